"""Fault injection on the bench wire and the TCU's E2E supervision reacting to it (lockstep, simulated clock)."""
import collections

import can
import numpy as np
import pytest
from cantools.autosar.end_to_end import check_profile2_crc

from hil.core.config import ConfigError, load_bench_config
from hil.core.faults import Fault, FaultInjectingBus, frames_dropped, injected_faults
from hil.core.frame_clock import FrameClock
from hil.core.scenario import scenario_from_mapping
from hil.engines.lockstep import run_lockstep
from tcc_can import e2e
from tcc_can.codec import Codec
from tcc_can.enums import TccMode
from tcu_emulator.node import E2E_STATE_CODES

CODEC = Codec.from_dbc()
CFG = load_bench_config()
VALUES = {"SlipSpeed": 10.0, "EngineSpeed": 1000.0, "TurbineSpeed": 990.0}


class WireBus(can.BusABC):
    """A fake bus, as cantools' tests make one: what is sent lands in ``sent``; ``recv`` serves ``incoming``."""

    def __init__(self):
        self.sent: list[can.Message] = []
        self.incoming: collections.deque = collections.deque()
        self.channel_info = "wire"
        super().__init__(channel="wire")

    def send(self, msg, timeout=None):
        self.sent.append(msg)

    def _recv_internal(self, timeout):
        return (self.incoming.popleft() if self.incoming else None), True


def wire(kind, n_frames=4, every_n=1):
    """Send ``n_frames`` PT_Speeds frames at t = 0, 0.01, ... through a FaultInjectingBus with a fault active
    from t = 0.015 s; return the receiver's check status per frame slot (what the TCU's state machine is fed),
    the fault bus and the receiver."""
    clock = FrameClock()
    inner = WireBus()
    bus = FaultInjectingBus(inner, (Fault("PT_Speeds", kind, 0.015, 1.0, every_n),), CODEC, clock)
    sender, receiver = CODEC.sender("PT_Speeds"), CODEC.receiver(["PT_Speeds"])
    statuses = []
    for k in range(n_frames):
        seen = len(inner.sent)
        sender.send(bus, VALUES, clock(0.01 * k))
        for frame in inner.sent[seen:]:
            receiver.decode(frame)
        statuses.append(receiver.take_status("PT_Speeds"))
    bus.shutdown()
    return statuses, bus, receiver


@pytest.mark.parametrize("kind, status, reason", [
    ("drop", e2e.NONEWDATA, None),
    ("corrupt_crc", e2e.ERROR, "crc"),
    ("wrong_dlc", e2e.ERROR, "dlc"),
    ("repeat_frame", e2e.REPEATED, "counter_repeat"),
    ("skip_counter", e2e.WRONGSEQUENCE, "sequence"),
])
def test_each_fault_kind_reaches_the_receiver_as_its_e2e_status(kind, status, reason):
    statuses, injector, receiver = wire(kind)
    assert statuses[:2] == [e2e.OK, e2e.OK]  # before the window
    assert statuses[2] == status
    assert injector.injected == {f"PT_Speeds:{kind}": 2}
    if reason is not None:
        assert receiver.stats.rejected_by_reason[reason] >= 1


def test_the_fault_bus_puts_on_the_wire_what_the_fault_leaves_and_the_counter_runs_on():
    """A drop in [0.015, 0.035) s: the frames of 0.02 and 0.03 s never reach the wire, the next one carries
    counter 4 (the sender counted the lost ones); frames of other messages and received ones pass as they are."""
    clock = FrameClock()
    inner = WireBus()
    bus = FaultInjectingBus(inner, (Fault("PT_Speeds", "drop", 0.015, 0.035),), CODEC, clock)
    speeds, command = CODEC.sender("PT_Speeds"), CODEC.sender("TCU_TccCommand")
    for k in range(5):
        speeds.send(bus, VALUES, clock(0.01 * k))
        command.send(bus, {"TccMode": 1, "TccDuty": 60.0, "TargetSlip": 80.0}, clock(0.01 * k))
    on_wire = [(m.timestamp, m.data[1] & 0x0F) for m in inner.sent if m.arbitration_id == CODEC.spec("PT_Speeds").frame_id]
    assert on_wire == [(0.0, 0), (0.01, 1), (0.04, 4)]
    assert sum(m.arbitration_id == CODEC.spec("TCU_TccCommand").frame_id for m in inner.sent) == 5
    assert bus.injected == {"PT_Speeds:drop": 2} and bus.dropped == 2
    assert injected_faults(bus, inner) == {"PT_Speeds:drop": 2} and frames_dropped(bus, inner) == 2
    received = can.Message(arbitration_id=0x123, data=b"\x01", timestamp=7.0)
    inner.incoming.append(received)
    assert bus.recv(timeout=0.0) is received and bus.recv(timeout=0.0) is None
    bus.shutdown()
    assert inner._is_shutdown  # the wrapper shuts down what it wraps


