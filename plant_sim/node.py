"""Plant node: apply the duty received on CAN, integrate 10 ms at the plant step, publish the frames.

The node is given, when it is built, its bus (any ``can.BusABC``; the bench may put a fault-injecting or
logging wrapper in between), codec, the plant, its parameters and the stamp function for its frames'
timestamps; the driver and road inputs come from ``environment(t_s) -> (throttle_pct, grade_pct, gear, brake_nm)``
(gear 0: the gearbox follows TCU_TccCommand's ``GearRequest``, a transmission whose TCU shifts it; a request
of 0 keeps the gear). If no valid TCC command arrives for
``command_timeout_s`` the duty falls to 0 % (the solenoid's unpowered state: clutch open).

Bench frames (``publish_bench_frame``): ``BENCH_PressureTrue`` carries the true pressure (the truth estimates
are scored against) and ``BENCH_PressureSensor`` the pressure as the rig's transducer gives it
(``plant_sim.pressure_sensor``, ``pressure_sensor.publish``); the TCU receives neither for its control or
estimation. The transducer's lag follows the true pressure at every plant step; it never changes the plant.

``BENCH_Control`` (``tcc_can.bench_control``: a script, a panel, the dashboard) overrides the environment's
throttle, grade and gear while its override bits are set; the scenario's profile resumes when they clear.

``PT_TransStatus`` carries the transmission oil (sump) temperature as a production ECU sends it, every
``GenMsgCycleTime`` of the DBC (100 ms: every tenth period, from the first publish on): the actuator's
``oil_temp_degC``, quantised by the signal (1 degC).

``PT_EngineTorque`` carries ``SolenoidCurrent`` (A): the coil current as a real TCU's driver stage measures it,
the read-back of what the actuator really gets (the TCU checks its command against it). With the averaged
coil (``pwm_ripple`` off) the coil state is already the PWM-period mean; with the switching coil the node
averages the current over the last PWM carrier period, as a driver stage's current sense does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import can
import numpy as np

from tcc_can import messages
from tcc_can.bench_control import ControlOverrides
from tcc_can.enums import TccMode
from tcc_can.plausibility import DbcRanges

from .actuator import solenoid_pressure_bar
from .pressure_sensor import PressureSensor, PressureSensorParams
from .torque_converter import RADPS_TO_RPM

MSG_SPEEDS = messages.SPEEDS
MSG_ENGINE_TORQUE = messages.ENGINE_TORQUE
MSG_PRESSURE_TRUE = messages.PRESSURE_TRUE
MSG_PRESSURE_SENSOR = messages.PRESSURE_SENSOR
MSG_TCC_COMMAND = messages.TCC_COMMAND
MSG_TRANS_STATUS = messages.TRANS_STATUS
MSG_BENCH_CONTROL = messages.BENCH_CONTROL


@dataclass(frozen=True)
class PlantNodeParams:
    period_s: float = field(default=0.01, metadata={"min": 0.001, "max": 0.1})
    command_timeout_s: float = field(default=0.1, metadata={"min": 0.01, "max": 10.0})
    publish_bench_frame: bool = True
    pressure_sensor: PressureSensorParams = PressureSensorParams()


class CoilCurrentSense:
    """The driver stage's coil current measurement (A): the mean over the last PWM carrier period.

    ``sample(i_A)`` after every plant step (switching coil only); ``current_A(i_A)`` the reading, given the
    coil's present current (the averaged coil's state is that mean already).
    """

    def __init__(self, switching: bool, carrier_hz: float, step_s: float):
        self.switching = switching
        n = max(1, int(round(1.0 / (carrier_hz * step_s))))
        self._window = [0.0] * n
        self._k = 0

    def sample(self, i_a: float) -> None:
        window = self._window
        window[self._k] = i_a
        self._k = (self._k + 1) % len(window)

    def current_A(self, i_a: float) -> float:
        return sum(self._window) / len(self._window) if self.switching else i_a


def frames_carry_node_time(t_s: float) -> float:
    """The default stamp: a frame's timestamp is the node time it is sent at (s)."""
    return t_s


