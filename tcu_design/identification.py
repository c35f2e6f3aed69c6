"""Identification of the hydraulic actuator from excitation data (paper Sec. 3; DESIGN.md Sec. 3).

Offline numerics (scipy allowed; the real-time side is :mod:`tcu_emulator.actuator_model`):

* :func:`multisine` - the excitation: sines on the DFT grid ``k fs / N`` inside a band.
* :func:`read_identification_csv` - offline data (``t_s, duty_pct, pressure_bar``).
* :func:`fit_arx` - least squares ARX with input offset, paper Eq. 2.
* :func:`reduce_arx` - balanced truncation to order 2 with band-limited Gramians (see below).
* :func:`fit_hammerstein` / :func:`select_hammerstein` - paper Eq. 3, polynomial degree by validation.
* :func:`select_play` - the same with a play operator (duty hysteresis) in front, width by validation.
* :func:`tustin_d2c` / :func:`tustin_c2d` - bilinear transform both ways.
* :func:`identify` - everything at once; :func:`write_model_yaml` - the model file the TCU loads.

Units: duty ``u`` in %, pressure ``P`` in bar (differential, positive engages), time in s.
Polynomial convention (all models): ``a = [1, a1, ..., a_na]``, ``b = [b0, b1, ..., b_nb]``, the
coefficients of ``q^0, q^-1, ...``; ``A(q) P(k) = B(q) v(k)``; ``b0 = 0`` for Eq. 2 (one-sample delay).
Written that way they are also the coefficients of ``z`` in descending powers (same length), and are
ready for ``scipy.signal.lfilter(b, a, v)``.

Why band-limited Gramians for the reduction: the excitation holds no energy above ``band_hz`` (10 Hz,
Nyquist 50 Hz), so what an ARX(10,10) does there is not determined by the data; its spurious
out-of-band modes can carry large *ordinary* Hankel singular values and push the excited 5 Hz mode
out of an order-2 truncation. The Gramians used for the truncation are therefore the frequency-limited
ones (Gawronski & Juang), integrated over the excited band only,

    Wc = 1/(2 pi) int_{-W}^{W} F F^H dθ,   F(θ) = (e^{jθ} I - A)^{-1} B,   W = 2 pi band_hz dt_s
    Wo = 1/(2 pi) int_{-W}^{W} G^H G dθ,   G(θ) = C (e^{jθ} I - A)^{-1},

computed by adaptive quadrature (for ``W = pi`` they equal the Lyapunov Gramians, which a test checks),
followed by square-root balancing and truncation. The ordinary Hankel singular values of the full model
are reported too (the paper's), and the reduced model's frequency response is checked against the full
one in ``0..check_hz`` (6 Hz, paper Fig. 4).
"""

from __future__ import annotations

import csv
import logging
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.signal
import yaml
from numpy.typing import ArrayLike

from tcu_emulator.actuator_model import (
    CONVENTIONS,
    EXCITATION_KEYS,
    IdentifiedActuator,
    actuator_from_dict,
    play_array,
)

__all__ = [
    "ArxModel",
    "HammersteinModel",
    "ReducedModel",
    "IdentificationResult",
    "multisine",
    "multisine_bins",
    "read_identification_csv",
    "min_csv_samples",
    "fit_arx",
    "fit_hammerstein",
    "select_hammerstein",
    "select_play",
    "fit_static_nonlinearity",
    "fit_hammerstein_static",
    "static_cv_rms",
    "staircase",
    "staircase_levels",
    "staircase_means",
    "one_step_prediction",
    "prediction_mse",
    "simulate",
    "simulation_mse",
    "ss_from_tf",
    "discrete_gramians",
    "band_limited_gramians",
    "hankel_singular_values",
    "balanced_truncation",
    "reduce_arx",
    "second_order_characteristics",
    "tustin_d2c",
    "tustin_c2d",
    "split_feedthrough",
    "continuous_second_order",
    "frequency_response",
    "max_relative_response_error",
    "static_gain",
    "static_prediction",
    "steady_state_comparison",
    "identify",
    "result_to_dict",
    "write_model_yaml",
    "actuator_from_result",
]

log = logging.getLogger(__name__)


# ---------------------------------------------------------------------------------------------------
# Excitation
# ---------------------------------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------------------------------
# Offline data
# ---------------------------------------------------------------------------------------------------

CSV_COLUMNS = ("t_s", "duty_pct", "pressure_bar")


def min_csv_samples(na: int = 10, nb: int = 10) -> int:
    """Fewest samples :func:`read_identification_csv` accepts: ``4 (na + nb) + max(na, nb)`` (90 for 10/10).

    That leaves at least four equations per ARX parameter after the ``max(na, nb)`` start-up samples.
    """
    return 4 * (na + nb) + max(na, nb)