def test_the_can_log_holds_the_wire_faulty_frames_included(tmp_path):
    """The TCU's own frames in can.blf are those on the wire: none in a drop window, a bad CRC where one
    was corrupted (every other command frame in 1.0-1.2 s: 10 frames)."""
    scenario = scenario_from_mapping({"name": "tcu-faults", "duration_s": 2.0, "faults": [
        {"message": "TCU_TccCommand", "kind": "drop", "from_s": 0.5, "to_s": 0.8},
        {"message": "TCU_TccCommand", "kind": "corrupt_crc", "from_s": 1.0, "to_s": 1.2, "every_n": 2}]}, "<test>")
    summary = run_lockstep(CFG, scenario, str(tmp_path)).summary
    spec = CODEC.spec("TCU_TccCommand")
    commands = [m for m in can.BLFReader(str(tmp_path / "can.blf")) if m.arbitration_id == spec.frame_id]
    times = np.array([m.timestamp for m in commands])
    assert len(commands) == 200 - 30 and not ((times > 0.5 - 1e-6) & (times < 0.8 - 1e-6)).any()
    bad = [round(m.timestamp, 2) for m in commands
           if not check_profile2_crc(m.data, spec.data_ids[m.data[1] & 0x0F])]
    assert bad == [round(1.0 + 0.02 * i, 2) for i in range(10)]
    assert summary["faults_injected"] == {"TCU_TccCommand:corrupt_crc": 10, "TCU_TccCommand:drop": 30}
    # 6 messages a cycle, PT_TransStatus every 10th, the plant's first 5, minus drops
    assert summary["frames"]["tx"] == 6 * 200 + 20 + 5 - 30


def test_every_n_affects_every_nth_frame_in_the_window():
    statuses, injector, _ = wire("corrupt_crc", n_frames=8, every_n=3)
    assert statuses == [e2e.OK, e2e.OK, e2e.ERROR, e2e.OK, e2e.OK, e2e.ERROR, e2e.OK, e2e.OK]
    assert injector.injected["PT_Speeds:corrupt_crc"] == 2


@pytest.mark.parametrize("faults, fragment", [
    ([{"message": "PT_Speeds", "kind": "melt", "from_s": 1, "to_s": 2}], "faults[0].kind: 'melt' is not one of"),
    ([{"message": "PT_Speeds", "kind": "drop", "from_s": 2, "to_s": 1}], "faults[0].to_s: must be after from_s"),
    ([{"message": "PT_Speeds", "kind": "drop", "from_s": 1}], "faults[0].to_s: missing"),
    ([{"message": "PT_Speeds", "kind": "drop", "from_s": 1, "to_s": 2, "every": 2}], "faults[0].every: unknown key"),
    ("drop", "faults: expected a list"),
])
def test_bad_fault_entries_are_named(faults, fragment):
    with pytest.raises(ConfigError, match=None) as err:
        scenario_from_mapping({"name": "f", "faults": faults}, "sc.yaml")
    assert str(err.value).startswith("sc.yaml: ") and fragment in str(err.value)


def test_unknown_message_is_named_when_the_bench_is_built():
    scenario = scenario_from_mapping({"name": "f", "duration_s": 0.1, "faults": [
        {"message": "PT_Nope", "kind": "drop", "from_s": 0, "to_s": 1}]}, "sc.yaml")
    with pytest.raises(ConfigError, match=r"sc.yaml: faults\[0\].message: 'PT_Nope' is not in the DBC"):
        run_lockstep(CFG, scenario, None)