class PlantNode:
    """``tick(t_s)``: read commands, advance the plant by one period, publish at the new time."""

    def __init__(self, bus: can.BusABC, codec, plant, environment, params: PlantNodeParams = PlantNodeParams(),
                 stamp=frames_carry_node_time):
        self.bus = bus
        self.plant = plant
        self.environment = environment
        self.params = params
        self.stamp = stamp  # stamp(t_s): timestamp (s) of a frame sent at node time t_s (s)
        # a command outside the DBC (duty beyond 0-100 %, a mode not in TccMode's table) is rejected (plausibility)
        # BENCH_Control (a script, a panel, the dashboard) overrides throttle, grade and gear while in force
        self.command_ranges = DbcRanges([codec.spec(MSG_TCC_COMMAND), codec.spec(MSG_BENCH_CONTROL)])
        self.receiver = codec.receiver([MSG_TCC_COMMAND, MSG_BENCH_CONTROL], sends=messages.PLANT_SENDS,
                                       plausibility=self.command_ranges.problem)
        self.overrides = ControlOverrides()
        self.speeds_sender = codec.sender(MSG_SPEEDS)
        self.torque_sender = codec.sender(MSG_ENGINE_TORQUE)
        self.truth_sender = codec.sender(MSG_PRESSURE_TRUE)
        self.sensor_sender = codec.sender(MSG_PRESSURE_SENSOR)
        self.trans_sender = codec.sender(MSG_TRANS_STATUS)
        cycle_ms = codec.spec(MSG_TRANS_STATUS).cycle_time_ms or 0
        # PT_TransStatus goes out every this many publishes (its DBC cycle over the node's period; at least 1)
        self.trans_every = max(1, int(round(cycle_ms / 1000.0 / params.period_s)))
        self.publishes = 0
        sensor = params.pressure_sensor
        self.sensor = (PressureSensor(sensor, plant.params.step_s, plant.pressure_bar)
                       if params.publish_bench_frame and sensor.publish else None)
        actuator = plant.params.actuator
        self.coil_sense = CoilCurrentSense(actuator.pwm_ripple, actuator.pwm_carrier_hz, plant.params.step_s)
        self._lagged = np.zeros(1)  # the transducer's lag as the plant's kernel tracks it (bar)
        if self.sensor is not None and self.sensor.has_lag:  # compiles (or loads) the kernel now, not mid-run
            plant.advance_tracked(0.0, self._lagged.copy(), self.sensor.lag_gain)
        self.last_command_s = -math.inf
        self.gear_request = 0  # GearRequest of the last valid TCC command (0: none)
        self.tx_frames = 0  # frames handed to the bus
        self.engine_torque_estimate_nm = 0.0

    def receive_commands(self, t_s: float) -> None:
        """Apply every TCC command waiting on the bus (the last valid one wins)."""
        while True:
            msg = self.bus.recv(timeout=0.0)
            if msg is None:
                return
            decoded = self.receiver.decode(msg)
            if decoded is None:
                continue
            name, values = decoded
            if name == MSG_BENCH_CONTROL:
                self.overrides.take(values)
                continue
            mode = int(values["TccMode"])
            self.plant.inputs.duty_pct = 0.0 if mode == TccMode.OPEN else float(values["TccDuty"])
            self.gear_request = int(values["GearRequest"])
            self.last_command_s = t_s

    def _send(self, sender, values: dict, t_s: float) -> None:
        self.tx_frames += sender.send(self.bus, values, self.stamp(t_s))

    @property
    def saturated_signals(self) -> int:
        """Signal values sent clamped to their DBC range (or NaN sent as 0), over all this node's frames."""
        return (self.speeds_sender.saturated + self.torque_sender.saturated + self.truth_sender.saturated
                + self.sensor_sender.saturated + self.trans_sender.saturated)

    def _advance(self, dt_s: float) -> None:
        """Integrate ``dt_s`` (s); the transducer's lag, if it has one, follows every plant step."""
        plant, sensor = self.plant, self.sensor
        coil = self.coil_sense
        if coil.switching:  # the driver stage's current sense sees every plant step
            for _ in range(int(round(dt_s / plant.params.step_s))):  # as Plant.advance steps
                plant.step()
                coil.sample(float(plant.actuator.x[0]))
                if sensor is not None and sensor.has_lag:
                    sensor.track(plant.pressure_bar)
            if sensor is not None and not sensor.has_lag:
                sensor.track(plant.pressure_bar)
        elif sensor is None:
            plant.advance(dt_s)
        elif sensor.has_lag:  # sensor.track after every step, inside the plant's kernel call
            lagged = self._lagged
            lagged[0] = sensor.lagged_bar
            plant.advance_tracked(dt_s, lagged, sensor.lag_gain)
            sensor.lagged_bar = float(lagged[0])
        else:
            plant.advance(dt_s)
            sensor.track(plant.pressure_bar)

    def tick(self, t_s: float, publish: bool = True) -> None:
        """Read commands, advance the plant one period from ``t_s`` (s), publish at the period's end.

        ``publish=False`` integrates without sending: catching up after a stall publishes only the newest
        state instead of a burst of stale frames.
        """
        plant = self.plant
        self.receive_commands(t_s)
        if t_s - self.last_command_s > self.params.command_timeout_s:
            plant.inputs.duty_pct = 0.0
        throttle, grade, gear, brake_nm = self.environment(t_s)
        if gear == 0:  # the TCU shifts this gearbox
            gear = self.gear_request or plant.inputs.gear
        overrides = self.overrides
        plant.inputs.throttle_pct = overrides.value("throttle_pct", throttle)
        plant.inputs.grade_pct = overrides.value("grade_pct", grade)
        plant.inputs.brake_nm = brake_nm
        plant.set_gear(int(overrides.value("gear", gear)) or gear)  # an override's gear 0 means none
        self._advance(self.params.period_s)
        if publish:
            self.publish(t_s + self.params.period_s)

    def publish(self, t_s: float) -> None:
        plant = self.plant
        out = plant.outputs()
        self.engine_torque_estimate_nm = plant.parts.engine.estimate_nm(out.engine_torque_nm)
        self._send(self.speeds_sender, {
            "SlipSpeed": out.slip_rpm,
            "EngineSpeed": max(out.engine_speed_radps, 0.0) * RADPS_TO_RPM,
            "TurbineSpeed": max(out.turbine_speed_radps, 0.0) * RADPS_TO_RPM}, t_s)
        self._send(self.torque_sender, {
            "EngineTorqueEst": self.engine_torque_estimate_nm, "ThrottlePos": plant.inputs.throttle_pct,
            "Gear": plant.inputs.gear, "VehicleSpeed": max(out.vehicle_speed_mps, 0.0) * 3.6,
            "SolenoidCurrent": self.coil_sense.current_A(float(plant.actuator.x[0]))}, t_s)
        if self.publishes % self.trans_every == 0:
            self._send(self.trans_sender, {"TransOilTemp": plant.params.actuator.oil_temp_degC}, t_s)
        self.publishes += 1
        if self.params.publish_bench_frame:
            self._send(self.truth_sender, {
                "PressureTrue": out.pressure_bar,
                "SolenoidPressure": solenoid_pressure_bar(plant.actuator.x),
                "TccDutyApplied": plant.inputs.duty_pct}, t_s)
            if self.sensor is not None:
                self._send(self.sensor_sender, {"PressureSensed": self.sensor.sample()}, t_s)
