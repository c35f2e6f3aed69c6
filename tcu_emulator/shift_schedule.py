"""The TCU's 4-speed shift schedule and its TCC lock-up schedule (drive cycles: the TCU selects the gear).

Shift lines: the vehicle speed (km/h, from CAN) at which to shift up from gear g to g+1 (``up_*_kph[g-1]``)
and down from g+1 to g (``down_*_kph[g-1]``), at light throttle (``throttle_light_pct`` and below) and heavy
throttle (``throttle_heavy_pct`` and above), linear in throttle between: the classic two-point schedule, early
upshifts when cruising, late ones when accelerating hard. Each down line lies below its up line at every
throttle (hysteresis, checked when built), so a speed between them never makes the gear hunt; one gear step
at a time, and at most one shift per ``min_gear_time_s``.

Lock-up (TCC slip control) is permitted only in ``lockup_gears`` above ``lockup_on_kph`` (off again below
``lockup_off_kph``), with the throttle open (a positive slip target needs engine torque driving the
turbine: in overrun the clutch stays open), and never through a shift: when the schedule decides a shift
the clutch is released at once, the gear request goes out ``release_before_shift_s`` later (the clutch's
pressure has fallen), and slip control is re-applied ``reapply_after_shift_s`` after the request once the
gearbox reports the requested gear. Speeds km/h, throttle %, times s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class ShiftScheduleParams:
    throttle_light_pct: float = field(default=10.0, metadata={"min": 0.0, "max": 100.0})
    throttle_heavy_pct: float = field(default=80.0, metadata={"min": 0.0, "max": 100.0})
    # 1->2, 2->3, 3->4 (the F4A42's ratios: ~1,900 rpm before a light upshift, ~4,900 rpm before a heavy one)
    up_light_kph: tuple[float, ...] = (18.0, 35.0, 55.0)
    up_heavy_kph: tuple[float, ...] = (50.0, 90.0, 135.0)
    # 2->1, 3->2, 4->3
    down_light_kph: tuple[float, ...] = (10.0, 25.0, 42.0)
    down_heavy_kph: tuple[float, ...] = (35.0, 70.0, 105.0)
    min_gear_time_s: float = field(default=1.5, metadata={"min": 0.0, "max": 60.0})
    release_before_shift_s: float = field(default=0.2, metadata={"min": 0.0, "max": 5.0})
    reapply_after_shift_s: float = field(default=1.0, metadata={"min": 0.0, "max": 30.0})
    lockup_gears: tuple[int, ...] = (3, 4)
    lockup_on_kph: float = field(default=40.0, metadata={"min": 0.0, "max": 300.0})
    lockup_off_kph: float = field(default=35.0, metadata={"min": 0.0, "max": 300.0})
    lockup_min_throttle_pct: float = field(default=2.0, metadata={"min": 0.0, "max": 100.0})


def _line_kph(light: float, heavy: float, p: ShiftScheduleParams, throttle_pct: float) -> float:
    span = p.throttle_heavy_pct - p.throttle_light_pct
    f = min(max((throttle_pct - p.throttle_light_pct) / span, 0.0), 1.0)
    return light + f * (heavy - light)


class ShiftSchedule:
    """``update(t_s, speed_kph, throttle_pct, engaged_gear)`` once per TCU cycle with valid inputs: returns
    whether TCC slip control is permitted; ``requested_gear`` is what TCU_TccCommand's GearRequest carries
    (0 until the first update: the gearbox keeps its gear)."""

    def __init__(self, params: ShiftScheduleParams, n_gears: int):
        p = params
        lines = (p.up_light_kph, p.up_heavy_kph, p.down_light_kph, p.down_heavy_kph)
        if any(len(line) != n_gears - 1 for line in lines):
            raise ValueError(f"shift_schedule: each shift line needs {n_gears - 1} speeds (gears 1..{n_gears})")
        if not p.throttle_light_pct < p.throttle_heavy_pct:
            raise ValueError("shift_schedule: throttle_light_pct must be below throttle_heavy_pct")
        for g in range(n_gears - 1):
            if not (p.down_light_kph[g] < p.up_light_kph[g] and p.down_heavy_kph[g] < p.up_heavy_kph[g]):
                raise ValueError(f"shift_schedule: the {g + 2}->{g + 1} down line must lie below the "
                                 f"{g + 1}->{g + 2} up line (hysteresis)")
        if not p.lockup_off_kph <= p.lockup_on_kph:
            raise ValueError("shift_schedule: lockup_off_kph must not exceed lockup_on_kph")
        if not all(1 <= g <= n_gears for g in p.lockup_gears):
            raise ValueError(f"shift_schedule: lockup_gears must be in 1..{n_gears}")
        self.params = p
        self.n_gears = n_gears
        self.requested_gear = 0
        self.target_gear = 0
        self.decided_s = -math.inf  # when the pending shift to target_gear was decided
        self.requested_s = -math.inf  # when requested_gear last changed
        self.lockup_speed_ok = False
        self.shifts = 0  # gear requests changed

    def up_kph(self, gear: int, throttle_pct: float) -> float:
        """Speed (km/h) of the upshift from ``gear`` at ``throttle_pct``."""
        p = self.params
        return _line_kph(p.up_light_kph[gear - 1], p.up_heavy_kph[gear - 1], p, throttle_pct)

    def down_kph(self, gear: int, throttle_pct: float) -> float:
        """Speed (km/h) of the downshift from ``gear`` (>= 2) to ``gear - 1`` at ``throttle_pct``."""
        p = self.params
        return _line_kph(p.down_light_kph[gear - 2], p.down_heavy_kph[gear - 2], p, throttle_pct)

    def update(self, t_s: float, speed_kph: float, throttle_pct: float, engaged_gear: int) -> bool:
        p = self.params
        if self.requested_gear == 0:  # first valid inputs: the schedule starts from the engaged gear
            self.requested_gear = self.target_gear = engaged_gear
        if self.target_gear == self.requested_gear and t_s - self.requested_s >= p.min_gear_time_s:
            gear = self.target_gear
            if gear < self.n_gears and speed_kph >= self.up_kph(gear, throttle_pct):
                self.target_gear, self.decided_s = gear + 1, t_s
            elif gear > 1 and speed_kph <= self.down_kph(gear, throttle_pct):
                self.target_gear, self.decided_s = gear - 1, t_s
        if self.target_gear != self.requested_gear and t_s - self.decided_s >= p.release_before_shift_s - 1e-9:
            self.requested_gear, self.requested_s = self.target_gear, t_s
            self.shifts += 1
        if speed_kph >= p.lockup_on_kph:
            self.lockup_speed_ok = True
        elif speed_kph < p.lockup_off_kph:
            self.lockup_speed_ok = False
        settled = (self.target_gear == self.requested_gear == engaged_gear
                   and t_s - self.requested_s >= p.reapply_after_shift_s - 1e-9)
        return (settled and self.lockup_speed_ok and engaged_gear in p.lockup_gears
                and throttle_pct >= p.lockup_min_throttle_pct)
