"""The compiled codec against its oracle, cantools: for every message of the DBC (whatever frames it holds),
random physical values give byte-identical frames to ``db.encode_message`` + ``cantools.autosar`` E2E, decode
to identical values (and types), and get identical E2E verdicts on valid, corrupted-CRC and wrong-counter
frames. A synthetic DBC covers what the bench's does not use (Motorola byte order, integer scaling with an
offset, a float signal, a multiplexed message coded by cantools itself)."""
import math

import can
import cantools
import pytest
from cantools.autosar.end_to_end import apply_profile2_crc, check_profile2_crc
from hypothesis import given, settings
from hypothesis import strategies as st

from tcc_can.codec import DEFAULT_DBC_PATH, REJECT_COUNTER_REPEAT, REJECT_CRC, REJECT_SEQUENCE, Codec
from tcc_can.frame_layout import compile_layout

DB = cantools.database.load_file(DEFAULT_DBC_PATH)
CODEC = Codec(DB)
MESSAGES = [m.name for m in DB.messages]


def _raw_range(signal):
    if signal.is_signed:
        return -(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1
    return 0, (1 << signal.length) - 1


def _physical(signal, data, steps_only):
    """A physical value of ``signal``: a whole number of steps inside its DBC range, or (``steps_only`` False)
    any float inside it, so rounding is exercised too."""
    lo, hi = signal.minimum, signal.maximum
    if steps_only:
        lo_raw, hi_raw = _raw_range(signal)
        lo_raw = max(lo_raw, math.ceil((lo - signal.offset) / signal.scale - 1e-9))
        hi_raw = min(hi_raw, math.floor((hi - signal.offset) / signal.scale + 1e-9))
        return data.draw(st.integers(lo_raw, hi_raw)) * signal.scale + signal.offset
    return data.draw(st.floats(lo, hi, allow_nan=False))


def _cantools_frame(message, values, counter):
    """The oracle: cantools encodes, cantools.autosar protects (counter and CRC in the DBC's E2E signals)."""
    spec = CODEC.spec(message.name)
    values = dict(values)
    if spec.data_ids is not None:
        values[spec.counter_signal] = counter
        values[spec.crc_signal] = 0
    payload = DB.encode_message(message.name, values, scaling=True, strict=False)
    if spec.data_ids is not None:
        payload = apply_profile2_crc(payload, spec.data_ids[counter])
    return bytes(payload)


def _payload_signals(name):
    spec = CODEC.spec(name)
    return [s for s in DB.get_message_by_name(name).signals if s.name not in (spec.crc_signal, spec.counter_signal)]


def test_every_message_of_the_dbc_is_compiled():
    assert MESSAGES  # the DBC as it is, with every frame it gets
    for name in MESSAGES:
        assert CODEC.spec(name).layout is not None, name


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=150, deadline=None)
@given(data=st.data(), steps_only=st.booleans())
def test_encoding_byte_identical_to_cantools(name, data, steps_only):
    message = DB.get_message_by_name(name)
    sender = CODEC.sender(name)
    outside = 0
    for counter in range(3):
        signals = _payload_signals(name)
        values = {s.name: _physical(s, data, steps_only) for s in signals}
        frame = sender.build(values, timestamp_s=1.5)
        # the sender sends a value outside the DBC range at the limit (a step times the scale can overshoot it
        # by a rounding error: 32767 * 0.1 > 3276.7) and counts it; cantools gets the value as sent
        sent = {s.name: min(max(values[s.name], s.minimum), s.maximum) for s in signals}
        outside += sum(sent[k] != v for k, v in values.items())
        assert bytes(frame.data) == _cantools_frame(message, sent, counter)
        assert frame.arbitration_id == message.frame_id and not frame.is_extended_id and frame.timestamp == 1.5
    assert sender.saturated == outside


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=150, deadline=None)
@given(payload=st.data())
def test_decoding_identical_to_cantools(name, payload):
    message = DB.get_message_by_name(name)
    data = payload.draw(st.binary(min_size=message.length, max_size=message.length))
    ours = CODEC.spec(name).decode(data)
    theirs = message.decode(data, decode_choices=False, scaling=True)
    assert list(ours) == list(theirs)
    for key, value in theirs.items():
        assert type(ours[key]) is type(value) and ours[key] == value, key


def _verdict_cantools(spec, data, last_counter):
    """What the receiver must say, from cantools' CRC check and profile 2's counter rule (MaxDeltaCounter 2)."""
    counter = data[1] & 0x0F
    if not check_profile2_crc(data, spec.data_ids[counter]):
        return REJECT_CRC
    if last_counter is not None and spec.message.cycle_time:  # an event message (BENCH_Control): CRC only
        delta = (counter - last_counter) % 16
        if delta == 0:
            return REJECT_COUNTER_REPEAT
        if delta > 2:
            return REJECT_SEQUENCE
    return None


