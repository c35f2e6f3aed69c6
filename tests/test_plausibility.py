"""Plausibility after E2E, in both nodes: frames with a valid CRC and counter but values no car can have are
rejected (``frames.rejected_by_reason.plausibility``, an E2E ERROR), so the TCU goes to its fail-safe instead of
acting on them; genuine frames are never refused."""
import math
import uuid
from types import SimpleNamespace

import can
import numpy as np
import pytest
from cantools.autosar.end_to_end import apply_profile2_crc

from hil.core.config import ConfigError, load_bench_config
from hil.core.frame_clock import FrameClock
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.core.signal_log import SignalStore
from hil.core.tcu_assembly_with_design import build_tcu_node
from hil.engines.lockstep import run_lockstep
from tcc_can import e2e, messages
from tcc_can.codec import REJECT_PLAUSIBILITY, Codec
from tcc_can.enums import TccMode
from tcc_can.plausibility import DbcRanges
from tcu_emulator.diagnosis import CONFIRMED
from tcu_emulator.plausibility import InputPlausibility, InputPlausibilityLimits

CODEC = Codec.from_dbc()
CFG = load_bench_config()
CYCLE_S = 0.01


def _checker(engine_rpm=2000.0, age_cycles=1):
    last = SimpleNamespace(engine_speed_rpm=engine_rpm, speeds_age_cycles=age_cycles)
    return InputPlausibility(InputPlausibilityLimits(), CODEC, 4, CYCLE_S, last), last


def _speeds(engine, turbine, slip=None):
    return {"SlipSpeed": engine - turbine if slip is None else slip, "EngineSpeed": engine, "TurbineSpeed": turbine}


def _torque(torque=100.0, gear=3, throttle=35.0, speed=60.0):
    # SolenoidCurrent: the coil current read-back the frame also carries (a decoded frame has every signal)
    return {"EngineTorqueEst": torque, "Gear": gear, "ThrottlePos": throttle, "VehicleSpeed": speed,
            "SolenoidCurrent": 0.5}


@pytest.mark.parametrize("values, problem", [
    (_speeds(2080.0, 2000.0), None),
    (_speeds(2080.0, 2000.0, slip=80.6), None),  # 0.6 rpm: the three signals' resolutions, 0.1 + 0.25 + 0.25
    (_speeds(2080.0, 2000.0, slip=80.7), "SlipSpeed 80.7 rpm is not EngineSpeed - TurbineSpeed = 80 rpm"),
    (_speeds(8000.0, 7920.0), "faster than 20000 rpm/s"),  # within the limit, but a jump from 2000 rpm
    (_speeds(16000.0, 15920.0), "EngineSpeed 16000 rpm above 8000 rpm"),
    (_speeds(7990.0, 8000.25), "TurbineSpeed 8000.25 rpm above 8000 rpm"),
    (_speeds(2200.0, 2100.0), None),  # +200 rpm in one cycle: 20,000 rpm/s, the limit
    (_speeds(2200.25, 2100.0), "EngineSpeed 2200.25 rpm after 2000 rpm 1 cycle(s) before: faster than"),
])
def test_speeds_checks(values, problem):
    checker, _ = _checker()
    got = checker.problem(messages.SPEEDS, values)
    assert got == problem if problem is None else problem in got


def test_rate_limit_grows_with_the_cycles_since_the_last_accepted_frame():
    checker, last = _checker(age_cycles=3)
    assert checker.problem(messages.SPEEDS, _speeds(2600.0, 2500.0)) is None  # 600 rpm in 3 cycles
    assert checker.problem(messages.SPEEDS, _speeds(2600.25, 2500.0)) is not None
    last.speeds_age_cycles = 10**6  # nothing accepted yet: any speed within the limits
    assert checker.problem(messages.SPEEDS, _speeds(7999.0, 7900.0)) is None


