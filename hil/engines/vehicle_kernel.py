"""One vehicle's whole closed-loop run as one numba kernel: the batch engine's plant node and TCU node, compiled.

What ``hil.engines.batch.BatchEngine`` runs per 10 ms in Python objects (the TCU's cycle on the plant's newest
signals, then the plant's tick on the TCU's command, the signals quantised as the DBC codes them), here in one
compiled loop over the cycles, calling the same kernels for the numbers (``plant_sim.kernels.plant_step``,
``tcu_emulator.kernels``). The orchestration around them (signal quantisation, the receivers' plausibility checks,
the E2E state machines on ``OK``/``ERROR``/``NONEWDATA``, input ages and timeouts, the oil-temperature schedule
and its inverse static map, the command read-back check, the fail-safe, the estimators' start and gear
scheduling, the log row) is the Python nodes' logic, line for line; ``tests/test_fleet_engine.py`` checks every
log column and summary figure against ``BatchEngine`` for Monte Carlo draws, bit for bit. ``hil.engines.fleet``
packs the arrays from the nodes the assembly builds and says which runs this kernel takes.

Layouts are the ``F_*`` (log fields), ``Q_*`` (quantised signals), ``K_*`` (counters) indices below; the
plant's arrays are ``plant_steps``'s. Times s, speeds rpm on CAN and rad/s inside, pressure bar, duty %.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

import plant_sim.kernels as plant_kernels
import tcu_emulator.kernels as tcu_kernels
from plant_sim.kernels.mechanics import S_PRESSURE_BAR, S_T_E, S_W_E, S_W_T
from plant_sim.kernels.plant_step import plant_steps
from tcc_can.kernel_cache import drop_stale_kernels
from tcu_emulator.kernels.adaptive_step import S_STATUS, adaptive_reset, adaptive_step
from tcu_emulator.kernels.control import (
    inverse_map_duty_pct,
    monitor_step,
    pressure_loop_step,
    py_max,
    py_min,
    slip_controller_step,
)
from tcu_emulator.kernels.drivetrain import feedforward_pressure_bar, known_slip_dynamics
from tcu_emulator.kernels.kalman_step import kalman_reset, kalman_step
from tcu_emulator.kernels.observer_step import robust_observer_reset, robust_observer_step
from tcu_emulator.kernels.predictor import bank_reset, bank_step, model_input

# this kernel inlines the plant's and the TCU's kernels: an edit of any of their files makes its cache stale
drop_stale_kernels(Path(__file__).parent / "__pycache__", ["vehicle_kernel"],
                   [Path(__file__), *Path(plant_kernels.__file__).parent.glob("*.py"),
                    *Path(tcu_kernels.__file__).parent.glob("*.py")], "vehicle_kernel")

RADPS_PER_RPM = 2.0 * math.pi / 60.0  # tcu_emulator.node
RADPS_TO_RPM = 60.0 / (2.0 * math.pi)  # plant_sim (kernels.mechanics)
KPH_PER_MPS = 3.6

# log fields (the TCU's row, tcu_emulator.node.TcuNode.cycle; hil.engines.fleet maps them to signals.csv columns)
(F_T, F_SLIP, F_TARGET, F_DUTY, F_TRUE, F_EST, F_PRED, F_LUEN, F_DEMAND, F_ENGINE, F_TURBINE, F_TORQUE, F_SPEED,
 F_GEAR, F_MODE, F_VALID, F_KF, F_ADAPTIVE, F_REF, F_ADAPTIVE_STATUS, F_E2E_SPEEDS, F_E2E_TORQUE, F_DIAG_RATIO,
 F_DIAG_STATE, F_CURRENT, F_LOST, F_OIL, F_OIL_FROM_CAN) = range(28)
FIELDS = 28
# quantised signals (rows of the quantiser plan), by message
(Q_SLIP, Q_ENGINE, Q_TURBINE, Q_TORQUE, Q_THROTTLE, Q_GEAR, Q_SPEED, Q_CURRENT, Q_OIL, Q_TRUE, Q_SOLENOID,
 Q_DUTY_APPLIED, Q_MODE, Q_DUTY, Q_TARGET, Q_GEAR_REQUEST) = range(16)
SIGNALS = 16
MSG_SPEEDS, MSG_TORQUE, MSG_TRANS, MSG_TRUTH, MSG_COMMAND = range(5)
MESSAGE_OF_SIGNAL = (0, 0, 0, 1, 1, 1, 1, 1, 2, 3, 3, 3, 4, 4, 4, 4)
# quantiser plan columns: conversion kind (frame_layout: 0 identity, 1 linear integer, 2 linear), scale, offset,
# raw range, whether the DBC gives a range, the range; DbcRanges: has min, min, has max, max, value-table size
(P_KIND, P_SCALE, P_OFFSET, P_RAW_MIN, P_RAW_MAX, P_HAS_LIMITS, P_LO, P_HI, P_CHECK_LO, P_MIN, P_CHECK_HI, P_MAX,
 P_CHOICES) = range(13)
PLAN_SIZE = 13
IDENTITY = 0
# counters
(K_CYCLES_NODATA, K_TRANSITIONS, K_STATE, K_FAILSAFE, K_LOSS_CYCLES, K_LOSS_ENTRIES, K_TCU_ACCEPTED, K_TCU_REJECTED,
 K_PLANT_ACCEPTED, K_PLANT_REJECTED, K_TCU_TX, K_PLANT_TX, K_SATURATED, K_ERROR_SIGNAL) = (0, 8, 10, 12, 13, 14, 15,
                                                                                          16, 17, 18, 19, 20, 21, 26)
COUNTERS = 27  # K_CYCLES_NODATA + 4 * message + state; K_TRANSITIONS/K_STATE + message; K_SATURATED + message
# E2E (E2ESupervisionParams) and its codes (tcc_can.e2e: STATES, the check statuses the batch engine gives)
(E_WINDOW, E_OK_INIT, E_ERR_INIT, E_OK_VALID, E_ERR_VALID, E_OK_INVALID, E_ERR_INVALID) = range(7)
NODATA, INIT, VALID, INVALID = 0, 1, 2, 3
ST_NONE, ST_OK, ST_ERROR, ST_NONEWDATA = -1, 0, 1, 2
# TCU limits (InputPlausibilityLimits + the receiver's derived figures)
(L_ENGINE_MAX, L_TURBINE_MAX, L_SPEED_MAX, L_ENGINE_STEP, L_DRAG, L_MARGIN, L_OIL_MIN, L_OIL_MAX, L_SLIP_TOL,
 L_GEARS, L_CURVE_MAX) = range(11)
# TCU parameters
(T_CYCLE, T_INPUT_TIMEOUT, T_OIL_TIMEOUT, T_DUTY_MIN, T_DUTY_MAX, T_REFERENCE_OIL, T_INIT_ERROR, T_INIT_FROM_PRED,
 T_CASCADE, T_LINEAR, T_MONITOR, T_ADAPTIVE, T_HAS_REF, T_SCHEDULED, T_CMD_ENABLED, T_CMD_FULL_A, T_CMD_DECAY,
 T_CMD_TOLERANCE, T_CMD_LATENCY, T_CMD_CONFIRM, T_CONFIRM_CYCLES) = range(21)
TCU_PARAMS = 21
# plant parameters
(N_TIMEOUT, N_PERIOD, N_RATIO, N_TIRE, N_GAIN_ERROR, N_BIAS, N_OIL, N_STEP, N_TRANS_EVERY, N_TRUTH, N_GEAR) = range(11)
PLANT_PARAMS = 11


@njit(cache=True, error_model="numpy")
def _quantise(plan, q, value, counters):
    """The value a receiver decodes of signal ``q`` sent as ``value`` (SignalQuantiser.quantise's rules)."""
    if value != value:  # NaN: sent as 0
        value = 0.0
        counters[K_SATURATED + MESSAGE_OF_SIGNAL[q]] += 1
    elif plan[q, P_HAS_LIMITS] != 0.0 and not plan[q, P_LO] <= value <= plan[q, P_HI]:
        value = plan[q, P_LO] if value < plan[q, P_LO] else plan[q, P_HI]
        counters[K_SATURATED + MESSAGE_OF_SIGNAL[q]] += 1
    if plan[q, P_KIND] == IDENTITY:
        raw = round(value)
    else:  # linear, and the linear-integer case (divmod's exact quotient is the same division, rounded)
        raw = round((value - plan[q, P_OFFSET]) / plan[q, P_SCALE])
    if not plan[q, P_RAW_MIN] <= raw <= plan[q, P_RAW_MAX]:
        counters[K_ERROR_SIGNAL] = q + 1
        return 0.0
    if plan[q, P_KIND] == IDENTITY:
        return float(raw)
    return raw * plan[q, P_SCALE] + plan[q, P_OFFSET]


@njit(cache=True, error_model="numpy")
def _dbc_ok(plan, choices, first, last, values):
    """DbcRanges.problem is None for signals ``first..last`` (their decoded ``values``)."""
    for q in range(first, last + 1):
        v = values[q]
        if (plan[q, P_CHECK_LO] != 0.0 and v < plan[q, P_MIN]) or (plan[q, P_CHECK_HI] != 0.0 and v > plan[q, P_MAX]):
            return False
        n = int(plan[q, P_CHOICES])
        if n > 0:
            found = False
            for j in range(n):
                if v == choices[q, j]:
                    found = True
            if not found:
                return False
    return True


@njit(cache=True, error_model="numpy")
def _e2e_check(e2e, window, m, status, counters):
    """One E2E_SMCheck of message ``m`` (0 speeds, 1 torque) with ``status``; returns the new state."""
    before = counters[K_STATE + m]
    state = before
    size = e2e[E_WINDOW]
    if before == NODATA:
        if status != ST_ERROR and status != ST_NONEWDATA:
            for j in range(size):
                window[m, j] = ST_NONE
            window[m, size] = 0  # next slot
            state = INIT
    else:
        nxt = window[m, size]
        window[m, nxt] = status
        window[m, size] = (nxt + 1) % size
        ok = 0
        err = 0
        for j in range(size):
            if window[m, j] == ST_OK:
                ok += 1
            elif window[m, j] == ST_ERROR:
                err += 1
        if before == INIT:
            if err <= e2e[E_ERR_INIT] and ok >= e2e[E_OK_INIT]:
                state = VALID
            elif err > e2e[E_ERR_INIT]:
                state = INVALID
        elif before == VALID:
            if not (err <= e2e[E_ERR_VALID] and ok >= e2e[E_OK_VALID]):
                state = INVALID
        elif err <= e2e[E_ERR_INVALID] and ok >= e2e[E_OK_INVALID]:
            state = VALID
    if state != before:
        counters[K_TRANSITIONS + m] += 1
    counters[K_STATE + m] = state
    counters[K_CYCLES_NODATA + 4 * m + state] += 1
    return state


@njit(cache=True, error_model="numpy")
def _full_load_nm(curve_n, curve_t, engine_rpm):
    """InputPlausibility.full_load_torque_nm."""
    n = len(curve_n)
    if engine_rpm <= curve_n[0]:
        return curve_t[0]
    if engine_rpm >= curve_n[n - 1]:
        return curve_t[n - 1]
    i = 0
    while curve_n[i] <= engine_rpm:  # bisect_right
        i += 1
    f = (engine_rpm - curve_n[i - 1]) / (curve_n[i] - curve_n[i - 1])
    return curve_t[i - 1] + f * (curve_t[i] - curve_t[i - 1])


@njit(cache=True, error_model="numpy")
def _weights(temps, oil_temp_degC):
    """OilTemperatureSchedule.weights: (i, w)."""
    n = len(temps)
    if n == 1 or oil_temp_degC <= temps[0]:
        return 0, 0.0
    if oil_temp_degC >= temps[n - 1]:
        return n - 2, 1.0
    i = 0
    while oil_temp_degC > temps[i + 1]:
        i += 1
    return i, (oil_temp_degC - temps[i]) / (temps[i + 1] - temps[i])


@njit(cache=True, error_model="numpy")
def _static_bar(poly, limits, static_gain, i, w, duty_pct):
    """The TCU's model's static pressure (bar) at a duty (%): point i's (fsum gains), blended with i + 1 by w."""
    p = static_gain[i] * model_input(poly, limits, i, duty_pct)
    if w == 0.0:
        return p
    return (1.0 - w) * p + w * (static_gain[i + 1] * model_input(poly, limits, i + 1, duty_pct))


@njit(cache=True, error_model="numpy")
def _inverse_map(poly, limits, static_gain, i, w, duty_grid, map_p, map_d):
    """InverseStaticMap's monotone curve (running maximum, 1e-9 steps) into map_p/map_d; returns its length."""
    n = 0
    best = -math.inf
    for j in range(len(duty_grid)):
        d = duty_grid[j]
        p = _static_bar(poly, limits, static_gain, i, w, d)
        if p > best + 1e-9:
            best = p
            map_p[n] = p
            map_d[n] = d
            n += 1
    return n


@njit(cache=True, error_model="numpy")
def _first_gear(has):
    """GearScheduledObserver's first design: the lowest gear with one (1-based)."""
    for j in range(len(has)):
        if has[j] != 0.0:
            return j + 1
    return 1


@njit(cache=True, error_model="numpy")
def _select(has, current, gear):
    """GearScheduledObserver.select: the design of ``gear`` where it has one, else the current one."""
    if gear == current or gear < 1 or gear > len(has) or has[gear - 1] == 0.0:
        return current
    return gear


@njit(cache=True, error_model="numpy")
def _publish(s, x, pp, noise, publishes, throttle_pct, gear, duty_applied, plan, counters, values, trans_every,
             truth):
    """PlantNode.publish: PT_Speeds, PT_EngineTorque, PT_TransStatus every ``trans_every``-th, BENCH_PressureTrue,
    quantised into ``values``; returns the publishes so far."""
    w_e = s[S_W_E]
    w_t = s[S_W_T]
    v_mps = w_t / pp[N_RATIO] * pp[N_TIRE]
    estimate = (1.0 + pp[N_GAIN_ERROR]) * s[S_T_E] + pp[N_BIAS] + noise[publishes]
    values[Q_SLIP] = _quantise(plan, Q_SLIP, (w_e - w_t) * RADPS_TO_RPM, counters)
    values[Q_ENGINE] = _quantise(plan, Q_ENGINE, py_max(w_e, 0.0) * RADPS_TO_RPM, counters)
    values[Q_TURBINE] = _quantise(plan, Q_TURBINE, py_max(w_t, 0.0) * RADPS_TO_RPM, counters)
    values[Q_TORQUE] = _quantise(plan, Q_TORQUE, estimate, counters)
    values[Q_THROTTLE] = _quantise(plan, Q_THROTTLE, throttle_pct, counters)
    values[Q_GEAR] = _quantise(plan, Q_GEAR, float(gear), counters)
    values[Q_SPEED] = _quantise(plan, Q_SPEED, py_max(v_mps, 0.0) * 3.6, counters)
    values[Q_CURRENT] = _quantise(plan, Q_CURRENT, x[0], counters)
    counters[K_PLANT_TX] += 2
    if publishes % trans_every == 0:
        values[Q_OIL] = _quantise(plan, Q_OIL, pp[N_OIL], counters)
        counters[K_PLANT_TX] += 1
    if truth:
        values[Q_TRUE] = _quantise(plan, Q_TRUE, s[S_PRESSURE_BAR], counters)
        values[Q_SOLENOID] = _quantise(plan, Q_SOLENOID, x[3], counters)
        values[Q_DUTY_APPLIED] = _quantise(plan, Q_DUTY_APPLIED, duty_applied, counters)
        counters[K_PLANT_TX] += 1
    return publishes + 1


@njit(cache=True, error_model="numpy")
def run_vehicle(  # noqa: PLR0913, PLR0912, PLR0915 -- one compiled loop takes every array of both nodes
        s, m, conv, wot, x, c, tabs, h_act, n_sub_act, plant_params, noise, throttle, grade, brake,
        plan, choices, e2e, limits, curve_n, curve_t, tcu, ctl, dt_cal, dt_sr, dt_cap, dt_tr, dt_inertia, dt_ratio,
        pa, pb, porder, ppoly, plimits, pstate, pplay, py, pv, pgain, static_gain, temps,
        ra, rb, rorder, rpoly, rlimits, rstate, rplay, ry, rv, rgain,
        duty_grid, map_p, map_d,
        ob_const, ob_nsub, ob_switch, ob_act, ob_d, ob_has, lu_const, lu_nsub, lu_act, lu_d, lu_has,
        kf_phi, kf_gamma, kf_gain, kf_d, kf_has, ad_phi, ad_gv, ad_gf, ad_gain, ad_params, ad_steady, ad_has,
        ob_state, lu_state, kf_state, ad_state, bounds, mon_state, target, n_cycles, log, counters):
    """Run ``n_cycles`` of the closed loop; the TCU's log rows into ``log`` (``F_*``), counts into ``counters``
    (``K_*``). Arrays are updated in place; returns the cycles run."""
    values = np.zeros(SIGNALS)  # the newest decoded value of every signal (what each receiver decodes)
    win = np.full((2, e2e[E_WINDOW] + 1), ST_NONE, dtype=np.int64)  # E2E windows, their next slot last
    # the plant node
    duty_applied = 0.0
    last_command_s = -math.inf
    publishes = 0
    # the TCU node's inputs (CanInputs) and state
    slip_rpm = 0.0
    engine_rpm = 0.0
    turbine_rpm = 0.0
    torque_nm = 0.0
    gear_can = 0
    speed_kph = 0.0
    current_a = 0.0
    oil_can = math.nan
    speeds_age = 10**6
    torque_age = 10**6
    oil_age = 10**6
    bench_true = math.nan
    estimating = False
    was_valid = False
    est_robust = 0.0
    est_luen = 0.0
    est_kf = math.nan
    est_adaptive = math.nan
    pred_bar = 0.0
    ref_bar = math.nan
    ob_gear = _first_gear(ob_has)
    lu_gear = _first_gear(lu_has)
    kf_gear = _first_gear(kf_has)
    ad_gear = _first_gear(ad_has)
    integral = np.zeros(1)  # the slip PI's and the cascade's integrators (bar)
    loop_integral = np.zeros(1)
    # the schedule (ScheduledPredictor / the node's inverse map)
    reference_oil = tcu[T_REFERENCE_OIL]
    sched_temp = math.nan
    sched_i, sched_w = 0, 0.0
    if tcu[T_SCHEDULED] != 0.0:
        sched_temp = reference_oil
        sched_i, sched_w = _weights(temps, reference_oil)
    map_n = _inverse_map(ppoly, plimits, static_gain, sched_i, sched_w, duty_grid, map_p, map_d)
    # the command read-back check (CommandPlausibility): a window of expected currents, the newest last
    latency = int(tcu[T_CMD_LATENCY])
    expected = np.zeros(latency)
    n_expected = 1
    below = 0
    lost = False
    cycle_s = tcu[T_CYCLE]
    period_s = plant_params[N_PERIOD]
    steps = int(plant_params[N_STEP])
    gear_plant = int(plant_params[N_GEAR])
    trans_every = int(plant_params[N_TRANS_EVERY])
    publish_truth = plant_params[N_TRUTH] != 0.0
    # the plant's first publish at t = 0
    publishes = _publish(s, x, plant_params, noise, publishes, throttle[0], gear_plant, duty_applied, plan, counters,
                         values, trans_every, publish_truth)
    pending_trans = (publishes - 1) % trans_every == 0
    t = 0.0
    for k in range(n_cycles):
        # ---- TCU cycle at t
        speeds_age += 1
        torque_age += 1
        oil_age += 1
        status_speeds = ST_NONEWDATA
        status_torque = ST_NONEWDATA
        # PT_Speeds
        ok = _dbc_ok(plan, choices, Q_SLIP, Q_TURBINE, values)
        e, tb, sl = values[Q_ENGINE], values[Q_TURBINE], values[Q_SLIP]
        if ok:
            if e > limits[L_ENGINE_MAX] or tb > limits[L_TURBINE_MAX]:
                ok = False
            elif abs(sl - (e - tb)) > limits[L_SLIP_TOL]:
                ok = False
            elif abs(e - engine_rpm) > limits[L_ENGINE_STEP] * max(speeds_age, 1):
                ok = False
        if ok:
            slip_rpm, engine_rpm, turbine_rpm = sl, e, tb
            speeds_age = 0
            status_speeds = ST_OK
            counters[K_TCU_ACCEPTED] += 1
        else:
            status_speeds = ST_ERROR
            counters[K_TCU_REJECTED] += 1
        # PT_EngineTorque
        ok = _dbc_ok(plan, choices, Q_TORQUE, Q_CURRENT, values)
        if ok:
            g = values[Q_GEAR]
            tq = values[Q_TORQUE]
            if not 1 <= g <= limits[L_GEARS]:
                ok = False
            elif values[Q_THROTTLE] > 100.0:
                ok = False
            elif values[Q_SPEED] > limits[L_SPEED_MAX]:
                ok = False
            else:
                curve = _full_load_nm(curve_n, curve_t, engine_rpm) if speeds_age == 0 else limits[L_CURVE_MAX]
                high = curve + limits[L_MARGIN]
                low = -(limits[L_DRAG] + limits[L_MARGIN])
                if not low <= tq <= high:
                    ok = False
        if ok:
            torque_nm = values[Q_TORQUE]
            gear_can = int(values[Q_GEAR])
            speed_kph = values[Q_SPEED]
            current_a = values[Q_CURRENT]
            torque_age = 0
            status_torque = ST_OK
            counters[K_TCU_ACCEPTED] += 1
        else:
            status_torque = ST_ERROR
            counters[K_TCU_REJECTED] += 1
        # PT_TransStatus (every trans_every publishes)
        if pending_trans:
            ok = _dbc_ok(plan, choices, Q_OIL, Q_OIL, values)
            if ok and not limits[L_OIL_MIN] <= values[Q_OIL] <= limits[L_OIL_MAX]:
                ok = False
            if ok:
                oil_can = values[Q_OIL]
                oil_age = 0
                counters[K_TCU_ACCEPTED] += 1
            else:
                counters[K_TCU_REJECTED] += 1
        # BENCH_PressureTrue: the log only
        if publish_truth:
            bench_true = values[Q_TRUE]
            counters[K_TCU_ACCEPTED] += 1
        # the oil temperature of this cycle; a new schedule rebuilds the inverse map
        oil_from_can = oil_age <= tcu[T_OIL_TIMEOUT]
        oil = oil_can if oil_from_can else reference_oil
        if tcu[T_SCHEDULED] != 0.0 and oil != sched_temp:
            sched_temp = oil
            i_new, w_new = _weights(temps, oil)
            if i_new != sched_i or w_new != sched_w:
                sched_i, sched_w = i_new, w_new
                map_n = _inverse_map(ppoly, plimits, static_gain, sched_i, sched_w, duty_grid, map_p, map_d)
        state_speeds = _e2e_check(e2e, win, 0, status_speeds, counters)
        state_torque = _e2e_check(e2e, win, 1, status_torque, counters)
        valid = (state_speeds == VALID and state_torque == VALID and speeds_age <= tcu[T_INPUT_TIMEOUT]
                 and torque_age <= tcu[T_INPUT_TIMEOUT] and gear_can >= 1)
        if was_valid and not valid:
            counters[K_FAILSAFE] += 1
        was_valid = valid
        # the command read-back (CommandPlausibility.check)
        if tcu[T_CMD_ENABLED] != 0.0:
            lowest = expected[0]
            for j in range(1, n_expected):
                if expected[j] < lowest:
                    lowest = expected[j]
            if current_a < lowest - tcu[T_CMD_TOLERANCE]:
                below += 1
            else:
                below = 0
            was_lost = lost
            lost = below >= tcu[T_CMD_CONFIRM]
            if lost:
                counters[K_LOSS_CYCLES] += 1
                if not was_lost:
                    counters[K_LOSS_ENTRIES] += 1
        target_rpm = target[k]
        w_e = engine_rpm * RADPS_PER_RPM
        w_t = turbine_rpm * RADPS_PER_RPM
        slip_radps = slip_rpm * RADPS_PER_RPM
        speed_mps = speed_kph / KPH_PER_MPS
        demand = math.nan
        if not valid:  # fail-safe: the clutch open, the controllers reset
            mode = 0
            duty = 0.0
            integral[0] = 0.0
            loop_integral[0] = 0.0
        else:
            mode = 1  # slip control
            ff = feedforward_pressure_bar(dt_sr, dt_cap, dt_tr, dt_cal, dt_inertia, dt_ratio, w_t + target_rpm
                                          * RADPS_PER_RPM, w_t, torque_nm, speed_mps, gear_can)
            demand = slip_controller_step(ctl, integral, target_rpm, slip_rpm, ff, cycle_s, lost)
            setpoint = demand
            if tcu[T_CASCADE] != 0.0 and estimating:
                setpoint = pressure_loop_step(ctl, loop_integral, demand, est_robust, cycle_s)
            duty = inverse_map_duty_pct(map_p[:map_n], map_d[:map_n], setpoint)
        duty = py_min(py_max(duty, tcu[T_DUTY_MIN]), tcu[T_DUTY_MAX])
        # CommandPlausibility.commanded (whether the check is enabled or not): a deque of maxlen latency
        steady_a = tcu[T_CMD_FULL_A] * duty / 100.0
        last_a = expected[n_expected - 1]
        new_a = steady_a + (last_a - steady_a) * tcu[T_CMD_DECAY]
        if n_expected < latency:
            expected[n_expected] = new_a
            n_expected += 1
        else:
            for j in range(latency - 1):
                expected[j] = expected[j + 1]
            expected[latency - 1] = new_a
        # the estimators: gear scheduling, the start, the period
        if valid:
            ob_gear = _select(ob_has, ob_gear, gear_can)
            lu_gear = _select(lu_has, lu_gear, gear_can)
            kf_gear = _select(kf_has, kf_gear, gear_can)
            if tcu[T_ADAPTIVE] != 0.0:
                ad_gear = _select(ad_has, ad_gear, gear_can)
        if valid and not estimating:
            bank_reset(pa, pb, porder, ppoly, plimits, pstate, pplay, pv, pgain, sched_i, sched_w, 0.0, True, duty)
            if tcu[T_HAS_REF] != 0.0:
                bank_reset(ra, rb, rorder, rpoly, rlimits, rstate, rplay, rv, rgain, 0, 0.0, 0.0, True, duty)
            start = tcu[T_INIT_ERROR]
            if tcu[T_INIT_FROM_PRED] != 0.0:
                start += _static_bar(ppoly, plimits, static_gain, sched_i, sched_w, duty)
            robust_observer_reset(ob_act[ob_gear - 1], ob_state, slip_radps, start, 0.0, False, 0.0, False)
            robust_observer_reset(lu_act[lu_gear - 1], lu_state, slip_radps, start, 0.0, False, 0.0, False)
            kalman_reset(kf_phi[kf_gear - 1], kf_gamma[kf_gear - 1], kf_d[kf_gear - 1], kf_state, slip_radps, start)
            if tcu[T_ADAPTIVE] != 0.0:
                adaptive_reset(ad_steady[ad_gear - 1], ad_state, slip_radps, start)
            estimating = True
        if estimating:
            pred_bar, v_model = bank_step(pa, pb, porder, ppoly, plimits, pstate, pplay, py, pv, pgain, sched_i,
                                          sched_w, duty)
            if tcu[T_HAS_REF] != 0.0:
                ref_bar, _ = bank_step(ra, rb, rorder, rpoly, rlimits, rstate, rplay, ry, rv, rgain, 0, 0.0, duty)
            if valid:
                f = known_slip_dynamics(dt_sr, dt_cap, dt_tr, dt_cal, dt_inertia, dt_ratio, w_e, w_t, torque_nm,
                                        speed_mps, max(gear_can, 1))
                gi = ob_gear - 1
                est_robust = robust_observer_step(ob_const[gi], ob_state, ob_nsub[gi], tcu[T_LINEAR] != 0.0,
                                                  ob_switch[gi] != 0.0, ob_d[gi], slip_radps, v_model, f)
                gi = lu_gear - 1
                est_luen = robust_observer_step(lu_const[gi], lu_state, lu_nsub[gi], tcu[T_LINEAR] != 0.0, False,
                                                lu_d[gi], slip_radps, v_model, f)
                gi = kf_gear - 1
                est_kf = kalman_step(kf_phi[gi], kf_gamma[gi], kf_gain[gi], kf_state, kf_d[gi], slip_radps, v_model, f)
                if tcu[T_ADAPTIVE] != 0.0:
                    gi = ad_gear - 1
                    est_adaptive = adaptive_step(ad_phi[gi], ad_gv[gi], ad_gf[gi], ad_gain[gi], ad_params[gi],
                                                 ad_state, slip_radps, v_model, f)
                if tcu[T_MONITOR] != 0.0:
                    monitor_step(bounds, mon_state, int(tcu[T_CONFIRM_CYCLES]), t, gear_can, kf_state[3], slip_radps,
                                 est_kf)
        # TCU_TccCommand, quantised as the plant decodes it
        values[Q_MODE] = _quantise(plan, Q_MODE, float(mode), counters)
        values[Q_DUTY] = _quantise(plan, Q_DUTY, duty, counters)
        values[Q_TARGET] = _quantise(plan, Q_TARGET, target_rpm, counters)
        values[Q_GEAR_REQUEST] = _quantise(plan, Q_GEAR_REQUEST, 0.0, counters)
        counters[K_TCU_TX] += 2  # TCU_TccCommand and TCU_Observer (no receiver: not quantised)
        row = log[k]
        row[F_T] = t
        row[F_SLIP] = slip_rpm
        row[F_TARGET] = target_rpm
        row[F_DUTY] = duty
        row[F_TRUE] = bench_true
        row[F_EST] = est_robust
        row[F_PRED] = pred_bar
        row[F_LUEN] = est_luen
        row[F_DEMAND] = demand
        row[F_ENGINE] = engine_rpm
        row[F_TURBINE] = turbine_rpm
        row[F_TORQUE] = torque_nm
        row[F_SPEED] = speed_kph
        row[F_GEAR] = gear_can
        row[F_MODE] = mode
        row[F_VALID] = 1.0 if valid else 0.0
        row[F_KF] = est_kf
        row[F_ADAPTIVE] = est_adaptive
        row[F_REF] = ref_bar
        row[F_ADAPTIVE_STATUS] = ad_state[S_STATUS]
        row[F_E2E_SPEEDS] = state_speeds
        row[F_E2E_TORQUE] = state_torque
        row[F_DIAG_RATIO] = mon_state[1]
        row[F_DIAG_STATE] = mon_state[0]
        row[F_CURRENT] = current_a
        row[F_LOST] = 1.0 if lost else 0.0
        row[F_OIL] = oil
        row[F_OIL_FROM_CAN] = 1.0 if oil_from_can else 0.0
        # ---- plant tick at t: the command, the timeout, the environment, 10 ms, the publish at t + period
        if _dbc_ok(plan, choices, Q_MODE, Q_GEAR_REQUEST, values):
            duty_applied = 0.0 if int(values[Q_MODE]) == 0 else values[Q_DUTY]
            last_command_s = t
            counters[K_PLANT_ACCEPTED] += 1
        else:
            counters[K_PLANT_REJECTED] += 1
        if t - last_command_s > plant_params[N_TIMEOUT]:
            duty_applied = 0.0
        plant_steps(s, m, conv, wot, x, c, tabs, h_act, n_sub_act, duty_applied, throttle[k], grade[k], brake[k],
                    steps)
        publishes = _publish(s, x, plant_params, noise, publishes, throttle[k], gear_plant, duty_applied, plan,
                             counters, values, trans_every, publish_truth)
        pending_trans = (publishes - 1) % trans_every == 0
        if counters[K_ERROR_SIGNAL] != 0:
            return k
        t += period_s
    return n_cycles
