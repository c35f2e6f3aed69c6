"""TCC slip controller: feedforward pressure from the drivetrain model plus PI on the slip error.

The controller outputs a desired clutch pressure (bar); the actuator model's inverse static map turns
it into PWM duty (%). Slip in rpm, positive when the engine drives. Anti-windup by clamping the
integrator when the duty saturates, and by holding it while the command is not applied (``hold_integrator``:
the TCU's command-loss plausibility, ``tcu_emulator.command_plausibility``). The arithmetic is
``tcu_emulator.kernels.control`` (numba, one source).
"""
from __future__ import annotations

import numpy as np

from tcu_emulator.calibration import SlipControllerParams
from tcu_emulator.kernels import control as k

__all__ = ["PressureLoop", "SlipController", "SlipControllerParams", "controller_params"]


def controller_params(p: SlipControllerParams) -> np.ndarray:
    """``p`` as the control kernels take it (``tcu_emulator.kernels.control``'s ``C_*`` layout)."""
    params = np.zeros(k.CONTROLLER_SIZE)
    params[k.C_KP], params[k.C_KI] = p.kp_bar_per_rpm, p.ki_bar_per_rpm_s
    params[k.C_P_MIN], params[k.C_P_MAX] = p.pressure_min_bar, p.pressure_max_bar
    params[k.C_FEEDFORWARD] = 1.0 if p.feedforward else 0.0
    params[k.C_INNER_KP], params[k.C_INNER_KI] = p.inner_kp, p.inner_ki_per_s
    params[k.C_INNER_LIMIT] = p.inner_correction_max_bar
    return params


class SlipController:
    """``step(target_slip_rpm, slip_rpm, feedforward_bar, dt_s, hold_integrator=False) -> pressure demand (bar)``."""

    def __init__(self, p: SlipControllerParams):
        self.p = p
        self._params = controller_params(p)
        self._integral = np.zeros(1)
        # compiles the kernel (or loads it from numba's cache) now, not in the first cycle
        k.slip_controller_step(self._params, np.zeros(1), 0.0, 0.0, 0.0, 0.01, False)

    @property
    def kernel_params(self) -> np.ndarray:
        """The parameters as the control kernels take them (``controller_params``; read-only)."""
        return self._params

    @property
    def integral_bar(self) -> float:
        """The PI's integrator (bar)."""
        return float(self._integral[0])

    def reset(self, integral_bar: float = 0.0) -> None:
        self._integral[0] = integral_bar

    def step(self, target_slip_rpm: float, slip_rpm: float, feedforward_bar: float, dt_s: float,
             hold_integrator: bool = False) -> float:
        """``hold_integrator``: the actuator does not get the command (the slip does not answer it): the
        integrator keeps its value instead of winding up."""
        return k.slip_controller_step(self._params, self._integral, float(target_slip_rpm), float(slip_rpm),
                                      float(feedforward_bar), float(dt_s), bool(hold_integrator))


class PressureLoop:
    """Inner loop of the cascade: corrects the pressure set point fed to the inverse static map so that
    the *estimated* pressure follows the demand. ``step(demand_bar, estimate_bar, dt_s) -> set point (bar)``.
    """

    def __init__(self, p: SlipControllerParams):
        self.p = p
        self._params = controller_params(p)
        self._integral = np.zeros(1)
        k.pressure_loop_step(self._params, np.zeros(1), 0.0, 0.0, 0.01)  # compiles (or loads) the kernel now

    @property
    def integral_bar(self) -> float:
        """The inner PI's integrator (bar)."""
        return float(self._integral[0])

    def reset(self) -> None:
        self._integral[0] = 0.0

    def step(self, demand_bar: float, estimate_bar: float, dt_s: float) -> float:
        return k.pressure_loop_step(self._params, self._integral, float(demand_bar), float(estimate_bar), float(dt_s))