@pytest.mark.parametrize("values, age, problem", [
    (_torque(), 0, None),
    (_torque(gear=15), 0, "Gear 15 outside 1..4"),
    (_torque(gear=0), 0, "Gear 0 outside 1..4"),
    (_torque(gear=4), 0, None),
    (_torque(throttle=100.5), 0, "ThrottlePos 100.5 % above 100 %"),
    (_torque(speed=260.01), 0, "VehicleSpeed 260.01 km/h above 260 km/h"),
    (_torque(torque=3000.0), 0, "EngineTorqueEst 3000 N m outside [-55, 190] N m at 2000 rpm"),
    (_torque(torque=190.0), 0, None),  # full load 160 N m at 2000 rpm + 30 N m
    (_torque(torque=190.1), 0, "outside [-55, 190] N m at 2000 rpm"),
    (_torque(torque=213.0), 1, None),  # no speeds frame this cycle: the curve's most, 183 + 30 N m
    (_torque(torque=213.1), 1, "outside [-55, 213] N m at an unknown engine speed"),
    (_torque(torque=-55.0), 0, None),  # drag 25 N m + 30 N m
    (_torque(torque=-55.1), 0, "outside [-55, 190] N m"),
])
def test_engine_torque_frame_checks(values, age, problem):
    checker, _ = _checker(age_cycles=age)
    got = checker.problem(messages.ENGINE_TORQUE, values)
    assert got == problem if problem is None else problem in got


def test_envelope_holds_the_idle_governors_reserve():
    checker, _ = _checker()
    assert checker.full_load_torque_nm(0.0) == 60.0 and checker.full_load_torque_nm(600.0) == 155.0
    assert checker.full_load_torque_nm(3250.0) == pytest.approx(177.5)
    assert checker.full_load_torque_nm(9000.0) == 120.0


def test_dbc_ranges_and_value_tables():
    ranges = DbcRanges([CODEC.spec(messages.TCC_COMMAND)])
    ok = {"TccMode": 1, "TccDuty": 100.0, "TargetSlip": 80.0, "GearRequest": 0}  # as decoded: every signal
    assert ranges.problem(messages.TCC_COMMAND, ok) is None
    assert ranges.problem(messages.TCC_COMMAND, {**ok, "GearRequest": 5}) == \
        "TCU_TccCommand.GearRequest 5 outside its DBC range [0, 4]"
    assert ranges.problem(messages.TCC_COMMAND, {**ok, "TccDuty": 100.01}) == \
        "TCU_TccCommand.TccDuty 100.01 outside its DBC range [0, 100]"
    assert ranges.problem(messages.TCC_COMMAND, {**ok, "TccMode": 9}) == \
        "TCU_TccCommand.TccMode 9 is not in its value table (0, 1, 2, 3, 4)"


def test_an_implausible_frame_is_an_e2e_error_counted_as_plausibility():
    receiver = CODEC.receiver([messages.ENGINE_TORQUE], plausibility=_checker()[0].problem)
    sender = CODEC.sender(messages.ENGINE_TORQUE)
    assert receiver.decode(sender.build(_torque(gear=15))) is None
    assert receiver.take_status(messages.ENGINE_TORQUE) == e2e.ERROR
    assert receiver.stats.rejected_by_reason == {REJECT_PLAUSIBILITY: 1} and receiver.stats.accepted == 0
    assert receiver.last_implausibility == "Gear 15 outside 1..4"
    assert receiver.decode(sender.build(_torque())) is not None  # the next frame's counter follows on
    assert receiver.take_status(messages.ENGINE_TORQUE) == e2e.OK


def test_limits_are_checked_when_the_config_is_loaded(tmp_path):
    path = tmp_path / "bench.yaml"
    path.write_text("tcu:\n  plausibility:\n    engine_full_load_speed_rpm: [0, 3000, 2000]\n"
                    "    engine_full_load_torque_nm: [60, 150, 160]\n")
    with pytest.raises(ConfigError, match=r"bench.yaml: tcu.plausibility: engine_full_load_speed_rpm must increase"):
        load_bench_config(str(path))
    path.write_text("tcu:\n  plausibility:\n    engine_speed_max_rpm: 500\n")
    with pytest.raises(ConfigError, match=r"tcu.plausibility.engine_speed_max_rpm: 500.0 outside"):
        load_bench_config(str(path))


