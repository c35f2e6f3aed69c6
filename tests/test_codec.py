"""Codec: every DBC message round-trips through cantools; E2E CRC and counter are checked on receive."""
import can
import cantools
import pytest
from cantools.autosar.end_to_end import check_profile2_crc
from hypothesis import given, settings
from hypothesis import strategies as st

from tcc_can.codec import (
    DEFAULT_DBC_PATH,
    REJECT_COUNTER_REPEAT,
    REJECT_CRC,
    REJECT_DLC,
    REJECT_SEQUENCE,
    Codec,
    standard_frame,
)

CODEC = Codec.from_dbc()
DB = cantools.database.load_file(DEFAULT_DBC_PATH)


def _payload_signals(message):
    return [s for s in message.signals if not s.name.endswith(("_CRC", "_Counter"))]


def test_matrix_is_500k_11bit_10ms_and_every_frame_e2e_protected():
    assert CODEC.bitrate() == 500_000
    # five control and bench frames, BENCH_PressureSensor, PT_TransStatus and BENCH_Control
    assert len(DB.messages) == 8
    cycles = {"PT_TransStatus": 100, "BENCH_Control": None}  # a temperature: 100 ms; overrides: on event
    for m in DB.messages:
        assert not m.is_extended_frame and m.frame_id < 0x800
        assert (m.cycle_time or None) == cycles.get(m.name, 10)
        assert CODEC.spec(m.name).data_ids is not None


@pytest.mark.parametrize("name", [m.name for m in DB.messages])
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_round_trip_every_message(name, data):
    message = DB.get_message_by_name(name)
    values = {}
    for s in _payload_signals(message):
        steps = data.draw(st.integers(min_value=round((s.minimum - s.offset) / s.scale),
                                      max_value=round((s.maximum - s.offset) / s.scale)))
        values[s.name] = steps * s.scale + s.offset
    sender = CODEC.sender(name)
    receiver = CODEC.receiver([name])
    for counter in range(3):
        frame = sender.build(values)
        assert frame.arbitration_id == message.frame_id and len(frame.data) == message.length
        assert frame.data[1] & 0x0F == counter
        assert check_profile2_crc(frame.data, CODEC.spec(name).data_ids[counter])
        decoded_name, decoded = receiver.decode(frame)
        assert decoded_name == name
        for key, value in values.items():
            assert decoded[key] == pytest.approx(value, abs=message.get_signal_by_name(key).scale / 2)
    assert receiver.stats.accepted == 3 and receiver.stats.rejected == 0


def _frame(name="PT_Speeds", **values):
    return CODEC.sender(name).build({"SlipSpeed": 50.0, "EngineSpeed": 1600.0, "TurbineSpeed": 1550.0, **values})


def test_corrupted_crc_is_rejected():
    frame = _frame()
    data = bytearray(frame.data)
    data[3] ^= 0x10
    receiver = CODEC.receiver(["PT_Speeds"])
    assert receiver.decode(can.Message(arbitration_id=frame.arbitration_id, data=data, is_extended_id=False)) is None
    assert receiver.stats.rejected_by_reason[REJECT_CRC] == 1


def test_wrong_dlc_is_rejected():
    frame = _frame()
    receiver = CODEC.receiver(["PT_Speeds"])
    short = can.Message(arbitration_id=frame.arbitration_id, data=frame.data[:6], is_extended_id=False)
    assert receiver.decode(short) is None
    assert receiver.stats.rejected_by_reason[REJECT_DLC] == 1


def test_repeated_counter_rejected_and_gap_counted_as_lost():
    sender = CODEC.sender("PT_Speeds")
    receiver = CODEC.receiver(["PT_Speeds"], max_delta_counter=2)
    values = {"SlipSpeed": 10.0, "EngineSpeed": 1000.0, "TurbineSpeed": 990.0}
    first = sender.build(values)
    assert receiver.decode(first) is not None
    assert receiver.decode(first) is None  # same counter again: stale frame
    sender.build(values)  # counter 1 lost on the wire
    assert receiver.decode(sender.build(values)) is not None  # counter 2: delta 2 accepted
    for _ in range(3):
        sender.build(values)  # 3, 4, 5 lost
    assert receiver.decode(sender.build(values)) is None  # counter 6: delta 4 > max
    assert receiver.stats.rejected_by_reason[REJECT_COUNTER_REPEAT] == 1
    assert receiver.stats.rejected_by_reason[REJECT_SEQUENCE] == 1
    assert receiver.stats.lost == 1  # counter 1; the jump 2 -> 6 is a wrong sequence, not "3 lost"


def test_unknown_id_ignored_not_rejected():
    receiver = CODEC.receiver(["PT_Speeds"])
    assert receiver.decode(can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False)) is None
    assert receiver.stats.ignored == 1 and receiver.stats.rejected == 0


@settings(max_examples=200, deadline=None)
@given(payload=st.binary(min_size=0, max_size=8), frame_id=st.sampled_from([m.frame_id for m in DB.messages]))
def test_random_payloads_never_raise(payload, frame_id):
    receiver = CODEC.receiver([m.name for m in DB.messages])
    result = receiver.decode(can.Message(arbitration_id=frame_id, data=payload, is_extended_id=False))
    assert result is None or result[0] in {m.name for m in DB.messages}
    assert receiver.stats.accepted + receiver.stats.rejected == 1


def test_out_of_range_and_nan_values_are_clamped_not_fatal():
    sender = CODEC.sender("TCU_Observer")
    frame = sender.build({"PressureEst": 50.0, "PressurePred": float("nan"), "PressureLuen": -40.0})
    _, values = CODEC.receiver(["TCU_Observer"]).decode(frame)
    assert values["PressureEst"] == pytest.approx(32.767)
    assert values["PressurePred"] == 0.0
    assert values["PressureLuen"] == pytest.approx(-32.768)
    assert sender.saturated == 3


@pytest.mark.parametrize("payload", [bytearray(b"\x01\x02\x03"), b"\x04\x05", bytearray(), bytes(8)])
def test_a_sent_frame_is_can_message_of_its_id_data_and_time(payload):
    frame = standard_frame(0x123, payload, 1.25)
    want = can.Message(arbitration_id=0x123, data=payload, is_extended_id=False, timestamp=1.25)
    slots = [name for name in can.Message.__slots__ if name != "__weakref__"]  # a field python-can adds fails here
    assert [(name, getattr(frame, name)) for name in slots] == [(name, getattr(want, name)) for name in slots]
    assert type(frame.data) is bytearray and (frame.data is payload) == isinstance(payload, bytearray)
    built = Codec.from_dbc().sender("PT_Speeds").build({"SlipSpeed": 12.5}, 0.5)
    assert built.timestamp == 0.5 and built.dlc == 8 and not built.is_extended_id and built.is_rx
