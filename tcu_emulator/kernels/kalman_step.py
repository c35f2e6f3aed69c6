"""One TCU period of the disturbance-state Kalman filter (``tcu_emulator.disturbance_kalman``).

``phi`` 4x4, ``gamma`` 4x2 (inputs v %, f rad/s^2), ``gain`` 4: the design. ``state``: ``[y, x2, x3, w]``, the
held input ``v`` and known term ``f`` of the period that just ended, and whether ``f`` is set (1/0: after a reset
the first step takes its own cycle's ``f``): updated in place.
"""
from __future__ import annotations

from numba import njit

V_HELD, F_HELD, HAVE_F = 4, 5, 6
STATE_SIZE = 7


@njit(cache=True, error_model="numpy")
def kalman_step(phi, gamma, gain, state, d, slip_radps, v, f_radps2):
    """Predict over the period that just ended, correct with this cycle's slip; return x2 + d v (bar)."""
    v_prev = state[V_HELD]
    f_prev = state[F_HELD] if state[HAVE_F] != 0.0 else f_radps2
    x0 = state[0]
    x1 = state[1]
    x2 = state[2]
    x3 = state[3]
    p0 = phi[0, 0] * x0 + phi[0, 1] * x1 + phi[0, 2] * x2 + phi[0, 3] * x3 + gamma[0, 0] * v_prev + gamma[0, 1] * f_prev
    p1 = phi[1, 0] * x0 + phi[1, 1] * x1 + phi[1, 2] * x2 + phi[1, 3] * x3 + gamma[1, 0] * v_prev + gamma[1, 1] * f_prev
    p2 = phi[2, 0] * x0 + phi[2, 1] * x1 + phi[2, 2] * x2 + phi[2, 3] * x3 + gamma[2, 0] * v_prev + gamma[2, 1] * f_prev
    p3 = phi[3, 0] * x0 + phi[3, 1] * x1 + phi[3, 2] * x2 + phi[3, 3] * x3 + gamma[3, 0] * v_prev + gamma[3, 1] * f_prev
    innovation = slip_radps - p0
    state[0] = p0 + gain[0] * innovation
    state[1] = p1 + gain[1] * innovation
    state[2] = p2 + gain[2] * innovation
    state[3] = p3 + gain[3] * innovation
    state[V_HELD] = v
    state[F_HELD] = f_radps2
    state[HAVE_F] = 1.0
    return state[1] + d * v


@njit(cache=True, error_model="numpy")
def kalman_reset(phi, gamma, d, state, slip_radps, pressure_bar):
    """Slip ``slip_radps``, the actuator in its steady state at ``pressure_bar`` (the input that holds it held), no
    disturbance; the first step takes the slip-row term ``f`` of its own cycle."""
    # steady state of the actuator block per unit v: (I - phi_23) x_23 = gamma_23,v
    a11 = 1.0 - phi[1, 1]
    a12 = -phi[1, 2]
    a21 = -phi[2, 1]
    a22 = 1.0 - phi[2, 2]
    det = a11 * a22 - a12 * a21
    x2_per_v = (gamma[1, 0] * a22 - a12 * gamma[2, 0]) / det
    x3_per_v = (a11 * gamma[2, 0] - a21 * gamma[1, 0]) / det
    gain = x2_per_v + d
    v = pressure_bar / gain if gain != 0.0 else 0.0
    state[0] = slip_radps
    state[1] = x2_per_v * v
    state[2] = x3_per_v * v
    state[3] = 0.0
    state[V_HELD] = v
    state[F_HELD] = 0.0
    state[HAVE_F] = 0.0
