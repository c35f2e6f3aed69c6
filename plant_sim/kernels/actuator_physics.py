"""The truth actuator's continuous-time model as a kernel (``plant_sim.actuator`` describes the physics).

Everything a derivative needs is one float array ``c`` (layout ``ACTUATOR_CONSTANTS``, packed once per
parameter set by ``plant_sim.actuator.DerivedConstants``) and the PWM-average tables ``tabs`` (rows
``TAB_A_OF_DUTY``, ``TAB_IN_OF_A``, ``TAB_EX_OF_A``, each uniform on [0, 1]). Internal units: A, stroke
fraction, bar, spool position m, velocity m/s, friction state m; flows m^3/s.
"""
from __future__ import annotations

import math

from numba import njit

from .interpolation import table_lookup

# layout of the constants array: name -> index (tests/test_plant_kernels.py checks the two agree)
ACTUATOR_CONSTANTS: tuple[str, ...] = (
    "korif", "t2", "v_supply", "r_ohm", "l_h", "tau_coil", "i_full", "i_pull", "i_drop", "arm_rate",
    "tau_arm", "ov_in", "ov_ex", "carrier_hz", "ripple", "a_in", "a_ex", "c_sol", "p_line", "p_set", "band",
    "a_mfeed", "a_mrel", "c_mod", "g_cons", "a_sig", "a_fb", "k_spring", "k_spring2", "x_spring2", "f0",
    "overlap", "width", "underlap", "width_ex", "stroke", "mass", "c_dash", "z_max", "sigma0", "k_ff",
    "k_stop", "c_eng", "c_dis", "g_conv", "g_eng", "g_dis",
)
(KORIF, T2, V_SUPPLY, R_OHM, L_H, TAU_COIL, I_FULL, I_PULL, I_DROP, ARM_RATE,
 TAU_ARM, OV_IN, OV_EX, CARRIER_HZ, RIPPLE, A_IN, A_EX, C_SOL, P_LINE, P_SET, BAND,
 A_MFEED, A_MREL, C_MOD, G_CONS, A_SIG, A_FB, K_SPRING, K_SPRING2, X_SPRING2, F0,
 OVERLAP, WIDTH, UNDERLAP, WIDTH_EX, STROKE, MASS, C_DASH, Z_MAX, SIGMA0, K_FF,
 K_STOP, C_ENG, C_DIS, G_CONV, G_ENG, G_DIS) = range(len(ACTUATOR_CONSTANTS))

# rows of the PWM-average tables
TAB_A_OF_DUTY, TAB_IN_OF_A, TAB_EX_OF_A = 0, 1, 2


@njit(cache=True, error_model="numpy")
def signed_sqrt(dp, t2):
    """Signed, regularised square root: sign(dp) sqrt|dp| outside a laminar core of width sqrt(t2)."""
    return dp / math.sqrt(math.sqrt(dp * dp + t2))


@njit(cache=True, error_model="numpy")
def signed_sqrt_slope(dp, t2):
    """d/d(dp) of ``signed_sqrt``."""
    r = dp * dp + t2
    return (1.0 - 0.5 * dp * dp / r) / math.sqrt(math.sqrt(r))


@njit(cache=True, error_model="numpy")
def armature_rate(i_A, a, i_pull, i_drop, rate):
    """Armature speed [stroke/s]: moves towards the inlet seat while the current exceeds the gap-dependent
    threshold (pull-in at a = 0, drop-out at a = 1: the magnetic latch), else back; 0 at the seats."""
    if i_A > i_pull + (i_drop - i_pull) * a:
        return rate if a < 1.0 else 0.0
    return -rate if a > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def open_fractions(a, ov_in, ov_ex):
    """Inlet and exhaust opening, fraction of the full seat area, at armature stroke ``a``."""
    f_in = (a - ov_in) / (1.0 - ov_in)
    f_ex = (1.0 - ov_ex - a) / (1.0 - ov_ex)
    return (min(max(f_in, 0.0), 1.0), min(max(f_ex, 0.0), 1.0))


@njit(cache=True, error_model="numpy")
def pwm_level(t_s, duty_pct, carrier_hz):
    """On/off PWM level at time t (period starts switched on)."""
    ph = t_s * carrier_hz
    ph -= math.floor(ph)
    return 1.0 if ph < duty_pct * 0.01 else 0.0


