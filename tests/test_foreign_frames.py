"""Frames that are not the bench's are never decoded as ours and are counted by reason: extended (29-bit)
IDs, 11-bit IDs outside the DBC, and frames of a node's own messages sent by someone else on the bus."""
import uuid

import can
import pytest

from hil.core.config import load_bench_config
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import load_scenario
from hil.core.signal_log import SignalStore
from hil.core.tcu_assembly_with_design import build_tcu_node
from hil.engines.lockstep import run_lockstep
from tcc_can import messages
from tcc_can.codec import IGNORE_EXTENDED_ID, IGNORE_OWN_ID, IGNORE_UNKNOWN_ID, Codec

CODEC = Codec.from_dbc()
CFG = load_bench_config()


def _extended(msg: can.Message) -> can.Message:
    return can.Message(arbitration_id=msg.arbitration_id, data=msg.data, is_extended_id=True)


@pytest.mark.parametrize("frame_id", [0x100, 0x110, 0x1FFFF100])
def test_receiver_ignores_extended_frames_whatever_their_low_bits(frame_id):
    receiver = CODEC.receiver([messages.SPEEDS, messages.ENGINE_TORQUE])
    frame = CODEC.sender(messages.SPEEDS).build({"SlipSpeed": 80.0, "EngineSpeed": 2000.0, "TurbineSpeed": 1920.0})
    assert receiver.decode(can.Message(arbitration_id=frame_id, data=frame.data, is_extended_id=True)) is None
    assert receiver.stats.ignored_by_reason == {IGNORE_EXTENDED_ID: 1}
    assert receiver.stats.accepted == receiver.stats.rejected == 0
    assert receiver.take_status(messages.SPEEDS) == "NONEWDATA"  # not even a frame for the E2E window
    assert receiver.decode(frame) is not None  # the same payload as an 11-bit frame is ours


def test_receiver_counts_unknown_and_own_ids_but_not_the_other_nodes_messages():
    receiver = CODEC.receiver([messages.TCC_COMMAND], sends=messages.PLANT_SENDS)
    for frame_id, n in ((0x555, 2), (CODEC.spec(messages.SPEEDS).frame_id, 1),
                        (CODEC.spec(messages.OBSERVER).frame_id, 3)):
        for _ in range(n):
            assert receiver.decode(can.Message(arbitration_id=frame_id, data=bytes(8), is_extended_id=False)) is None
    assert receiver.stats.ignored_by_reason == {IGNORE_UNKNOWN_ID: 2, IGNORE_OWN_ID: 1}  # TCU_Observer: not counted
    assert receiver.stats.ignored == 6 and receiver.stats.rejected == 0


def test_tcu_node_ignores_a_29_bit_frame_with_a_bench_id():
    channel = f"foreign-{uuid.uuid4().hex[:8]}"
    scenario = load_scenario("slip-steps")
    with can.Bus(interface="virtual", channel=channel) as tcu_bus, \
            can.Bus(interface="virtual", channel=channel) as stranger:
        tcu = build_tcu_node(CFG, scenario, tcu_bus, CODEC, SignalStore())
        speeds = CODEC.sender(messages.SPEEDS).build({"SlipSpeed": 80.0, "EngineSpeed": 2000.0,
                                                      "TurbineSpeed": 1920.0})
        torque = CODEC.sender(messages.ENGINE_TORQUE).build({"EngineTorqueEst": 100.0, "ThrottlePos": 35.0,
                                                             "Gear": 3, "VehicleSpeed": 60.0})
        for frame in (speeds, torque):
            stranger.send(_extended(frame))
        stranger.send(can.Message(arbitration_id=0x7AB, data=bytes(8), is_extended_id=False))
        stranger.send(CODEC.sender(messages.TCC_COMMAND).build({"TccMode": 1, "TccDuty": 100.0, "TargetSlip": 0.0}))
        tcu.cycle(0.0)
        stats = tcu.receiver.stats
        assert stats.ignored_by_reason == {IGNORE_EXTENDED_ID: 2, IGNORE_UNKNOWN_ID: 1, IGNORE_OWN_ID: 1}
        assert stats.accepted == 0
        assert tcu.inputs.engine_speed_rpm == 0.0 and tcu.inputs.gear == 0  # nothing taken from them
        assert {m.state for m in tcu.e2e.values()} == {"NODATA"}
        for frame in (speeds, torque):  # the same frames with 11-bit IDs are the plant's
            stranger.send(frame)
        tcu.cycle(0.01)
        assert stats.accepted == 2 and tcu.inputs.engine_speed_rpm == 2000.0 and tcu.inputs.gear == 3


def test_plant_node_ignores_a_29_bit_command_with_the_tcu_id():
    channel = f"foreign-{uuid.uuid4().hex[:8]}"
    with can.Bus(interface="virtual", channel=channel) as plant_bus, \
            can.Bus(interface="virtual", channel=channel) as stranger:
        node = build_plant_node(CFG, load_scenario("slip-steps"), plant_bus, CODEC)
        command = CODEC.sender(messages.TCC_COMMAND).build({"TccMode": 1, "TccDuty": 80.0, "TargetSlip": 80.0})
        stranger.send(_extended(command))
        node.receive_commands(0.0)
        assert node.plant.inputs.duty_pct == 0.0
        assert node.receiver.stats.ignored_by_reason == {IGNORE_EXTENDED_ID: 1}
        stranger.send(command)
        node.receive_commands(0.01)
        assert node.plant.inputs.duty_pct == 80.0


def test_summary_counts_ignored_frames_by_reason():
    summary = run_lockstep(CFG, load_scenario("slip-steps").__class__(name="short", duration_s=0.5), None).summary
    assert summary["frames"]["ignored_by_reason"] == {IGNORE_UNKNOWN_ID: 0, IGNORE_EXTENDED_ID: 0, IGNORE_OWN_ID: 0}
