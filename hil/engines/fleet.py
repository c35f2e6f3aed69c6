"""The batch engine's compiled path: a vehicle's whole run as one kernel call (``hil.engines.vehicle_kernel``).

``FleetEngine.run(cfg, scenario)`` returns what ``BatchEngine.run`` returns (``BatchResult``: summary.json's keys and
the TCU's log), bit for bit (``tests/test_fleet_engine.py``), for the runs it takes (:func:`fleet_problem`: a
scenario without a drive cycle, TCU shifts, faults, floods or controls; the averaged solenoid; the TCU's standard
estimators ``est``, ``luen``, ``kf`` and optionally ``adaptive``, scheduled by gear; no duty schedule); for any
other it runs ``BatchEngine`` (the Python nodes) and says so in ``engine_used``. The nodes are built by the same
assembly as in every engine, and their arrays (constants, states, quantiser plans, plausibility limits) handed to
the kernel: the TCU's once per configuration and scenario, the plant's per vehicle. Those are the objects' own
kernel arrays (their ``kernel_arrays``/``kernel_state``, the arrays their own kernels take; no copy of their set-up
logic here): a change to one of those layouts breaks ``tests/test_fleet_engine.py`` loudly, not the figures. What is modelled is the
batch engine's (``hil.engines.batch``'s module doc): signals quantised by the DBC, no frames.
"""
from __future__ import annotations

import dataclasses
import math
from collections import Counter

import numpy as np

from hil.core import recorder, tcu_assembly
from hil.core.config import BenchConfig
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import Scenario
from hil.core.signal_log import SignalStore
from hil.core.summary import PlantFacts, RunFacts, build_summary
from hil.engines import vehicle_kernel as vk
from hil.engines.batch import BATCH_MODE, BatchEngine, BatchResult, batch_problem
from hil.engines.signal_codec import SignalChannel, SignalCodec
from tcc_can import messages
from tcc_can.codec import REJECT_PLAUSIBILITY, ReceiveStats
from tcc_can.e2e import STATES
from tcu_emulator.adaptive_estimator import AdaptiveEstimator
from tcu_emulator.diagnosis import STATES as DIAG_STATES
from tcu_emulator.disturbance_kalman import DisturbanceKalman
from tcu_emulator.duration_histogram import DurationHistogramUs
from tcu_emulator.observer import RobustObserver
from tcu_emulator.signal_columns import ADAPTIVE, KALMAN, LUENBERGER, ROBUST

COMPILED, PYTHON = "compiled", "python"  # BatchResult.engine_used
# signal -> its quantiser row (vehicle_kernel.Q_*), per message
SIGNAL_ROWS = {
    messages.SPEEDS: {"SlipSpeed": vk.Q_SLIP, "EngineSpeed": vk.Q_ENGINE, "TurbineSpeed": vk.Q_TURBINE},
    messages.ENGINE_TORQUE: {"EngineTorqueEst": vk.Q_TORQUE, "ThrottlePos": vk.Q_THROTTLE, "Gear": vk.Q_GEAR,
                             "VehicleSpeed": vk.Q_SPEED, "SolenoidCurrent": vk.Q_CURRENT},
    messages.TRANS_STATUS: {"TransOilTemp": vk.Q_OIL},
    messages.PRESSURE_TRUE: {"PressureTrue": vk.Q_TRUE, "SolenoidPressure": vk.Q_SOLENOID,
                             "TccDutyApplied": vk.Q_DUTY_APPLIED},
    messages.TCC_COMMAND: {"TccMode": vk.Q_MODE, "TccDuty": vk.Q_DUTY, "TargetSlip": vk.Q_TARGET,
                           "GearRequest": vk.Q_GEAR_REQUEST},
}
MESSAGE_ORDER = (messages.SPEEDS, messages.ENGINE_TORQUE, messages.TRANS_STATUS, messages.PRESSURE_TRUE,
                 messages.TCC_COMMAND)  # vehicle_kernel.MSG_*
