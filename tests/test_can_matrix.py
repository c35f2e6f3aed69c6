"""The CAN matrix's names in code match the DBC: message names (tcc_can.messages) and value tables (tcc_can.enums)."""
import pickle
import re

import pytest

from tcc_can import messages
from tcc_can.codec import DEFAULT_DBC_PATH, Codec, load_database
from tcc_can.enums import ObserverStatus, TccMode, member_name

DB = load_database()


def _val_tables_in_dbc_text() -> dict[str, dict[int, str]]:
    """``VAL_`` lines read from the DBC text with a regex (not through cantools): signal -> {value: name}."""
    with open(DEFAULT_DBC_PATH, encoding="utf-8") as fh:
        text = fh.read()
    tables = {}
    for signal, body in re.findall(r"^VAL_ \d+ (\w+) (.*?);", text, flags=re.MULTILINE):
        tables[signal] = {int(v): name for v, name in re.findall(r'(\d+) "([^"]*)"', body)}
    return tables


def test_every_message_name_is_a_dbc_message_and_every_dbc_message_has_a_name():
    assert sorted(messages.ALL) == sorted(m.name for m in DB.messages)
    assert len(set(messages.ALL)) == len(messages.ALL) == 8
    assert sorted(messages.PLANT_SENDS + messages.TCU_SENDS + messages.BENCH_SENDS) == sorted(messages.ALL)
    for name in messages.PLANT_SENDS:
        assert DB.get_message_by_name(name).senders == ["PLANT"]
    for name in messages.TCU_SENDS:
        assert DB.get_message_by_name(name).senders == ["TCU"]
    for name in messages.BENCH_SENDS:
        assert DB.get_message_by_name(name).senders == ["BENCH"]


def test_the_control_frame_is_event_triggered_and_checked_by_crc_only():
    """BENCH_Control has no cycle time: a receiver checks its CRC but not its counter's sequence (its senders
    come and go); a corrupted one is still rejected."""
    message = DB.get_message_by_name(messages.BENCH_CONTROL)
    assert message.cycle_time in (None, 0) and message.senders == ["BENCH"]
    codec = Codec(DB)
    sender, receiver = codec.sender(messages.BENCH_CONTROL), codec.receiver([messages.BENCH_CONTROL])
    values = {"ControlOverrides": 1, "ControlTargetSlip": 90.0}
    first = sender.build(values)
    sender.counter = 9  # another sender, later: a counter jump of 8 (a sequence error for a cyclic message)
    assert receiver.decode(first) is not None and receiver.decode(sender.build(values)) is not None
    bad = sender.build(values)
    bad.data[0] ^= 0x5A
    assert receiver.decode(bad) is None and receiver.stats.rejected_by_reason == {"crc": 1}


def test_the_sensed_pressure_frame_is_for_the_bench_alone():
    """BENCH_PressureSensor (the rig's transducer) is received by the bench only, E2E-protected, 10 ms."""
    message = DB.get_message_by_name(messages.PRESSURE_SENSOR)
    assert message.senders == ["PLANT"] and message.cycle_time == 10
    assert {r for s in message.signals for r in s.receivers} == {"BENCH"}
    spec = Codec(DB).spec(messages.PRESSURE_SENSOR)
    assert spec.data_ids == tuple(range(176, 192)) and (spec.crc_signal, spec.counter_signal) == (
        "PSensor_CRC", "PSensor_Counter")
    assert message.get_signal_by_name("PressureSensed").scale == 0.001


@pytest.mark.parametrize("enum_class", [TccMode, ObserverStatus])
def test_enums_equal_the_dbc_value_tables(enum_class):
    table = _val_tables_in_dbc_text()[enum_class.__name__]
    assert {m.value: m.name for m in enum_class} == {v: member_name(n) for v, n in table.items()}


def test_enum_members_are_the_ones_the_nodes_use():
    assert [(m.name, int(m)) for m in TccMode] == [("OPEN", 0), ("SLIP_CONTROL", 1), ("LOCK", 2),
                                                   ("IDENTIFICATION", 3), ("FIXED_DUTY", 4)]
    assert [(m.name, int(m)) for m in ObserverStatus] == [("INIT", 0), ("CONVERGING", 1), ("VALID", 2),
                                                          ("INPUT_INVALID", 3)]
    assert pickle.loads(pickle.dumps(TccMode.LOCK)) is TccMode.LOCK  # rows cross process boundaries


@pytest.mark.parametrize("dbc_name, expected", [("SlipControl", "SLIP_CONTROL"), ("Open", "OPEN"),
                                                ("InputInvalid", "INPUT_INVALID"), ("Mode2Lock", "MODE2_LOCK")])
def test_member_name(dbc_name, expected):
    assert member_name(dbc_name) == expected


def test_frame_encoded_with_an_enum_decodes_to_the_plain_number():
    codec = Codec(DB)
    frame = codec.sender(messages.TCC_COMMAND).build({"TccMode": TccMode.SLIP_CONTROL, "TccDuty": 42.0,
                                                      "TargetSlip": 50.0})
    plain = codec.sender(messages.TCC_COMMAND).build({"TccMode": 1, "TccDuty": 42.0, "TargetSlip": 50.0})
    assert bytes(frame.data) == bytes(plain.data)
    assert frame.data[1] >> 4 == 1  # TccMode: bits 12..15
    name, values = codec.receiver([messages.TCC_COMMAND]).decode(frame)
    assert name == messages.TCC_COMMAND
    assert values["TccMode"] == 1 and type(values["TccMode"]) is int  # a number, not a NamedSignalValue
    assert values["TccMode"] == TccMode.SLIP_CONTROL
    status_frame = codec.sender(messages.OBSERVER).build({"ObserverStatus": ObserverStatus.INPUT_INVALID})
    _, status_values = codec.receiver([messages.OBSERVER]).decode(status_frame)
    assert status_values["ObserverStatus"] == 3 and type(status_values["ObserverStatus"]) is int