def read_identification_csv(
    path: str | Path,
    *,
    min_samples: int | None = None,
    max_jitter: float = 0.01,
    notes: list[str] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read ``t_s, duty_pct, pressure_bar`` from a CSV file with a header (extra columns are ignored).

    Returns ``(t_s, duty_pct, pressure_bar)`` on a uniform time grid; the model's sample time is then
    ``t_s[1] - t_s[0]`` (any rate is accepted; the observer applies Tustin with that dt).

    Non-uniform sampling: when ``max |dt - median(dt)| / median(dt) > max_jitter`` (1 %), the signals are
    resampled linearly onto ``t0 + k * median(dt)``; a note saying so is appended to ``notes`` (if given)
    and logged at WARNING level. A sample rate other than 100 Hz adds a note as well.

    Raises ``ValueError`` with one line ``"<path>: <what>"`` for: unreadable file, no header, a missing
    column, an empty / non-numeric / NaN / infinite value ("row N" counts data rows from 1; the file line
    is N + 1), fewer than ``min_samples`` rows (default :func:`min_csv_samples` = 90), or time that does
    not strictly increase ("non-monotone time at row N").
    """
    p = Path(path)
    min_n = min_csv_samples() if min_samples is None else int(min_samples)
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise ValueError(f"{p}: empty file (expected a header with {', '.join(CSV_COLUMNS)})")
            names = [h.strip() for h in header]
            cols = {}
            for c in CSV_COLUMNS:
                if c not in names:
                    raise ValueError(f"{p}: missing column '{c}' (header has: {', '.join(names)})")
                cols[c] = names.index(c)
            rows: list[tuple[float, float, float]] = []
            row_numbers: list[int] = []
            for row_no, row in enumerate(reader, start=1):
                if not row or all(not cell.strip() for cell in row):
                    continue
                values = []
                for c in CSV_COLUMNS:
                    j = cols[c]
                    cell = row[j].strip() if j < len(row) else ""
                    try:
                        x = float(cell)
                    except ValueError:
                        raise ValueError(
                            f"{p}: non-numeric value {cell!r} in column '{c}' at row {row_no}"
                        ) from None
                    if math.isnan(x):
                        raise ValueError(f"{p}: NaN in column '{c}' at row {row_no}")
                    if math.isinf(x):
                        raise ValueError(f"{p}: infinite value in column '{c}' at row {row_no}")
                    values.append(x)
                rows.append((values[0], values[1], values[2]))
                row_numbers.append(row_no)
    except OSError as exc:
        raise ValueError(f"{p}: cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a UTF-8 text file") from None
    if len(rows) < min_n:
        raise ValueError(f"{p}: fewer than {min_n} samples (got {len(rows)})")
    data = np.asarray(rows, dtype=float)
    t, u, y = data[:, 0], data[:, 1], data[:, 2]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{p}: non-monotone time at row {row_numbers[i]} (t_s={t[i]!r} after {t[i - 1]!r})")
    dt_med = float(np.median(dt))
    jitter = float(np.max(np.abs(dt - dt_med)) / dt_med)
    msgs: list[str] = []
    if jitter > max_jitter:
        n_new = int(math.floor((t[-1] - t[0]) / dt_med + 1e-9)) + 1
        t_new = t[0] + dt_med * np.arange(n_new)
        u = np.interp(t_new, t, u)
        y = np.interp(t_new, t, y)
        t = t_new
        msgs.append(
            f"{p}: sample time jitter {100.0 * jitter:.1f} % > {100.0 * max_jitter:.1f} %: "
            f"resampled linearly to dt = {dt_med:.6g} s ({n_new} samples)"
        )
        if n_new < min_n:
            raise ValueError(f"{p}: fewer than {min_n} samples after resampling (got {n_new})")
    if abs(dt_med - 0.01) > 1e-3 * 0.01:
        msgs.append(
            f"{p}: sample rate {1.0 / dt_med:.6g} Hz, not the TCU's 100 Hz: "
            f"the model's sample_time_s is {dt_med:.6g} s"
        )
    for msg in msgs:
        log.warning("%s", msg)
        if notes is not None:
            notes.append(msg)
    return t, u, y


# ---------------------------------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------------------------------


class DiscreteModel(Protocol):
    """What prediction / simulation need: polynomials, sample time and the input map ``v(u)``."""

    @property
    def a(self) -> np.ndarray: ...

    @property
    def b(self) -> np.ndarray: ...

    @property
    def dt_s(self) -> float: ...

    def input_signal(self, duty_pct: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class ArxModel:
    """Linear model ``A(q) P(k) = B(q) (u(k) - u_offset_pct)`` (paper Eq. 2; module conventions).

    ``a = [1, a1, ..., a_na]``, ``b = [b0, b1, ..., b_nb]`` (``b0 = 0`` from :func:`fit_arx`, possibly
    nonzero for a reduced model); pressure in bar, duty in %, ``dt_s`` the sample time in s.
    """

    a: np.ndarray
    b: np.ndarray
    u_offset_pct: float
    dt_s: float

    @property
    def na(self) -> int:
        return len(self.a) - 1

    @property
    def nb(self) -> int:
        return len(self.b) - 1

    def input_signal(self, duty_pct: np.ndarray) -> np.ndarray:
        """``v = u - u_off`` in %."""
        return np.asarray(duty_pct, dtype=float) - self.u_offset_pct

    def poles(self) -> np.ndarray:
        return np.roots(self.a)


@dataclass(frozen=True, eq=False)
class HammersteinModel:
    """``A(q) P(k) = B(q) v(k)``, ``v = phi(u) (u - u_off)`` (paper Eq. 3; module conventions).

    ``poly``: ``phi`` in powers of duty %, highest first (``numpy.polyval``), evaluated with the duty
    clipped to ``duty_range_pct`` (the fitted range). Normalised so that the mean of ``phi`` over the
    fitting data is 1 (so ``B`` carries the average small-signal gain; ``phi = 1`` is the linear model).
    ``play_halfwidth_pct``: a play operator in front (:class:`~tcu_emulator.actuator_model.DutyPlay`,
    started at the first sample of a sequence); 0 is the paper's Eq. 3.
    """

    a: np.ndarray
    b: np.ndarray
    poly: np.ndarray
    u_offset_pct: float
    dt_s: float
    duty_range_pct: tuple[float, float] = (0.0, 100.0)
    play_halfwidth_pct: float = 0.0

    @property
    def degree(self) -> int:
        return len(self.poly) - 1

    def phi(self, duty_pct: np.ndarray) -> np.ndarray:
        lo, hi = self.duty_range_pct
        return np.polyval(self.poly, np.clip(np.asarray(duty_pct, dtype=float), lo, hi))

    def static_input(self, duty_pct: np.ndarray) -> np.ndarray:
        """``phi(u) (u - u_off)`` without the play: the input for a duty held constant (%)."""
        u = np.asarray(duty_pct, dtype=float)
        return self.phi(u) * (u - self.u_offset_pct)

    def input_signal(self, duty_pct: np.ndarray) -> np.ndarray:
        """Input of the linear part for a duty sequence (%): the play operator, then ``phi``."""
        return self.static_input(play_array(duty_pct, self.play_halfwidth_pct))

    def poles(self) -> np.ndarray:
        return np.roots(self.a)


def _lag_matrix(x: np.ndarray, lags: Iterable[int], start: int) -> np.ndarray:
    """Columns ``x(k - i)`` for ``i`` in ``lags``, rows ``k = start .. N-1``."""
    n = x.size
    return np.column_stack([x[start - i : n - i] for i in lags])


def _lstsq(phi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares with column scaling (the regressors mix bar and % of very different sizes)."""
    scale = np.linalg.norm(phi, axis=0)
    scale[scale == 0.0] = 1.0
    theta, *_ = np.linalg.lstsq(phi / scale, y, rcond=None)
    return theta / scale


def _check_xy(duty_pct: Any, pressure_bar: Any, n_min: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    u = np.asarray(duty_pct, dtype=float).ravel()
    y = np.asarray(pressure_bar, dtype=float).ravel()
    if u.shape != y.shape:
        raise ValueError(f"{what}: duty and pressure differ in length ({u.size} vs {y.size})")
    if u.size < n_min:
        raise ValueError(f"{what}: need at least {n_min} samples, got {u.size}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError(f"{what}: data contain NaN or infinite values")
    return u, y


def _fit_linear(v: np.ndarray, y: np.ndarray, na: int, nb: int) -> tuple[np.ndarray, np.ndarray]:
    n0 = max(na, nb)
    phi = np.hstack([-_lag_matrix(y, range(1, na + 1), n0), _lag_matrix(v, range(1, nb + 1), n0)])
    theta = _lstsq(phi, y[n0:])
    return np.concatenate([[1.0], theta[:na]]), np.concatenate([[0.0], theta[na:]])


def fit_arx(
    duty_pct: Any, pressure_bar: Any, na: int, nb: int, u_offset_pct: float, dt_s: float = 0.01
) -> ArxModel:
    """Least-squares ARX with input offset (paper Eq. 2), one-sample delay (no ``b0``).

    Minimises ``sum_k e(k)^2`` over ``k = max(na, nb) .. N-1`` with
    ``e(k) = A(q) P(k) - B(q) (u(k) - u_off)``; pressure in bar, duty in %.
    """
    if na < 1 or nb < 1:
        raise ValueError("fit_arx: na and nb must be >= 1")
    u, y = _check_xy(duty_pct, pressure_bar, 2 * (na + nb) + max(na, nb), "fit_arx")
    a, b = _fit_linear(u - u_offset_pct, y, na, nb)
    return ArxModel(a=a, b=b, u_offset_pct=float(u_offset_pct), dt_s=float(dt_s))


def _hammerstein_ls(
    y: np.ndarray, w: np.ndarray, na: int, nb: int, n_iter: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Equation-error Hammerstein LS on (possibly prefiltered) ``y`` and basis inputs ``w`` (m, N).

    Returns ``(a[1:], b[1:], c, cost)``: over-parameterised LS, rank-1 separation, alternating LS.
    """
    m = w.shape[0]
    n0 = max(na, nb)
    ylags = -_lag_matrix(y, range(1, na + 1), n0)
    wlags = np.stack([_lag_matrix(w[j], range(1, nb + 1), n0) for j in range(m)], axis=2)  # (rows, nb, m)
    target = y[n0:]
    theta = _lstsq(np.hstack([ylags, wlags.reshape(wlags.shape[0], nb * m)]), target)
    uu, ss, vvt = np.linalg.svd(theta[na:].reshape(nb, m))
    c = vvt[0].copy()
    a = theta[:na]
    b = uu[:, 0] * ss[0]
    best = math.inf
    for _ in range(max(1, n_iter)):
        th = _lstsq(np.hstack([ylags, wlags @ c]), target)
        a, b = th[:na], th[na:]
        th = _lstsq(np.hstack([ylags, np.einsum("rij,i->rj", wlags, b)]), target)
        a, c = th[:na], th[na:]
        pred = ylags @ a + np.einsum("rij,i,j->r", wlags, b, c)
        j = float(np.mean((target - pred) ** 2))
        done = best - j <= 1e-12 * max(best, 1e-300)
        best = min(best, j)
        if done:
            break
    return a, b, c, best


def fit_hammerstein(
    duty_pct: Any,
    pressure_bar: Any,
    degree: int,
    u_offset_pct: float,
    dt_s: float = 0.01,
    na: int = 2,
    nb: int = 2,
    method: str = "sm",
    n_iter: int = 20,
    n_sm_iter: int = 30,
    a_init: ArrayLike | None = None,
    play_halfwidth_pct: float = 0.0,
) -> HammersteinModel:
    """Hammerstein model (paper Eq. 3): ``A(q) P = B(q) phi(u) (u - u_off)``, ``phi`` of ``degree``.

    With ``play_halfwidth_pct > 0`` the duty first passes the play operator of that half-width and
    ``u`` below is the played duty (the width itself is chosen by :func:`select_play`).

    1. Over-parameterised least squares: with ``x = (u - u_off) / s`` (``s = max |u - u_off|``) the
       regressors ``x(k-i)^j (u(k-i) - u_off)``, ``i = 1..nb``, ``j = 0..degree``, make the model linear
       in ``a`` and ``theta_ij = b_i c_j``.
    2. Rank-1 separation: the leading singular pair of ``[theta_ij]`` gives ``b`` and ``c``.
    3. Alternating least squares, ``(a, b)`` with ``c`` fixed, then ``(a, c)`` with ``b`` fixed; each
       step lowers the same criterion (at most ``n_iter`` rounds).
    4. Normalisation: mean of ``phi`` over the fitting data = 1; ``phi`` is stored in powers of duty.

    ``method="ls"`` stops there: the equation-error fit of the paper, which minimises the one-step
    prediction residual but is biased by measurement noise on ``P`` for a low order (a 5 Hz system
    read with 0.05 bar noise came out near 13 Hz in our tests). ``method="sm"`` (default) repeats
    steps 1-3 on data prefiltered by ``1/A`` of the previous estimate (Steiglitz-McBride iterations,
    at most ``n_sm_iter``; the first prefilter is ``a_init`` if given, else ``1``), which approaches the
    output-error (simulation) fit the pure predictor needs. An unstable estimate ends the iterations;
    of the plain LS fit and the iterates, the one with the lowest free-run simulation MSE on the fitting
    data is returned, so ``"sm"`` never simulates the fitting data worse than ``"ls"``.
    """
    if degree < 0 or na < 1 or nb < 1:
        raise ValueError("fit_hammerstein: need degree >= 0, na >= 1, nb >= 1")
    if method not in ("ls", "sm"):
        raise ValueError(f"fit_hammerstein: method must be 'ls' or 'sm', got {method!r}")
    m = degree + 1
    u, y = _check_xy(duty_pct, pressure_bar, 2 * (na + nb * m) + max(na, nb), "fit_hammerstein")
    if not (play_halfwidth_pct >= 0.0 and math.isfinite(play_halfwidth_pct)):
        raise ValueError(f"fit_hammerstein: play_halfwidth_pct must be finite and >= 0, got {play_halfwidth_pct!r}")
    u = play_array(u, play_halfwidth_pct)
    du = u - u_offset_pct
    scale = float(np.max(np.abs(du))) or 1.0
    x = du / scale
    w = np.stack([x**j * du for j in range(m)])  # (m, N): basis inputs w_j = x^j (u - u_off)

    def sim_cost(a_: np.ndarray, b_: np.ndarray, c_: np.ndarray) -> float:
        """Free-run simulation MSE on the fitting data (measured initial conditions)."""
        return _free_run_mse(np.concatenate([[1.0], a_]), np.concatenate([[0.0], b_]), c_ @ w, y)

    def ls_fit(y_: np.ndarray, w_: np.ndarray) -> tuple[np.ndarray, tuple]:
        a_, b_, c_, _ = _hammerstein_ls(y_, w_, na, nb, n_iter)
        return np.concatenate([[1.0], a_]), (a_, b_, c_)

    first = ls_fit(y, w)
    a, b, c = first[1]
    if method == "sm":
        a, b, c = _steiglitz_mcbride(ls_fit, lambda params: sim_cost(*params), y, w, first, a_init, n_sm_iter)
    mean_phi = float(np.mean(np.polynomial.polynomial.polyval(x, c)))
    if abs(mean_phi) < 1e-12 * float(np.max(np.abs(c))):
        mean_phi = float(c[np.argmax(np.abs(c))])
    c = c / mean_phi
    b = b * mean_phi
    # phi(u) = sum_j c_j ((u - u_off) / s)^j  ->  powers of u, highest first
    shift = np.polynomial.Polynomial([-u_offset_pct / scale, 1.0 / scale])
    poly_u = np.polynomial.Polynomial(c)(shift).coef[::-1]
    if poly_u.size < m:
        poly_u = np.concatenate([np.zeros(m - poly_u.size), poly_u])
    return HammersteinModel(
        a=np.concatenate([[1.0], a]),
        b=np.concatenate([[0.0], b]),
        poly=poly_u,
        u_offset_pct=float(u_offset_pct),
        dt_s=float(dt_s),
        duty_range_pct=(float(np.min(u)), float(np.max(u))),
        play_halfwidth_pct=float(play_halfwidth_pct),
    )


def select_hammerstein(
    fit_duty: Any,
    fit_pressure: Any,
    val_duty: Any,
    val_pressure: Any,
    degrees: Iterable[int],
    u_offset_pct: float,
    dt_s: float = 0.01,
    na: int = 2,
    nb: int = 2,
    criterion: str = "sim",
    rel_tol: float = 0.01,
    method: str = "sm",
    a_init: ArrayLike | None = None,
    static_duty: Any = None,
    static_pressure: Any = None,
    play_halfwidth_pct: float = 0.0,
) -> tuple[HammersteinModel, dict[int, dict[str, float]]]:
    """Fit one Hammerstein model per candidate degree; keep the best on the validation data.

    ``play_halfwidth_pct``: the play operator every candidate gets (:func:`fit_hammerstein`); not with
    static data (a steady-state map has no hysteresis direction to fit).

    ``criterion``: ``"sim"`` (free-run simulation MSE, what the pure predictor does; default) or
    ``"pred"`` (one-step prediction MSE). Parsimony: the lowest degree whose score is within
    ``rel_tol`` (1 %) of the best is chosen. ``method``, ``a_init``: see :func:`fit_hammerstein`.
    With ``static_duty`` / ``static_pressure`` (a measured steady-state map) each candidate is the
    two-experiment model of :func:`fit_hammerstein_static` instead; ``phi`` is then a fit of static data,
    so its degree is chosen on static data too: by the leave-one-out error of the static fit
    (:func:`static_cv_rms`, score ``"static_cv_rms"`` in bar; same parsimony rule), not by ``criterion``
    (the dynamic scores are still reported).
    Returns the model and ``{degree: {"pred_mse", "sim_mse"}}`` (validation data, bar^2).
    """
    if criterion not in ("sim", "pred"):
        raise ValueError(f"select_hammerstein: criterion must be 'sim' or 'pred', got {criterion!r}")
    degs = sorted(set(int(d) for d in degrees))
    if not degs:
        raise ValueError("select_hammerstein: no candidate degree")
    vu = np.asarray(val_duty, dtype=float)
    vy = np.asarray(val_pressure, dtype=float)
    models: dict[int, HammersteinModel] = {}
    scores: dict[int, dict[str, float]] = {}
    if (static_duty is None) != (static_pressure is None):
        raise ValueError("select_hammerstein: give both static_duty and static_pressure, or neither")
    if static_duty is not None and play_halfwidth_pct != 0.0:
        raise ValueError("select_hammerstein: a play operator is not fitted together with static data")
    for d in degs:
        if static_duty is None:
            mdl = fit_hammerstein(
                fit_duty, fit_pressure, d, u_offset_pct, dt_s, na, nb, method=method, a_init=a_init,
                play_halfwidth_pct=play_halfwidth_pct,
            )
        else:
            mdl = fit_hammerstein_static(
                fit_duty, fit_pressure, static_duty, static_pressure, d, u_offset_pct, dt_s, na, nb,
                method=method, a_init=a_init,
            )
        models[d] = mdl
        scores[d] = {"pred_mse": prediction_mse(mdl, vu, vy), "sim_mse": simulation_mse(mdl, vu, vy)}
        if static_duty is not None:
            scores[d]["static_cv_rms"] = static_cv_rms(static_duty, static_pressure, d, u_offset_pct)
    key = "sim_mse" if criterion == "sim" else "pred_mse"
    if static_duty is not None:
        key = "static_cv_rms"
    finite = {d: s[key] for d, s in scores.items() if math.isfinite(s[key])}
    if not finite:
        raise ValueError("select_hammerstein: every candidate degree diverged on the validation data")
    best = min(finite.values())
    limit = best * (1.0 + rel_tol) + 1e-12 * float(np.var(vy))
    chosen = min(d for d, s in finite.items() if s <= limit)
    return models[chosen], scores


def select_play(
    fit_duty: Any,
    fit_pressure: Any,
    val_duty: Any,
    val_pressure: Any,
    halfwidths_pct: Iterable[float],
    degrees: Iterable[int],
    u_offset_pct: float,
    dt_s: float = 0.01,
    rel_tol: float = 0.01,
    **kwargs: Any,
) -> tuple[HammersteinModel, dict[int, dict[str, float]], dict[float, dict[str, float]]]:
    """Hammerstein model with a play operator in front: the half-width by validation simulation MSE.

    For each candidate half-width (%) the degree is chosen by :func:`select_hammerstein` (``kwargs``
    go there); of those models the one with the lowest free-run simulation MSE on the validation data is
    kept, but a width > 0 only if it beats the model without play (the paper's Eq. 3) by more than
    ``rel_tol``. A width for which every degree diverges is skipped. Returns the model, its degree
    scores (as :func:`select_hammerstein`) and ``{halfwidth: {"degree", "sim_mse", "pred_mse"}}``
    (validation, bar^2).
    """
    widths = sorted(set(float(h) for h in halfwidths_pct) | {0.0})
    if any(not (h >= 0.0 and math.isfinite(h)) for h in widths):
        raise ValueError(f"select_play: half-widths must be finite and >= 0, got {widths}")
    degs = list(degrees)
    candidates: dict[float, tuple[HammersteinModel, dict[int, dict[str, float]]]] = {}
    table: dict[float, dict[str, float]] = {}
    for h in widths:
        try:
            mdl, scores = select_hammerstein(
                fit_duty, fit_pressure, val_duty, val_pressure, degs, u_offset_pct, dt_s, rel_tol=rel_tol,
                play_halfwidth_pct=h, **kwargs,
            )
        except ValueError:
            if h == 0.0:
                raise
            log.info("select_play: every degree diverged with a play of %g %%; width skipped", h)
            continue
        candidates[h] = (mdl, scores)
        table[h] = {"degree": mdl.degree, **scores[mdl.degree]}
    best = min(table, key=lambda h: table[h]["sim_mse"])
    if not table[best]["sim_mse"] < table[0.0]["sim_mse"] * (1.0 - rel_tol):
        best = 0.0
    mdl, scores = candidates[best]
    return mdl, scores, table


# ---------------------------------------------------------------------------------------------------
# Static nonlinearity from a steady-state staircase (two-experiment Hammerstein identification)
# ---------------------------------------------------------------------------------------------------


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


def _phi_basis(duty_pct: np.ndarray, u_offset_pct: float, scale: float, degree: int) -> np.ndarray:
    du = duty_pct - u_offset_pct
    x = du / scale
    return np.stack([x**j * du for j in range(degree + 1)], axis=1)  # (N, degree + 1)


def _poly_in_duty(c: np.ndarray, u_offset_pct: float, scale: float) -> np.ndarray:
    """``sum_j c_j ((u - u_off) / s)^j`` in powers of ``u``, highest first, length ``len(c)``."""
    shift = np.polynomial.Polynomial([-u_offset_pct / scale, 1.0 / scale])
    poly_u = np.polynomial.Polynomial(c)(shift).coef[::-1]
    if poly_u.size < c.size:
        poly_u = np.concatenate([np.zeros(c.size - poly_u.size), poly_u])
    return poly_u


def fit_static_nonlinearity(
    duty_pct: Any, pressure_bar: Any, degree: int, u_offset_pct: float
) -> np.ndarray:
    """Least squares ``P_ss(u) ~ phi(u) (u - u_off)`` for measured steady-state points (bar, %).

    ``phi`` of ``degree`` in powers of duty, highest first (``numpy.polyval``); the fit is in the
    scaled basis ``x^j (u - u_off)``, ``x = (u - u_off) / max |u - u_off|``. The residual is the
    pressure error, so points near ``u_off`` (where ``phi`` hardly matters) get no extra weight.
    """
    u, p = _check_xy(duty_pct, pressure_bar, degree + 2, "fit_static_nonlinearity")
    if degree < 0:
        raise ValueError("fit_static_nonlinearity: degree must be >= 0")
    scale = float(np.max(np.abs(u - u_offset_pct))) or 1.0
    c = _lstsq(_phi_basis(u, u_offset_pct, scale, degree), p)
    return _poly_in_duty(c, u_offset_pct, scale)


def static_cv_rms(duty_pct: Any, pressure_bar: Any, degree: int, u_offset_pct: float) -> float:
    """Leave-one-out RMS error in bar of :func:`fit_static_nonlinearity` (PRESS, via the hat matrix)."""
    u, p = _check_xy(duty_pct, pressure_bar, degree + 2, "static_cv_rms")
    scale = float(np.max(np.abs(u - u_offset_pct))) or 1.0
    x = _phi_basis(u, u_offset_pct, scale, degree)
    q, _ = np.linalg.qr(x / np.linalg.norm(x, axis=0))
    resid = p - q @ (q.T @ p)
    lev = np.sum(q * q, axis=1)
    if np.any(lev > 1.0 - 1e-9):
        return math.inf
    return float(np.sqrt(np.mean((resid / (1.0 - lev)) ** 2)))


def _dc_constrained_ls(v: np.ndarray, y: np.ndarray, na: int, nb: int, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Equation-error LS of ``A(q) y = B(q) v`` subject to ``B(1) = gain A(1)`` (static gain ``gain``).

    ``b_nb`` is eliminated: ``y(k) - g v(k-nb) = sum a_i (g v(k-nb) - y(k-i)) + sum_{i<nb} b_i (v(k-i) - v(k-nb))``.
    Returns the monic ``a`` and ``b`` (``b0 = 0``) lists.
    """
    n0 = max(na, nb)
    target = y[n0:]
    ylags = _lag_matrix(y, range(1, na + 1), n0)
    vlast = v[n0 - nb : v.size - nb]
    cols = [gain * vlast[:, None] - ylags]
    if nb > 1:
        cols.append(_lag_matrix(v, range(1, nb), n0) - vlast[:, None])
    theta = _lstsq(np.hstack(cols), target - gain * vlast)
    a = theta[:na]
    b_head = theta[na:]
    b_last = gain * (1.0 + float(np.sum(a))) - float(np.sum(b_head))
    return np.concatenate([[1.0], a]), np.concatenate([[0.0], b_head, [b_last]])


def _free_run_mse(a: np.ndarray, b: np.ndarray, v: np.ndarray, y: np.ndarray) -> float:
    """Free-run simulation MSE of ``A y = B v`` started from the measured first ``len(a) - 1`` samples."""
    n0 = max(len(a), len(b)) - 1
    zi = scipy.signal.lfiltic(b, a, y[n0 - 1 :: -1], v[n0 - 1 :: -1])
    with np.errstate(over="ignore", invalid="ignore"):
        out, _ = scipy.signal.lfilter(b, a, v[n0:], zi=zi)
        err = float(np.mean((y[n0:] - out) ** 2))
    return err if math.isfinite(err) else math.inf


def _steiglitz_mcbride(ls_fit, cost, y: np.ndarray, u: np.ndarray, first: tuple, a_init: ArrayLike | None,
                       n_iter: int) -> tuple:
    """Steiglitz-McBride iterations around a least-squares fit ``ls_fit(y, u) -> (A, params)``.

    Each round refits on ``y`` and ``u`` (along their last axis) prefiltered by ``1/A`` of the previous
    estimate; the first prefilter is ``a_init`` if stable, else ``first``'s ``A``, else 1. Stops at an
    unstable estimate or when ``A`` stops changing (at most ``n_iter`` rounds). Returns the ``params`` of
    lowest ``cost(params)`` among ``first`` and the iterates.
    """
    a_first, params_first = first
    best = (cost(params_first), params_first)
    filt = np.asarray(a_init, dtype=float) if a_init is not None else a_first
    if not _is_stable(filt):
        filt = a_first if _is_stable(a_first) else np.ones(1)
    for _ in range(max(1, n_iter)):
        a_new, params = ls_fit(scipy.signal.lfilter([1.0], filt, y), scipy.signal.lfilter([1.0], filt, u))
        if not _is_stable(a_new):
            break
        c = cost(params)
        if c < best[0]:
            best = (c, params)
        step = float(np.max(np.abs(a_new - filt))) if filt.size == a_new.size else math.inf
        filt = a_new
        if step < 1e-10:
            break
    return best[1]


def fit_hammerstein_static(
    fit_duty: Any,
    fit_pressure: Any,
    static_duty: Any,
    static_pressure: Any,
    degree: int,
    u_offset_pct: float,
    dt_s: float = 0.01,
    na: int = 2,
    nb: int = 2,
    method: str = "sm",
    n_sm_iter: int = 30,
    a_init: ArrayLike | None = None,
) -> HammersteinModel:
    """Two-experiment Hammerstein model (paper Eq. 3): ``phi`` from steady state, dynamics from excitation.

    1. ``phi`` (``degree``) from the measured steady-state points ``static_duty`` / ``static_pressure``
       (e.g. the up-and-down :func:`staircase`) by :func:`fit_static_nonlinearity`, so that
       ``phi(u) (u - u_off)`` is the steady-state pressure in bar.
    2. With ``v = phi(u) (u - u_off)`` fixed (duty clipped to the staircase range for ``phi``), the linear
       part ``A(q) P = B(q) v`` from the excitation data ``fit_*`` under ``B(1) = A(1)`` (unit static
       gain: the static curve is the measured one, the excitation only sets the dynamics), by
       equation-error LS (``method="ls"``) or, default ``"sm"``, Steiglitz-McBride iterations with the
       same constraint (first prefilter ``a_init`` if stable), keeping of LS and iterates the one with
       the lowest free-run simulation MSE on the fitting data.
    3. Normalisation as :func:`fit_hammerstein`: mean ``phi`` over the fitting data = 1 (``b`` scaled
       by the inverse, so the static curve is unchanged); ``duty_range_pct`` = the staircase range.
    """
    if degree < 0 or na < 1 or nb < 1:
        raise ValueError("fit_hammerstein_static: need degree >= 0, na >= 1, nb >= 1")
    if method not in ("ls", "sm"):
        raise ValueError(f"fit_hammerstein_static: method must be 'ls' or 'sm', got {method!r}")
    u, y = _check_xy(fit_duty, fit_pressure, 2 * (na + nb) + max(na, nb), "fit_hammerstein_static")
    su, sp = _check_xy(static_duty, static_pressure, degree + 2, "fit_hammerstein_static (static data)")
    poly = fit_static_nonlinearity(su, sp, degree, u_offset_pct)
    rng = (float(np.min(su)), float(np.max(su)))
    v = np.polyval(poly, np.clip(u, *rng)) * (u - u_offset_pct)
    def ls_fit(y_: np.ndarray, v_: np.ndarray) -> tuple[np.ndarray, tuple]:
        a_, b_ = _dc_constrained_ls(v_, y_, na, nb, 1.0)
        return a_, (a_, b_)

    first = ls_fit(y, v)
    a, b = first[1]
    if method == "sm":
        a, b = _steiglitz_mcbride(ls_fit, lambda params: _free_run_mse(*params, v, y), y, v, first, a_init,
                                  n_sm_iter)
    mean_phi = float(np.mean(np.polyval(poly, np.clip(u, *rng))))
    if abs(mean_phi) < 1e-12 * float(np.max(np.abs(poly))):
        mean_phi = 1.0
    return HammersteinModel(
        a=a,
        b=b * mean_phi,
        poly=poly / mean_phi,
        u_offset_pct=float(u_offset_pct),
        dt_s=float(dt_s),
        duty_range_pct=rng,
    )


# ---------------------------------------------------------------------------------------------------
# Prediction and simulation
# ---------------------------------------------------------------------------------------------------


def _start(model: DiscreteModel) -> int:
    return max(len(model.a), len(model.b)) - 1


def one_step_prediction(model: DiscreteModel, duty_pct: Any, pressure_bar: Any) -> np.ndarray:
    """One-step-ahead prediction ``P^(k) = B(q) v(k) + (1 - A(q)) P(k)`` from measured past data, bar.

    The first ``max(na, nb)`` entries (no full past) are NaN.
    """
    u = np.asarray(duty_pct, dtype=float)
    y = np.asarray(pressure_bar, dtype=float)
    v = model.input_signal(u)
    pred = scipy.signal.lfilter(model.b, [1.0], v) + y - scipy.signal.lfilter(model.a, [1.0], y)
    pred[: _start(model)] = np.nan
    return pred


def prediction_mse(model: DiscreteModel, duty_pct: Any, pressure_bar: Any) -> float:
    """Mean square one-step prediction residual, bar^2 (the paper's 0.2376 / 0.1308 figure)."""
    y = np.asarray(pressure_bar, dtype=float)
    n0 = _start(model)
    return float(np.mean((y[n0:] - one_step_prediction(model, duty_pct, y)[n0:]) ** 2))


def simulate(model: DiscreteModel, duty_pct: Any, pressure_bar: Any = None) -> np.ndarray:
    """Free-run (open-loop) simulation in bar: the model fed with duty only.

    With ``pressure_bar`` given, the first ``max(na, nb)`` samples are the measured ones and set the
    initial conditions; without it the model starts at rest (``v = 0``, ``P = 0``: 0 bar at ``u_off``).
    """
    u = np.asarray(duty_pct, dtype=float)
    v = model.input_signal(u)
    if pressure_bar is None:
        return scipy.signal.lfilter(model.b, model.a, v)
    y = np.asarray(pressure_bar, dtype=float)
    n0 = _start(model)
    out = np.empty_like(v)
    out[:n0] = y[:n0]
    if n0 == 0:
        return scipy.signal.lfilter(model.b, model.a, v)
    zi = scipy.signal.lfiltic(model.b, model.a, y[n0 - 1 :: -1], v[n0 - 1 :: -1])
    out[n0:], _ = scipy.signal.lfilter(model.b, model.a, v[n0:], zi=zi)
    return out


def simulation_mse(model: DiscreteModel, duty_pct: Any, pressure_bar: Any) -> float:
    """Mean square free-run simulation error in bar^2 (measured initial conditions, see :func:`simulate`)."""
    y = np.asarray(pressure_bar, dtype=float)
    n0 = _start(model)
    with np.errstate(over="ignore", invalid="ignore"):
        err = float(np.mean((y[n0:] - simulate(model, duty_pct, y)[n0:]) ** 2))
    return err if math.isfinite(err) else math.inf


# ---------------------------------------------------------------------------------------------------
# State space, Gramians, balanced truncation
# ---------------------------------------------------------------------------------------------------


def ss_from_tf(b: ArrayLike, a: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Controllable canonical realisation ``(A, B, C, D)`` of ``B(q)/A(q)`` (module conventions)."""
    av = np.asarray(a, dtype=float)
    bv = np.asarray(b, dtype=float)
    n = max(av.size, bv.size) - 1
    a0 = av[0]
    av = np.concatenate([av, np.zeros(n + 1 - av.size)]) / a0
    bv = np.concatenate([bv, np.zeros(n + 1 - bv.size)]) / a0
    d = bv[0]
    c = bv[1:] - d * av[1:]
    am = np.zeros((n, n))
    am[0, :] = -av[1:]
    am[1:, :-1] = np.eye(n - 1)
    bm = np.zeros((n, 1))
    bm[0, 0] = 1.0
    return am, bm, c.reshape(1, n), np.array([[d]])


def discrete_gramians(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Controllability and observability Gramians of a stable discrete system (Lyapunov equations)."""
    wc = scipy.linalg.solve_discrete_lyapunov(a, b @ b.T)
    wo = scipy.linalg.solve_discrete_lyapunov(a.T, c.T @ c)
    return (wc + wc.T) / 2.0, (wo + wo.T) / 2.0


def band_limited_gramians(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, band_rad: float, epsrel: float = 1e-10
) -> tuple[np.ndarray, np.ndarray]:
    """Frequency-limited Gramians over ``|θ| <= band_rad`` (rad/sample, ``<= pi``); see module docstring.

    ``Wc = (1/pi) Re int_0^W F F^H dθ``, ``Wo = (1/pi) Re int_0^W G^H G dθ`` by adaptive Gauss-Kronrod
    quadrature (``scipy.integrate.quad_vec``) with breakpoints at the pole angles. Needs no pole on the
    unit circle inside the band; stability is not required.
    """
    if not 0.0 < band_rad <= math.pi:
        raise ValueError(f"band_rad must be in (0, pi], got {band_rad}")
    n = a.shape[0]
    eye = np.eye(n)

    def integrand(theta: float) -> np.ndarray:
        x = np.linalg.inv(np.exp(1j * theta) * eye - a)
        f = x @ b
        g = c @ x
        return np.concatenate([(f @ f.conj().T).real.ravel(), (g.conj().T @ g).real.ravel()])

    ang = np.abs(np.angle(np.linalg.eigvals(a)))
    pts = sorted(set(float(t) for t in ang if 1e-9 < t < band_rad - 1e-9))
    res, _ = scipy.integrate.quad_vec(
        integrand, 0.0, band_rad, epsrel=epsrel, points=pts or None, limit=20000
    )
    wc = res[: n * n].reshape(n, n) / math.pi
    wo = res[n * n :].reshape(n, n) / math.pi
    return (wc + wc.T) / 2.0, (wo + wo.T) / 2.0


def _psd_factor(w: np.ndarray) -> np.ndarray:
    """``L`` with ``W = L L^T`` for a symmetric positive semidefinite ``W`` (eigen-decomposition)."""
    lam, vec = np.linalg.eigh((w + w.T) / 2.0)
    return vec * np.sqrt(np.clip(lam, 0.0, None))


def hankel_singular_values(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, band_rad: float | None = None
) -> np.ndarray:
    """Hankel singular values, descending (``sqrt(eig(Wc Wo))`` via the square-root factors).

    ``band_rad=None``: ordinary discrete Gramians (stable systems only); else band-limited Gramians.
    """
    wc, wo = discrete_gramians(a, b, c) if band_rad is None else band_limited_gramians(a, b, c, band_rad)
    return np.linalg.svd(_psd_factor(wo).T @ _psd_factor(wc), compute_uv=False)


def balanced_truncation(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, order: int, band_rad: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Square-root balanced truncation of a discrete system to ``order`` states.

    ``band_rad=None`` uses the ordinary Gramians, otherwise the band-limited ones. With
    ``Wc = Lc Lc^T``, ``Wo = Lo Lo^T`` and ``Lo^T Lc = U S V^T``: ``T = Lc V_r S_r^-1/2``,
    ``T^-1 = S_r^-1/2 U_r^T Lo^T``; returns ``(Ar, Br, Cr, Dr, singular_values)`` (``D`` unchanged).
    """
    wc, wo = discrete_gramians(a, b, c) if band_rad is None else band_limited_gramians(a, b, c, band_rad)
    lc, lo = _psd_factor(wc), _psd_factor(wo)
    u, s, vt = np.linalg.svd(lo.T @ lc)
    if order < 1 or order > a.shape[0]:
        raise ValueError(f"balanced_truncation: order must be 1..{a.shape[0]}, got {order}")
    if s[order - 1] <= 1e-14 * s[0]:
        raise ValueError(f"balanced_truncation: system has fewer than {order} significant states")
    root = 1.0 / np.sqrt(s[:order])
    t = (lc @ vt[:order].T) * root
    ti = (u[:, :order].T @ lo.T) * root[:, None]
    return ti @ a @ t, ti @ b, c @ t, np.array(d, dtype=float), s


def second_order_characteristics(a: ArrayLike, dt_s: float) -> tuple[float, float]:
    """Natural frequency in Hz and damping ratio of a 2nd-order discrete ``A(q) = 1 + a1 q^-1 + a2 q^-2``.

    Poles mapped exactly, ``s = ln(z) / dt``; ``wn = sqrt(s1 s2)``, ``zeta = -(s1 + s2) / (2 wn)`` (also
    for two real poles, where ``zeta > 1``).
    """
    z = np.roots(np.asarray(a, dtype=float))
    if z.size != 2:
        raise ValueError("second_order_characteristics: need a 2nd-order A polynomial")
    s = np.log(z.astype(complex)) / dt_s
    wn = math.sqrt(abs(complex(s[0] * s[1])))
    zeta = float(-(s[0] + s[1]).real / (2.0 * wn)) if wn > 0 else 1.0
    return wn / (2.0 * math.pi), zeta


@dataclass(frozen=True, eq=False)
class ReducedModel:
    """Reduced-order model of an ARX and how it was obtained.

    ``model``: the reduced :class:`ArxModel` (``a``, ``b`` of length ``order + 1``; ``b0`` = the full
    model's ``b0``, 0 for Eq. 2). ``hankel_singular_values``: ordinary ones of the full model (NaN when the
    full model is unstable); ``band_singular_values``: the band-limited ones that drove the truncation.
    ``in_band_max_rel_error``: ``max |G_r - G| / max |G|`` over ``0..check_hz``.
    """

    model: ArxModel
    hankel_singular_values: np.ndarray
    band_singular_values: np.ndarray
    band_hz: float
    method: str
    natural_frequency_hz: float
    damping: float
    check_hz: float
    in_band_max_rel_error: float
    notes: tuple[str, ...] = ()


def _ss_to_tf(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    num, den = scipy.signal.ss2tf(a, b, c, d)
    return np.real(den), np.real(num[0])


def _is_stable(a: ArrayLike) -> bool:
    return bool(np.all(np.abs(np.roots(np.asarray(a, dtype=float))) < 1.0))


def reduce_arx(
    model: ArxModel, order: int = 2, band_hz: float | None = 10.0, check_hz: float = 6.0
) -> ReducedModel:
    """Balanced truncation of an ARX to ``order`` with Gramians limited to ``0..band_hz`` (module docstring).

    ``band_hz=None`` (or at/above Nyquist) uses the ordinary Gramians. Should the band-limited
    truncation come out unstable (frequency-limited truncation does not guarantee stability), the
    ordinary truncation is used instead and a note says so.
    """
    am, bm, cm, dm = ss_from_tf(model.b, model.a)
    dt = model.dt_s
    nyq_hz = 0.5 / dt
    notes: list[str] = []
    try:
        hsv = hankel_singular_values(am, bm, cm) if _is_stable(model.a) else np.full(am.shape[0], np.nan)
    except (np.linalg.LinAlgError, ValueError):
        hsv = np.full(am.shape[0], np.nan)
    if not _is_stable(model.a):
        notes.append("full-order model unstable: ordinary Hankel singular values undefined (NaN)")
    if band_hz is None or band_hz >= nyq_hz:
        band_rad, method, eff_band = None, "balanced truncation (ordinary Gramians)", nyq_hz
    else:
        band_rad = 2.0 * math.pi * band_hz * dt
        method = f"balanced truncation with band-limited Gramians (0-{band_hz:g} Hz)"
        eff_band = float(band_hz)
    ar, br, cr, dr, sv = balanced_truncation(am, bm, cm, dm, order, band_rad)
    den, num = _ss_to_tf(ar, br, cr, dr)
    if not _is_stable(den) and band_rad is not None and _is_stable(model.a):
        ar, br, cr, dr, _ = balanced_truncation(am, bm, cm, dm, order, None)
        den, num = _ss_to_tf(ar, br, cr, dr)
        method = "balanced truncation (ordinary Gramians; band-limited result was unstable)"
        notes.append("band-limited truncation unstable, fell back to ordinary balanced truncation")
    reduced = ArxModel(a=den / den[0], b=num / den[0], u_offset_pct=model.u_offset_pct, dt_s=dt)
    if order == 2:
        wn_hz, zeta = second_order_characteristics(reduced.a, dt)
    else:
        wn_hz, zeta = math.nan, math.nan
    err = max_relative_response_error(model, reduced, min(check_hz, nyq_hz))
    return ReducedModel(
        model=reduced,
        hankel_singular_values=hsv,
        band_singular_values=sv,
        band_hz=eff_band,
        method=method,
        natural_frequency_hz=wn_hz,
        damping=zeta,
        check_hz=float(check_hz),
        in_band_max_rel_error=err,
        notes=tuple(notes),
    )


# ---------------------------------------------------------------------------------------------------
# Bilinear (Tustin) transform
# ---------------------------------------------------------------------------------------------------


def _pad(p: ArrayLike, n: int) -> np.ndarray:
    """Descending-power polynomial left-padded with zeros to degree ``n``."""
    pv = np.atleast_1d(np.asarray(p, dtype=float))
    pv = np.trim_zeros(pv, "f") if np.any(pv) else np.zeros(1)
    if pv.size > n + 1:
        raise ValueError("numerator degree exceeds denominator degree")
    return np.concatenate([np.zeros(n + 1 - pv.size), pv])


def _bilinear_substitute(coef: np.ndarray, up: np.ndarray, down: np.ndarray) -> np.ndarray:
    """``sum_k coef_k X^(n-k)`` with ``X = up/down``, multiplied through by ``down^n`` (highest first)."""
    n = coef.size - 1
    out = np.zeros(n + 1)
    for k, ck in enumerate(coef):
        term = np.array([ck])
        for _ in range(n - k):
            term = np.polymul(term, up)
        for _ in range(k):
            term = np.polymul(term, down)
        out = np.polyadd(out, term)
    out = np.asarray(out, dtype=float)
    return np.concatenate([np.zeros(n + 1 - out.size), out])


def tustin_d2c(num_z: ArrayLike, den_z: ArrayLike, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete ``N(z)/D(z)`` (descending powers of z) to continuous via ``z = (1 + s T/2)/(1 - s T/2)``.

    Returns ``(num_s, den_s)`` in descending powers of s, both of the denominator's length, ``den_s``
    monic. The module's ``q^-1`` lists (``b``, ``a`` of equal length) are valid ``num_z``, ``den_z``.
    """
    den = np.trim_zeros(np.asarray(den_z, dtype=float), "f")
    n = den.size - 1
    num = _pad(num_z, n)
    t = float(dt_s)
    up, down = np.array([t, 2.0]), np.array([-t, 2.0])  # z = (2 + sT) / (2 - sT)
    ns = _bilinear_substitute(num, up, down)
    ds = _bilinear_substitute(den, up, down)
    if abs(ds[0]) < 1e-14 * np.max(np.abs(ds)):
        raise ValueError("tustin_d2c: pole at z = -1 has no continuous counterpart")
    return ns / ds[0], ds / ds[0]


def tustin_c2d(num_s: ArrayLike, den_s: ArrayLike, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous ``N(s)/D(s)`` to discrete via ``s = (2/T)(z - 1)/(z + 1)``; inverse of :func:`tustin_d2c`.

    Returns ``(num_z, den_z)`` in descending powers of z (equal length, = ``q^-1`` lists), monic ``den_z``.
    """
    den = np.trim_zeros(np.asarray(den_s, dtype=float), "f")
    n = den.size - 1
    num = _pad(num_s, n)
    g = 2.0 / float(dt_s)
    up, down = np.array([g, -g]), np.array([1.0, 1.0])
    nz = _bilinear_substitute(num, up, down)
    dz = _bilinear_substitute(den, up, down)
    return nz / dz[0], dz / dz[0]


def split_feedthrough(num_s: ArrayLike, den_s: ArrayLike) -> tuple[float, float, float, float, float]:
    """``(d s^2 + n1 s + n2)/(s^2 + a1 s + a2)`` -> ``(b1, b2, a1, a2, d)`` with
    ``G(s) = (b1 s + b2)/(s^2 + a1 s + a2) + d``."""
    den = np.asarray(den_s, dtype=float)
    if den.size != 3:
        raise ValueError("split_feedthrough: need a 2nd-order denominator")
    den = den / den[0]
    num = _pad(num_s, 2) / float(np.asarray(den_s, dtype=float)[0])
    d = num[0]
    return (float(num[1] - d * den[1]), float(num[2] - d * den[2]), float(den[1]), float(den[2]), float(d))


def continuous_second_order(model: DiscreteModel) -> tuple[float, float, float, float, float]:
    """Tustin transform of a 2nd-order discrete model, split as in :func:`split_feedthrough`."""
    n = max(len(model.a), len(model.b))
    b = np.concatenate([np.asarray(model.b, dtype=float), np.zeros(n - len(model.b))])  # q^-1 lists:
    a = np.concatenate([np.asarray(model.a, dtype=float), np.zeros(n - len(model.a))])  # pad at the end
    num_s, den_s = tustin_d2c(b, a, model.dt_s)
    return split_feedthrough(num_s, den_s)


# ---------------------------------------------------------------------------------------------------
# Frequency and steady-state responses
# ---------------------------------------------------------------------------------------------------


def frequency_response(model: DiscreteModel, freqs_hz: Any) -> np.ndarray:
    """``B(e^{-jwT}) / A(e^{-jwT})`` of the linear part, bar per % of ``v``, at ``freqs_hz``."""
    w = np.exp(-2j * math.pi * np.asarray(freqs_hz, dtype=float) * model.dt_s)
    return np.polyval(np.asarray(model.b)[::-1], w) / np.polyval(np.asarray(model.a)[::-1], w)


def max_relative_response_error(
    full: DiscreteModel, reduced: DiscreteModel, f_max_hz: float, n_points: int = 400
) -> float:
    """``max |G_r(f) - G(f)| / max |G(f)|`` over ``0 <= f <= f_max_hz``."""
    f = np.linspace(0.0, f_max_hz, n_points)
    g = frequency_response(full, f)
    gr = frequency_response(reduced, f)
    return float(np.max(np.abs(gr - g)) / np.max(np.abs(g)))


def static_gain(model: DiscreteModel) -> float:
    """``B(1) / A(1)``: steady-state bar per % of ``v``."""
    return float(np.sum(model.b) / np.sum(model.a))


def static_prediction(model: DiscreteModel, duty_pct: Any) -> np.ndarray:
    """Steady-state pressure in bar the model predicts for each constant duty in % (the centre of a play
    operator's band: each duty held on its own, not a sequence)."""
    u = np.asarray(duty_pct, dtype=float)
    static_input = getattr(model, "static_input", None)
    return static_gain(model) * (static_input(u) if static_input is not None else model.input_signal(u))


def steady_state_comparison(
    result: IdentificationResult, map_duty_pct: Any, map_pressure_bar: Any
) -> dict[str, Any]:
    """Each model's static prediction at the measured steady-state map points (paper Fig. 5).

    Returns ``{"duty_pct", "measured_bar", "arx10", "reduced", "hammerstein"}`` (arrays, bar) plus
    ``"mse": {model: mean square deviation from the map, bar^2}``.
    """
    u = np.asarray(map_duty_pct, dtype=float)
    p = np.asarray(map_pressure_bar, dtype=float)
    if u.shape != p.shape:
        raise ValueError("steady_state_comparison: map duty and pressure differ in length")
    out: dict[str, Any] = {"duty_pct": u, "measured_bar": p}
    mse = {}
    for name, mdl in (
        ("arx10", result.arx),
        ("reduced", result.reduced.model),
        ("hammerstein", result.hammerstein),
    ):
        pred = static_prediction(mdl, u)
        out[name] = pred
        mse[name] = float(np.mean((pred - p) ** 2))
    out["mse"] = mse
    return out


# ---------------------------------------------------------------------------------------------------
# Everything at once, and the model file
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """All identified models and their metrics (bar^2 for the MSEs).

    ``metrics = {"fit": {...}, "validation": {...}}``, each with ``mse_arx10, mse_reduced,
    mse_hammerstein`` (one-step prediction residual MSE, the paper's number), ``sim_mse_arx10,
    sim_mse_reduced, sim_mse_hammerstein`` (free-run simulation) and ``n_samples``.
    ``static_experiment``: ``None`` (``phi`` from the excitation data, paper Eq. 3 in one fit) or, for the
    two-experiment model of :func:`fit_hammerstein_static`, ``{"duty_pct", "pressure_bar"}`` (the
    measured steady-state points) and ``"rms_residual_bar"`` (of the model's static curve at them).
    """

    arx: ArxModel
    reduced: ReducedModel
    hammerstein: HammersteinModel
    reduced_continuous: tuple[float, float, float, float, float]
    hammerstein_continuous: tuple[float, float, float, float, float]
    hammerstein_natural_frequency_hz: float
    hammerstein_damping: float
    hammerstein_scores: dict[int, dict[str, float]]
    hammerstein_criterion: str
    hammerstein_method: str
    metrics: dict[str, dict[str, float]]
    sample_time_s: float
    notes: tuple[str, ...] = field(default=())
    static_experiment: dict[str, Any] | None = None
    play_scores: dict[float, dict[str, float]] | None = None


def _metrics(models: Mapping[str, DiscreteModel], u: np.ndarray, y: np.ndarray) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, mdl in models.items():
        out[f"mse_{name}"] = prediction_mse(mdl, u, y)
    for name, mdl in models.items():
        out[f"sim_mse_{name}"] = simulation_mse(mdl, u, y)
    out["n_samples"] = int(u.size)
    return out


def identify(
    fit_duty: Any,
    fit_pressure: Any,
    val_duty: Any,
    val_pressure: Any,
    dt_s: float,
    na: int = 10,
    nb: int = 10,
    u_offset_pct: float = 60.0,
    poly_degrees: Iterable[int] = range(0, 5),
    *,
    band_hz: float | None = 10.0,
    check_hz: float = 6.0,
    degree_criterion: str = "sim",
    hammerstein_method: str = "sm",
    static_duty: Any = None,
    static_pressure: Any = None,
    play_halfwidths_pct: Iterable[float] = (0.0,),
) -> IdentificationResult:
    """Paper Sec. 3 end to end: ARX(na, nb), its 2nd-order reduction, the 2nd-order Hammerstein model.

    Fits on ``fit_*``, scores on both sets, picks the Hammerstein degree from ``poly_degrees`` on the
    validation set (:func:`select_hammerstein`, ``degree_criterion``), converts both 2nd-order models
    with Tustin (``T = dt_s``). ``band_hz``: the excited band the reduction keeps (:func:`reduce_arx`).
    ``hammerstein_method``: ``"sm"`` (default; Steiglitz-McBride, first prefilter = the reduced model's
    ``A``) or ``"ls"`` (the paper's plain equation-error least squares), see :func:`fit_hammerstein`.
    ``static_duty``, ``static_pressure``: measured steady-state points (a staircase); when given, the
    Hammerstein model takes ``phi`` from them and only its dynamics from ``fit_*``
    (:func:`fit_hammerstein_static`); ARX and reduced models are unaffected.
    ``play_halfwidths_pct``: candidate half-widths (%) of a play operator in front of the Hammerstein
    model, chosen on the validation set (:func:`select_play`); ``(0,)`` (default) is the paper's Eq. 3.
    Not with static data.
    """
    fu, fy = _check_xy(fit_duty, fit_pressure, 2 * (na + nb) + max(na, nb), "identify (fit data)")
    vu, vy = _check_xy(val_duty, val_pressure, 2 * (na + nb) + max(na, nb), "identify (validation data)")
    arx = fit_arx(fu, fy, na, nb, u_offset_pct, dt_s)
    reduced = reduce_arx(arx, 2, band_hz, check_hz)
    widths = [float(h) for h in play_halfwidths_pct]
    play_scores = None
    if static_duty is not None or widths in ([], [0.0]):
        if any(h != 0.0 for h in widths):
            raise ValueError("identify: a play operator is not fitted together with a static staircase")
        ham, scores = select_hammerstein(
            fu, fy, vu, vy, poly_degrees, u_offset_pct, dt_s,
            criterion=degree_criterion, method=hammerstein_method, a_init=reduced.model.a,
            static_duty=static_duty, static_pressure=static_pressure,
        )
    else:
        ham, scores, play_scores = select_play(
            fu, fy, vu, vy, widths, poly_degrees, u_offset_pct, dt_s,
            criterion=degree_criterion, method=hammerstein_method, a_init=reduced.model.a,
        )
    static = None
    if static_duty is not None:
        su = np.asarray(static_duty, dtype=float).ravel()
        sp = np.asarray(static_pressure, dtype=float).ravel()
        rms = float(np.sqrt(np.mean((static_prediction(ham, su) - sp) ** 2)))
        static = {"duty_pct": su, "pressure_bar": sp, "rms_residual_bar": rms}
    models: dict[str, DiscreteModel] = {"arx10": arx, "reduced": reduced.model, "hammerstein": ham}
    notes = list(reduced.notes)
    for name, mdl in models.items():
        if not _is_stable(mdl.a):
            notes.append(f"{name} model is unstable (poles {np.round(np.roots(mdl.a), 4).tolist()})")
    h_wn, h_zeta = second_order_characteristics(ham.a, dt_s)
    return IdentificationResult(
        arx=arx,
        reduced=reduced,
        hammerstein=ham,
        reduced_continuous=continuous_second_order(reduced.model),
        hammerstein_continuous=continuous_second_order(ham),
        hammerstein_natural_frequency_hz=h_wn,
        hammerstein_damping=h_zeta,
        hammerstein_scores=scores,
        hammerstein_criterion=degree_criterion,
        hammerstein_method=hammerstein_method,
        metrics={"fit": _metrics(models, fu, fy), "validation": _metrics(models, vu, vy)},
        sample_time_s=float(dt_s),
        notes=tuple(notes),
        static_experiment=static,
        play_scores=play_scores,
    )


def _floats(x: Any) -> list[float]:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


def _continuous_dict(c: tuple[float, float, float, float, float]) -> dict[str, Any]:
    b1, b2, a1, a2, d = c
    return {"num": [b1, b2], "den": [1.0, a1, a2], "feedthrough": d}


def result_to_dict(result: IdentificationResult, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The model-file mapping (see :mod:`tcu_emulator.actuator_model` for keys and conventions).

    ``extra`` adds top-level keys (provenance; ``excitation`` belongs here: ``seed, n_samples, n_sines,
    band_hz, offset_pct, amplitude_pct``, missing entries written as null). An ``extra`` key that
    collides with a model key is a ``ValueError``.
    """
    r = result
    red = r.reduced
    ham = r.hammerstein
    data: dict[str, Any] = {
        "format": "tcc-hil actuator model",
        "version": 1,
        "conventions": dict(CONVENTIONS),
        "sample_time_s": r.sample_time_s,
        "arx": {
            "na": r.arx.na,
            "nb": r.arx.nb,
            "u_offset_pct": r.arx.u_offset_pct,
            "a": _floats(r.arx.a),
            "b": _floats(r.arx.b),
        },
        "reduced": {
            "a": _floats(red.model.a),
            "b": _floats(red.model.b),
            "natural_frequency_hz": float(red.natural_frequency_hz),
            "damping": float(red.damping),
            "hankel_singular_values": _floats(red.hankel_singular_values),
            "band_singular_values": _floats(red.band_singular_values),
            "band_hz": float(red.band_hz),
            "method": red.method,
            "in_band_max_rel_error": float(red.in_band_max_rel_error),
            "check_hz": float(red.check_hz),
            "continuous": _continuous_dict(r.reduced_continuous),
        },
        "hammerstein": {
            "degree": ham.degree,
            "poly": _floats(ham.poly),
            "duty_range_pct": [float(ham.duty_range_pct[0]), float(ham.duty_range_pct[1])],
            "play_halfwidth_pct": float(ham.play_halfwidth_pct),
            "normalisation": "mean of phi over the fitting data = 1",
            "method": _hammerstein_method_text(r),
            "phi_source": "multisine" if r.static_experiment is None else "staircase",
            "a": _floats(ham.a),
            "b": _floats(ham.b),
            "natural_frequency_hz": float(r.hammerstein_natural_frequency_hz),
            "damping": float(r.hammerstein_damping),
            "continuous": _continuous_dict(r.hammerstein_continuous),
            "degree_selection": {
                "criterion": "validation simulation MSE"
                if r.hammerstein_criterion == "sim"
                else "validation prediction MSE",
                "scores": {
                    int(d): {k: float(v) for k, v in s.items()} for d, s in r.hammerstein_scores.items()
                },
            },
        },
        "metrics": {
            part: {k: (int(v) if k == "n_samples" else float(v)) for k, v in m.items()}
            for part, m in r.metrics.items()
        },
        "notes": list(r.notes),
    }
    if r.play_scores is not None:
        data["hammerstein"]["play_selection"] = {
            "criterion": "validation simulation MSE (degree chosen per width)",
            "scores": {float(h): {k: (int(v) if k == "degree" else float(v)) for k, v in s.items()}
                       for h, s in r.play_scores.items()},
        }
    if r.static_experiment is not None:
        se = r.static_experiment
        data["hammerstein"]["static_experiment"] = {
            "duty_pct": _floats(se["duty_pct"]),
            "pressure_bar": [round(x, 5) for x in _floats(se["pressure_bar"])],
            "rms_residual_bar": float(se["rms_residual_bar"]),
        }
    extra = dict(extra or {})
    exc = dict(extra.pop("excitation", None) or {})
    data["excitation"] = {k: exc.get(k) for k in EXCITATION_KEYS} | {
        k: v for k, v in exc.items() if k not in EXCITATION_KEYS
    }
    for k, v in extra.items():
        if k in data:
            raise ValueError(f"write_model_yaml: extra key '{k}' collides with a model key")
        data[k] = v
    return _plain(data)


def _hammerstein_method_text(r: IdentificationResult) -> str:
    lin = {"sm": "Steiglitz-McBride prefiltered LS", "ls": "equation-error LS"}[r.hammerstein_method]
    if r.static_experiment is None:
        return lin
    return f"phi: LS fit of the steady-state staircase; linear part: {lin} on the multisine, unit static gain"


def _plain(x: Any) -> Any:
    """numpy scalars / arrays / tuples -> plain Python for yaml.safe_dump."""
    if isinstance(x, Mapping):
        return {(k if isinstance(k, (str, int)) else str(k)): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


class _ModelDumper(yaml.SafeDumper):
    """Block style for mappings, flow style for lists of numbers (one line per coefficient vector)."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flow = all(x is None or isinstance(x, (int, float)) for x in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_ModelDumper.add_representer(list, _represent_list)


def write_model_yaml(
    result: IdentificationResult, path: str | Path, extra: Mapping[str, Any] | None = None
) -> Path:
    """Write the model file the TCU loads with :func:`tcu_emulator.actuator_model.load_actuator_model`.

    The mapping is validated by the loader's own checks before it is written.
    """
    data = result_to_dict(result, extra)
    p = Path(path)
    actuator_from_dict(data, source=str(p))
    p.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.dump(data, Dumper=_ModelDumper, sort_keys=False, default_flow_style=False, width=110)
    p.write_text(text, encoding="utf-8")
    return p


def actuator_from_result(
    result: IdentificationResult, extra: Mapping[str, Any] | None = None
) -> IdentifiedActuator:
    """The :class:`IdentifiedActuator` the model file would load to, without a file."""
    return actuator_from_dict(result_to_dict(result, extra), source="<memory>")