ESTIMATOR_NAMES = ((ROBUST, LUENBERGER, KALMAN), (ROBUST, LUENBERGER, KALMAN, ADAPTIVE))
# signals.csv column -> log field (the estimators' columns by name; the rest as tcu_emulator.signal_columns)
FIELD_OF_COLUMN = {
    "t_s": vk.F_T, "slip_rpm": vk.F_SLIP, "target_slip_rpm": vk.F_TARGET, "duty_pct": vk.F_DUTY,
    "pressure_true_bar": vk.F_TRUE, "pressure_est_bar": vk.F_EST, "pressure_pred_bar": vk.F_PRED,
    "pressure_luen_bar": vk.F_LUEN, "pressure_demand_bar": vk.F_DEMAND, "engine_speed_rpm": vk.F_ENGINE,
    "turbine_speed_rpm": vk.F_TURBINE, "engine_torque_est_nm": vk.F_TORQUE, "vehicle_speed_kph": vk.F_SPEED,
    "gear": vk.F_GEAR, "mode": vk.F_MODE, "inputs_valid": vk.F_VALID, "pressure_kf_bar": vk.F_KF,
    "pressure_adaptive_bar": vk.F_ADAPTIVE, "pressure_ref_bar": vk.F_REF, "adaptive_status": vk.F_ADAPTIVE_STATUS,
    "e2e_speeds_state": vk.F_E2E_SPEEDS, "e2e_torque_state": vk.F_E2E_TORQUE, "diag_ratio": vk.F_DIAG_RATIO,
    "diag_state": vk.F_DIAG_STATE, "solenoid_current_A": vk.F_CURRENT, "command_loss": vk.F_LOST,
    "oil_temp_degC": vk.F_OIL, "oil_temp_from_can": vk.F_OIL_FROM_CAN,
}
ZERO_COLUMNS = ("late", "control_overrides")  # nothing is late on a simulated clock; no BENCH_Control


def fleet_problem(scenario: Scenario) -> str | None:
    """Why the compiled path does not take ``scenario`` (then the Python nodes run it), else None."""
    problem = batch_problem(scenario)
    if problem:
        return problem
    if scenario.drive_cycle or scenario.tcu_shifts:
        return f"scenario {scenario.name}: a driver or the TCU's shifts (the compiled path keeps the scenario's gear)"
    return None


def _plan(spec_plan, checks) -> dict[str, list]:
    rows = {}
    for name, kind, scale, offset, raw_min, raw_max, lo, hi in spec_plan:
        rows[name] = [kind, scale, offset, raw_min, raw_max, lo is not None, lo or 0.0, hi or 0.0,
                      False, 0.0, False, 0.0, 0, ()]
    for name, lo, hi, choices in checks:
        row = rows[name]
        row[8:14] = [lo is not None, lo or 0.0, hi is not None, hi or 0.0, len(choices or ()),
                     tuple(sorted(choices or ()))]
    return rows


