"""The plant step as one kernel: the actuator (P_c held over the step), then the mechanics, ``n_steps`` times.

Arrays as in ``actuator_integrators`` (actuator state ``x``, ``c``, ``tabs``) and ``mechanics`` (state ``s``,
constants ``m``, ``conv``, ``wot``); both states are updated in place. Inputs held over the call: duty [%],
throttle [%], grade [%], brake torque at the wheels [N m] (0: no brakes).
"""
from __future__ import annotations

from numba import njit

from .actuator_integrators import actuator_step
from .mechanics import S_PRESSURE_BAR, S_T_S, mechanics_step


@njit(cache=True, error_model="numpy")
def plant_steps(s, m, conv, wot, x, c, tabs, h_act, n_sub, duty_pct, throttle_pct, grade_pct, brake_nm, n_steps):
    """Advance the plant ``n_steps`` fixed steps of ``m[STEP_S]`` (the actuator in ``n_sub`` sub-steps of ``h_act``)."""
    for _ in range(n_steps):
        p_c = actuator_step(x, c, tabs, h_act, n_sub, s[S_T_S], duty_pct)
        s[S_PRESSURE_BAR] = p_c
        mechanics_step(s, m, conv, wot, p_c, throttle_pct, grade_pct, brake_nm)


@njit(cache=True, error_model="numpy")
def plant_steps_tracked(s, m, conv, wot, x, c, tabs, h_act, n_sub, duty_pct, throttle_pct, grade_pct, brake_nm,
                        n_steps, lagged, lag_gain):
    """``plant_steps``, and after every step a first-order lag ``lagged[0] += lag_gain (P_c - lagged[0])`` on the
    step's P_c (bar): the rig transducer's lag (``pressure_sensor.PressureSensor.track``) without a call per step."""
    for _ in range(n_steps):
        p_c = actuator_step(x, c, tabs, h_act, n_sub, s[S_T_S], duty_pct)
        s[S_PRESSURE_BAR] = p_c
        mechanics_step(s, m, conv, wot, p_c, throttle_pct, grade_pct, brake_nm)
        lagged[0] += lag_gain * (s[S_PRESSURE_BAR] - lagged[0])
