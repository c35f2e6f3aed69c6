"""One TCU period of the robust (boundary-layer) observer, and of the Luenberger observer (no switching term).

``const``: the 30 numbers ``RobustObserver`` computes once (row-major ``exp(A_in h)``; the first-order-hold input
columns for v, f, y; the slopes' columns for f, y; the dead-zone correction vector; ``c``, ``1/(1 - c)``, eps).
``state``: ``x1`` (rad/s), ``x2`` (bar), ``x3`` (bar/s), the held input ``v`` (%), the previous slip ``y``
(rad/s) and known term ``f`` (rad/s^2), whether ``f`` has a previous sample (1/0), the innovation ``y - x1``
(rad/s): updated in place. The scheme and its timing are described in ``tcu_emulator.observer``.
"""
from __future__ import annotations

from numba import njit

X1, X2, X3, V_PREV, Y_PREV, F_PREV, HAVE_F, INNOVATION = range(8)
STATE_SIZE = 8


@njit(cache=True, error_model="numpy")
def robust_observer_step(const, state, n_sub, linear, switching, d, slip_radps, v, f_radps2):
    """Advance over the period that just ended (the held input ``v`` of the last call); return x2 + d v (bar)."""
    m11 = const[0]
    m12 = const[1]
    m13 = const[2]
    m21 = const[3]
    m22 = const[4]
    m23 = const[5]
    m31 = const[6]
    m32 = const[7]
    m33 = const[8]
    gv1 = const[9]
    gv2 = const[10]
    gv3 = const[11]
    gf1 = const[12]
    gf2 = const[13]
    gf3 = const[14]
    gy1 = const[15]
    gy2 = const[16]
    gy3 = const[17]
    hf1 = const[18]
    hf2 = const[19]
    hf3 = const[20]
    hy1 = const[21]
    hy2 = const[22]
    hy3 = const[23]
    g1 = const[24]
    g2 = const[25]
    g3 = const[26]
    c = const[27]
    inv1mc = const[28]
    eps = const[29]
    y1 = slip_radps
    f1 = f_radps2
    if linear:
        y0 = state[Y_PREV]
        f0 = state[F_PREV] if state[HAVE_F] != 0.0 else f1
    else:
        y0 = y1
        f0 = f1
    inv_n = 1.0 / n_sub
    dy = (y1 - y0) * inv_n
    df = (f1 - f0) * inv_n
    vh = state[V_PREV]  # the command the actuator saw during the period that just ended
    # input contribution of substep 0 and its increment per substep (v held, y and f linear)
    u1 = gv1 * vh + gf1 * f0 + gy1 * y0 + hf1 * df + hy1 * dy
    u2 = gv2 * vh + gf2 * f0 + gy2 * y0 + hf2 * df + hy2 * dy
    u3 = gv3 * vh + gf3 * f0 + gy3 * y0 + hf3 * df + hy3 * dy
    du1 = gf1 * df + gy1 * dy
    du2 = gf2 * df + gy2 * dy
    du3 = gf3 * df + gy3 * dy
    x1 = state[X1]
    x2 = state[X2]
    x3 = state[X3]
    if switching:
        yj = y0
        for _ in range(n_sub):
            ej = yj - x1
            dzj = ej - eps if ej > eps else (ej + eps if ej < -eps else 0.0)
            n1 = m11 * x1 + m12 * x2 + m13 * x3 + u1
            n2 = m21 * x1 + m22 * x2 + m23 * x3 + u2
            n3 = m31 * x1 + m32 * x2 + m33 * x3 + u3
            yj += dy
            e0 = yj - n1 + c * dzj
            dze = (e0 - eps if e0 > eps else (e0 + eps if e0 < -eps else 0.0)) * inv1mc
            corr = 0.5 * (dzj + dze)
            x1 = n1 - g1 * corr
            x2 = n2 - g2 * corr
            x3 = n3 - g3 * corr
            u1 += du1
            u2 += du2
            u3 += du3
    else:
        n1 = m11 * x1 + m12 * x2 + m13 * x3 + u1
        n2 = m21 * x1 + m22 * x2 + m23 * x3 + u2
        x3 = m31 * x1 + m32 * x2 + m33 * x3 + u3
        x1 = n1
        x2 = n2
    state[X1] = x1
    state[X2] = x2
    state[X3] = x3
    state[Y_PREV] = y1
    state[F_PREV] = f1
    state[HAVE_F] = 1.0
    state[V_PREV] = v
    state[INNOVATION] = y1 - x1
    return x2 + d * v


# the identified actuator as the observer's reset takes it: G(s) = (b1 s + b2) / (s^2 + a1 s + a2) + d
A_A1, A_A2, A_B1, A_B2, A_D = range(5)


@njit(cache=True, error_model="numpy")
def robust_observer_reset(actuator, state, slip_radps, pressure_bar, x3, has_x3, v, has_v):
    """x1 = slip, the actuator states in the model's steady state at ``pressure_bar``: v_ss = P/G(0),
    x2 = P - d v_ss, x3 = a1 x2 - b1 v_ss (``x3`` where ``has_x3``); the held input v_ss (``v`` where ``has_v``)."""
    a2 = actuator[A_A2]
    d = actuator[A_D]
    gain = actuator[A_B2] / a2 + d if a2 != 0.0 else 0.0
    v_ss = pressure_bar / gain if gain != 0.0 else 0.0
    x2 = pressure_bar - d * v_ss
    state[X1] = slip_radps
    state[X2] = x2
    state[X3] = actuator[A_A1] * x2 - actuator[A_B1] * v_ss if not has_x3 else x3
    state[V_PREV] = v_ss if not has_v else v
    state[Y_PREV] = slip_radps
    state[F_PREV] = 0.0
    state[HAVE_F] = 0.0
    state[INNOVATION] = 0.0