@njit(cache=True, error_model="numpy")
def modulator_flow_slope(c, pm):
    """d Q_mod / d p_m [m^3/s per bar] of the quasi-static modulator valve at p_m [bar]."""
    t2 = c[T2]
    k = c[KORIF]
    band = c[BAND]
    s = (c[P_SET] - pm) / band
    if 0.0 < s < 1.0:
        return k * c[A_MFEED] * (-signed_sqrt(c[P_LINE] - pm, t2) / band
                                 - s * signed_sqrt_slope(c[P_LINE] - pm, t2))
    if s >= 1.0:
        return -k * c[A_MFEED] * signed_sqrt_slope(c[P_LINE] - pm, t2)
    if s > -1.0:
        return -k * c[A_MREL] * (signed_sqrt(pm, t2) / band - s * signed_sqrt_slope(pm, t2))
    return -k * c[A_MREL] * signed_sqrt_slope(pm, t2)


@njit(cache=True, error_model="numpy")
def internal_derivatives(c, tabs, t_s, d, i_a, a, pm, ps, xs, vs, z, pe, pd):
    """Derivatives in internal units (spool position m, velocity m/s, friction state m); ``d`` duty [%]."""
    t2 = c[T2]
    k = c[KORIF]
    # coil and armature
    if c[RIPPLE] != 0.0:
        u = pwm_level(t_s, d, c[CARRIER_HZ])
        di = (c[V_SUPPLY] * u - c[R_OHM] * i_a) / c[L_H]
        da = armature_rate(i_a, a, c[I_PULL], c[I_DROP], c[ARM_RATE])
        f_in, f_ex = open_fractions(min(max(a, 0.0), 1.0), c[OV_IN], c[OV_EX])
    else:
        di = (c[V_SUPPLY] * d * 0.01 - c[R_OHM] * i_a) / c[L_H]
        da = (table_lookup(tabs[TAB_A_OF_DUTY], i_a / c[I_FULL]) - a) / c[TAU_ARM]
        f_in = table_lookup(tabs[TAB_IN_OF_A], a)
        f_ex = table_lookup(tabs[TAB_EX_OF_A], a)
    # modulator valve (quasi-static reducing/relieving spool) and solenoid chamber
    s = (c[P_SET] - pm) / c[BAND]
    if s > 0.0:
        q_mod = k * c[A_MFEED] * (s if s < 1.0 else 1.0) * signed_sqrt(c[P_LINE] - pm, t2)
    else:
        q_mod = -k * c[A_MREL] * (-s if s > -1.0 else 1.0) * signed_sqrt(pm, t2)
    q_sin = k * c[A_IN] * f_in * signed_sqrt(pm - ps, t2)
    q_sex = k * c[A_EX] * f_ex * signed_sqrt(ps, t2)
    dpm = (q_mod - c[G_CONS] * pm - q_sin) / c[C_MOD]
    dps = (q_sin - q_sex - c[A_SIG] * vs) / c[C_SOL]
    # control valve metering: feed edges overlapped, exhaust edges underlapped
    op = xs - c[OVERLAP]
    op = op if op > 0.0 else 0.0
    on = -xs - c[OVERLAP]
    on = on if on > 0.0 else 0.0
    xe = c[UNDERLAP] - xs  # engage exhaust opening
    xe = xe if xe > 0.0 else 0.0
    xd = c[UNDERLAP] + xs  # disengage exhaust opening
    xd = xd if xd > 0.0 else 0.0
    kw = k * c[WIDTH]
    kx = k * c[WIDTH_EX]
    dle = c[P_LINE] - pe
    dld = c[P_LINE] - pd
    q_conv = c[G_CONV] * (pe - pd)
    dpe = (kw * op * signed_sqrt(dle, t2) - kx * xe * signed_sqrt(pe, t2) - q_conv - c[G_ENG] * pe) / c[C_ENG]
    dpd = (kw * on * signed_sqrt(dld, t2) - kx * xd * signed_sqrt(pd, t2) + q_conv - c[G_DIS] * pd) / c[C_DIS]
    # spool forces: signal, preload + springs, feedback, dashpot, Dahl friction, flow forces, stops
    f_flow = c[K_FF] * (c[WIDTH] * (on * abs(dld) - op * abs(dle)) + c[WIDTH_EX] * (xe * abs(pe) - xd * abs(pd)))
    force = (c[A_SIG] * ps * 1e5 - c[F0] - c[K_SPRING] * xs - c[A_FB] * (pe - pd) * 1e5 - c[C_DASH] * vs
             - c[SIGMA0] * z + f_flow)
    if xs > c[X_SPRING2]:
        force -= c[K_SPRING2] * (xs - c[X_SPRING2])
    if xs > c[STROKE]:
        force -= c[K_STOP] * (xs - c[STROKE])
    elif xs < -c[STROKE]:
        force -= c[K_STOP] * (xs + c[STROKE])
    dz = vs - abs(vs) * z / c[Z_MAX]
    return (di, da, dpm, dps, vs, force / c[MASS], dz, dpe, dpd)
