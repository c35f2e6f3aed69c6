"""Warnings in summary.json (always a list of one-line strings) and on the console: rejects or fail-safe entries
without injected faults, implausible frames, frames of other senders, lost frames beyond the injected faults;
hil test-scenarios fails a scenario on the same surprises."""
import dataclasses
import uuid

import can
import pytest

from hil.commands.common import print_summary
from hil.core.checks import bench_checks
from hil.core.config import load_bench_config
from hil.core.faults import Fault
from hil.core.recorder import frame_statistics
from hil.core.run_warnings import run_warnings
from hil.core.scenario import load_scenario, scenario_from_mapping
from hil.core.signal_log import SignalStore
from hil.core.summary import RunFacts, build_summary
from hil.core.tcu_assembly_with_design import build_tcu_node
from hil.engines.lockstep import run_lockstep
from tcc_can import messages
from tcc_can.codec import Codec

CLEAN = {"tx": 10, "rx": 10, "rejected": 0, "rejected_by_reason": {}, "lost": 0, "saturated": 0,
         "ignored_by_reason": {"unknown_id": 0, "extended_id": 0, "own_id": 0}}


def _frames(**changes):
    frames = {**CLEAN, **changes}
    frames["rejected"] = sum(frames["rejected_by_reason"].values())
    return frames


@pytest.mark.parametrize("mode, frames, e2e, faults, expected", [
    ("lockstep", CLEAN, {"failsafe_entries": 0}, {}, []),
    ("realtime", _frames(rejected_by_reason={"crc": 1636, "counter_repeat": 4}), {"failsafe_entries": 3}, {},
     ["1640 frames rejected (counter_repeat 4, crc 1636) in a run that injected no faults: a faulty or foreign "
      "sender on the bus?",
      "3 fail-safe entries (clutch opened: the TCU's inputs went bad) in a run that injected no faults"]),
    ("lockstep", _frames(rejected_by_reason={"crc": 10, "dlc": 3}), {"failsafe_entries": 4}, {"PT_Speeds:drop": 30},
     []),  # faults-e2e: what its faults make
    ("lockstep", _frames(rejected_by_reason={"crc": 10, "plausibility": 2}), None, {"PT_Speeds:corrupt_crc": 10},
     ["2 frames rejected as implausible (E2E-valid values no car can have): a faulty or foreign sender on the bus?"]),
    ("realtime", _frames(ignored_by_reason={"unknown_id": 5, "extended_id": 2, "own_id": 0}), None, {},
     ["7 frames on the bench's bus that are not the bench's (extended_id 2, unknown_id 5): another sender is on "
      "the bus"]),
    ("replay", _frames(ignored_by_reason={"unknown_id": 5, "extended_id": 0, "own_id": 0}), None, {}, []),
    ("realtime", _frames(ignored_by_reason={"unknown_id": 900}), None, {"FLOOD:flood": 900}, []),
    ("realtime", _frames(lost=3), None, {}, ["3 frames lost (E2E counter gaps)"]),
    ("lockstep", _frames(lost=10), None, {"PT_Speeds:drop": 30, "PT_EngineTorque:corrupt_crc": 10}, []),
    ("lockstep", _frames(lost=12), None, {"PT_EngineTorque:corrupt_crc": 10},
     ["12 frames lost (E2E counter gaps), 10 frames affected by injected faults"]),
])
def test_warnings(mode, frames, e2e, faults, expected):
    assert run_warnings(mode, frames, e2e, faults) == expected


def test_a_clean_run_has_an_empty_warnings_list_and_every_bench_check_passes():
    scenario = load_scenario("slip-steps")
    summary = run_lockstep(load_bench_config(), dataclasses.replace(scenario, duration_s=1.0), None,
                           write_files=False).summary
    assert summary["warnings"] == []
    assert list(summary)[-1] == "warnings"
    checks = dict(bench_checks(summary, scenario))
    assert set(checks) == {"run completed", "estimates finite", "no frame rejected", "no fail-safe entry",
                           "no implausible frame", "no frame of another sender"}
    assert set(checks.values()) == {None}


def test_a_stranger_on_the_bus_is_a_warning_in_the_summary_and_on_the_console(capsys):
    """A TCU that saw 29-bit frames, an unknown ID and implausible frames: summary.json says so, print_summary
    prints each warning on stderr, and the bench's checks fail the scenario."""
    codec, cfg = Codec.from_dbc(), load_bench_config()
    scenario = scenario_from_mapping({"name": "stranger", "duration_s": 0.05}, "<test>")
    channel = f"stranger-{uuid.uuid4().hex[:8]}"
    with can.Bus(interface="virtual", channel=channel) as bus, can.Bus(interface="virtual", channel=channel) as x:
        sink = SignalStore()
        tcu = build_tcu_node(cfg, scenario, bus, codec, sink)
        torque = codec.sender(messages.ENGINE_TORQUE)
        for _ in range(3):
            x.send(torque.build({"EngineTorqueEst": 3000.0, "ThrottlePos": 35.0, "Gear": 3, "VehicleSpeed": 60.0}))
        x.send(can.Message(arbitration_id=0x100, data=bytes(8), is_extended_id=True))
        x.send(can.Message(arbitration_id=0x6A0, data=bytes(8), is_extended_id=False))
        for k in range(5):
            tcu.cycle(k * 0.01)
        sink.close()
    facts = RunFacts(scenario="stranger", mode="lockstep", bus="virtual", duration_s=0.05,
                     timing={"period_us": {"p50": 1e4, "p99": 1e4, "max": 1e4}, "deadline_misses": 0},
                     frames=frame_statistics(tcu.tx_frames, [tcu.receiver.stats]), e2e=tcu.e2e_summary())
    summary = build_summary(facts, sink.signals())
    assert summary["warnings"] == [
        "3 frames rejected (plausibility 3) in a run that injected no faults: a faulty or foreign sender on the bus?",
        "2 frames on the bench's bus that are not the bench's (extended_id 1, unknown_id 1): another sender is on "
        "the bus"]
    print_summary(summary, "DIR")
    err = capsys.readouterr().err
    assert err.splitlines() == [f"warning: {w}" for w in summary["warnings"]]
    failed = {name: why for name, why in bench_checks(summary, scenario) if why}
    assert failed == {"no frame rejected": "3 frames rejected without injected faults ({'plausibility': 3})",
                      "no implausible frame": "3 frames rejected as implausible (no injected fault makes one)",
                      "no frame of another sender": "2 frames on the bus that are not the bench's "
                                                    "({'unknown_id': 1, 'extended_id': 1, 'own_id': 0})"}


def test_a_flood_fault_expects_foreign_frames():
    scenario = dataclasses.replace(load_scenario("slip-steps"), faults=(Fault("PT_Speeds", "flood", 1.0, 2.0),))
    summary = {"interrupted": False, "pressure_error_bar": {"rms": 0.1, "predictor": {"rms": 0.1}},
               "frames": _frames(ignored_by_reason={"unknown_id": 500}), "e2e": {"failsafe_entries": 0}}
    assert "no frame of another sender" not in dict(bench_checks(summary, scenario))
