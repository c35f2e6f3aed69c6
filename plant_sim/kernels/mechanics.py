"""The plant's mechanics as kernels: converter, engine request, road load, clutch, one RK4 step with stick/slip.

``plant_sim.model`` documents the equations. Per-gear constants are one float array ``m`` (layout
``MECHANICS_CONSTANTS``, packed by ``plant_sim.model.PlantParts``); tables: ``conv`` rows ``CONV_SR``,
``CONV_CAPACITY``, ``CONV_TORQUE_RATIO`` (speed ratio, 1/K^2 [N m/rpm^2], TR) and ``wot`` rows
``WOT_SPEED``, ``WOT_TORQUE`` (rpm, N m). Speeds rad/s, torques N m, pressure bar, time s.
The mechanical state is one float array ``s`` (layout ``MECH_STATE``), updated in place.
"""
from __future__ import annotations

import math

from numba import njit

from .interpolation import interp_clamped

RADPS_TO_RPM = 60.0 / (2.0 * math.pi)
GRAVITY_MPS2 = 9.81
AIR_DENSITY_KGPM3 = 1.2

MECHANICS_CONSTANTS: tuple[str, ...] = (
    "step_s", "i_e", "i_v", "ratio", "k_c", "torque_lag_s", "static_friction_ratio", "clutch_damping",
    "damping_fade_bar", "mass_kg", "passengers_kg", "tire_radius_m", "rolling_resistance", "drag_coefficient",
    "frontal_area_m2", "friction_torque_nm", "idle_speed_rpm", "idle_gain_nm_per_rpm", "idle_torque_max_nm",
    "coast_factor",
)
(STEP_S, I_E, I_V, RATIO, K_C, TORQUE_LAG_S, STATIC_FRICTION_RATIO, CLUTCH_DAMPING,
 DAMPING_FADE_BAR, MASS_KG, PASSENGERS_KG, TIRE_RADIUS_M, ROLLING_RESISTANCE, DRAG_COEFFICIENT,
 FRONTAL_AREA_M2, FRICTION_TORQUE_NM, IDLE_SPEED_RPM, IDLE_GAIN_NM_PER_RPM, IDLE_TORQUE_MAX_NM,
 COAST_FACTOR) = range(len(MECHANICS_CONSTANTS))

# the mechanical state array
MECH_STATE: tuple[str, ...] = ("t_s", "w_e", "w_t", "t_e", "locked", "lock_events", "pressure_bar")
S_T_S, S_W_E, S_W_T, S_T_E, S_LOCKED, S_LOCK_EVENTS, S_PRESSURE_BAR = range(len(MECH_STATE))

CONV_SR, CONV_CAPACITY, CONV_TORQUE_RATIO = 0, 1, 2
WOT_SPEED, WOT_TORQUE = 0, 1


@njit(cache=True, error_model="numpy")
def converter_torques_nm(conv, coast_factor, w_e_radps, w_t_radps):
    """(T_p, T_t) [N m] of the converter at engine and turbine speed [rad/s]: drive, coupling and coast."""
    n_e = w_e_radps * RADPS_TO_RPM
    n_t = w_t_radps * RADPS_TO_RPM
    if n_e >= n_t:
        if n_e <= 0.0:
            return 0.0, 0.0
        sr = n_t / n_e
        t_p = interp_clamped(conv[CONV_SR], conv[CONV_CAPACITY], sr) * n_e * n_e
        return t_p, interp_clamped(conv[CONV_SR], conv[CONV_TORQUE_RATIO], sr) * t_p
    if n_t <= 0.0:
        return 0.0, 0.0
    sr = n_e / n_t
    t = -coast_factor * interp_clamped(conv[CONV_SR], conv[CONV_CAPACITY], sr) * n_t * n_t
    return t, t


@njit(cache=True, error_model="numpy")
def engine_request_nm(wot, friction_torque_nm, idle_speed_rpm, idle_gain_nm_per_rpm, idle_torque_max_nm,
                      throttle_pct, w_e_radps):
    """Indicated torque [N m] the engine heads for (before the lag): map x throttle - friction + idle governor."""
    n = w_e_radps * RADPS_TO_RPM
    thr = min(max(throttle_pct, 0.0), 100.0) / 100.0
    friction = friction_torque_nm * (0.5 + 0.5 * max(n, 0.0) / 3000.0)
    torque = interp_clamped(wot[WOT_SPEED], wot[WOT_TORQUE], n) * thr - friction
    if n < idle_speed_rpm:
        torque += min(idle_gain_nm_per_rpm * (idle_speed_rpm - n), idle_torque_max_nm) + friction
    return torque


