"""The TCU's control arithmetic: slip PI, the cascade's pressure loop, the inverse static map, the actuator monitor.

``min``/``max`` are written as Python's builtins pick (``max(a, b)`` is ``b`` only if ``b > a``), so the compiled and
the uncompiled kernel agree with the pure-Python TCU to the bit, NaN included. Units: slip rpm, pressure bar, duty %.
"""
from __future__ import annotations

from numba import njit

# slip controller parameters (SlipControllerParams)
C_KP, C_KI, C_P_MIN, C_P_MAX, C_FEEDFORWARD, C_INNER_KP, C_INNER_KI, C_INNER_LIMIT = range(8)
CONTROLLER_SIZE = 8
# actuator monitor state
M_STATE, M_RATIO, M_MAX_RATIO, M_EXCEEDED, M_CONFIRMED_AT, M_FIRST_PENDING = range(6)
MONITOR_SIZE = 6
PASSED, PENDING, CONFIRMED = 0, 1, 2


@njit(cache=True, error_model="numpy")
def py_max(a, b):
    """Python's ``max(a, b)``."""
    return b if b > a else a


@njit(cache=True, error_model="numpy")
def py_min(a, b):
    """Python's ``min(a, b)``."""
    return b if b < a else a


@njit(cache=True, error_model="numpy")
def slip_controller_step(params, integral, target_slip_rpm, slip_rpm, feedforward_bar, dt_s, hold_integrator):
    """Feedforward + PI on the slip error, anti-windup by clamping; ``integral`` (1 element, bar) in place.
    Returns the pressure demand (bar) within ``[C_P_MIN, C_P_MAX]``."""
    error = slip_rpm - target_slip_rpm  # more slip than wanted -> more pressure
    ff = feedforward_bar if params[C_FEEDFORWARD] != 0.0 else 0.0
    candidate = integral[0] + params[C_KI] * error * dt_s
    demand = ff + params[C_KP] * error + candidate
    if not hold_integrator and params[C_P_MIN] < demand < params[C_P_MAX]:
        integral[0] = candidate  # integrate only while not saturated (anti-windup)
    demand = ff + params[C_KP] * error + integral[0]
    return py_min(py_max(demand, params[C_P_MIN]), params[C_P_MAX])


@njit(cache=True, error_model="numpy")
def pressure_loop_step(params, integral, demand_bar, estimate_bar, dt_s):
    """The cascade's inner PI on the estimated pressure; ``integral`` (1 element, bar) in place. The set point (bar)."""
    error = demand_bar - estimate_bar
    limit = params[C_INNER_LIMIT]
    integral[0] = py_min(py_max(integral[0] + params[C_INNER_KI] * error * dt_s, -limit), limit)
    correction = py_min(py_max(params[C_INNER_KP] * error + integral[0], -limit), limit)
    return demand_bar + correction


@njit(cache=True, error_model="numpy")
def inverse_map_duty_pct(pressures_bar, duties_pct, pressure_bar):
    """Duty (%) for a pressure (bar) on a monotone static curve: the ends held, linear in between (bisection)."""
    n = len(pressures_bar)
    if pressure_bar <= pressures_bar[0]:
        return duties_pct[0]
    if pressure_bar >= pressures_bar[n - 1]:
        return duties_pct[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if pressures_bar[mid] <= pressure_bar:
            lo = mid
        else:
            hi = mid
    f = (pressure_bar - pressures_bar[lo]) / (pressures_bar[hi] - pressures_bar[lo])
    return duties_pct[lo] + f * (duties_pct[hi] - duties_pct[lo])


@njit(cache=True, error_model="numpy")
def monitor_step(bounds, state, confirm_cycles, t_s, gear, w_radps2, slip_radps, pressure_bar):
    """One valid cycle of the actuator monitor (``tcu_emulator.diagnosis``): ``bounds[gear - 1] = (has a bound,
    constant rad/s^2, per slip 1/s, per pressure rad/s^2/bar)``; ``state`` (the ``M_*`` layout) in place.
    Returns the state code (PASSED, PENDING, CONFIRMED)."""
    if gear < 1 or gear > bounds.shape[0] or bounds[gear - 1, 0] == 0.0:
        return int(state[M_STATE])
    bound = bounds[gear - 1, 1] + bounds[gear - 1, 2] * abs(slip_radps) + bounds[gear - 1, 3] * abs(pressure_bar)
    ratio = abs(w_radps2) / bound
    state[M_RATIO] = ratio
    state[M_MAX_RATIO] = py_max(state[M_MAX_RATIO], ratio)
    if state[M_STATE] == CONFIRMED:
        return CONFIRMED
    if ratio > 1.0:
        state[M_EXCEEDED] += 1.0
        if state[M_FIRST_PENDING] != state[M_FIRST_PENDING]:  # NaN: none yet
            state[M_FIRST_PENDING] = t_s
        state[M_STATE] = PENDING
        if state[M_EXCEEDED] >= confirm_cycles:
            state[M_STATE] = CONFIRMED
            state[M_CONFIRMED_AT] = t_s
    else:
        state[M_EXCEEDED] = 0.0
        state[M_STATE] = PASSED
    return int(state[M_STATE])
