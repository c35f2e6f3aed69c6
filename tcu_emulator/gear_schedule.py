"""Gain scheduling of an estimator by the engaged gear (read from CAN).

The vehicle inertia at the turbine changes ~15x from 1st to 4th gear, so the observer is designed per gear;
on a gear change the new gear's observer continues from the current estimate (the actuator part is the
same identified model in every design, so the states carry over exactly).
"""
from __future__ import annotations


class GearScheduledObserver:
    """An estimator of the TCU (``tcu_emulator.estimator.Estimator``) named ``name``: one observer per gear;
    ``select(gear)`` before ``reset``/``step`` (unknown gears keep the last)."""

    def __init__(self, name: str, by_gear: dict):
        if not by_gear:
            raise ValueError("gear scheduling needs at least one observer design")
        self.name = name
        self.by_gear = dict(by_gear)
        self.gear = min(self.by_gear)
        self.current = self.by_gear[self.gear]
        self.switches = 0

    def select(self, gear: int) -> None:
        if gear == self.gear or gear not in self.by_gear:
            return
        new = self.by_gear[gear]
        new.adopt_state(self.current)
        self.current, self.gear = new, gear
        self.switches += 1

    def reset(self, slip_radps: float, pressure_bar: float = 0.0) -> None:
        self.current.reset(slip_radps, pressure_bar)

    def step(self, slip_radps: float, v: float, f_radps2: float) -> float:
        return self.current.step(slip_radps, v, f_radps2)

    @property
    def state(self) -> tuple[float, float, float]:
        return self.current.state

    @property
    def reports_status(self) -> bool:
        """Whether the scheduled estimators report a ``status`` (then the TCU logs ``<name>_status``)."""
        return hasattr(self.current, "status")

    @property
    def status(self) -> int:
        """The current design's status code (estimators that have one: the adaptive estimator)."""
        return int(self.current.status)

    @property
    def disturbance_radps2(self) -> float:
        """The current design's disturbance estimate (estimators that have one: the Kalman filter)."""
        return self.current.disturbance_radps2