class _TcuPack:
    """The TCU node's arrays for the kernel (built once per configuration and scenario), or why it has none."""

    def __init__(self, tcu, cfg: BenchConfig, n_gears: int):
        self.problem: str | None = None
        names = tuple(e.name for e in tcu.estimators)
        if names not in ESTIMATOR_NAMES:
            self.problem = f"estimators {', '.join(names) or 'none'} (the compiled path runs est, luen, kf[, adaptive])"
            return
        if tcu.duty_schedule is not None or tcu.shift_schedule is not None or tcu.model is None:
            self.problem = "a duty schedule, a shift schedule or no actuator model"
            return
        self.columns = tcu.columns
        self.adaptive = ADAPTIVE in names
        est = {e.name: e for e in tcu.estimators}
        self.arrays: dict[str, tuple] = {}
        self._observers("ob", est[ROBUST], n_gears)
        self._observers("lu", est[LUENBERGER], n_gears)
        self._kalman(est[KALMAN], n_gears)
        self._adaptive(est.get(ADAPTIVE), n_gears)
        if self.problem:
            return
        linear = {o.kernel_arrays[2] for e in (est[ROBUST], est[LUENBERGER]) for o in e.by_gear.values()}
        if len(linear) != 1:
            self.problem = "observers with different hold rules"
            return
        bank = tcu.predictor.bank
        ref = tcu.reference_predictor.bank if tcu.reference_predictor is not None else bank
        scheduled = tcu.scheduled
        if scheduled:
            models, which = tcu.predictor.schedule.models, tcu.predictor.which
            temps = np.array(tcu.predictor.schedule.temps_degC)
        else:
            models, which, temps = (tcu.model,), tcu.model_kind, np.zeros(1)
        static_gain = np.array([math.fsum(m.discrete(which)[0]) / math.fsum(m.discrete(which)[1]) for m in models])
        p = cfg.tcu
        n_grid = int(round((p.duty_max_pct - p.duty_min_pct) / 0.1)) + 1  # InverseStaticMap's grid, 0.1 % steps
        self.duty_grid = np.array([p.duty_min_pct + i * 0.1 for i in range(n_grid)])
        self.bank = bank
        self.ref = ref
        self.static_gain, self.temps = static_gain, temps
        plaus = tcu.plausibility
        lim = plaus.limits
        curve_n, curve_t, curve_max = plaus.full_load_curve
        self.limits = np.array([lim.engine_speed_max_rpm, lim.turbine_speed_max_rpm, lim.vehicle_speed_max_kph,
                                plaus.engine_step_max_rpm, lim.engine_drag_torque_nm, lim.engine_torque_margin_nm,
                                lim.oil_temp_min_degC, lim.oil_temp_max_degC, plaus.slip_tolerance_rpm,
                                plaus.n_gears, curve_max], dtype=float)
        self.curve_n, self.curve_t = np.array(curve_n, dtype=float), np.array(curve_t, dtype=float)
        e2e = p.e2e
        self.e2e = np.array([e2e.window_size, e2e.min_ok_state_init, e2e.max_error_state_init, e2e.min_ok_state_valid,
                             e2e.max_error_state_valid, e2e.min_ok_state_invalid, e2e.max_error_state_invalid],
                            dtype=np.int64)
        cc = tcu.command_check
        monitor = tcu.monitor
        values = np.zeros(vk.TCU_PARAMS)
        values[[vk.T_CYCLE, vk.T_INPUT_TIMEOUT, vk.T_OIL_TIMEOUT, vk.T_DUTY_MIN, vk.T_DUTY_MAX]] = (
            p.cycle_s, p.input_timeout_cycles, p.oil_temp_timeout_cycles, p.duty_min_pct, p.duty_max_pct)
        values[vk.T_REFERENCE_OIL] = tcu.reference_oil_temp_degC
        values[vk.T_INIT_ERROR] = tcu.initial_pressure_error_bar
        values[vk.T_INIT_FROM_PRED] = tcu.init_from_predictor
        values[vk.T_CASCADE] = tcu.pressure_loop is not None
        values[vk.T_LINEAR] = linear.pop()
        values[vk.T_MONITOR] = monitor is not None
        values[vk.T_ADAPTIVE] = self.adaptive
        values[vk.T_HAS_REF] = tcu.reference_predictor is not None
        values[vk.T_SCHEDULED] = scheduled
        values[[vk.T_CMD_ENABLED, vk.T_CMD_FULL_A, vk.T_CMD_DECAY, vk.T_CMD_TOLERANCE, vk.T_CMD_LATENCY,
                vk.T_CMD_CONFIRM]] = (cc.p.enabled, cc.p.full_current_A, cc.decay_per_cycle, cc.p.tolerance_A,
                                      cc.p.latency_cycles, cc.p.confirm_cycles)
        values[vk.T_CONFIRM_CYCLES] = monitor.confirm_cycles if monitor is not None else 1
        self.tcu = values
        self.monitor = monitor is not None
        self.bounds = monitor.kernel_arrays[0] if monitor is not None else np.zeros((n_gears, 4))
        self.monitor_state = monitor.kernel_state.copy() if monitor is not None else np.zeros(6)
        self.confirm_s = monitor.confirm_s if monitor is not None else 0.0
        self.ctl = tcu.controller.kernel_params
        d = tcu.drivetrain
        self.drivetrain = d.kernel_arrays
        self.target = tcu.target_slip_rpm
        self.command_plan = tcu.command_sender.quantiser.plan
        self.tcu_checks = plaus.dbc_ranges

    def _gear_table(self, by_gear: dict, n_gears: int) -> np.ndarray:
        return np.array([1.0 if g in by_gear else 0.0 for g in range(1, n_gears + 1)])

    def _first(self, by_gear: dict, n_gears: int):
        return [by_gear.get(g) or by_gear[min(by_gear)] for g in range(1, n_gears + 1)]

    def _observers(self, key: str, scheduled, n_gears: int) -> None:
        objs = self._first(scheduled.by_gear, n_gears)
        if not all(isinstance(o, RobustObserver) for o in objs):
            self.problem = f"estimator {scheduled.name}: not a RobustObserver"
            return
        const, n_sub, _, switching, d, actuator = zip(*(o.kernel_arrays for o in objs))
        self.arrays[key] = (np.array(const), np.array(n_sub, dtype=np.int64), np.array(switching, dtype=float),
                            np.array(actuator), np.array(d), self._gear_table(scheduled.by_gear, n_gears),
                            scheduled.current.kernel_state.copy())

    def _kalman(self, scheduled, n_gears: int) -> None:
        objs = self._first(scheduled.by_gear, n_gears)
        if not all(isinstance(o, DisturbanceKalman) for o in objs):
            self.problem = "estimator kf: not a DisturbanceKalman"
            return
        phi, gamma, gain, d = zip(*(o.kernel_arrays for o in objs))
        self.arrays["kf"] = (np.array(phi), np.array(gamma), np.array(gain), np.array(d),
                             self._gear_table(scheduled.by_gear, n_gears), scheduled.current.kernel_state.copy())

    def _adaptive(self, scheduled, n_gears: int) -> None:
        if scheduled is None:  # the kernel's adaptive arrays unused: the Kalman filter's shapes
            phi = np.zeros((n_gears, 4, 4))
            four = np.zeros((n_gears, 4))
            self.arrays["ad"] = (phi, four, four, four, np.ones((n_gears, 15)), np.ones((n_gears, 4)),
                                 np.zeros(n_gears), np.zeros(29))
            return
        objs = self._first(scheduled.by_gear, n_gears)
        if not all(isinstance(o, AdaptiveEstimator) for o in objs):
            self.problem = "estimator adaptive: not an AdaptiveEstimator"
            return
        self.arrays["ad"] = (*(np.array(column) for column in zip(*(o.kernel_arrays for o in objs))),
                             self._gear_table(scheduled.by_gear, n_gears), scheduled.current.kernel_state.copy())