def _run(faults, duration_s=3.0):
    # as slip-steps: 3rd gear, 35 % throttle up a 2.5 % grade, so the clutch carries ~2/3 of the torque
    scenario = scenario_from_mapping({"name": "faults", "duration_s": duration_s, "gear": 3,
                                      "throttle_pct": [[0, 35]], "grade_pct": [[0, 2.5]],
                                      "initial_slip_rpm": 80, "target_slip_rpm": [[0, 80]],
                                      "faults": faults}, "<test>")
    result = run_lockstep(CFG, scenario, None)
    return result.summary, result.signals


def _first(signals, mask, after_s):
    t = signals["t_s"]
    return float(t[mask & (t >= after_s)][0])


def test_lost_speeds_frame_sends_the_tcu_to_fail_safe_and_back():
    summary, signals = _run([{"message": "PT_Speeds", "kind": "drop", "from_s": 1.0, "to_s": 1.3}])
    state = signals["e2e_speeds_state"]
    mode = signals["mode"]
    # the last frame before the gap is published at 0.99 s; 5 cycles without one (1.00 .. 1.04) -> INVALID
    assert _first(signals, state == E2E_STATE_CODES[e2e.INVALID], 0.5) == pytest.approx(1.04)
    assert _first(signals, mode == TccMode.OPEN, 0.5) == pytest.approx(1.04)  # fail-safe: clutch open
    # frames again from 1.30: one wrong sequence (the counter jumped), then 4 good ones -> VALID at 1.34
    assert _first(signals, state == E2E_STATE_CODES[e2e.VALID], 1.1) == pytest.approx(1.34)
    assert _first(signals, mode == TccMode.SLIP_CONTROL, 1.1) == pytest.approx(1.34)
    assert summary["faults_injected"] == {"PT_Speeds:drop": 30}
    assert summary["e2e"]["failsafe_entries"] == 1
    assert summary["e2e"]["messages"]["PT_Speeds"]["cycles_by_state"]["INVALID"] == 30
    assert summary["e2e"]["messages"]["PT_EngineTorque"]["cycles_by_state"]["INVALID"] == 0
    assert summary["frames"]["rejected_by_reason"] == {"sequence": 1}
    # the observers held their estimate while the inputs were invalid
    est = signals["pressure_est_bar"]
    held = (signals["t_s"] >= 1.04) & (signals["t_s"] < 1.34)
    assert np.ptp(est[held]) == 0.0
    # and the loop recovers: the slip is back near its target a second later
    late = signals["t_s"] >= 2.5
    assert np.sqrt(np.mean((signals["slip_rpm"][late] - 80.0) ** 2)) < 5.0


def test_corrupted_torque_frames_are_rejected_and_counted():
    summary, signals = _run([{"message": "PT_EngineTorque", "kind": "corrupt_crc", "from_s": 2.0, "to_s": 2.2,
                           "every_n": 2}])
    injected = summary["faults_injected"]["PT_EngineTorque:corrupt_crc"]
    assert injected == 10  # of the 20 frames in [2.0, 2.2) s every other: 2.00, 2.02, ... 2.18
    assert summary["frames"]["rejected_by_reason"]["crc"] == injected
    state = signals["e2e_torque_state"]
    assert _first(signals, state == E2E_STATE_CODES[e2e.INVALID], 1.5) == pytest.approx(2.02)  # 2 errors in 6
    assert summary["e2e"]["failsafe_entries"] == 1


def test_a_lost_tcu_command_stops_the_plant_applying_old_duty():
    """Faults on what the TCU sends: the plant's command timeout (0.1 s) opens the clutch."""
    summary, signals = _run([{"message": "TCU_TccCommand", "kind": "drop", "from_s": 1.0, "to_s": 1.5}])
    assert summary["faults_injected"] == {"TCU_TccCommand:drop": 50}
    t = signals["t_s"]
    slip = signals["slip_rpm"]
    before = slip[(t > 0.8) & (t < 1.0)]
    during = slip[(t > 1.3) & (t < 1.5)]
    assert np.max(np.abs(before - 80.0)) < 5.0
    assert np.mean(during) > 110.0  # the clutch opened: towards the converter's own slip (~135 rpm here)