@pytest.mark.parametrize("name", MESSAGES)
@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_e2e_verdicts_identical_to_cantools(name, data):
    """Valid frames, a corrupted CRC (any byte, any bit), a repeated and a jumped counter: the receiver's
    verdict is cantools'; an accepted frame decodes to cantools' values."""
    message = DB.get_message_by_name(name)
    spec = CODEC.spec(name)
    receiver = CODEC.receiver([name])
    last = None
    for _ in range(6):
        values = {s.name: _physical(s, data, True) for s in _payload_signals(name)}
        counter = (0 if last is None else last + data.draw(st.sampled_from([0, 1, 1, 2, 3, 7]))) % 16
        payload = bytearray(_cantools_frame(message, values, counter))
        if data.draw(st.booleans()):  # flip bits somewhere: the CRC must catch it (or cantools agrees it does not)
            payload[data.draw(st.integers(0, message.length - 1))] ^= data.draw(st.integers(1, 255))
        expected = _verdict_cantools(spec, payload, last)
        rejected_before = dict(receiver.stats.rejected_by_reason)
        result = receiver.decode(can.Message(arbitration_id=message.frame_id, data=payload, is_extended_id=False))
        if expected is None:
            assert result is not None
            assert result == (name, message.decode(bytes(payload), decode_choices=False, scaling=True))
        else:
            assert result is None
            assert receiver.stats.rejected_by_reason[expected] == rejected_before.get(expected, 0) + 1
        if expected in (None, REJECT_SEQUENCE):
            last = payload[1] & 0x0F


SYNTHETIC_DBC = """VERSION ""
BS_:
BU_: A
BO_ 1 Motorola: 8 A
 SG_ Crc : 0|8@1+ (1,0) [0|255] "" A
 SG_ Cnt : 8|4@1+ (1,0) [0|15] "" A
 SG_ Flag : 12|1@1+ (1,0) [0|1] "" A
 SG_ Big12 : 21|12@0- (0.5,-3) [-1027|1020.5] "" A
 SG_ Big20 : 39|20@0+ (2,100) [100|2097250] "" A
 SG_ Small : 59|3@0+ (1,0) [0|7] "" A
BO_ 2 WithFloat: 8 A
 SG_ F : 0|32@1+ (1,0) [0|0] "" A
BO_ 3 Muxed: 4 A
 SG_ Mux M : 0|8@1+ (1,0) [0|0] "" A
 SG_ S0 m0 : 8|16@1- (0.1,0) [0|0] "" A
 SG_ S1 m1 : 8|16@1+ (1,5) [0|0] "" A
BA_DEF_ BO_ "E2EDataIdBase" INT 0 255;
BA_DEF_DEF_ "E2EDataIdBase" 0;
BA_ "E2EDataIdBase" BO_ 1 33;
SIG_VALTYPE_ 2 F : 1;
"""


def _synthetic():
    return cantools.database.load_string(SYNTHETIC_DBC, database_format="dbc")


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_motorola_and_integer_scaling_identical_to_cantools(data):
    db = _synthetic()
    message = db.get_message_by_name("Motorola")
    layout = compile_layout(message)
    assert layout is not None
    values = {}
    for signal in message.signals:
        lo_raw, hi_raw = _raw_range(signal)
        raw = data.draw(st.integers(lo_raw, hi_raw))
        # off the step by less than half a step (a tie, 0.5, only where rounding up stays inside the bits)
        off_steps = data.draw(st.sampled_from([0, 0.2, -0.26, 0.49, -0.49] + ([0.5] if raw < hi_raw else [])))
        values[signal.name] = (raw + off_steps) * signal.scale + signal.offset
    assert layout.encode(values) == message.encode(values, scaling=True, strict=False)
    payload = data.draw(st.binary(min_size=8, max_size=8))
    theirs = message.decode(payload, decode_choices=False, scaling=True)
    ours = layout.decode(payload)
    assert ours == theirs and [type(v) for v in ours.values()] == [type(v) for v in theirs.values()]


def test_values_cantools_refuses_are_refused_alike():
    """A raw value outside its bits (no DBC limits clamp it here) or a non-number: cantools' own error."""
    message = _synthetic().get_message_by_name("Motorola")
    layout = compile_layout(message)
    good = {s.name: 0 if s.name not in ("Big12", "Big20") else s.offset for s in message.signals}
    for bad in ({"Small": 8}, {"Big20": 97}, {"Flag": math.inf}, {"Small": "x"}):
        with pytest.raises(Exception) as ours:
            layout.encode({**good, **bad})
        with pytest.raises(Exception) as theirs:
            message.encode({**good, **bad}, scaling=True, strict=False)
        assert type(ours.value) is type(theirs.value) and str(ours.value) == str(theirs.value)


def test_float_and_multiplexed_messages_fall_back_to_cantools():
    db = _synthetic()
    codec = Codec(db)
    for name in ("WithFloat", "Muxed"):
        assert codec.spec(name).layout is None
    sender = codec.sender("Muxed")
    frame = sender.build({"Mux": 1, "S1": 12})
    assert bytes(frame.data) == db.encode_message("Muxed", {"Mux": 1, "S1": 12, "S0": 0}, strict=False)
    assert codec.spec("Muxed").decode(frame.data) == {"Mux": 1, "S1": 12}
    assert codec.spec("WithFloat").decode(codec.sender("WithFloat").build({"F": 2.5}).data) == {"F": 2.5}