def _bank_arrays(bank):
    """A predictor bank's constants and fresh copies of its states (a vehicle starts from the built node's)."""
    a, b, order, poly, limits, gain_ratio = bank.kernel_arrays
    state, play, y, v = (array.copy() for array in bank.kernel_state)
    return (a, b, order, poly, limits, state, play, y, v, gain_ratio)


class FleetEngine:
    """``run(cfg, scenario) -> BatchResult`` as ``BatchEngine.run``, compiled where :func:`fleet_problem` and the
    TCU allow (``engine_used`` on the result: ``compiled`` or ``python``)."""

    def __init__(self, batch: BatchEngine | None = None):
        self.batch = batch or BatchEngine()
        self._tcu: dict[tuple, _TcuPack] = {}

    def _tcu_pack(self, cfg: BenchConfig, scenario: Scenario, codec, n_gears: int) -> _TcuPack:
        key = (cfg.actuator_model_file, repr(cfg.tcu), repr(cfg.controller), repr(cfg.calibration), repr(cfg.observer),
               repr(cfg.adaptive), repr(cfg.diagnosis), repr(scenario.target_slip_rpm), repr(scenario.tcu))
        if key not in self._tcu:
            model, schedule = self.batch.model_and_schedule(cfg)
            tcu = tcu_assembly.build_tcu_node(cfg, scenario, SignalChannel().open(), codec, SignalStore(), model=model,
                                              schedule=schedule, design=self.batch.designs)
            self._tcu[key] = _TcuPack(tcu, cfg, n_gears)
        return self._tcu[key]

    def run(self, cfg: BenchConfig, scenario: Scenario) -> BatchResult:
        problem = fleet_problem(scenario)
        if problem is None:
            result = self._run_compiled(cfg, scenario)
            if result is not None:
                return result
        result = self.batch.run(cfg, scenario)
        result.engine_used = PYTHON
        return result

    def _run_compiled(self, cfg: BenchConfig, scenario: Scenario) -> BatchResult | None:
        period = cfg.tcu.cycle_s
        if abs(cfg.plant_node.period_s - period) > 1e-12:
            return None
        codec = SignalCodec(self.batch.codec)
        n_gears = len(cfg.calibration.vehicle_inertia_by_gear_kgm2)
        node_params = dataclasses.replace(cfg.plant_node, pressure_sensor=dataclasses.replace(
            cfg.plant_node.pressure_sensor, publish=False))  # as BatchEngine: no rig transducer
        pack = self._tcu_pack(cfg, scenario, codec, n_gears)
        if pack.problem:
            return None
        plant_node = build_plant_node(cfg, scenario, SignalChannel().open(), codec, node_params=node_params)
        plant = plant_node.plant
        if plant_node.coil_sense.switching or plant_node.sensor is not None:
            return None
        n_cycles = int(round(scenario.duration_s / period))
        times = np.empty(n_cycles)
        t = 0.0
        for k in range(n_cycles):  # the scheduler's due times, accumulated as SimClock and PeriodicScheduler do
            times[k] = t
            t += period
        # the environment of a scenario without a driver (plant_assembly.build_plant_node): its profiles, no brake
        throttle, grade = scenario.throttle().values(times), scenario.grade().values(times)
        brake = np.zeros(n_cycles)
        engine = plant.parts.engine
        noise = np.array(engine.estimate_noise_nm(n_cycles + 1))  # one draw per publish, from the engine's stream
        plant_params = np.zeros(vk.PLANT_PARAMS)
        plant_params[[vk.N_TIMEOUT, vk.N_PERIOD, vk.N_RATIO, vk.N_TIRE, vk.N_GAIN_ERROR, vk.N_BIAS, vk.N_OIL,
                      vk.N_STEP, vk.N_TRANS_EVERY, vk.N_TRUTH, vk.N_GEAR]] = (
            node_params.command_timeout_s, period, plant.parts.ratio, plant.params.vehicle.tire_radius_m,
            engine.p.estimate_gain_error, engine.p.estimate_bias_nm, plant.params.actuator.oil_temp_degC,
            int(round(period / plant.params.step_s)), plant_node.trans_every, node_params.publish_bench_frame,
            scenario.gear)
        rows: dict[str, list] = {}
        for name, sender in ((messages.SPEEDS, plant_node.speeds_sender), (messages.ENGINE_TORQUE,
                             plant_node.torque_sender), (messages.TRANS_STATUS, plant_node.trans_sender),
                             (messages.PRESSURE_TRUE, plant_node.truth_sender)):
            checks = pack.tcu_checks.checks(name) if name != messages.PRESSURE_TRUE else ()
            rows.update({f"{name}.{k}": v for k, v in _plan(sender.quantiser.plan, checks).items()})
        plant_checks = plant_node.command_ranges.checks(messages.TCC_COMMAND)
        rows.update({f"{messages.TCC_COMMAND}.{k}": v for k, v in _plan(pack.command_plan, plant_checks).items()})
        wanted = {f"{m}.{s}": q for m, signals in SIGNAL_ROWS.items() for s, q in signals.items()}
        if set(rows) != set(wanted):
            return None
        width = max(1, max(len(r[13]) for r in rows.values()))
        plan = np.zeros((vk.SIGNALS, vk.PLAN_SIZE))
        choices = np.zeros((vk.SIGNALS, width))
        for key, row in rows.items():
            q = wanted[key]
            plan[q] = [float(v) for v in row[:13]]
            choices[q, : len(row[13])] = row[13]
        ob, lu, kf, ad = (pack.arrays[k] for k in ("ob", "lu", "kf", "ad"))
        ob_state, lu_state, kf_state, ad_state = ob[6].copy(), lu[6].copy(), kf[5].copy(), ad[7].copy()
        mon_state = pack.monitor_state.copy()
        target = pack.target.values(times)
        log = np.empty((n_cycles, vk.FIELDS))
        counters = np.zeros(vk.COUNTERS, dtype=np.int64)
        map_p, map_d = np.zeros(len(pack.duty_grid)), np.zeros(len(pack.duty_grid))
        cal, sr, cap, tr, inertia, ratio = pack.drivetrain
        done = vk.run_vehicle(  # type: ignore[call-arg]  # numba's Dispatcher stub: (*args) is not typed
            *plant.kernel_arrays, plant_params, noise, throttle, grade, brake,
            plan, choices, pack.e2e, pack.limits, pack.curve_n, pack.curve_t, pack.tcu, pack.ctl, cal, sr, cap, tr,
            inertia, ratio, *_bank_arrays(pack.bank), pack.static_gain, pack.temps, *_bank_arrays(pack.ref),
            pack.duty_grid, map_p, map_d, *ob[:6], lu[0], lu[1], lu[3], lu[4], lu[5], *kf[:5], *ad[:7],
            ob_state, lu_state, kf_state, ad_state, pack.bounds, mon_state, target, n_cycles, log, counters)
        if counters[vk.K_ERROR_SIGNAL]:
            raise ValueError(f"cycle {done}: a signal's raw value outside its bits (quantiser row "
                             f"{counters[vk.K_ERROR_SIGNAL] - 1})")
        signals = self._signals(pack, log)
        result = BatchResult(build_summary(self._facts(scenario, pack, counters, mon_state, times, n_cycles, plant,
                                                       period), signals), signals)
        result.engine_used = COMPILED
        return result

    @staticmethod
    def _signals(pack: _TcuPack, log: np.ndarray) -> dict[str, np.ndarray]:
        out = {}
        for name in pack.columns:
            if name in ZERO_COLUMNS:
                out[name] = np.zeros(len(log))
            elif name in ("diag_ratio", "diag_state") and not pack.monitor:
                out[name] = np.full(len(log), math.nan if name == "diag_ratio" else -1.0)
            else:
                out[name] = log[:, FIELD_OF_COLUMN[name]].copy()
        return out

    @staticmethod
    def _facts(scenario, pack: _TcuPack, counters, mon_state, times, n_cycles: int, plant, period: float) -> RunFacts:
        histogram = DurationHistogramUs()
        histogram.add_many(np.diff(times) * 1e6)  # start-to-start on the simulated clock
        e2e_messages = {}
        for m, name in enumerate((messages.SPEEDS, messages.ENGINE_TORQUE)):
            e2e_messages[name] = {"cycles_by_state": {state: int(counters[vk.K_CYCLES_NODATA + 4 * m + j])
                                                      for j, state in enumerate(STATES)},
                                  "transitions": int(counters[vk.K_TRANSITIONS + m]),
                                  "state": STATES[int(counters[vk.K_STATE + m])]}
        e2e = {"messages": e2e_messages, "failsafe_entries": int(counters[vk.K_FAILSAFE]),
               "command_loss_cycles": int(counters[vk.K_LOSS_CYCLES]),
               "command_loss_entries": int(counters[vk.K_LOSS_ENTRIES])}
        tcu_stats = ReceiveStats(accepted=int(counters[vk.K_TCU_ACCEPTED]))
        plant_stats = ReceiveStats(accepted=int(counters[vk.K_PLANT_ACCEPTED]))
        if counters[vk.K_TCU_REJECTED]:
            tcu_stats.rejected_by_reason = Counter({REJECT_PLAUSIBILITY: int(counters[vk.K_TCU_REJECTED])})
        if counters[vk.K_PLANT_REJECTED]:
            plant_stats.rejected_by_reason = Counter({REJECT_PLAUSIBILITY: int(counters[vk.K_PLANT_REJECTED])})
        saturated = int(sum(counters[vk.K_SATURATED:vk.K_SATURATED + 5]))
        diagnosis = None
        if pack.monitor:
            confirmed, pending = float(mon_state[4]), float(mon_state[5])
            diagnosis = {"state": DIAG_STATES[int(mon_state[0])],
                         "confirmed_at_s": None if math.isnan(confirmed) else confirmed,
                         "first_pending_s": None if math.isnan(pending) else pending,
                         "max_ratio": float(mon_state[2]), "confirm_s": pack.confirm_s}
        return RunFacts(scenario=scenario.name, mode=BATCH_MODE, bus="signals (no frames)",
                        duration_s=scenario.duration_s,
                        timing={"period_us": histogram.statistics(), "deadline_misses": 0, "clock": "simulated"},
                        frames=recorder.frame_statistics(int(counters[vk.K_TCU_TX] + counters[vk.K_PLANT_TX]),
                                                         [tcu_stats, plant_stats], saturated),
                        e2e=e2e, diagnosis=diagnosis, expected_cycles=n_cycles,
                        plant=PlantFacts(ticks=int(round(plant.t_s / period))), drive_cycle=scenario.drive_cycle)
