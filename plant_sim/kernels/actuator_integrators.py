"""Fixed-step integration of the truth actuator as kernels: one plant step (``actuator_step``) at constant duty.

``plant_sim.actuator_stepper.ActuatorStepper`` documents the methods (ROS2 for the averaged solenoid,
semi-implicit Euler with the exact PWM coil for the switching one) and calls these. State ``x`` in the
units of ``plant_sim.actuator.STATE_NAMES`` (updated in place); ``c`` and ``tabs`` as in
``actuator_physics``; ``h_s`` the sub-step [s], ``n_sub`` sub-steps per plant step.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .actuator_physics import (
    A_EX,
    A_IN,
    ARM_RATE,
    C_DASH,
    C_DIS,
    C_ENG,
    C_MOD,
    C_SOL,
    CARRIER_HZ,
    G_CONS,
    G_CONV,
    G_DIS,
    G_ENG,
    I_DROP,
    I_FULL,
    I_PULL,
    K_SPRING,
    K_SPRING2,
    K_STOP,
    KORIF,
    L_H,
    MASS,
    OV_EX,
    OV_IN,
    OVERLAP,
    P_LINE,
    R_OHM,
    RIPPLE,
    SIGMA0,
    STROKE,
    T2,
    TAB_EX_OF_A,
    TAB_IN_OF_A,
    TAU_ARM,
    TAU_COIL,
    UNDERLAP,
    WIDTH,
    WIDTH_EX,
    X_SPRING2,
    Z_MAX,
    armature_rate,
    internal_derivatives,
    modulator_flow_slope,
    open_fractions,
    signed_sqrt_slope,
)
from .interpolation import table_lookup

GAMMA_ROS2 = 1.0 + 1.0 / math.sqrt(2.0)


@njit(cache=True, error_model="numpy")
def substeps_ros2(c, tabs, h, n_sub, t_s, d, i_a, a, pm, ps, xs, vs, z, pe, pd):
    """``n_sub`` ROS2 sub-steps of ``h`` [s] from ``t_s`` at duty ``d`` [%]; internal units in and out."""
    g = GAMMA_ROS2 * h
    # --- W = I - g J (diagonal + spool block) at the start of the step, kept for its sub-steps
    t2 = c[T2]
    k = c[KORIF]
    f_in = table_lookup(tabs[TAB_IN_OF_A], a)
    f_ex = table_lookup(tabs[TAB_EX_OF_A], a)
    jm = modulator_flow_slope(c, pm)
    dsin = k * c[A_IN] * f_in * signed_sqrt_slope(pm - ps, t2)
    w_i = 1.0 / (1.0 + g * c[R_OHM] / c[L_H])
    w_a = 1.0 / (1.0 + g / c[TAU_ARM])
    w_m = 1.0 / (1.0 - g * (jm - c[G_CONS] - dsin) / c[C_MOD])
    w_s = 1.0 / (1.0 + g * (dsin + k * c[A_EX] * f_ex * signed_sqrt_slope(ps, t2)) / c[C_SOL])
    op = xs - c[OVERLAP]
    on = -xs - c[OVERLAP]
    xe = c[UNDERLAP] - xs
    xd = c[UNDERLAP] + xs
    je = k * c[WIDTH_EX] * signed_sqrt_slope(pe, t2) * xe if xe > 0.0 else 0.0
    if op > 0.0:
        je += k * c[WIDTH] * op * signed_sqrt_slope(c[P_LINE] - pe, t2)
    jd = k * c[WIDTH_EX] * signed_sqrt_slope(pd, t2) * xd if xd > 0.0 else 0.0
    if on > 0.0:
        jd += k * c[WIDTH] * on * signed_sqrt_slope(c[P_LINE] - pd, t2)
    w_e = 1.0 / (1.0 + g * (je + c[G_CONV] + c[G_ENG]) / c[C_ENG])
    w_d = 1.0 / (1.0 + g * (jd + c[G_CONV] + c[G_DIS]) / c[C_DIS])
    mass = c[MASS]
    c_dash = c[C_DASH]
    z_max = c[Z_MAX]
    g_cm = g * c_dash / mass
    g_zm = g / z_max
    gs0 = g * c[SIGMA0] / mass
    t = t_s
    for _ in range(n_sub):
        # stage 1: W k1 = f(y)
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = internal_derivatives(c, tabs, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
        # spool block of W, refreshed every sub-step: the Dahl stiffness |v|/z_max is taken at the
        # larger of |v| and the quasi-static speed |F_drive|/c the spool reaches within ~m/c
        k_eff = c[K_SPRING]
        if xs > c[X_SPRING2]:
            k_eff += c[K_SPRING2]
        if xs > c[STROKE] or xs < -c[STROKE]:
            k_eff += c[K_STOP]
        v_w = abs(r5 * mass / c_dash + vs)
        v_w = v_w if v_w > abs(vs) else abs(vs)
        alpha = 1.0 / (1.0 + g_zm * v_w)
        gz = g * (1.0 - (z if vs >= 0.0 else -z) / z_max)  # g * d(dz/dt)/dv
        gk = g * k_eff / mass
        gsa = gs0 * alpha
        w_v = 1.0 / (1.0 + g_cm + g * gk + gsa * gz)
        a0 = r0 * w_i
        a1 = r1 * w_a
        a2 = r2 * w_m
        a3 = r3 * w_s
        a5 = (r5 - gk * r4 - gsa * r6) * w_v
        a4 = r4 + g * a5
        a6 = alpha * (r6 + gz * a5)
        a7 = r7 * w_e
        a8 = r8 * w_d
        # stage 2: W k2 = f(y + h k1) - 2 k1
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = internal_derivatives(
            c, tabs, t + h, d, i_a + h * a0, a + h * a1, pm + h * a2, ps + h * a3, xs + h * a4, vs + h * a5,
            z + h * a6, pe + h * a7, pd + h * a8)
        r4 -= 2.0 * a4
        r5 -= 2.0 * a5
        r6 -= 2.0 * a6
        b5 = (r5 - gk * r4 - gsa * r6) * w_v
        b4 = r4 + g * b5
        b6 = alpha * (r6 + gz * b5)
        # y += h (3/2 k1 + 1/2 k2)
        i_a += h * (1.5 * a0 + 0.5 * (r0 - 2.0 * a0) * w_i)
        a += h * (1.5 * a1 + 0.5 * (r1 - 2.0 * a1) * w_a)
        pm += h * (1.5 * a2 + 0.5 * (r2 - 2.0 * a2) * w_m)
        ps += h * (1.5 * a3 + 0.5 * (r3 - 2.0 * a3) * w_s)
        xs += h * (1.5 * a4 + 0.5 * b4)
        vs += h * (1.5 * a5 + 0.5 * b5)
        z += h * (1.5 * a6 + 0.5 * b6)
        pe += h * (1.5 * a7 + 0.5 * (r7 - 2.0 * a7) * w_e)
        pd += h * (1.5 * a8 + 0.5 * (r8 - 2.0 * a8) * w_d)
        t += h
    # the mean stroke and the bristle deflection are bounded physically; keep round-off inside
    a = 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)
    z = -z_max if z < -z_max else (z_max if z > z_max else z)
    return (i_a, a, pm, ps, xs, vs, z, pe, pd)


@njit(cache=True, error_model="numpy")
def coil_pwm_exact(c, i_a, t0, h, duty_pct):
    """Coil current [A] after [t0, t0+h] under the on/off PWM, exact across the switching instants.

    The PWM period starts switched on; segments between switching instants are integrated exactly,
    the level of a segment is taken at its midpoint (robust against rounding at the instants).
    """
    period = 1.0 / c[CARRIER_HZ]
    on_s = duty_pct * 0.01 * period
    t_end = t0 + h
    k = math.floor(t0 / period)
    # the switching instants inside (t0, t_end), ascending: at most two per carrier period it touches
    cuts = np.empty(2 * (int(h / period) + 3) + 1)
    n_cuts = 0
    while True:
        base = k * period
        for tc in (base, base + on_s):
            if t0 < tc < t_end:
                j = n_cuts  # insertion keeps them sorted (they arrive sorted but for ties)
                while j > 0 and cuts[j - 1] > tc:
                    cuts[j] = cuts[j - 1]
                    j -= 1
                cuts[j] = tc
                n_cuts += 1
        if base + period >= t_end:
            break
        k += 1
    cuts[n_cuts] = t_end
    n_cuts += 1
    tau = c[TAU_COIL]
    i_full = c[I_FULL]
    t = t0
    for m in range(n_cuts):
        tc = cuts[m]
        seg = tc - t
        if seg <= 0.0:
            continue
        mid = 0.5 * (t + tc)
        ph = mid - math.floor(mid / period) * period
        target = i_full if ph < on_s else 0.0
        i_a = target + (i_a - target) * math.exp(-seg / tau)
        t = tc
    return i_a


@njit(cache=True, error_model="numpy")
def substeps_switching(c, tabs, h, n_sub, t_s, d, i_a, a, pm, ps, xs, vs, z, pe, pd):
    """``n_sub`` semi-implicit Euler sub-steps of the switching solenoid; internal units in and out."""
    t2 = c[T2]
    k = c[KORIF]
    kw = k * c[WIDTH]
    kx = k * c[WIDTH_EX]
    kin = k * c[A_IN]
    kex = k * c[A_EX]
    mass = c[MASS]
    zmax = c[Z_MAX]
    p_line = c[P_LINE]
    t = t_s
    for _ in range(n_sub):
        i_a = coil_pwm_exact(c, i_a, t, h, d)
        a += h * armature_rate(i_a, a, c[I_PULL], c[I_DROP], c[ARM_RATE])
        a = 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)
        f_in, f_ex = open_fractions(a, c[OV_IN], c[OV_EX])
        t += h
        # modulator and solenoid pressures, each linearly implicit in itself
        r = internal_derivatives(c, tabs, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
        jm = modulator_flow_slope(c, pm)
        dsin = kin * f_in * signed_sqrt_slope(pm - ps, t2)
        pm += h * r[2] / (1.0 - h * (jm - c[G_CONS] - dsin) / c[C_MOD])
        ps += h * r[3] / (1.0 + h * (dsin + kex * f_ex * signed_sqrt_slope(ps, t2)) / c[C_SOL])
        # spool block, linearly implicit in spring/stop, dashpot and friction stiffness
        r = internal_derivatives(c, tabs, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
        k_eff = c[K_SPRING]
        if xs > c[X_SPRING2]:
            k_eff += c[K_SPRING2]
        if xs > c[STROKE] or xs < -c[STROKE]:
            k_eff += c[K_STOP]
        alpha = 1.0 / (1.0 + h * abs(vs) / zmax)
        hm = h / mass
        # r[5] holds the full force / mass at (x, v, z); implicit corrections for the linear terms
        dv = (r[5] * h - hm * (h * k_eff * vs + c[SIGMA0] * (alpha * (z + h * vs) - z))) / (
            1.0 + hm * (c[C_DASH] + h * k_eff + h * c[SIGMA0] * alpha))
        vs += dv
        xs += h * vs
        z = alpha * (z + h * vs)
        z = -zmax if z < -zmax else (zmax if z > zmax else z)
        # chamber pressures, each linearly implicit in itself
        r = internal_derivatives(c, tabs, t, d, i_a, a, pm, ps, xs, vs, z, pe, pd)
        op = xs - c[OVERLAP]
        on = -xs - c[OVERLAP]
        xe = c[UNDERLAP] - xs
        xd = c[UNDERLAP] + xs
        je = kx * signed_sqrt_slope(pe, t2) * xe if xe > 0.0 else 0.0
        if op > 0.0:
            je += kw * op * signed_sqrt_slope(p_line - pe, t2)
        jd = kx * signed_sqrt_slope(pd, t2) * xd if xd > 0.0 else 0.0
        if on > 0.0:
            jd += kw * on * signed_sqrt_slope(p_line - pd, t2)
        pe += h * r[7] / (1.0 + h * (je + c[G_CONV] + c[G_ENG]) / c[C_ENG])
        pd += h * r[8] / (1.0 + h * (jd + c[G_CONV] + c[G_DIS]) / c[C_DIS])
    return (i_a, a, pm, ps, xs, vs, z, pe, pd)


@njit(cache=True, error_model="numpy")
def actuator_step(x, c, tabs, h, n_sub, t_s, duty_pct):
    """Advance ``x`` (units of ``STATE_NAMES``, in place) by ``n_sub`` sub-steps of ``h`` [s] from ``t_s`` [s]
    at constant duty [%] (clipped to 0..100); return P_c = P_engage - P_disengage [bar]."""
    d = duty_pct if duty_pct > 0.0 else 0.0
    d = d if d < 100.0 else 100.0
    if c[RIPPLE] != 0.0:
        y = substeps_switching(c, tabs, h, n_sub, t_s, d, x[0], x[1], x[2], x[3], x[4] * 1e-3, x[5] * 1e-3,
                               x[6] * 1e-6, x[7], x[8])
    else:
        y = substeps_ros2(c, tabs, h, n_sub, t_s, d, x[0], x[1], x[2], x[3], x[4] * 1e-3, x[5] * 1e-3,
                          x[6] * 1e-6, x[7], x[8])
    i_a, a, pm, ps, xs, vs, z, pe, pd = y
    x[0] = i_a
    x[1] = a
    x[2] = pm
    x[3] = ps
    x[4] = xs * 1e3
    x[5] = vs * 1e3
    x[6] = z * 1e6
    x[7] = pe
    x[8] = pd
    return pe - pd


@njit(cache=True, error_model="numpy")
def actuator_hold(x, c, tabs, h, n_sub, t_s, dt_s, duty_pct, n_steps):
    """``n_steps`` plant steps of ``dt_s`` [s] at one duty [%] from ``t_s`` (t advanced by repeated addition,
    as a Python loop ``t += dt_s`` does); return the time after them [s]."""
    t = t_s
    for _ in range(n_steps):
        actuator_step(x, c, tabs, h, n_sub, t, duty_pct)
        t += dt_s
    return t
