"""TCU emulator node: one 100 Hz cycle = read CAN, estimate pressure, control slip, send CAN, log a row.

The node is given, when it is built, everything it works with: its bus (any ``can.BusABC``; the bench may put
a fault-injecting or logging wrapper in between), codec, the objects it runs, its estimators (a list of
named ones, ``tcu_emulator.estimator``), the sink its log rows go to (``signal_columns.SignalSink``) and the
stamp function for its frames' timestamps. It keeps no rows and knows nothing of the plant. The
bench-only true-pressure frame is decoded for the log only: no estimator or controller ever sees it
(``bench_pressure_bar`` is written to the log row and read nowhere else).

The transmission oil temperature (``PT_TransStatus``, 100 ms) passes the per-frame E2E checks and plausibility
like the other inputs; it is used while a frame is at most ``oil_temp_timeout_cycles`` old, else the TCU uses
its model's reference temperature (``oil_temp_from_can`` 0 in the log). A scheduled predictor
(``oil_temperature_schedule.ScheduledPredictor``) is scheduled by it, and so are the inverse static map and the
estimators' start; with one, ``reference_predictor`` (the fixed reference model) runs beside it on the same
duty for the log only (column ``pressure_ref_bar``).

With a ``shift_schedule`` (``tcu_emulator.shift_schedule.ShiftSchedule``: a drive cycle) the TCU selects the
gear (TCU_TccCommand's ``GearRequest``, from the CAN vehicle speed and throttle) and slip control runs only
where its lock-up schedule permits it; elsewhere the clutch is open (duty 0, ``TccMode`` 0, the controller
reset; not a fail-safe) while the estimators run on. Without one ``GearRequest`` is 0 (no request).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import can
import numpy as np

from tcc_can import messages
from tcc_can.bench_control import ControlOverrides
from tcc_can.e2e import STATES, VALID, E2EStateMachine
from tcc_can.enums import ObserverStatus, TccMode
from tcu_emulator.calibration import TcuParams
from tcu_emulator.command_plausibility import CommandPlausibility
from tcu_emulator.diagnosis import STATE_CODES as DIAG_STATE_CODES
from tcu_emulator.kernels.control import inverse_map_duty_pct
from tcu_emulator.plausibility import InputPlausibility
from tcu_emulator.signal_columns import LUENBERGER, PUBLISHED, ROBUST, column_names, log_only_estimators

RADPS_PER_RPM = 2.0 * math.pi / 60.0
KPH_PER_MPS = 3.6

MSG_SPEEDS = messages.SPEEDS
MSG_ENGINE_TORQUE = messages.ENGINE_TORQUE
MSG_PRESSURE_TRUE = messages.PRESSURE_TRUE
MSG_TCC_COMMAND = messages.TCC_COMMAND
MSG_TRANS_STATUS = messages.TRANS_STATUS
MSG_BENCH_CONTROL = messages.BENCH_CONTROL
REFERENCE = "ref"  # the log column pressure_ref_bar: the fixed reference predictor beside a scheduled one
MSG_OBSERVER = messages.OBSERVER

E2E_STATE_CODES = {name: i for i, name in enumerate(STATES)}  # 0 NODATA, 1 INIT, 2 VALID, 3 INVALID
SUPERVISED_MESSAGES = (MSG_SPEEDS, MSG_ENGINE_TORQUE)  # what control and estimation use


class InverseStaticMap:
    """Duty (%) for a desired steady-state pressure (bar), from a model's static curve.

    The curve is made monotone (running maximum from the zero-pressure duty upwards) before inversion.
    """

    def __init__(self, static_pressure_bar, duty_min_pct: float = 0.0, duty_max_pct: float = 100.0,
                 step_pct: float = 0.1):
        n = int(round((duty_max_pct - duty_min_pct) / step_pct)) + 1
        duties = [duty_min_pct + i * step_pct for i in range(n)]
        pressures = [static_pressure_bar(d) for d in duties]
        mono_p, mono_d = [], []
        best = -math.inf
        for d, p in zip(duties, pressures):
            if p > best + 1e-9:
                best = p
                mono_p.append(p)
                mono_d.append(d)
        self._p = np.array(mono_p)
        self._d = np.array(mono_d)
        self.duty_pct(0.0)  # compiles the kernel (or loads it from numba's cache) now, not in the first cycle

    def duty_pct(self, pressure_bar: float) -> float:
        return inverse_map_duty_pct(self._p, self._d, float(pressure_bar))


@dataclass
class CanInputs:
    """Latest accepted values from CAN (the TCU's view of the car)."""

    slip_rpm: float = 0.0
    engine_speed_rpm: float = 0.0
    turbine_speed_rpm: float = 0.0
    engine_torque_est_nm: float = 0.0
    throttle_pct: float = 0.0
    gear: int = 0
    vehicle_speed_kph: float = 0.0
    solenoid_current_A: float = 0.0  # the driver stage's coil current read-back
    oil_temp_degC: float = math.nan  # TransOilTemp of the newest accepted PT_TransStatus
    speeds_age_cycles: int = 10**6
    torque_age_cycles: int = 10**6
    oil_temp_age_cycles: int = 10**6


def frames_carry_node_time(t_s: float) -> float:
    """The default stamp: a frame's timestamp is the node time it is sent at (s)."""
    return t_s


class TcuNode:
    """The TCU application. ``cycle(t_s, late)`` runs one task period and hands its log row to ``signal_sink``.

    ``estimators``: named estimators (``tcu_emulator.estimator.Estimator``), each with its own log column
    ``pressure_<name>_bar``; ``est`` and ``luen`` are also sent on TCU_Observer (without ``est`` the frame
    carries the predictor's estimate there, without ``luen`` 0). ``monitor``: an actuator monitor
    (``diagnosis.ActuatorMonitor``) on the disturbance estimate (``disturbance_radps2``) of the estimator named
    ``monitored``. ``duty_schedule``: optional sequence of duties (%) sent one per cycle in identification
    mode instead of the slip controller's output (then the last value is held). ``stamp(t_s)``: the timestamp
    (s) of a frame sent at node time ``t_s`` (s); by default the node time itself.
    """

    def __init__(self, bus: can.BusABC, codec, params: TcuParams, drivetrain, actuator_model, controller,
                 predictor, target_slip_rpm, signal_sink, estimators=(), duty_schedule=None,
                 initial_pressure_error_bar: float = 0.0, pressure_loop=None, model_kind: str = "hammerstein",
                 monitor=None, monitored: str | None = None, stamp=frames_carry_node_time,
                 init_from_predictor: bool = True, reference_predictor=None,
                 reference_oil_temp_degC: float = 80.0, shift_schedule=None):
        self.bus = bus
        self.params = params
        self.drivetrain = drivetrain
        self.model = actuator_model
        self.controller = controller
        self.pressure_loop = pressure_loop
        self.model_kind = model_kind  # which identified model (hammerstein | reduced) all estimators use
        self.predictor = predictor
        self.estimators = tuple(estimators)
        names = tuple(e.name for e in self.estimators)
        # estimators that report a status (e.g. the adaptive one) get a column <name>_status
        self._status = tuple(i for i, e in enumerate(self.estimators)
                             if getattr(e, "reports_status", hasattr(e, "status")))
        self.reference_predictor = reference_predictor  # log only: pressure_ref_bar
        self.pressure_ref_bar = math.nan
        self.columns = column_names(names + ((REFERENCE,) if reference_predictor is not None else ()),
                                    [names[i] for i in self._status])  # checks the names
        # the estimates, one per estimator; a published one starts at what its frame signal carries (0)
        self.estimates_bar = [0.0 if name in PUBLISHED else math.nan for name in names]
        self._robust = names.index(ROBUST) if ROBUST in names else None
        self._luenberger = names.index(LUENBERGER) if LUENBERGER in names else None
        self._log_only = tuple(names.index(name) for name in log_only_estimators(names))
        self.monitor = monitor
        self._watch: tuple[Any, int] | None = None  # (monitor, index of the estimator it watches)
        if monitor is not None:
            if monitored not in names:
                raise ValueError(f"the actuator monitor watches estimator {monitored!r}, which the TCU does not "
                                 f"run (estimators: {', '.join(names) or 'none'})")
            self._watch = (monitor, names.index(monitored))
        self.target_slip_rpm = target_slip_rpm
        self.shift_schedule = shift_schedule
        self.lockup_permitted = True  # the lock-up schedule's verdict (always, without a shift schedule)
        self.duty_schedule = duty_schedule
        self.initial_pressure_error_bar = initial_pressure_error_bar
        self.init_from_predictor = init_from_predictor
        self.stamp = stamp
        if actuator_model is None and duty_schedule is None:
            raise ValueError("the TCU needs an actuator model unless it only plays a duty schedule")
        # a scheduled predictor (oil temperature) has its own static curve; else the model's
        self._schedule = getattr(predictor, "set_oil_temp_degC", None)
        self.reference_oil_temp_degC = reference_oil_temp_degC
        self.oil_temp_degC = reference_oil_temp_degC
        self.oil_temp_from_can = False
        self.inverse_map = None if actuator_model is None else self._build_inverse_map()
        self.inputs = CanInputs()
        # E2E-valid inputs no car can have are rejected (plausibility: an E2E ERROR); rates against the last accepted
        self.plausibility = InputPlausibility(params.plausibility, codec, len(drivetrain.cal.overall_ratio_by_gear),
                                              params.cycle_s, self.inputs)
        self.overrides = ControlOverrides()  # BENCH_Control: the target slip while one is in force
        self.receiver = codec.receiver([MSG_SPEEDS, MSG_ENGINE_TORQUE, MSG_TRANS_STATUS, MSG_PRESSURE_TRUE,
                                        MSG_BENCH_CONTROL],
                                       sends=messages.TCU_SENDS,
                                       plausibility=self.plausibility.problem)
        # AUTOSAR E2E supervision of the inputs the TCU acts on (the bench frame is log-only)
        self.e2e = {name: E2EStateMachine(params.e2e) for name in SUPERVISED_MESSAGES}
        self.e2e_state_cycles = {name: dict.fromkeys(STATES, 0) for name in SUPERVISED_MESSAGES}
        self.failsafe_entries = 0
        self._was_valid = False
        self.command_check = CommandPlausibility(params.command_plausibility, params.cycle_s)
        self.command_sender = codec.sender(MSG_TCC_COMMAND)
        self.observer_sender = codec.sender(MSG_OBSERVER)
        self.bench_pressure_bar = math.nan  # log only
        self.duty_pct = 0.0
        self.mode = TccMode.OPEN
        self.estimating = False
        self.k = 0  # cycles run
        self.tx_frames = 0  # frames handed to the bus
        self.pressure_pred_bar = 0.0
        self._append_row = signal_sink.append
        signal_sink.start(self.columns)  # last: a node that fails to build leaves no log behind

    @property
    def scheduled(self) -> bool:
        """Whether the predictor (and the inverse map) is scheduled by the oil temperature."""
        return self._schedule is not None

    def static_pressure_bar(self, duty_pct: float) -> float:
        """The TCU's model's steady-state pressure (bar) at a constant duty (%): the scheduled one's if scheduled."""
        if self._schedule is not None:
            return self.predictor.static_pressure_bar(duty_pct)
        return self.model.static_pressure_bar(duty_pct, self.model_kind)

    def _build_inverse_map(self) -> InverseStaticMap:
        p = self.params
        return InverseStaticMap(self.static_pressure_bar, p.duty_min_pct, p.duty_max_pct)

    def _schedule_by_oil_temp(self) -> None:
        """The oil temperature of this cycle: CAN's while fresh, else the reference; re-schedules the model."""
        inputs = self.inputs
        self.oil_temp_from_can = inputs.oil_temp_age_cycles <= self.params.oil_temp_timeout_cycles
        self.oil_temp_degC = inputs.oil_temp_degC if self.oil_temp_from_can else self.reference_oil_temp_degC
        schedule = self._schedule
        if schedule is not None and schedule(self.oil_temp_degC) and self.inverse_map is not None:
            self.inverse_map = self._build_inverse_map()  # once per 1 degC step of the signal

    @property
    def pressure_est_bar(self) -> float:
        """The estimate TCU_Observer carries as PressureEst (bar): the robust observer's, else the predictor's."""
        return self.pressure_pred_bar if self._robust is None else self.estimates_bar[self._robust]

    @property
    def pressure_luen_bar(self) -> float:
        """PressureLuen on TCU_Observer (bar): the Luenberger observer's estimate, 0 without one."""
        return 0.0 if self._luenberger is None else self.estimates_bar[self._luenberger]

    def e2e_summary(self) -> dict:
        """Per supervised message: TCU cycles spent in each E2E state, state changes, final state; and how
        often the TCU fell back to its fail-safe (clutch open) from an active mode."""
        out = {name: {"cycles_by_state": dict(self.e2e_state_cycles[name]), "transitions": m.transitions,
                      "state": m.state} for name, m in self.e2e.items()}
        return {"messages": out, "failsafe_entries": self.failsafe_entries, **self.command_check.summary()}

    # -- CAN in ---------------------------------------------------------------------------------
    def _drain_bus(self) -> None:
        bus, receiver, inputs = self.bus, self.receiver, self.inputs
        while True:
            msg = bus.recv(timeout=0.0)
            if msg is None:
                return
            decoded = receiver.decode(msg)
            if decoded is None:
                continue
            name, values = decoded
            if name == MSG_SPEEDS:
                inputs.slip_rpm = values["SlipSpeed"]
                inputs.engine_speed_rpm = values["EngineSpeed"]
                inputs.turbine_speed_rpm = values["TurbineSpeed"]
                inputs.speeds_age_cycles = 0
            elif name == MSG_ENGINE_TORQUE:
                inputs.engine_torque_est_nm = values["EngineTorqueEst"]
                inputs.throttle_pct = values["ThrottlePos"]
                inputs.gear = int(values["Gear"])
                inputs.vehicle_speed_kph = values["VehicleSpeed"]
                inputs.solenoid_current_A = values["SolenoidCurrent"]
                inputs.torque_age_cycles = 0
            elif name == MSG_TRANS_STATUS:
                inputs.oil_temp_degC = values["TransOilTemp"]
                inputs.oil_temp_age_cycles = 0
            elif name == MSG_BENCH_CONTROL:
                self.overrides.take(values)
            else:  # MSG_PRESSURE_TRUE: bench sensor, for the log only
                self.bench_pressure_bar = values["PressureTrue"]

    def _send(self, sender, values: dict, t_s: float) -> None:
        self.tx_frames += sender.send(self.bus, values, self.stamp(t_s))

    @property
    def saturated_signals(self) -> int:
        """Signal values sent clamped to their DBC range (or NaN sent as 0), over all this node's frames."""
        return self.command_sender.saturated + self.observer_sender.saturated

    # -- one task period ------------------------------------------------------------------------
    def cycle(self, t_s: float, late: bool = False, applied: tuple[float, int] | None = None) -> None:
        """One task period at node time ``t_s`` (s). ``applied = (duty_pct, mode)`` (replay of a recording):
        the duty and mode the recorded TCU really commanded replace this TCU's own, so its estimators run on
        what the actuator got."""
        p = self.params
        inputs = self.inputs
        inputs.speeds_age_cycles += 1
        inputs.torque_age_cycles += 1
        inputs.oil_temp_age_cycles += 1
        self._drain_bus()
        self._schedule_by_oil_temp()
        e2e_valid = True
        for name, machine in self.e2e.items():
            state = machine.check(self.receiver.take_status(name))
            self.e2e_state_cycles[name][state] += 1
            e2e_valid = e2e_valid and state == VALID
        valid = (e2e_valid and inputs.speeds_age_cycles <= p.input_timeout_cycles
                 and inputs.torque_age_cycles <= p.input_timeout_cycles and inputs.gear >= 1)
        if self._was_valid and not valid:  # this TCU's inputs went bad: it falls back to its fail-safe
            self.failsafe_entries += 1
        self._was_valid = valid
        command_lost = self.command_check.check(inputs.solenoid_current_A)
        shift = self.shift_schedule
        if shift is not None and valid:
            self.lockup_permitted = shift.update(t_s, inputs.vehicle_speed_kph, inputs.throttle_pct, inputs.gear)
        target = self.overrides.value("target_slip_rpm", self.target_slip_rpm(t_s))
        w_e = inputs.engine_speed_rpm * RADPS_PER_RPM
        w_t = inputs.turbine_speed_rpm * RADPS_PER_RPM
        slip_radps = inputs.slip_rpm * RADPS_PER_RPM
        speed_mps = inputs.vehicle_speed_kph / KPH_PER_MPS
        demand = math.nan
        if not valid:
            # fail-safe: open the clutch (duty 0) until speeds and torque are E2E-VALID and fresh again
            self.mode, duty = TccMode.OPEN, 0.0
            self.controller.reset()
            if self.pressure_loop is not None:
                self.pressure_loop.reset()
        elif not self.lockup_permitted:
            # the lock-up schedule opens the clutch (shift, low gear or speed, overrun): as the fail-safe's
            # output, but the inputs are good and the estimators run on
            self.mode, duty = TccMode.OPEN, 0.0
            self.controller.reset()
            if self.pressure_loop is not None:
                self.pressure_loop.reset()
        elif self.duty_schedule is not None:
            self.mode = TccMode.IDENTIFICATION
            schedule = self.duty_schedule
            duty = schedule[min(self.k, len(schedule) - 1)]
        else:
            self.mode = TccMode.SLIP_CONTROL
            # feedforward at the *target* slip: computing it at the measured slip would cancel the
            # converter's natural slip damping (more slip -> more impeller torque) and destabilise the loop
            ff = self.drivetrain.feedforward_pressure_bar(w_t + target * RADPS_PER_RPM, w_t,
                                                          inputs.engine_torque_est_nm, speed_mps, inputs.gear)
            demand = self.controller.step(target, inputs.slip_rpm, ff, p.cycle_s, hold_integrator=command_lost)
            setpoint = demand
            if self.pressure_loop is not None and self.estimating:
                # estimate of the previous cycle: this cycle's needs this cycle's duty
                setpoint = self.pressure_loop.step(demand, self.pressure_est_bar, p.cycle_s)
            inverse_map = self.inverse_map
            assert inverse_map is not None  # slip control has the actuator model (checked when built)
            duty = inverse_map.duty_pct(setpoint)
        duty = min(max(duty, p.duty_min_pct), p.duty_max_pct)
        if applied is not None:
            duty, self.mode = applied
        self.duty_pct = duty
        self.command_check.commanded(duty)

        # estimators see only CAN inputs and the TCU's own duty; their design follows the CAN gear
        estimators, estimates = self.estimators, self.estimates_bar
        if valid:
            for est in estimators:
                est.select(inputs.gear)
        if valid and not self.estimating and self.predictor is not None:
            # the predictor starts in the model's steady state at this duty; every estimator at the same
            # pressure (init_from_predictor; else at 0 bar), plus the scenario's initial error
            self.predictor.reset(None, duty)
            if self.reference_predictor is not None:
                self.reference_predictor.reset(None, duty)
            start = self.initial_pressure_error_bar
            if self.init_from_predictor:
                start += self.static_pressure_bar(duty)
            for est in estimators:
                est.reset(slip_radps, start)
            self.estimating = True
        status = ObserverStatus.INPUT_INVALID if not valid else ObserverStatus.VALID
        if self.estimating:
            self.pressure_pred_bar = self.predictor.step(duty)  # needs only the TCU's own duty
            if self.reference_predictor is not None:
                self.pressure_ref_bar = self.reference_predictor.step(duty)
            # the observers need slip, speeds and torque: while those are not E2E-VALID and fresh they hold
            # their estimate (published with ObserverStatus.INPUT_INVALID) and resume from it afterwards
            if valid and estimators:
                v = self.predictor.input_v  # this cycle's model input (after the play operator, if any)
                f = self.drivetrain.known_slip_dynamics(w_e, w_t, inputs.engine_torque_est_nm, speed_mps,
                                                        max(inputs.gear, 1))
                for i, est in enumerate(estimators):
                    estimates[i] = est.step(slip_radps, v, f)
                watch = self._watch
                if watch is not None:
                    monitor, i = watch
                    monitor.step(t_s, inputs.gear, estimators[i].disturbance_radps2, slip_radps, estimates[i])
        else:
            status = ObserverStatus.INIT

        est_bar, pred_bar, luen_bar = self.pressure_est_bar, self.pressure_pred_bar, self.pressure_luen_bar
        self._send(self.command_sender, {"TccMode": self.mode, "TccDuty": duty, "TargetSlip": target,
                                         "GearRequest": 0 if shift is None else shift.requested_gear}, t_s)
        self._send(self.observer_sender, {"ObserverStatus": status, "PressureEst": est_bar,
                                          "PressurePred": pred_bar, "PressureLuen": luen_bar}, t_s)
        monitor = self.monitor
        # the columns of signal_columns.signal_columns(), in order: head, TCU_Observer's estimates, middle,
        # the log-only estimates, the estimators' status codes, tail
        self._append_row((t_s, inputs.slip_rpm, target, duty, self.bench_pressure_bar,
                          est_bar, pred_bar, luen_bar,
                          demand, inputs.engine_speed_rpm, inputs.turbine_speed_rpm, inputs.engine_torque_est_nm,
                          inputs.vehicle_speed_kph, inputs.gear, self.mode, int(valid), int(late),
                          *[estimates[i] for i in self._log_only],
                          *((self.pressure_ref_bar,) if self.reference_predictor is not None else ()),
                          *[estimators[i].status for i in self._status],
                          E2E_STATE_CODES[self.e2e[MSG_SPEEDS].state],
                          E2E_STATE_CODES[self.e2e[MSG_ENGINE_TORQUE].state],
                          monitor.ratio if monitor is not None else math.nan,
                          DIAG_STATE_CODES[monitor.state] if monitor is not None else -1,
                          inputs.solenoid_current_A, int(command_lost), self.oil_temp_degC,
                          int(self.oil_temp_from_can), self.overrides.mask))
        self.k += 1
