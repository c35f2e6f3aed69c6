"""Drive cycles: a legislated vehicle speed trace (km/h at 1 Hz) read from the package data ``configs/cycles/``.

``wltc_class3b.csv``: the WLTC class 3b (UNECE GTR No. 15; EU 2017/1151 Annex XXI, Sub-Annex 1), 1801 samples
at 0-1800 s, max 131.3 km/h, 23.27 km; the file's header names where the numbers were read from.
A run's figures against its trace are ``hil.core.metrics.drive_cycle_figures``'s.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from hil.core.config_loader import CONFIG_DIR, ConfigError

CYCLE_DIR = os.path.join(CONFIG_DIR, "cycles")


@dataclass(frozen=True)
class SpeedTrace:
    """A speed trace: ``t_s`` (s, strictly increasing from 0) and ``speed_kph`` (km/h, >= 0), same length."""

    name: str
    t_s: tuple[float, ...]
    speed_kph: tuple[float, ...]

    @property
    def duration_s(self) -> float:
        return self.t_s[-1]

    def distance_km(self) -> float:
        """The trace's distance (km): trapezoidal integral of the speed over time."""
        total_m = 0.0
        for i in range(1, len(self.t_s)):
            total_m += 0.5 * (self.speed_kph[i] + self.speed_kph[i - 1]) / 3.6 * (self.t_s[i] - self.t_s[i - 1])
        return total_m / 1000.0


def load_speed_trace(name_or_path: str) -> SpeedTrace:
    """A cycle by name (``configs/cycles/NAME.csv``) or path: ``#`` comment lines, a ``t_s,speed_kph`` header, rows."""
    path = name_or_path if os.path.exists(name_or_path) else os.path.join(CYCLE_DIR, f"{name_or_path}.csv")
    if not os.path.exists(path):
        known = sorted(f[:-4] for f in os.listdir(CYCLE_DIR) if f.endswith(".csv"))
        raise ConfigError(f"drive cycle {name_or_path!r}: no such file or name (known: {', '.join(known)})")
    t_s: list[float] = []
    speed_kph: list[float] = []
    with open(path, encoding="utf-8") as f:
        rows = [line.strip() for line in f if line.strip() and not line.startswith("#")]
    if not rows or rows[0] != "t_s,speed_kph":
        raise ConfigError(f"{path}: expected the header t_s,speed_kph")
    for n, row in enumerate(rows[1:], start=2):
        try:
            t, v = (float(x) for x in row.split(","))
        except ValueError:
            raise ConfigError(f"{path}: row {n}: expected two numbers, got {row!r}") from None
        if (t_s and t <= t_s[-1]) or (not t_s and t != 0.0) or not 0.0 <= v <= 400.0:
            raise ConfigError(f"{path}: row {n}: time must rise from 0 s and speed lie in [0, 400] km/h: {row!r}")
        t_s.append(t)
        speed_kph.append(v)
    if len(t_s) < 2:
        raise ConfigError(f"{path}: a speed trace needs at least two rows")
    return SpeedTrace(os.path.splitext(os.path.basename(path))[0], tuple(t_s), tuple(speed_kph))


def trace_speed_kph(trace: SpeedTrace, t_s: np.ndarray) -> np.ndarray:
    """The trace's speed (km/h) at the times ``t_s`` (s): linear between its points, held after the last."""
    return np.interp(t_s, np.asarray(trace.t_s), np.asarray(trace.speed_kph))
