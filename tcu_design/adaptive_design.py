"""Design of the adaptive estimator (``tcu_emulator.adaptive_estimator``): its Kalman gain and adaptation limits.

From one gear's observer design (the identified actuator ``(b1 s + b2)/(s^2 + a1 s + a2) + d`` and the nominal
slip row ``alpha``, ``beta``) the model with a random-walk pressure-error state ``delta`` (bar)::

    y' = -alpha y - beta (x2 + d v + delta) + f + w_T,   x2' = -a1 x2 + x3 + b1 v,   x3' = -a2 x2 + b2 v,
    delta' = w_delta

is discretised with a zero-order hold over the TCU period; the steady-state Kalman gain comes from the discrete
Riccati equation (scipy, design time only) with the slip-row noise of the torque-estimate error (uniform within
``torque_error_max_nm``: standard deviation max/sqrt(3), new every period, through the engine inertia), the
pressure-error random walk ``pressure_error_noise_bar_per_sqrt_s`` and the slip measurement's resolution
(0.1 rpm on CAN: a uniform quantisation error). The design refuses (ValueError, one line) a filter whose error
dynamics are not stable.

The split of the slip-to-model gain ratio kappa = theta g (clutch gain times actuator gain error) comes from
the configured spreads in log terms: s_mu = log(mu_hi / mu_lo) / 2, s_g = log(1 + actuator_gain_tolerance);
mu_share = s_mu^2 / (s_mu^2 + s_g^2) (1 with a zero tolerance: the actuator gain trusted, 0 with a zero mu range).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from tcu_emulator.adaptive_estimator import AdaptiveDesign
from tcu_emulator.observer_records import ObserverDesign

SLIP_RESOLUTION_RADPS = 0.1 * 2.0 * math.pi / 60.0  # PT_Speeds SlipSpeed: 0.1 rpm


@dataclass(frozen=True)
class AdaptiveOptions:
    """What the designer chooses (``adaptive:`` in the configuration; units in the names)."""

    engine_inertia_kgm2: float
    torque_error_max_nm: float
    friction_coefficient_ratio_range: tuple[float, float]  # mu_lo / mu_nom, mu_hi / mu_nom
    damping_fade_bar: float = 0.2
    pressure_error_noise_bar_per_sqrt_s: float = 0.3
    actuator_gain_tolerance: float = 0.2
    filter_rate_per_s: float = 5.0
    window_s: float = 5.0
    excitation_window_s: float = 1.0
    excitation_min_bar: float = 0.05
    slip_min_radps: float = 1.0
    gain_error_threshold: float = 0.03


def discrete_model(design: ObserverDesign, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi 4x4, Gamma_v 4, Gamma_f 4): zero-order hold of the model above over ``dt_s``."""
    act = design.actuator
    alpha, beta = design.alpha_per_s, design.beta_radps2_per_bar
    a = np.array([[-alpha, -beta, 0.0, -beta], [0.0, -act.a1, 1.0, 0.0], [0.0, -act.a2, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 0.0]])
    b_v = np.array([-beta * act.d, act.b1, act.b2, 0.0])
    b_f = np.array([1.0, 0.0, 0.0, 0.0])
    big = np.zeros((6, 6))
    big[:4, :4] = a * dt_s
    big[:4, 4] = b_v * dt_s
    big[:4, 5] = b_f * dt_s
    e = scipy.linalg.expm(big)
    return e[:4, :4], e[:4, 4], e[:4, 5]


def kalman_gain(phi: np.ndarray, q_diag: np.ndarray, r_slip: float) -> np.ndarray:
    """Steady-state Kalman gain (4) for slip measurements y = x[0] with noise variance ``r_slip``."""
    c = np.array([[1.0, 0.0, 0.0, 0.0]])
    p = scipy.linalg.solve_discrete_are(phi.T, c.T, np.diag(q_diag), np.array([[r_slip]]))
    return (p @ c.T / (c @ p @ c.T + r_slip)).ravel()


def mu_share(options: AdaptiveOptions) -> float:
    lo, hi = options.friction_coefficient_ratio_range
    s_mu = math.log(hi / lo) / 2.0
    s_g = math.log1p(options.actuator_gain_tolerance)
    return 1.0 if s_g == 0.0 else s_mu**2 / (s_mu**2 + s_g**2)


def design_adaptive(design: ObserverDesign, dt_s: float, options: AdaptiveOptions) -> AdaptiveDesign:
    """One gear's adaptive estimator from its observer design (module doc)."""
    lo, hi = options.friction_coefficient_ratio_range
    if not (0.0 < lo <= 1.0 <= hi):
        raise ValueError(f"adaptive design: the mu range ratio ({lo}, {hi}) must bracket 1")
    if options.actuator_gain_tolerance < 0.0 or not min(options.window_s, options.excitation_window_s) > dt_s:
        raise ValueError("adaptive design: actuator_gain_tolerance must be >= 0 and the windows longer than a period")
    phi, g_v, g_f = discrete_model(design, dt_s)
    slip_noise = options.torque_error_max_nm / math.sqrt(3.0) / options.engine_inertia_kgm2 * dt_s  # rad/s
    q = np.array([slip_noise**2, 0.0, 0.0, options.pressure_error_noise_bar_per_sqrt_s**2 * dt_s])
    r = SLIP_RESOLUTION_RADPS**2 / 12.0
    k = kalman_gain(phi, q, r)
    c = np.array([[1.0, 0.0, 0.0, 0.0]])
    radius = float(np.abs(np.linalg.eigvals((np.eye(4) - np.outer(k, c)) @ phi)).max())
    if not radius < 1.0:
        raise ValueError(f"adaptive design: the filter's error dynamics are not stable (spectral radius {radius:.4f})")
    act = design.actuator
    tol = options.actuator_gain_tolerance
    return AdaptiveDesign(
        phi=tuple(tuple(float(x) for x in row) for row in phi),
        gamma_v=tuple(float(x) for x in g_v), gamma_f=tuple(float(x) for x in g_f), gain=tuple(float(x) for x in k),
        d=float(act.d), static_gain_bar_per_pct=float(act.static_gain_bar_per_pct),
        x3_per_x2_per_s=float(act.a1), x3_per_v=float(act.b1),
        alpha_per_s=float(design.alpha_per_s), beta_radps2_per_bar=float(design.beta_radps2_per_bar),
        dt_s=float(dt_s), damping_fade_bar=float(options.damping_fade_bar),
        filter_rate_per_s=float(options.filter_rate_per_s), window_s=float(options.window_s),
        excitation_window_s=float(options.excitation_window_s),
        excitation_min_bar=float(options.excitation_min_bar), slip_min_radps=float(options.slip_min_radps),
        kappa_range=(float(lo / (1.0 + tol)), float(hi * (1.0 + tol))), mu_share=float(mu_share(options)),
        gain_error_threshold=float(options.gain_error_threshold))
