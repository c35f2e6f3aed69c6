"""The driver of a drive cycle: a PI controller on vehicle speed that works the throttle and the brake pedal.

The driver is part of the plant's environment (as the road is), never of the TCU: ``DriveCycleDriver.step``
gets the vehicle speed the plant has now and returns the throttle (%) and the brake torque at the wheels (N m)
for the next period. One PI output ``u`` (% of pedal) is split: ``u > 0`` is throttle, ``u < 0`` brake pedal
(``-u`` % of ``brake_max_nm``), so the driver brakes only when closing the throttle does not slow the car
enough, as a driver does. The speed error is taken against the trace ``preview_s`` ahead: a driver sees the
next second of the trace on the cycle's display (the legal driver's aid) and anticipates it; without preview a
PI lags the trace by about its integral time. The integral is clamped to the pedal range and frozen while the
output saturates in the direction of the error (anti-windup).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field


@dataclass(frozen=True)
class DriverParams:
    kp_pct_per_kph: float = field(default=6.0, metadata={"min": 0.0, "max": 100.0})
    ki_pct_per_kph_s: float = field(default=1.5, metadata={"min": 0.0, "max": 100.0})
    preview_s: float = field(default=1.0, metadata={"min": 0.0, "max": 5.0})
    # 100 % pedal: ~0.8 g for 1400 kg on 0.30 m tyres (1400 * 9.81 * 0.8 * 0.30 = 3296 N m)
    brake_max_nm: float = field(default=3300.0, metadata={"min": 0.0, "max": 20000.0})


class DriveCycleDriver:
    """Follows a speed trace ``t_s`` (s, rising) / ``speed_kph`` (km/h), linear between points, held after."""

    def __init__(self, t_s, speed_kph, params: DriverParams = DriverParams()):
        if len(t_s) != len(speed_kph) or len(t_s) < 2:
            raise ValueError("a speed trace needs matching times and speeds, at least two points")
        self.t = [float(x) for x in t_s]
        self.v = [float(x) for x in speed_kph]
        self.params = params
        self.integral_pct = 0.0
        self.throttle_pct = 0.0
        self.brake_nm = 0.0

    def target_kph(self, t_s: float) -> float:
        """The trace's speed (km/h) at ``t_s`` (s). The rule of ``hil.core.scenario.Profile``, written again
        here on purpose: the plant imports nothing of ``hil``, and the ``hil tcu`` process, which reads
        scenarios, must not import ``plant_sim``."""
        t, v = self.t, self.v
        if t_s <= t[0]:
            return v[0]
        if t_s >= t[-1]:
            return v[-1]
        i = bisect.bisect_right(t, t_s)
        return v[i - 1] + (t_s - t[i - 1]) / (t[i] - t[i - 1]) * (v[i] - v[i - 1])

    def step(self, t_s: float, speed_kph: float, dt_s: float) -> tuple[float, float]:
        """(throttle %, brake N m) for the period from ``t_s`` (s) of ``dt_s`` (s) at vehicle speed ``speed_kph``."""
        p = self.params
        error_kph = self.target_kph(t_s + p.preview_s) - speed_kph
        u = p.kp_pct_per_kph * error_kph + self.integral_pct
        saturated = (u >= 100.0 and error_kph > 0.0) or (u <= -100.0 and error_kph < 0.0)
        if not saturated:
            self.integral_pct = min(max(self.integral_pct + p.ki_pct_per_kph_s * error_kph * dt_s, -100.0), 100.0)
        u = min(max(u, -100.0), 100.0)
        self.throttle_pct = max(u, 0.0)
        self.brake_nm = max(-u, 0.0) / 100.0 * p.brake_max_nm
        return self.throttle_pct, self.brake_nm
