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
allows — a conservative monitor, by design. Plain floats: it runs in the 100 Hz task.
"""
from __future__ import annotations

from dataclasses import dataclass

PASSED, PENDING, CONFIRMED = "PASSED", "PENDING", "CONFIRMED"
STATE_CODES = {PASSED: 0, PENDING: 1, CONFIRMED: 2}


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
    """``step(t_s, gear, w_radps2, slip_radps, pressure_bar)`` once per valid TCU cycle; ``state``, ``ratio``."""

    def __init__(self, bounds_by_gear: dict[int, UncertaintyBound], cycle_s: float, confirm_s: float = 0.5):
        if not bounds_by_gear:
            raise ValueError("ActuatorMonitor: no uncertainty bounds")
        if not confirm_s > 0.0:
            raise ValueError(f"ActuatorMonitor: confirm_s must be > 0, got {confirm_s}")
        self.bounds = dict(bounds_by_gear)
        self.confirm_s = float(confirm_s)
        self.confirm_cycles = max(1, int(round(confirm_s / cycle_s)))
        self.state = PASSED
        self.ratio = 0.0
        self.max_ratio = 0.0
        self.confirmed_at_s: float | None = None
        self.first_pending_s: float | None = None
        self._exceeded = 0

    def step(self, t_s: float, gear: int, w_radps2: float, slip_radps: float, pressure_bar: float) -> str:
        bound = self.bounds.get(gear)
        if bound is None:
            return self.state
        self.ratio = abs(w_radps2) / bound.at(slip_radps, pressure_bar)
        self.max_ratio = max(self.max_ratio, self.ratio)
        if self.state == CONFIRMED:
            return self.state
        if self.ratio > 1.0:
            self._exceeded += 1
            if self.first_pending_s is None:
                self.first_pending_s = t_s
            self.state = PENDING
            if self._exceeded >= self.confirm_cycles:
                self.state = CONFIRMED
                self.confirmed_at_s = t_s
        else:
            self._exceeded = 0
            self.state = PASSED
        return self.state

    def summary(self) -> dict:
        return {"state": self.state, "confirmed_at_s": self.confirmed_at_s, "first_pending_s": self.first_pending_s,
                "max_ratio": self.max_ratio, "confirm_s": self.confirm_s}
