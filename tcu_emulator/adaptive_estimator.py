"""Beyond the paper: a pressure estimator that adapts the clutch gain (mu) as a slow parameter.

The TCU's slip model, with the clutch damping fade-in the plant's clutch has (``drivetrain_model.damping_fade``)
and the clutch gain as an unknown ratio ``theta = k_c / k_c,nom`` (mu / mu_nom)::

    y' = f - alpha fade(P) y - theta beta max(P, 0) + W,      P = x2 + d v   (identified actuator)

Two parts, both plain floats (no numpy in ``step``):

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

from tcu_emulator.drivetrain_model import damping_fade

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
    as clutch gain, mu / mu_nom) and ``excitation_bar`` (the gate's measure) after each step."""

    def __init__(self, design: AdaptiveDesign):
        self.design = design
        self._phi = design.phi
        self._gv = design.gamma_v
        self._gf = design.gamma_f
        self._k = design.gain
        self._rate = 1.0 - math.exp(-design.filter_rate_per_s * design.dt_s)
        self._forget = 1.0 - design.dt_s / design.window_s
        self._excitation_rate = design.dt_s / design.excitation_window_s
        # the regression's filters (and the model, from a start that may be off) settle before it adapts
        self._settle_steps = math.ceil(SETTLE_TIME_CONSTANTS / (design.filter_rate_per_s * design.dt_s))
        self.reset(0.0, 0.0)

    def reset(self, slip_radps: float, pressure_bar: float = 0.0) -> None:
        """Start at slip ``slip_radps`` and the actuator model's steady state at ``pressure_bar``; kappa = 1."""
        d = self.design
        v_ss = pressure_bar / d.static_gain_bar_per_pct if d.static_gain_bar_per_pct != 0.0 else 0.0
        x2 = pressure_bar - d.d * v_ss
        x3 = d.x3_per_x2_per_s * x2 - d.x3_per_v * v_ss
        self.x = [float(slip_radps), x2, x3, 0.0]  # the filter, in torque-equivalent pressure (theta = 1 here)
        self._model = [x2, x3]  # the actuator model run open loop (P_m)
        self._v = v_ss
        self._f_eff: float | None = None
        self.kappa = 1.0
        self.theta = 1.0
        self._theta_v = 1.0  # the theta the filter's actuator input was scaled with
        self._rls = [1.0, 0.0]  # [kappa, bias / beta (bar)]
        self._cov = [[1.0, 0.0], [0.0, 1.0]]
        self._filtered: list[float] | None = None  # H[y], H[f - alpha fade y], H[max(P_m, 0)]
        self._steps = 0
        self._mean_bar = 0.0
        self._var_bar2 = 0.0
        self.excitation_bar = 0.0
        self.adapted = False
        self.status = AdaptiveStatus.INIT
        self.pressure_bar = float(pressure_bar)

    def adopt_state(self, other: AdaptiveEstimator) -> None:
        """Continue from ``other`` (the design of another gear: the same actuator model)."""
        self.x = list(other.x)
        self._model = list(other._model)
        self._v, self._f_eff = other._v, other._f_eff
        self.kappa, self.theta, self._theta_v = other.kappa, other.theta, other._theta_v
        self._rls = list(other._rls)
        self._cov = [list(row) for row in other._cov]
        self._filtered = None if other._filtered is None else list(other._filtered)
        self._mean_bar, self._var_bar2, self.excitation_bar = other._mean_bar, other._var_bar2, other.excitation_bar
        self._steps = other._steps
        self.adapted, self.status, self.pressure_bar = other.adapted, other.status, other.pressure_bar

    def step(self, slip_radps: float, v: float, f_radps2: float) -> float:
        """Advance over the period that just ended (inputs of the previous cycle); return P [bar] now."""
        d = self.design
        phi, gv, gf, k, x = self._phi, self._gv, self._gf, self._k, self.x
        y = slip_radps
        theta = self._theta_v
        u = theta * self._v
        fe = f_radps2 if self._f_eff is None else self._f_eff
        pred = [phi[i][0] * x[0] + phi[i][1] * x[1] + phi[i][2] * x[2] + phi[i][3] * x[3] + gv[i] * u + gf[i] * fe
                for i in range(4)]
        innovation = y - pred[0]
        x = [pred[i] + k[i] * innovation for i in range(4)]
        self.x = x
        pi_bar = x[1] + d.d * theta * v + x[3]  # torque-equivalent pressure theta P
        pressure = pi_bar / theta
        # the actuator model open loop (its sub-block of phi: y and delta do not enter it)
        m = self._model
        m2 = phi[1][1] * m[0] + phi[1][2] * m[1] + gv[1] * self._v
        m3 = phi[2][1] * m[0] + phi[2][2] * m[1] + gv[2] * self._v
        self._model = [m2, m3]
        model_bar = m2 + d.d * v
        self._adapt(y, f_radps2, model_bar)
        # the next period's known input: the fade of the damping and no clutch torque below 0 bar
        alpha, beta = d.alpha_per_s, d.beta_radps2_per_bar
        self._f_eff = (f_radps2 - alpha * (damping_fade(pressure, d.damping_fade_bar) - 1.0) * y
                       + beta * min(pi_bar, 0.0))
        # a new theta rescales the filter's actuator states (pi = theta P keeps P)
        new_theta = self.theta
        if new_theta != theta:
            scale = new_theta / theta
            x[1] *= scale
            x[2] *= scale
            self._theta_v = new_theta
        self._v = v
        self.pressure_bar = pressure
        return pressure

    def _adapt(self, y: float, f_radps2: float, model_bar: float) -> None:
        """Filtered regression for kappa, gated on excitation (see the module doc); sets ``status``."""
        d = self.design
        fade_bar = d.damping_fade_bar
        g = f_radps2 - d.alpha_per_s * damping_fade(model_bar, fade_bar) * y
        p_pos = model_bar if model_bar > 0.0 else 0.0
        flt = self._filtered
        if flt is None:  # filters start in steady state at the first sample
            flt = [y, g, p_pos]
            self._mean_bar, self._var_bar2 = p_pos, 0.0
        else:
            r = self._rate
            flt[0] += r * (y - flt[0])
            flt[1] += r * (g - flt[1])
            flt[2] += r * (p_pos - flt[2])
        self._filtered = flt
        lam = d.filter_rate_per_s
        # z / beta = -kappa H[P_m] + bias / beta
        z = (lam * (y - flt[0]) - flt[1]) / d.beta_radps2_per_bar
        forget = self._forget
        rate = self._excitation_rate  # exponentially weighted mean and variance over excitation_window_s
        dev = flt[2] - self._mean_bar
        self._mean_bar += rate * dev
        self._var_bar2 = (1.0 - rate) * (self._var_bar2 + rate * dev * dev)
        self.excitation_bar = math.sqrt(self._var_bar2)
        self._steps += 1
        excited = (self.excitation_bar >= d.excitation_min_bar and y >= d.slip_min_radps
                   and model_bar >= fade_bar and self._steps > self._settle_steps)
        if excited:
            r0, r1 = -flt[2], 1.0
            c = self._cov
            c0 = c[0][0] * r0 + c[0][1] * r1
            c1 = c[1][0] * r0 + c[1][1] * r1
            den = forget + r0 * c0 + r1 * c1
            g0, g1 = c0 / den, c1 / den
            err = z - (self._rls[0] * r0 + self._rls[1] * r1)
            self._rls = [self._rls[0] + g0 * err, self._rls[1] + g1 * err]
            self._cov = [[(c[0][0] - g0 * c0) / forget, (c[0][1] - g0 * c1) / forget],
                         [(c[1][0] - g1 * c0) / forget, (c[1][1] - g1 * c1) / forget]]
            lo, hi = d.kappa_range
            self.kappa = min(max(self._rls[0], lo), hi)
            self.theta = self.kappa ** d.mu_share
            self.adapted = True
        if abs(math.log(self.kappa)) > d.gain_error_threshold and 0.0 < d.mu_share < 1.0:
            self.status = AdaptiveStatus.AMBIGUOUS
        elif excited:
            self.status = AdaptiveStatus.ADAPTING
        else:
            self.status = AdaptiveStatus.HOLDING if self.adapted else AdaptiveStatus.INIT
