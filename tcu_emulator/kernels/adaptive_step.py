"""One TCU period of the clutch-gain-adaptive estimator (``tcu_emulator.adaptive_estimator``: the model there).

``phi`` 4x4, ``gamma_v``, ``gamma_f``, ``gain`` (4): the design's filter; ``params``: the scalars in the order of
the ``P_*`` indices below. ``state``: the ``S_*`` layout below (filter ``[y, x2', x3', delta]``, the open-loop model
``[x2, x3]``, held inputs, kappa/theta, the RLS estimate and covariance, the regression filters, the excitation
statistics, counters and the status code): updated in place.
"""
from __future__ import annotations

import math

from numba import njit

from .drivetrain import damping_fade

# params
(P_D, P_ALPHA, P_BETA, P_FADE_BAR, P_RATE, P_FORGET, P_EXCITATION_RATE, P_SETTLE_STEPS, P_FILTER_RATE,
 P_EXCITATION_MIN, P_SLIP_MIN, P_KAPPA_LO, P_KAPPA_HI, P_MU_SHARE, P_GAIN_ERROR_THRESHOLD) = range(15)
PARAMS_SIZE = 15
# state
(S_Y, S_X2, S_X3, S_DELTA, S_M2, S_M3, S_V, S_F_EFF, S_HAVE_F_EFF, S_KAPPA, S_THETA, S_THETA_V, S_RLS0, S_RLS1,
 S_C00, S_C01, S_C10, S_C11, S_FLT0, S_FLT1, S_FLT2, S_HAVE_FLT, S_STEPS, S_MEAN, S_VAR, S_EXCITATION, S_ADAPTED,
 S_STATUS, S_PRESSURE) = range(29)
STATE_SIZE = 29
# status codes (AdaptiveStatus)
INIT, ADAPTING, HOLDING, AMBIGUOUS = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def _adapt(params, st, y, f_radps2, model_bar):
    """Filtered regression for kappa, gated on excitation; sets the status code."""
    fade_bar = params[P_FADE_BAR]
    g = f_radps2 - params[P_ALPHA] * damping_fade(model_bar, fade_bar) * y
    p_pos = model_bar if model_bar > 0.0 else 0.0
    if st[S_HAVE_FLT] == 0.0:  # filters start in steady state at the first sample
        st[S_FLT0] = y
        st[S_FLT1] = g
        st[S_FLT2] = p_pos
        st[S_HAVE_FLT] = 1.0
        st[S_MEAN] = p_pos
        st[S_VAR] = 0.0
    else:
        r = params[P_RATE]
        st[S_FLT0] += r * (y - st[S_FLT0])
        st[S_FLT1] += r * (g - st[S_FLT1])
        st[S_FLT2] += r * (p_pos - st[S_FLT2])
    lam = params[P_FILTER_RATE]
    # z / beta = -kappa H[P_m] + bias / beta
    z = (lam * (y - st[S_FLT0]) - st[S_FLT1]) / params[P_BETA]
    forget = params[P_FORGET]
    rate = params[P_EXCITATION_RATE]  # exponentially weighted mean and variance over the excitation window
    dev = st[S_FLT2] - st[S_MEAN]
    st[S_MEAN] += rate * dev
    st[S_VAR] = (1.0 - rate) * (st[S_VAR] + rate * dev * dev)
    st[S_EXCITATION] = math.sqrt(st[S_VAR])
    st[S_STEPS] += 1.0
    excited = (st[S_EXCITATION] >= params[P_EXCITATION_MIN] and y >= params[P_SLIP_MIN]
               and model_bar >= fade_bar and st[S_STEPS] > params[P_SETTLE_STEPS])
    if excited:
        r0 = -st[S_FLT2]
        r1 = 1.0
        c00 = st[S_C00]
        c01 = st[S_C01]
        c10 = st[S_C10]
        c11 = st[S_C11]
        c0 = c00 * r0 + c01 * r1
        c1 = c10 * r0 + c11 * r1
        den = forget + r0 * c0 + r1 * c1
        g0 = c0 / den
        g1 = c1 / den
        err = z - (st[S_RLS0] * r0 + st[S_RLS1] * r1)
        st[S_RLS0] = st[S_RLS0] + g0 * err
        st[S_RLS1] = st[S_RLS1] + g1 * err
        st[S_C00] = (c00 - g0 * c0) / forget
        st[S_C01] = (c01 - g0 * c1) / forget
        st[S_C10] = (c10 - g1 * c0) / forget
        st[S_C11] = (c11 - g1 * c1) / forget
        kappa = min(max(st[S_RLS0], params[P_KAPPA_LO]), params[P_KAPPA_HI])
        st[S_KAPPA] = kappa
        st[S_THETA] = kappa ** params[P_MU_SHARE]
        st[S_ADAPTED] = 1.0
    mu_share = params[P_MU_SHARE]
    if abs(math.log(st[S_KAPPA])) > params[P_GAIN_ERROR_THRESHOLD] and 0.0 < mu_share < 1.0:
        st[S_STATUS] = AMBIGUOUS
    elif excited:
        st[S_STATUS] = ADAPTING
    else:
        st[S_STATUS] = HOLDING if st[S_ADAPTED] != 0.0 else INIT