# -- spoofed frames on the bus, in lockstep ------------------------------------------------------------------
class SpoofingBus(can.BusABC):
    """A node's bus on which the frames of some messages, in a time window, carry other values with a valid E2E
    CRC and the sender's own counter: a sender whose application is wrong, or a stranger that learned E2E."""

    def __init__(self, bus, clock: FrameClock, window_s, changes):
        self.bus, self.clock, self.window_s, self.changes = bus, clock, window_s, changes
        self.specs = {spec.frame_id: spec for spec in CODEC.specs.values()}
        self.spoofed = 0
        super().__init__(channel=bus.channel_info)

    def send(self, msg, timeout=None):
        spec = self.specs.get(msg.arbitration_id)
        if spec is not None and spec.name in self.changes and \
                self.window_s[0] <= self.clock.node_time_s < self.window_s[1]:
            values = spec.message.decode(msg.data, decode_choices=False, scaling=True)
            values.update(self.changes[spec.name](values))
            raw = spec.message.encode(values, scaling=True, strict=False)
            data = apply_profile2_crc(raw, spec.data_ids[msg.data[1] & 0x0F])
            msg = can.Message(arbitration_id=msg.arbitration_id, data=data, is_extended_id=False,
                              timestamp=msg.timestamp)
            self.spoofed += 1
        self.bus.send(msg, timeout)

    def _recv_internal(self, timeout):
        return self.bus.recv(timeout), True

    def shutdown(self):
        super().shutdown()
        self.bus.shutdown()


SPOOF_WINDOW_S = (3.0, 4.0)
SCENARIO = scenario_from_mapping({"name": "spoofed", "duration_s": 6.0, "gear": 3, "initial_speed_kph": 60,
                                  "initial_slip_rpm": 80, "throttle_pct": 35, "grade_pct": 2.5,
                                  "target_slip_rpm": 80}, "<test>")


def _run_spoofed(changes, on_tcu_side=False):
    """The lockstep loop (as hil.engines.lockstep) with a spoofing bus under the plant (or the TCU)."""
    channel = f"spoof-{uuid.uuid4().hex[:8]}"
    plant_clock, tcu_clock = FrameClock(), FrameClock()
    plant_bus = can.Bus(interface="virtual", channel=channel)
    tcu_bus = can.Bus(interface="virtual", channel=channel)
    if on_tcu_side:
        tcu_bus = spoofer = SpoofingBus(tcu_bus, tcu_clock, SPOOF_WINDOW_S, changes)
    else:
        plant_bus = spoofer = SpoofingBus(plant_bus, plant_clock, SPOOF_WINDOW_S, changes)
    sink = SignalStore()
    plant = build_plant_node(CFG, SCENARIO, plant_bus, CODEC, stamp=plant_clock)
    tcu = build_tcu_node(CFG, SCENARIO, tcu_bus, CODEC, sink, stamp=tcu_clock)
    applied_duty = []
    try:
        plant.publish(0.0)
        for k in range(int(round(SCENARIO.duration_s / CYCLE_S))):
            tcu.cycle(k * CYCLE_S)
            plant.tick(k * CYCLE_S)
            applied_duty.append(plant.plant.inputs.duty_pct)
    finally:
        plant_bus.shutdown()
        tcu_bus.shutdown()
    sink.close()
    return tcu, plant, sink.signals(), spoofer, np.asarray(applied_duty)


SPOOFS = {  # each as the issue measured it (before these checks: 100 % duty, estimates to 35 bar, CONFIRMED)
    "gear 15": {messages.ENGINE_TORQUE: lambda v: {"Gear": 15}},
    "16,000 rpm": {messages.SPEEDS: lambda v: {"EngineSpeed": 16000.0, "TurbineSpeed": 16000.0 - v["SlipSpeed"]}},
    "3,000 N m": {messages.ENGINE_TORQUE: lambda v: {"EngineTorqueEst": 3000.0}},
    "slip not engine - turbine": {messages.SPEEDS: lambda v: {"SlipSpeed": v["SlipSpeed"] + 200.0}},
}


