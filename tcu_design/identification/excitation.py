"""Excitation signals for identifying the actuator (paper Sec. 3): the multisine and the steady-state staircase.

* :func:`multisine` - sines on the DFT grid ``k fs / N`` inside a band (the dynamics experiment).
* :func:`staircase` - an up-and-down duty staircase and its averaging windows (the steady-state map, from
  which the two-experiment Hammerstein fit takes ``phi``).

Units: duty in %, pressure in bar, time in samples of the TCU cycle.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike


def multisine_bins(
    n_samples: int = 1024,
    sample_rate_hz: float = 100.0,
    n_sines: int = 50,
    band_hz: tuple[float, float] = (0.0, 10.0),
) -> np.ndarray:
    """DFT bins ``k`` (frequency ``k * sample_rate_hz / n_samples``) of the multisine lines.

    Candidates are the bins with ``1 <= k < n_samples / 2`` and ``band_hz[0] <= f_k <= band_hz[1]``;
    ``n_sines`` of them are taken evenly spread over the candidates (lowest and highest included).
    """
    if n_samples < 4 or sample_rate_hz <= 0.0 or n_sines < 1:
        raise ValueError("multisine: need n_samples >= 4, sample_rate_hz > 0, n_sines >= 1")
    f_lo, f_hi = band_hz
    df = sample_rate_hz / n_samples
    k = np.arange(1, (n_samples + 1) // 2)
    f = k * df
    cand = k[(f >= f_lo - 1e-12 * df) & (f <= f_hi + 1e-12 * df)]
    if cand.size < n_sines:
        raise ValueError(
            f"multisine: only {cand.size} DFT bins (spacing {df:.4g} Hz) lie in {f_lo}..{f_hi} Hz, "
            f"{n_sines} sines requested"
        )
    idx = np.floor(np.linspace(0.0, cand.size - 1, n_sines) + 0.5).astype(int)
    return cand[idx]


def multisine(
    n_samples: int = 1024,
    sample_rate_hz: float = 100.0,
    n_sines: int = 50,
    band_hz: tuple[float, float] = (0.0, 10.0),
    offset_pct: float = 60.0,
    amplitude_pct: float = 15.0,
    seed: int | None = 0,
    phases: str = "random",
    line_amplitudes: str | ArrayLike = "flat",
    duty_range_pct: tuple[float, float] = (0.0, 100.0),
) -> np.ndarray:
    """Periodic multisine PWM duty in % (paper Sec. 3: 50 sines in 0-10 Hz, N = 1024 at 100 Hz).

    ``u(n) = offset_pct + s(n)``, ``s(n) = c * sum_m A_m cos(2 pi k_m n / N + phi_m)`` with the bins
    ``k_m`` from :func:`multisine_bins`, so the period is exactly ``n_samples`` and every line sits on
    one DFT bin. The scale ``c`` makes ``max |s| = amplitude_pct`` (the peak duty deviation), then the
    duty is clipped to ``duty_range_pct`` (no clipping happens when ``offset +- amplitude`` lies inside).

    Args:
        phases: ``"random"`` (uniform in [0, 2 pi), from ``numpy.random.default_rng(seed)``) or
            ``"schroeder"`` (``phi_m = -pi m (m - 1) / M``, low crest factor, deterministic).
        line_amplitudes: ``"flat"`` (all ``A_m = 1``, equal power per line), ``"random"`` (``A_m``
            uniform in [0.5, 1.0], drawn before the phases from the same generator), ``"pink"``
            (``A_m = (f_m / f_1)^(-1/2)``: power per line falling as ``1/f``, so the low lines that
            fix the static gain get more of the signal, 10x the amplitude of the 10 Hz line), or a
            sequence of ``n_sines`` non-negative amplitudes (relative; only their ratios matter).
        seed: the same seed gives the same signal.
    """
    bins = multisine_bins(n_samples, sample_rate_hz, n_sines, band_hz)
    rng = np.random.default_rng(seed)
    m = bins.size
    if isinstance(line_amplitudes, str):
        if line_amplitudes == "flat":
            amps = np.ones(m)
        elif line_amplitudes == "random":
            amps = rng.uniform(0.5, 1.0, m)
        elif line_amplitudes == "pink":
            amps = (bins / bins[0]) ** -0.5
        else:
            raise ValueError(
                f"multisine: line_amplitudes must be 'flat', 'random', 'pink' or a sequence, "
                f"got {line_amplitudes!r}"
            )
    else:
        amps = np.asarray(line_amplitudes, dtype=float).ravel()
        if amps.size != m or not np.all(np.isfinite(amps)) or np.any(amps < 0.0) or not np.any(amps > 0.0):
            raise ValueError(
                f"multisine: line_amplitudes needs {m} finite non-negative values, not all zero"
            )
    if phases == "random":
        ph = rng.uniform(0.0, 2.0 * math.pi, m)
    elif phases == "schroeder":
        idx = np.arange(1, m + 1)
        ph = -math.pi * idx * (idx - 1) / m
    else:
        raise ValueError(f"multisine: phases must be 'random' or 'schroeder', got {phases!r}")
    n = np.arange(n_samples)
    s = (amps[:, None] * np.cos(2.0 * math.pi * np.outer(bins, n) / n_samples + ph[:, None])).sum(axis=0)
    s *= amplitude_pct / np.max(np.abs(s))
    lo, hi = duty_range_pct
    return np.clip(offset_pct + s, lo, hi)


def staircase_levels(lo_pct: float = 40.0, hi_pct: float = 90.0, step_pct: float = 2.5) -> np.ndarray:
    """Duty levels of an up-and-down staircase: ``lo, lo + step, ..., hi, hi, ..., lo`` (%).

    Each level is visited once on the way up and once on the way down, so a level's two values sit on
    the rising and the falling branch of a hysteretic map and their mean on its centre line.
    """
    if not (step_pct > 0.0 and hi_pct > lo_pct):
        raise ValueError("staircase_levels: need step_pct > 0 and hi_pct > lo_pct")
    n = int(math.floor((hi_pct - lo_pct) / step_pct + 1e-9))
    up = lo_pct + step_pct * np.arange(n + 1)
    return np.concatenate([up, up[::-1]])


def staircase(
    levels_pct: Any,
    hold_samples: int = 50,
    ramp_samples: int = 20,
    average_samples: int = 20,
    start_pct: float | None = None,
) -> tuple[np.ndarray, list[slice]]:
    """Duty schedule (one value per sample) for a steady-state staircase, and the averaging windows.

    Each level takes ``hold_samples``: a linear ramp from the previous level over the first
    ``ramp_samples`` (a ramp rather than a jump, so the pressure does not overshoot and the point sits
    on the branch of the direction of travel), then constant; the window is its last
    ``average_samples``. ``start_pct`` (default: the first level) is where the first ramp starts.
    Returns ``(schedule, windows)`` with ``windows[i]`` the slice of ``schedule`` for level ``i``.
    """
    lv = np.asarray(levels_pct, dtype=float).ravel()
    if lv.size < 1 or not 1 <= ramp_samples < hold_samples or not 1 <= average_samples <= hold_samples - ramp_samples:
        raise ValueError(
            "staircase: need levels, 1 <= ramp_samples < hold_samples, 1 <= average_samples <= hold - ramp"
        )
    prev = float(lv[0] if start_pct is None else start_pct)
    parts, windows = [], []
    frac = np.arange(1, ramp_samples + 1) / ramp_samples
    for i, level in enumerate(lv):
        parts.append(prev + (level - prev) * frac)
        parts.append(np.full(hold_samples - ramp_samples, level))
        end = (i + 1) * hold_samples
        windows.append(slice(end - average_samples, end))
        prev = float(level)
    return np.concatenate(parts), windows


def staircase_means(pressure_bar: Any, windows: Iterable[slice]) -> np.ndarray:
    """Mean pressure in bar over each averaging window of :func:`staircase`."""
    y = np.asarray(pressure_bar, dtype=float)
    return np.array([float(np.mean(y[w])) for w in windows])