@njit(cache=True, error_model="numpy")
def adaptive_step(phi, gamma_v, gamma_f, gain, params, st, slip_radps, v, f_radps2):
    """Advance over the period that just ended (inputs of the previous cycle); return P (bar) now."""
    y = slip_radps
    theta = st[S_THETA_V]
    u = theta * st[S_V]
    fe = st[S_F_EFF] if st[S_HAVE_F_EFF] != 0.0 else f_radps2
    x0 = st[S_Y]
    x1 = st[S_X2]
    x2 = st[S_X3]
    x3 = st[S_DELTA]
    p0 = phi[0, 0] * x0 + phi[0, 1] * x1 + phi[0, 2] * x2 + phi[0, 3] * x3 + gamma_v[0] * u + gamma_f[0] * fe
    p1 = phi[1, 0] * x0 + phi[1, 1] * x1 + phi[1, 2] * x2 + phi[1, 3] * x3 + gamma_v[1] * u + gamma_f[1] * fe
    p2 = phi[2, 0] * x0 + phi[2, 1] * x1 + phi[2, 2] * x2 + phi[2, 3] * x3 + gamma_v[2] * u + gamma_f[2] * fe
    p3 = phi[3, 0] * x0 + phi[3, 1] * x1 + phi[3, 2] * x2 + phi[3, 3] * x3 + gamma_v[3] * u + gamma_f[3] * fe
    innovation = y - p0
    n0 = p0 + gain[0] * innovation
    n1 = p1 + gain[1] * innovation
    n2 = p2 + gain[2] * innovation
    n3 = p3 + gain[3] * innovation
    d = params[P_D]
    pi_bar = n1 + d * theta * v + n3  # torque-equivalent pressure theta P
    pressure = pi_bar / theta
    # the actuator model open loop (its sub-block of phi: y and delta do not enter it)
    m0 = st[S_M2]
    m1 = st[S_M3]
    vm = st[S_V]
    m2 = phi[1, 1] * m0 + phi[1, 2] * m1 + gamma_v[1] * vm
    m3 = phi[2, 1] * m0 + phi[2, 2] * m1 + gamma_v[2] * vm
    st[S_M2] = m2
    st[S_M3] = m3
    model_bar = m2 + d * v
    _adapt(params, st, y, f_radps2, model_bar)
    # the next period's known input: the fade of the damping and no clutch torque below 0 bar
    alpha = params[P_ALPHA]
    beta = params[P_BETA]
    st[S_F_EFF] = (f_radps2 - alpha * (damping_fade(pressure, params[P_FADE_BAR]) - 1.0) * y
                   + beta * min(pi_bar, 0.0))
    st[S_HAVE_F_EFF] = 1.0
    # a new theta rescales the filter's actuator states (pi = theta P keeps P)
    new_theta = st[S_THETA]
    if new_theta != theta:
        scale = new_theta / theta
        n1 *= scale
        n2 *= scale
        st[S_THETA_V] = new_theta
    st[S_Y] = n0
    st[S_X2] = n1
    st[S_X3] = n2
    st[S_DELTA] = n3
    st[S_V] = v
    st[S_PRESSURE] = pressure
    return pressure


# the design's steady-state constants as the reset takes them
R_STATIC_GAIN, R_D, R_X3_PER_X2, R_X3_PER_V = range(4)


@njit(cache=True, error_model="numpy")
def adaptive_reset(steady, st, slip_radps, pressure_bar):
    """Start at slip ``slip_radps`` and the actuator model's steady state at ``pressure_bar``; kappa = 1, the
    regression and its filters cleared."""
    gain = steady[R_STATIC_GAIN]
    v_ss = pressure_bar / gain if gain != 0.0 else 0.0
    x2 = pressure_bar - steady[R_D] * v_ss
    x3 = steady[R_X3_PER_X2] * x2 - steady[R_X3_PER_V] * v_ss
    for i in range(STATE_SIZE):
        st[i] = 0.0
    # the filter, in torque-equivalent pressure (theta = 1 here), and the actuator model run open loop (P_m)
    st[S_Y] = slip_radps
    st[S_X2] = x2
    st[S_X3] = x3
    st[S_M2] = x2
    st[S_M3] = x3
    st[S_V] = v_ss
    st[S_KAPPA] = 1.0
    st[S_THETA] = 1.0
    st[S_THETA_V] = 1.0
    st[S_RLS0] = 1.0  # [kappa, bias / beta (bar)]
    st[S_C00] = 1.0
    st[S_C11] = 1.0
    st[S_STATUS] = INIT
    st[S_PRESSURE] = pressure_bar