@pytest.mark.parametrize("name", SPOOFS)
def test_spoofed_e2e_valid_frames_put_the_tcu_in_its_failsafe(name):
    tcu, _, signals, spoofer, _ = _run_spoofed(SPOOFS[name])
    assert spoofer.spoofed == 100  # one frame a cycle for 1 s, each with a valid CRC and counter
    assert dict(tcu.receiver.stats.rejected_by_reason) == {REJECT_PLAUSIBILITY: 100}
    t, mode, duty = signals["t_s"], signals["mode"], signals["duty_pct"]
    # INVALID after the 2nd error (max_error_state_valid 1): the clutch open from the 2nd spoofed frame on
    held = (t >= SPOOF_WINDOW_S[0] + 0.015) & (t < SPOOF_WINDOW_S[1])
    assert (mode[held] == TccMode.OPEN).all() and (duty[held] == 0.0).all()
    assert tcu.failsafe_entries == 1
    assert duty.max() < 80.0 and TccMode.LOCK not in set(mode)  # no lock-up, no 100 % command
    assert np.all(np.abs(signals["pressure_est_bar"][t >= 1.0]) < 1.0)  # estimates stay physical
    assert tcu.monitor is not None and tcu.monitor.state != CONFIRMED  # no false actuator fault
    assert tcu.monitor.summary()["confirmed_at_s"] is None
    # back in slip control after the spoofing: VALID at the 4th good frame
    after = t >= SPOOF_WINDOW_S[1] + 0.05
    assert (mode[after] == TccMode.SLIP_CONTROL).all()
    assert abs(signals["slip_rpm"][-1] - 80.0) < 1.0


@pytest.mark.parametrize("change, why", [
    (lambda v: {"TccDuty": 150.0}, "TCU_TccCommand.TccDuty 150 outside its DBC range [0, 100]"),
    (lambda v: {"TccMode": 9, "TccDuty": 95.0}, "TCU_TccCommand.TccMode 9 is not in its value table"),
])
def test_the_plant_refuses_an_implausible_command(change, why):
    """The plant keeps the last plausible command and after its 0.1 s command timeout opens the clutch."""
    _, plant, _, spoofer, applied = _run_spoofed({messages.TCC_COMMAND: change}, on_tcu_side=True)
    assert spoofer.spoofed == 100
    assert dict(plant.receiver.stats.rejected_by_reason) == {REJECT_PLAUSIBILITY: 100}
    assert plant.receiver.last_implausibility.startswith(why)
    k0 = int(SPOOF_WINDOW_S[0] / CYCLE_S)
    assert applied[k0 - 1] > 50.0 and np.all(applied[k0:k0 + 10] == applied[k0 - 1])  # the last one held
    assert np.all(applied[k0 + 11:k0 + 100] == 0.0)  # then 0 % (clutch open), never 150 or 95 %


@pytest.mark.parametrize("scenario", ["paper-combined", "faults-e2e"])
def test_genuine_frames_are_never_refused(scenario):
    """The bench's scenarios: no plausibility reject (faults-e2e keeps its 10 CRC, 3 DLC, 10 repeat, 6 sequence)."""
    summary = run_lockstep(CFG, load_scenario(scenario), None, write_files=False).summary
    assert REJECT_PLAUSIBILITY not in summary["frames"]["rejected_by_reason"]
    if scenario == "faults-e2e":
        assert summary["frames"]["rejected_by_reason"] == {"crc": 10, "dlc": 3, "counter_repeat": 10, "sequence": 6}
    else:
        assert summary["frames"]["rejected"] == 0
    assert math.isfinite(summary["pressure_error_bar"]["rms"])
