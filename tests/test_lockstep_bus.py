"""The in-process lockstep bus: python-can ``virtual``'s delivery (order, copies, timestamps, filters) without
its per-receiver deep copy and thread-safe queue, and lockstep runs on it identical to runs on ``virtual``."""
import dataclasses
import uuid

import can
import numpy as np
import pytest

from hil.core.bus import LockstepChannel, received_copy
from hil.core.config import load_bench_config
from hil.core.scenario import load_scenario
from hil.engines.lockstep import run_lockstep

CFG = load_bench_config(None)


def _frames(n):
    return [can.Message(arbitration_id=0x100 + i, data=bytes([i, 255 - i, i]), is_extended_id=i == 2,
                        timestamp=0.01 * i, is_remote_frame=False) for i in range(n)]


def _virtual_pair():
    channel = f"test-{uuid.uuid4().hex[:8]}"
    return [can.Bus(interface="virtual", channel=channel, receive_own_messages=False, preserve_timestamps=True)
            for _ in range(3)], channel


def test_delivers_as_python_can_virtual_does():
    lockstep = LockstepChannel("ch-a")
    ours = [lockstep.open() for _ in range(3)]
    theirs, channel = _virtual_pair()
    try:
        for bus_set in (ours, theirs):
            for msg in _frames(4):
                bus_set[0].send(msg)
            bus_set[1].send(can.Message(arbitration_id=0x200, data=b"\x01", is_extended_id=False, timestamp=0.5))
        for i, n in ((1, 4), (2, 5)):  # handle 1 sent the fifth frame itself
            got = [ours[i].recv(0.0) for _ in range(n)]
            want = [theirs[i].recv(0.0) for _ in range(n)]
            for a, b in zip(got, want):
                assert a.equals(b, timestamp_delta=0, check_channel=False) and a.is_rx and b.is_rx
                assert a.channel == "ch-a" and b.channel == channel
            assert ours[i].recv(0.0) is None and theirs[i].recv(0.0) is None
        # the sender gets nothing of its own, the other handle only the other's frame
        assert [m.arbitration_id for m in iter(lambda: ours[0].recv(0.0), None)] == [0x200]
    finally:
        for bus in ours + theirs:
            bus.shutdown()


def test_each_receiver_has_its_own_copy():
    lockstep = LockstepChannel("ch-b")
    a, b, c = lockstep.open(), lockstep.open(), lockstep.open()
    sent = can.Message(arbitration_id=0x100, data=bytearray(b"\x00\x01"), is_extended_id=False)
    a.send(sent)
    got_b, got_c = b.recv(), c.recv()
    got_b.data[0] = 0xAA
    got_b.channel = None  # the CAN log does this to the frames it logs
    assert got_c.data == bytearray(b"\x00\x01") and sent.data == bytearray(b"\x00\x01")
    assert got_c.channel == "ch-b" and got_b is not got_c


@pytest.mark.parametrize("fields", [
    {"arbitration_id": 0x100, "data": b"\x01\x02", "is_extended_id": False, "timestamp": 0.25, "is_rx": False},
    {"arbitration_id": 0x1ABCDEF, "data": bytearray(64), "is_fd": True, "bitrate_switch": True,
     "error_state_indicator": True, "channel": "can7", "timestamp": 1.5},
    {"arbitration_id": 0x7FF, "is_remote_frame": True, "dlc": 4, "is_extended_id": False},
    {"arbitration_id": 0, "is_error_frame": True, "data": b"\x00" * 8, "dlc": 8},
    {"arbitration_id": 0x123, "data": b"\x05", "dlc": 3, "is_extended_id": False},  # a dlc that is not len(data)
])
def test_a_received_copy_is_can_message_built_from_the_frame(fields):
    msg = can.Message(**fields)
    copy = received_copy(msg, "ch-x")
    want = can.Message(timestamp=msg.timestamp, arbitration_id=msg.arbitration_id,
                       is_extended_id=msg.is_extended_id, is_remote_frame=msg.is_remote_frame,
                       is_error_frame=msg.is_error_frame, channel="ch-x", dlc=msg.dlc, data=bytearray(msg.data),
                       is_fd=msg.is_fd, is_rx=True, bitrate_switch=msg.bitrate_switch,
                       error_state_indicator=msg.error_state_indicator)
    slots = [name for name in can.Message.__slots__ if name != "__weakref__"]  # a field python-can adds fails here
    assert [(name, getattr(copy, name)) for name in slots] == [(name, getattr(want, name)) for name in slots]
    assert type(copy.data) is bytearray and copy.data is not msg.data


def test_filters_and_shutdown():
    lockstep = LockstepChannel("ch-c")
    a, b = lockstep.open(), lockstep.open()
    b.set_filters([{"can_id": 0x100, "can_mask": 0x7FF, "extended": False}])
    for msg in _frames(3):
        a.send(msg)
    assert [m.arbitration_id for m in iter(lambda: b.recv(0.0), None)] == [0x100]
    b.shutdown()
    assert lockstep.handles == [a]
    a.send(_frames(1)[0])  # nobody left to receive it: no error, as on virtual
    with pytest.raises(can.CanOperationError):
        b.recv(0.0)
    with pytest.raises(can.CanOperationError):
        b.send(_frames(1)[0])


class _Frames(can.Listener):
    def __init__(self):
        self.frames = []

    def on_message_received(self, msg):
        self.frames.append((msg.timestamp, msg.arbitration_id, msg.is_extended_id, bytes(msg.data), msg.is_rx))


def _wall_clock_free(summary):
    out = dict(summary)
    out.pop("bus")
    out["timing"] = {k: v for k, v in summary["timing"].items() if k != "compute_us"}
    out.pop("plant", None)  # its timing is wall clock too
    return out


@pytest.mark.parametrize("scenario_name, duration_s", [("faults-e2e", 3.0), ("configs/reliability/flood.yaml", 3.3)])
def test_lockstep_run_same_frames_in_the_same_order_as_on_virtual(scenario_name, duration_s):
    """Drops, corrupt CRCs (faults-e2e to 3 s) and a foreign flood (a third handle on the channel): every frame
    the TCU's log sees, in the same order with the same contents, and the same signals and summary."""
    scenario = dataclasses.replace(load_scenario(scenario_name), duration_s=duration_s)
    runs = {}
    for bus in ("lockstep", "virtual"):
        frames = _Frames()
        result = run_lockstep(CFG, scenario, None, bench_listener=frames, bus=bus)
        runs[bus] = (frames.frames, result)
    (ours, ours_run), (theirs, theirs_run) = runs["lockstep"], runs["virtual"]
    assert len(ours) > 100 * duration_s * 5 and ours == theirs
    assert ours_run.summary["bus"].startswith("lockstep:") and theirs_run.summary["bus"].startswith("virtual:")
    assert _wall_clock_free(ours_run.summary) == _wall_clock_free(theirs_run.summary)
    assert ours_run.signals.keys() == theirs_run.signals.keys()
    for key, values in ours_run.signals.items():
        np.testing.assert_array_equal(values, theirs_run.signals[key], err_msg=key)
    if scenario.floods:
        assert ours_run.summary["faults_injected"]["FLOOD:flood"] > 0


def test_unknown_lockstep_bus_is_refused():
    with pytest.raises(ValueError, match="lockstep bus 'vcan0'"):
        run_lockstep(CFG, load_scenario("slip-steps"), None, bus="vcan0")
