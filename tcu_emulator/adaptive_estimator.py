"""Beyond the paper: a pressure estimator that adapts the clutch gain (mu) as a slow parameter.

The TCU's slip model, with the clutch damping fade-in the plant's clutch has (``drivetrain_model.damping_fade``)
and the clutch gain as an unknown ratio ``theta = k_c / k_c,nom`` (mu / mu_nom)::

    y' = f - alpha fade(P) y - theta beta max(P, 0) + W,      P = x2 + d v   (identified actuator)

Two parts (their period: the numba kernel ``tcu_emulator.kernels.adaptive_step``):

* **A Kalman filter on the torque-equivalent pressure** ``pi = theta P`` (bar): the slip row is nominal in
  ``pi``, so the model (matrices and gain from ``tcu_design.adaptive_design``) never changes with theta; the
  actuator part is driven by ``theta v`` and a random-walk pressure-error state ``delta`` (bar, the actuator
  model's error, which slip corrects)::  state ``[y, x2', x3', delta]``, ``pi = x2' + d theta v + delta``,
  estimate ``P = pi / theta``. The fade and the clutch's capacity limit (no torque below 0 bar) enter the
  known input: ``f_eff = f - alpha (fade(P) - 1) y + beta min(pi, 0)``.
* **The gain ratio** ``kappa`` from slip, with excitation gating: filtered regression (all signals through
  ``r/(s + r)``) ``z = -kappa beta H[max(P_m, 0)] + b`` with ``P_m`` the actuator model run open loop and ``b``
  a slow bias (grade, torque bias: W), solved by recursive least squares with forgetting over ``window_s``,
  updated only while the clutch slips (``y >= slip_min``), the model pressure is above the fade band, the
  filters have settled after a reset, and the filtered model pressure's standard deviation over the last
  ``excitation_window_s`` is at least ``excitation_min_bar`` (a persistence-of-excitation measure: the
  regressor's own variation; a constant regressor cannot separate kappa from the bias); otherwise held.

What slip can tell is ``kappa = theta g``, the clutch gain times the actuator's gain error ``g`` (true over
model pressure): a mu error and an actuator gain error are the same to slip (DESIGN.md §4). The estimator does
not guess which: it splits ``log kappa`` by the ranges it was configured with (``theta = kappa ** mu_share``,
``mu_share = s_mu^2 / (s_mu^2 + s_g^2)``, the split that is most likely if both errors are independent and
log-normal with those spreads; 1 when the actuator gain is trusted), and reports
:class:`AdaptiveStatus` ``AMBIGUOUS`` whenever a gain error beyond ``gain_error_threshold`` is detected and
both explanations are open (``0 < mu_share < 1``).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import IntEnum
from typing import Any

import numpy as np

from tcu_emulator.kernels import adaptive_step as k
from tcu_emulator.kernels.adaptive_step import adaptive_step

__all__ = ["AdaptiveDesign", "AdaptiveEstimator", "AdaptiveStatus"]

SETTLE_TIME_CONSTANTS = 5.0  # no adaptation for this many filter time constants after a reset (1 s at 5 1/s)


class AdaptiveStatus(IntEnum):
    """``adaptive_status`` in ``signals.csv``."""

    INIT = 0  # no excitation yet: kappa = 1 (the nominal clutch gain)
    ADAPTING = 1  # excited this cycle, kappa updating, no gain error detected
    HOLDING = 2  # not excited: kappa held, no gain error detected
    AMBIGUOUS = 3  # a gain error detected: mu and the actuator gain cannot be told apart from slip alone


@dataclass(frozen=True)
class AdaptiveDesign:
    """One gear's adaptive estimator (``tcu_design.adaptive_design`` makes it; the design file holds it).

    ``phi`` 4x4 and ``gamma_v``/``gamma_f`` (inputs ``theta v`` [%] and ``f_eff`` [rad/s^2]): the zero-order-hold
    model over ``dt_s`` of state ``[y rad/s, x2 bar, x3 bar/s, delta bar]``; ``gain``: its steady-state Kalman
    gain (per rad/s of slip innovation). ``alpha_per_s``, ``beta_radps2_per_bar``: the nominal slip row;
    ``d``: the actuator's feedthrough (bar/%); ``static_gain_bar_per_pct``: its DC gain.
    """

    phi: tuple[tuple[float, ...], ...]
    gamma_v: tuple[float, ...]
    gamma_f: tuple[float, ...]
    gain: tuple[float, ...]
    d: float
    static_gain_bar_per_pct: float
    x3_per_x2_per_s: float  # steady state of the actuator part: x3 = a1 x2 - b1 v
    x3_per_v: float
    alpha_per_s: float
    beta_radps2_per_bar: float
    dt_s: float
    damping_fade_bar: float
    filter_rate_per_s: float
    window_s: float
    excitation_window_s: float
    excitation_min_bar: float
    slip_min_radps: float
    kappa_range: tuple[float, float]
    mu_share: float
    gain_error_threshold: float

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["phi"] = [list(row) for row in self.phi]
        for key in ("gamma_v", "gamma_f", "gain", "kappa_range"):
            out[key] = list(out[key])
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AdaptiveDesign:
        values = dict(data)
        values["phi"] = tuple(tuple(float(x) for x in row) for row in values["phi"])
        for key in ("gamma_v", "gamma_f", "gain", "kappa_range"):
            values[key] = tuple(float(x) for x in values[key])
        design = cls(**values)
        if len(design.phi) != 4 or any(len(row) != 4 for row in design.phi) or len(design.gain) != 4:
            raise ValueError("adaptive design: phi must be 4x4 and gain 4 long")
        lo, hi = design.kappa_range
        if not (0.0 < lo <= 1.0 <= hi and 0.0 <= design.mu_share <= 1.0):
            raise ValueError(f"adaptive design: kappa_range {design.kappa_range} must bracket 1, mu_share in [0, 1]")
        return design


class AdaptiveEstimator:
    """``reset(slip_radps, pressure_bar)``, ``step(slip_radps, v, f_radps2) -> P bar`` (the estimator interface);
    ``status`` (:class:`AdaptiveStatus`), ``kappa`` (slip-to-model gain ratio), ``theta`` (the share of it taken
    as clutch gain, mu / mu_nom) and ``excitation_bar`` (the gate's measure) after each step. The period's
    arithmetic is ``tcu_emulator.kernels.adaptive_step`` (numba, one source)."""

    def __init__(self, design: AdaptiveDesign):
        self.design = design
        self._phi = np.array(design.phi, dtype=float)
        self._gv = np.array(design.gamma_v, dtype=float)
        self._gf = np.array(design.gamma_f, dtype=float)
        self._k = np.array(design.gain, dtype=float)
        params = np.zeros(k.PARAMS_SIZE)
        params[k.P_D] = design.d
        params[k.P_ALPHA] = design.alpha_per_s
        params[k.P_BETA] = design.beta_radps2_per_bar
        params[k.P_FADE_BAR] = design.damping_fade_bar
        params[k.P_RATE] = 1.0 - math.exp(-design.filter_rate_per_s * design.dt_s)
        params[k.P_FORGET] = 1.0 - design.dt_s / design.window_s
        params[k.P_EXCITATION_RATE] = design.dt_s / design.excitation_window_s
        # the regression's filters (and the model, from a start that may be off) settle before it adapts
        params[k.P_SETTLE_STEPS] = math.ceil(SETTLE_TIME_CONSTANTS / (design.filter_rate_per_s * design.dt_s))
        params[k.P_FILTER_RATE] = design.filter_rate_per_s
        params[k.P_EXCITATION_MIN] = design.excitation_min_bar
        params[k.P_SLIP_MIN] = design.slip_min_radps
        params[k.P_KAPPA_LO], params[k.P_KAPPA_HI] = design.kappa_range
        params[k.P_MU_SHARE] = design.mu_share
        params[k.P_GAIN_ERROR_THRESHOLD] = design.gain_error_threshold
        self._params = params
        self._steady = np.array((design.static_gain_bar_per_pct, design.d, design.x3_per_x2_per_s, design.x3_per_v),
                                dtype=float)  # adaptive_step's R_* layout
        self._state = np.zeros(k.STATE_SIZE)
        self.pressure_bar = 0.0
        self.reset(0.0, 0.0)
        # compiles the kernel (or loads it from numba's cache) now, not in the first cycle; on a scratch state
        adaptive_step(self._phi, self._gv, self._gf, self._k, self._params, self._state.copy(), 0.0, 0.0, 0.0)

    def reset(self, slip_radps: float, pressure_bar: float = 0.0) -> None:
        """Start at slip ``slip_radps`` and the actuator model's steady state at ``pressure_bar``; kappa = 1."""
        k.adaptive_reset(self._steady, self._state, float(slip_radps), float(pressure_bar))
        self.pressure_bar = float(pressure_bar)

    def adopt_state(self, other: AdaptiveEstimator) -> None:
        """Continue from ``other`` (the design of another gear: the same actuator model)."""
        self._state[:] = other._state
        self.pressure_bar = other.pressure_bar

    def step(self, slip_radps: float, v: float, f_radps2: float) -> float:
        """Advance over the period that just ended (inputs of the previous cycle); return P [bar] now."""
        p = adaptive_step(self._phi, self._gv, self._gf, self._k, self._params, self._state, float(slip_radps),
                          float(v), float(f_radps2))
        self.pressure_bar = p
        return p

    @property
    def kernel_arrays(self) -> tuple:
        """(phi, gamma_v, gamma_f, gain, params, steady) as ``adaptive_step`` / ``adaptive_reset`` take them."""
        return (self._phi, self._gv, self._gf, self._k, self._params, self._steady)

    @property
    def kernel_state(self) -> np.ndarray:
        """The state the kernels update in place (``adaptive_step``'s layout)."""
        return self._state

    @property
    def x(self) -> list[float]:
        """The filter's state ``[y rad/s, x2 bar, x3 bar/s, delta bar]`` (torque-equivalent pressure)."""
        return [float(v) for v in self._state[k.S_Y:k.S_DELTA + 1]]

    @property
    def kappa(self) -> float:
        return float(self._state[k.S_KAPPA])

    @property
    def theta(self) -> float:
        return float(self._state[k.S_THETA])

    @property
    def excitation_bar(self) -> float:
        return float(self._state[k.S_EXCITATION])

    @property
    def adapted(self) -> bool:
        return bool(self._state[k.S_ADAPTED])

    @property
    def status(self) -> AdaptiveStatus:
        return AdaptiveStatus(int(self._state[k.S_STATUS]))
