"""The TCU's calibrated drivetrain model (``tcu_emulator.drivetrain_model``): converter, slip-row term, feedforward.

Arrays: the converter's speed-ratio grid ``sr`` with capacity ``1/K^2`` (N m per rpm^2) and torque ratio ``tr``
(closed at speed ratio 1 by the model); ``inertia_by_gear`` (kg m^2 at the turbine) and ``ratio_by_gear``;
``cal = (engine inertia kg m^2, road load a0 N, a2 N/(m/s)^2, tyre radius m, damping N m s/rad, clutch gain
N m/bar)`` (the ``CAL_*`` indices). Speeds rad/s, torques N m, pressure bar.
"""
from __future__ import annotations

from numba import njit

RADPS_TO_RPM = 60.0 / (2.0 * 3.141592653589793)
CAL_ENGINE_INERTIA, CAL_A0, CAL_A2, CAL_TIRE_RADIUS, CAL_DAMPING, CAL_CLUTCH_GAIN = range(6)


@njit(cache=True, error_model="numpy")
def numpy_interp(xp, fp, x):
    """``numpy.interp(x, xp, fp)`` for one finite x, the same arithmetic and end rules as numpy's C code (written
    out so the compiled and the uncompiled kernel run the same lines; numba's own ``np.interp`` is a separate port)."""
    n = len(xp)
    if x < xp[0]:
        return fp[0]
    if x > xp[n - 1]:
        return fp[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:  # xp[lo] <= x < xp[hi] (or x == xp[n - 1])
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    if x >= xp[n - 1]:
        return fp[n - 1]
    if xp[lo] == x:
        return fp[lo]
    slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo])
    return slope * (x - xp[lo]) + fp[lo]


@njit(cache=True, error_model="numpy")
def damping_fade(pressure_bar, fade_bar):
    """Share (0..1) of the clutch damping acting at ``pressure_bar``: min(max(P, 0) / fade_bar, 1)."""
    if pressure_bar <= 0.0:
        return 0.0
    share = pressure_bar / fade_bar
    return share if share < 1.0 else 1.0


@njit(cache=True, error_model="numpy")
def converter_torques(sr, capacity, tr, w_e_radps, w_t_radps):
    """Impeller and turbine torque (N m) in drive; 0 when the engine does not drive the turbine."""
    n_e = w_e_radps * RADPS_TO_RPM
    if n_e <= 0.0 or w_t_radps >= w_e_radps:
        return 0.0, 0.0
    ratio = max(w_t_radps, 0.0) / w_e_radps
    t_p = numpy_interp(sr, capacity, ratio) * n_e * n_e
    return t_p, numpy_interp(sr, tr, ratio) * t_p


@njit(cache=True, error_model="numpy")
def by_gear(values, gear):
    """``values`` of ``gear`` (1-based, clamped to the table)."""
    return values[min(max(gear, 1), len(values)) - 1]


@njit(cache=True, error_model="numpy")
def road_load_at_turbine_nm(cal, ratio_by_gear, vehicle_speed_mps, gear):
    """Road load (N m) at the turbine: (a0 + a2 v |v|) r_w / ratio."""
    force = cal[CAL_A0] + cal[CAL_A2] * vehicle_speed_mps * abs(vehicle_speed_mps)
    return force * cal[CAL_TIRE_RADIUS] / by_gear(ratio_by_gear, gear)


@njit(cache=True, error_model="numpy")
def known_slip_dynamics(sr, capacity, tr, cal, inertia_by_gear, ratio_by_gear, w_e_radps, w_t_radps,
                        engine_torque_nm, vehicle_speed_mps, gear):
    """f = (T_e - T_p)/I_e - (T_t - T_l/(r_t r_f))/I_v in rad/s^2 (T_e is the ECU estimate)."""
    t_p, t_t = converter_torques(sr, capacity, tr, w_e_radps, w_t_radps)
    i_e = cal[CAL_ENGINE_INERTIA]
    i_v = by_gear(inertia_by_gear, gear)
    return (engine_torque_nm - t_p) / i_e - (t_t - road_load_at_turbine_nm(cal, ratio_by_gear, vehicle_speed_mps,
                                                                           gear)) / i_v


@njit(cache=True, error_model="numpy")
def feedforward_pressure_bar(sr, capacity, tr, cal, inertia_by_gear, ratio_by_gear, w_e_radps, w_t_radps,
                             engine_torque_nm, vehicle_speed_mps, gear):
    """Pressure (bar) that makes dy/dt = 0 at the current slip: k_c P = f / (1/I_e + 1/I_v) - c y."""
    i_e = cal[CAL_ENGINE_INERTIA]
    i_v = by_gear(inertia_by_gear, gear)
    f = known_slip_dynamics(sr, capacity, tr, cal, inertia_by_gear, ratio_by_gear, w_e_radps, w_t_radps,
                            engine_torque_nm, vehicle_speed_mps, gear)
    slip = w_e_radps - w_t_radps
    return (f / (1.0 / i_e + 1.0 / i_v) - cal[CAL_DAMPING] * slip) / cal[CAL_CLUTCH_GAIN]