@njit(cache=True, error_model="numpy")
def road_load_nm(mass_kg, passengers_kg, tire_radius_m, rolling_resistance, drag_coefficient, frontal_area_m2,
                 speed_mps, grade_pct):
    """T_l [N m] at the wheel = r_w (m g f_r cos + 0.5 rho C_d A v|v| + m g sin(grade)); grade in %."""
    m = mass_kg + passengers_kg
    angle = math.atan(grade_pct / 100.0)
    # rolling resistance smoothed through zero speed so standstill has no discontinuity
    rolling = m * GRAVITY_MPS2 * rolling_resistance * math.cos(angle) * math.tanh(speed_mps / 0.1)
    drag = 0.5 * AIR_DENSITY_KGPM3 * drag_coefficient * frontal_area_m2 * speed_mps * abs(speed_mps)
    return tire_radius_m * (rolling + drag + m * GRAVITY_MPS2 * math.sin(angle))


@njit(cache=True, error_model="numpy")
def clutch_capacity_nm(k_c_nm_per_bar, pressure_bar):
    """Kinetic friction torque capacity (N m >= 0) at differential pressure ``pressure_bar``."""
    return k_c_nm_per_bar * pressure_bar if pressure_bar > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def applied_damping_nms_per_rad(damping_nms_per_rad, fade_bar, pressure_bar):
    """c_eff = c min(max(P_c, 0) / fade, 1) in N m s/rad: the damping of the applied clutch."""
    if pressure_bar <= 0.0:
        return 0.0
    return damping_nms_per_rad * min(pressure_bar / fade_bar, 1.0)


@njit(cache=True, error_model="numpy")
def hold_torque_nm(m, conv, w, t_e, t_l_turbine):
    """Clutch torque [N m] needed to keep w_e = w_t = w [rad/s], and the common acceleration [rad/s^2]."""
    t_p, t_t = converter_torques_nm(conv, m[COAST_FACTOR], w, w)
    i_e, i_v = m[I_E], m[I_V]
    accel = (t_e - t_p + t_t - t_l_turbine) / (i_e + i_v)
    return t_e - t_p - i_e * accel, accel


@njit(cache=True, error_model="numpy")
def slip_derivatives(m, conv, w_e, w_t, t_e, request, t_l_turbine, friction_nm, damping):
    """Slipping-phase derivatives; ``friction_nm`` = capacity x the slip direction at the step start
    (held over the step so RK4's stages never see the friction flip sign at zero slip)."""
    t_p, t_t = converter_torques_nm(conv, m[COAST_FACTOR], w_e, w_t)
    t_c = damping * (w_e - w_t) + friction_nm
    tau = m[TORQUE_LAG_S]
    return ((t_e - t_p - t_c) / m[I_E], (t_t + t_c - t_l_turbine) / m[I_V], (request - t_e) / tau)


