"""Engine: torque map T_e(throttle, speed), first-order torque lag, idle governor, ECU torque estimate.

Torques in N m (positive drives), speeds in rad/s, throttle in % (0..100).
"""
from __future__ import annotations

import random
from dataclasses import dataclass, field

import numpy as np

from .kernels.mechanics import RADPS_TO_RPM, WOT_SPEED, WOT_TORQUE, engine_request_nm

# Full-load curve of a 2.0 L naturally aspirated engine (guess, typical of 2000-era 4-cylinders).
WOT_SPEED_RPM = (0.0, 600.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0, 4500.0, 5000.0, 5500.0,
                 6000.0, 6500.0)
WOT_TORQUE_NM = (0.0, 95.0, 130.0, 150.0, 160.0, 168.0, 175.0, 180.0, 183.0, 180.0, 174.0, 165.0, 150.0, 120.0)


@dataclass(frozen=True)
class EngineParams:
    torque_lag_s: float = field(default=0.1, metadata={"min": 0.005, "max": 1.0})   # DESIGN.md guess
    friction_torque_nm: float = field(default=12.0, metadata={"min": 0.0, "max": 60.0})  # at 3000 rpm, guess
    idle_speed_rpm: float = field(default=750.0, metadata={"min": 400.0, "max": 1500.0})
    idle_gain_nm_per_rpm: float = field(default=0.4, metadata={"min": 0.0, "max": 10.0})  # governor P gain
    idle_torque_max_nm: float = field(default=60.0, metadata={"min": 0.0, "max": 200.0})
    # ECU torque estimate error (paper's "torque estimation error"): T_est = (1+gain) T_e + bias + U(-b, b)
    estimate_bias_nm: float = field(default=0.0, metadata={"min": -100.0, "max": 100.0})
    estimate_gain_error: float = field(default=0.0, metadata={"min": -0.5, "max": 0.5})
    estimate_random_nm: float = field(default=0.0, metadata={"min": 0.0, "max": 100.0})
    estimate_seed: int = 1


def full_load_table() -> np.ndarray:
    """The full-load curve as the kernels' 2 x 14 float array (rows ``WOT_SPEED`` rpm, ``WOT_TORQUE`` N m)."""
    table = np.empty((2, len(WOT_SPEED_RPM)))
    table[WOT_SPEED], table[WOT_TORQUE] = WOT_SPEED_RPM, WOT_TORQUE_NM
    table.flags.writeable = False
    return table


class Engine:
    """Static torque request and the ECU estimate; the lag state lives in the plant state vector."""

    def __init__(self, p: EngineParams):
        self.p = p
        self._rng = random.Random(p.estimate_seed)
        self.full_load = full_load_table()

    def torque_request_nm(self, throttle_pct: float, w_e_radps: float) -> float:
        """Indicated torque the engine heads for (before the lag): map x throttle - friction + idle governor
        (``plant_sim.kernels.mechanics.engine_request_nm``)."""
        p = self.p
        return engine_request_nm(self.full_load, float(p.friction_torque_nm), float(p.idle_speed_rpm),
                                 float(p.idle_gain_nm_per_rpm), float(p.idle_torque_max_nm), float(throttle_pct),
                                 float(w_e_radps))

    def torque_derivative(self, torque_nm: float, request_nm: float) -> float:
        """d T_e / dt of the first-order lag (N m/s)."""
        return (request_nm - torque_nm) / self.p.torque_lag_s

    def estimate_nm(self, torque_nm: float) -> float:
        """ECU estimate with bias, gain error and a bounded uniform random error (new draw per call)."""
        p = self.p
        noise = self._rng.uniform(-p.estimate_random_nm, p.estimate_random_nm) if p.estimate_random_nm else 0.0
        return (1.0 + p.estimate_gain_error) * torque_nm + p.estimate_bias_nm + noise

    def estimate_noise_nm(self, n: int) -> list[float]:
        """The random errors (N m) of the next ``n`` ``estimate_nm`` calls, drawn now from the same stream (it moves
        on as those calls would move it): ``random.Random.uniform(-a, a)`` is ``-a + (a - -a) * random()``."""
        a = self.p.estimate_random_nm
        if not a:
            return [0.0] * n
        draw, low, span = self._rng.random, -a, a - -a
        return [low + span * draw() for _ in range(n)]


def idle_speed_radps(p: EngineParams) -> float:
    return p.idle_speed_rpm / RADPS_TO_RPM


