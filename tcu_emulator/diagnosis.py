"""On-board diagnosis of the hydraulic actuator from slip alone: a monitor on the Kalman disturbance estimate.

The disturbance-state Kalman filter (``disturbance_kalman``) estimates ``w``, everything in the slip row
that the nominal model with the *predicted* actuator does not explain (rad/s^2). In a healthy car ``w`` is
the mechanical uncertainty ``W``, and the observer design bounds it at the current operating point
(``tcu_design.uncertainty.worst_case_uncertainty``, term by term, with the configured ranges)::

    |W| <= bound = torque_term + inertia_term + d_alpha |slip| + d_beta |P_c|      [rad/s^2]

A ``w`` beyond that bound cannot come from the uncertainty the TCU was designed for: the actuator does not
do what its identified model says (a leak, a sticking valve, a weak supply ...). The monitor compares
``ratio = |w| / bound`` with 1 and debounces like an OBD monitor: ``PENDING`` while the ratio exceeds 1,
``CONFIRMED`` (latched: a stored fault) once it has exceeded 1 for ``confirm_s`` without a break, back to
``PASSED`` from ``PENDING`` as soon as it is below. The bound is a guarantee, so the monitor has no false
alarms inside the design ranges by construction, and it detects only faults larger than the uncertainty
allows — a conservative monitor, by design. It runs in the 100 Hz task.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tcu_emulator.kernels import control as k

PASSED, PENDING, CONFIRMED = "PASSED", "PENDING", "CONFIRMED"
STATES = (PASSED, PENDING, CONFIRMED)  # by code (tcu_emulator.kernels.control)
STATE_CODES = {name: code for code, name in enumerate(STATES)}


@dataclass(frozen=True)
class UncertaintyBound:
    """``bound = constant + per_slip * |slip| + per_pressure * |P_c|`` [rad/s^2] for one gear's design."""

    constant_radps2: float
    per_slip_per_s: float
    per_pressure_radps2_per_bar: float

    @classmethod
    def from_design(cls, design) -> UncertaintyBound:
        """From an ``ObserverDesign``: its ``rho`` terms, each divided by the range it was taken at."""
        terms, unc = design.rho_terms, design.uncertainty
        y_max = max(abs(unc.slip_min_radps), abs(unc.slip_max_radps))
        p_max = max(abs(unc.pressure_min_bar), abs(unc.pressure_max_bar))
        return cls(terms["torque"] + terms["inertia"], terms["damping"] / y_max, terms["clutch_gain"] / p_max)

    def at(self, slip_radps: float, pressure_bar: float) -> float:
        return self.constant_radps2 + self.per_slip_per_s * abs(slip_radps) + \
            self.per_pressure_radps2_per_bar * abs(pressure_bar)


class ActuatorMonitor:
    """``step(t_s, gear, w_radps2, slip_radps, pressure_bar)`` once per valid TCU cycle; ``state``, ``ratio``. The
    step's arithmetic is ``tcu_emulator.kernels.control.monitor_step`` (numba, one source)."""

    def __init__(self, bounds_by_gear: dict[int, UncertaintyBound], cycle_s: float, confirm_s: float = 0.5):
        if not bounds_by_gear:
            raise ValueError("ActuatorMonitor: no uncertainty bounds")
        if not confirm_s > 0.0:
            raise ValueError(f"ActuatorMonitor: confirm_s must be > 0, got {confirm_s}")
        self.bounds = dict(bounds_by_gear)
        self.confirm_s = float(confirm_s)
        self.confirm_cycles = max(1, int(round(confirm_s / cycle_s)))
        positive = [g for g in self.bounds if g >= 1]
        self._bounds = np.zeros((max(positive, default=0), 4))  # row gear - 1: (has a bound, the three terms)
        for gear, b in self.bounds.items():
            if gear >= 1:
                self._bounds[gear - 1] = (1.0, b.constant_radps2, b.per_slip_per_s, b.per_pressure_radps2_per_bar)
        self._state = np.zeros(k.MONITOR_SIZE)
        self._state[k.M_CONFIRMED_AT] = self._state[k.M_FIRST_PENDING] = math.nan
        # compiles the kernel (or loads it from numba's cache) now, not in the first cycle; on a scratch state
        k.monitor_step(self._bounds, self._state.copy(), self.confirm_cycles, 0.0, 1, 0.0, 0.0, 0.0)

    def step(self, t_s: float, gear: int, w_radps2: float, slip_radps: float, pressure_bar: float) -> str:
        return STATES[k.monitor_step(self._bounds, self._state, self.confirm_cycles, float(t_s), int(gear),
                                     float(w_radps2), float(slip_radps), float(pressure_bar))]

    @property
    def kernel_arrays(self) -> tuple:
        """(bounds by gear, confirm cycles) as ``monitor_step`` takes them (read-only)."""
        return (self._bounds, self.confirm_cycles)

    @property
    def kernel_state(self) -> np.ndarray:
        """The state ``monitor_step`` updates in place (``control``'s ``M_*`` layout)."""
        return self._state

    @property
    def state(self) -> str:
        return STATES[int(self._state[k.M_STATE])]

    @property
    def ratio(self) -> float:
        """|w| / bound of the last step with a bound."""
        return float(self._state[k.M_RATIO])

    @property
    def max_ratio(self) -> float:
        return float(self._state[k.M_MAX_RATIO])

    @property
    def confirmed_at_s(self) -> float | None:
        t = float(self._state[k.M_CONFIRMED_AT])
        return None if math.isnan(t) else t

    @property
    def first_pending_s(self) -> float | None:
        t = float(self._state[k.M_FIRST_PENDING])
        return None if math.isnan(t) else t

    def summary(self) -> dict:
        return {"state": self.state, "confirmed_at_s": self.confirmed_at_s, "first_pending_s": self.first_pending_s,
                "max_ratio": self.max_ratio, "confirm_s": self.confirm_s}
