"""TCC slip controller: feedforward pressure from the drivetrain model plus PI on the slip error.

The controller outputs a desired clutch pressure (bar); the actuator model's inverse static map turns
it into PWM duty (%). Slip in rpm, positive when the engine drives. Anti-windup by clamping the
integrator when the duty saturates, and by holding it while the command is not applied (``hold_integrator``:
the TCU's command-loss plausibility, ``tcu_emulator.command_plausibility``).
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class SlipControllerParams:
    kp_bar_per_rpm: float = field(default=0.004, metadata={"min": 0.0, "max": 1.0})
    ki_bar_per_rpm_s: float = field(default=0.02, metadata={"min": 0.0, "max": 10.0})
    pressure_min_bar: float = field(default=-1.0, metadata={"min": -5.0, "max": 0.0})
    pressure_max_bar: float = field(default=4.0, metadata={"min": 0.0, "max": 10.0})
    feedforward: bool = True
    # cascade (paper's "precise feedback control"): an inner PI closes on the *estimated* pressure
    cascade: bool = False
    inner_kp: float = field(default=0.3, metadata={"min": 0.0, "max": 10.0})        # bar per bar
    inner_ki_per_s: float = field(default=4.0, metadata={"min": 0.0, "max": 100.0})  # bar per bar s
    inner_correction_max_bar: float = field(default=1.0, metadata={"min": 0.0, "max": 5.0})


class SlipController:
    """``step(target_slip_rpm, slip_rpm, feedforward_bar, dt_s, hold_integrator=False) -> pressure demand (bar)``."""

    def __init__(self, p: SlipControllerParams):
        self.p = p
        self.integral_bar = 0.0

    def reset(self, integral_bar: float = 0.0) -> None:
        self.integral_bar = integral_bar

    def step(self, target_slip_rpm: float, slip_rpm: float, feedforward_bar: float, dt_s: float,
             hold_integrator: bool = False) -> float:
        """``hold_integrator``: the actuator does not get the command (the slip does not answer it): the
        integrator keeps its value instead of winding up."""
        p = self.p
        # more slip than wanted -> more pressure
        error = slip_rpm - target_slip_rpm
        ff = feedforward_bar if p.feedforward else 0.0
        candidate = self.integral_bar + p.ki_bar_per_rpm_s * error * dt_s
        demand = ff + p.kp_bar_per_rpm * error + candidate
        if not hold_integrator and p.pressure_min_bar < demand < p.pressure_max_bar:
            self.integral_bar = candidate  # integrate only while not saturated (anti-windup)
        demand = ff + p.kp_bar_per_rpm * error + self.integral_bar
        return min(max(demand, p.pressure_min_bar), p.pressure_max_bar)


class PressureLoop:
    """Inner loop of the cascade: corrects the pressure set point fed to the inverse static map so that
    the *estimated* pressure follows the demand. ``step(demand_bar, estimate_bar, dt_s) -> set point (bar)``.
    """

    def __init__(self, p: SlipControllerParams):
        self.p = p
        self.integral_bar = 0.0

    def reset(self) -> None:
        self.integral_bar = 0.0

    def step(self, demand_bar: float, estimate_bar: float, dt_s: float) -> float:
        p = self.p
        error = demand_bar - estimate_bar
        limit = p.inner_correction_max_bar
        self.integral_bar = min(max(self.integral_bar + p.inner_ki_per_s * error * dt_s, -limit), limit)
        correction = min(max(p.inner_kp * error + self.integral_bar, -limit), limit)
        return demand_bar + correction