@njit(cache=True, error_model="numpy")
def mechanics_step(s, m, conv, wot, p_c, throttle_pct, grade_pct, brake_nm):
    """One RK4 step of ``m[STEP_S]`` of the mechanics at clutch pressure ``p_c`` [bar] held over it (``s`` in place).

    ``brake_nm`` (>= 0): the service brakes' torque at the wheels [N m], opposing motion like the rolling
    resistance (smoothed through zero speed the same way, so a braked car at rest holds against creep to within
    a few cm/s and never reverses); 0 leaves the step exactly as without brakes.

    Locked: one inertia I_e + I_v on (w, T_e), while the clutch holds the torque it must transmit (x the
    static friction ratio); else slipping with the friction's sign held from the step start; slip crossing
    zero inside the step sticks (momentum-conserving) if the clutch can hold the common motion.
    """
    h = m[STEP_S]
    cap = clutch_capacity_nm(m[K_C], p_c)
    damping = applied_damping_nms_per_rad(m[CLUTCH_DAMPING], m[DAMPING_FADE_BAR], p_c)
    w_e, w_t, t_e = s[S_W_E], s[S_W_T], s[S_T_E]
    speed_mps = w_t / m[RATIO] * m[TIRE_RADIUS_M]
    t_l_turbine = road_load_nm(m[MASS_KG], m[PASSENGERS_KG], m[TIRE_RADIUS_M], m[ROLLING_RESISTANCE],
                               m[DRAG_COEFFICIENT], m[FRONTAL_AREA_M2], speed_mps, grade_pct) / m[RATIO]
    if brake_nm != 0.0:
        t_l_turbine += brake_nm * math.tanh(speed_mps / 0.1) / m[RATIO]
    request = engine_request_nm(wot, m[FRICTION_TORQUE_NM], m[IDLE_SPEED_RPM], m[IDLE_GAIN_NM_PER_RPM],
                                m[IDLE_TORQUE_MAX_NM], throttle_pct, w_e)
    tau = m[TORQUE_LAG_S]
    if s[S_LOCKED] != 0.0:
        hold, _ = hold_torque_nm(m, conv, w_e, t_e, t_l_turbine)
        if abs(hold) <= cap * m[STATIC_FRICTION_RATIO]:
            # locked: one inertia I_e + I_v; RK4 on (w, T_e)
            k1a = hold_torque_nm(m, conv, w_e, t_e, t_l_turbine)[1]
            k1b = (request - t_e) / tau
            k2a = hold_torque_nm(m, conv, w_e + 0.5 * h * k1a, t_e + 0.5 * h * k1b, t_l_turbine)[1]
            k2b = (request - (t_e + 0.5 * h * k1b)) / tau
            k3a = hold_torque_nm(m, conv, w_e + 0.5 * h * k2a, t_e + 0.5 * h * k2b, t_l_turbine)[1]
            k3b = (request - (t_e + 0.5 * h * k2b)) / tau
            k4a = hold_torque_nm(m, conv, w_e + h * k3a, t_e + h * k3b, t_l_turbine)[1]
            k4b = (request - (t_e + h * k3b)) / tau
            w = w_e + h / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a)
            s[S_W_E] = w
            s[S_W_T] = w
            s[S_T_E] = t_e + h / 6.0 * (k1b + 2 * k2b + 2 * k3b + k4b)
            s[S_T_S] += h
            return
        s[S_LOCKED] = 0.0
    old_slip = w_e - w_t
    if old_slip == 0.0:  # just broke away: slip in the direction of the torque the clutch could not hold
        hold, _ = hold_torque_nm(m, conv, w_e, t_e, t_l_turbine)
        direction = 1.0 if hold > 0.0 else -1.0
    else:
        direction = 1.0 if old_slip > 0.0 else -1.0
    cap = direction * cap
    k1 = slip_derivatives(m, conv, w_e, w_t, t_e, request, t_l_turbine, cap, damping)
    k2 = slip_derivatives(m, conv, w_e + 0.5 * h * k1[0], w_t + 0.5 * h * k1[1], t_e + 0.5 * h * k1[2], request,
                          t_l_turbine, cap, damping)
    k3 = slip_derivatives(m, conv, w_e + 0.5 * h * k2[0], w_t + 0.5 * h * k2[1], t_e + 0.5 * h * k2[2], request,
                          t_l_turbine, cap, damping)
    k4 = slip_derivatives(m, conv, w_e + h * k3[0], w_t + h * k3[1], t_e + h * k3[2], request, t_l_turbine, cap,
                          damping)
    new_w_e = w_e + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
    new_w_t = w_t + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    new_t_e = t_e + h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    s[S_T_E] = new_t_e
    new_slip = new_w_e - new_w_t
    if new_slip * direction <= 0.0:
        # slip reached zero inside the step: stick if the clutch can hold the common motion
        i_e, i_v = m[I_E], m[I_V]
        w = (i_e * new_w_e + i_v * new_w_t) / (i_e + i_v)  # momentum-conserving lock-up
        hold, _ = hold_torque_nm(m, conv, w, new_t_e, t_l_turbine)
        if abs(hold) <= abs(cap) * m[STATIC_FRICTION_RATIO]:
            new_w_e = new_w_t = w
            s[S_LOCKED] = 1.0
            s[S_LOCK_EVENTS] += 1.0
    s[S_W_E] = new_w_e
    s[S_W_T] = new_w_t
    s[S_T_S] += h
