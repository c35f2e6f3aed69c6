"""Measurement files (issue 13): ``--log-format blf,asc,log,mf4``, frames a node sends marked Tx, timestamps in
time order.

Each CAN log is read back with python-can's own reader and must give can.blf's frames (IDs, data, direction,
timestamps within the format's resolution: BLF ns after a start in ms, ASC µs from the first frame, candump
µs); the MF4 is read with python-can's MF4Reader (the frames) and asammdf (every DBC message's signals with
the DBC's units and the values cantools decodes from can.blf; every signals.csv column with its unit and
values). Lockstep, a two-process run over python-can-remote (``two_process``) and the plant alone.
"""
import dataclasses
import json
import os
import subprocess
import sys

import can
import cantools
import numpy as np
import pytest

from hil import cli
from hil.core import recorder
from hil.core.bus import LockstepChannel
from hil.core.config import load_bench_config
from hil.core.mf4_export import MF4_FILE, signals_csv_columns
from hil.core.scenario import load_scenario, scenario_from_mapping, with_duration
from hil.engines.lockstep import run_lockstep
from hil.engines.realtime_plant import run_plant_realtime
from tcc_can.codec import DEFAULT_DBC_PATH
from tcu_emulator.signal_columns import HEAD, MIDDLE, TAIL, published_columns

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DB = cantools.database.load_file(DEFAULT_DBC_PATH)
TCU_SENT_IDS = {DB.get_message_by_name(name).frame_id for name in ("TCU_TccCommand", "TCU_Observer")}
PLANT_SENT_IDS = {m.frame_id for m in DB.messages if m.senders == ["PLANT"]}
ALL_FORMATS = "blf,asc,log,mf4"


def _read(path):
    with can.LogReader(str(path)) as reader:
        return list(reader)


def _frame_keys(frames):
    return [(m.arbitration_id, bytes(m.data), m.is_rx) for m in frames]


def _times(frames):
    return np.array([m.timestamp for m in frames])


def _assert_same_frames_as_blf(run_dir, formats=("asc", "log")):
    """Every text log gives can.blf's frames: IDs, data, direction; timestamps to the format's resolution."""
    blf = _read(run_dir / "can.blf")
    assert blf and np.all(np.diff(_times(blf)) >= 0)
    if "asc" in formats:  # python-can's ASC: µs from the first frame (relative_timestamp, its default)
        asc = list(can.ASCReader(str(run_dir / "can.asc")))
        assert _frame_keys(asc) == _frame_keys(blf)
        np.testing.assert_allclose(_times(asc), _times(blf) - blf[0].timestamp, atol=1.5e-6)
        assert np.all(np.diff(_times(asc)) >= 0)
    if "log" in formats:  # candump -L: absolute, µs
        log = list(can.CanutilsLogReader(str(run_dir / "can.log")))
        assert _frame_keys(log) == _frame_keys(blf)
        np.testing.assert_allclose(_times(log), _times(blf), rtol=0, atol=1.5e-6)
        assert np.all(np.diff(_times(log)) >= 0)
    return blf


def _assert_directions(frames, sent_ids):
    """The node's own frames Tx (is_rx False), every other frame Rx; each of its messages there."""
    assert all(m.is_rx == (m.arbitration_id not in sent_ids) for m in frames)
    assert {m.arbitration_id for m in frames if not m.is_rx} == set(sent_ids)


def _assert_mf4(run_dir, blf, t0_s, signals=True):
    """can.mf4: the frames (python-can's MF4Reader), every DBC message's signals decoded with units, and the
    signals.csv columns with units, all on the run's time base (t0_s: the absolute time of t = 0 s)."""
    asammdf = pytest.importorskip("asammdf")
    mf4 = run_dir / MF4_FILE
    frames = list(can.MF4Reader(str(mf4)))
    assert _frame_keys(frames) == _frame_keys(blf)
    np.testing.assert_allclose(_times(frames), _times(blf), rtol=0, atol=1e-6)
    mdf = asammdf.MDF(str(mf4))
    groups = {g.channel_group.acq_name: i for i, g in enumerate(mdf.groups)}
    for message in DB.messages:
        assert message.name in groups, message.name
        mine = [m for m in blf if m.arbitration_id == message.frame_id]
        for sig in message.signals:
            channel = mdf.get(sig.name, group=groups[message.name])
            assert channel.unit == (sig.unit or "")
            expected = [message.decode(bytes(m.data), decode_choices=False)[sig.name] for m in mine]
            np.testing.assert_allclose(channel.samples, expected, rtol=0, atol=1e-9)
            np.testing.assert_allclose(channel.timestamps, _times(mine) - t0_s, rtol=0, atol=1e-6)
    if not signals:
        assert "signals.csv" not in groups
        return mdf
    table = recorder.read_signals_csv(str(run_dir / "signals.csv"))
    header = list(table)
    # the fixed columns' units from signal_columns; an estimate beyond TCU_Observer's is in bar, a status has none
    units = {c.name: c.unit for c in (*HEAD, *published_columns(), *MIDDLE, *TAIL)}
    units.update({name: "bar" for name in header if name not in units and name.endswith("_bar")})
    units.update({name: "-" for name in header if name not in units and name.endswith("_status")})
    assert set(header) <= set(units)
    assert [c.unit for c in signals_csv_columns(header)] == [units[name] for name in header]
    for name in header[1:]:
        channel = mdf.get(name, group=groups["signals.csv"])
        assert channel.unit == units[name]
        np.testing.assert_array_equal(channel.samples, table[name])
        np.testing.assert_allclose(channel.timestamps, table["t_s"], rtol=0, atol=1e-12)
    return mdf


# -- the flag ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, formats", [
    ("blf", ("blf",)), ("mf4,asc", ("asc", "mf4")), (" LOG , blf,log", ("blf", "log")), (ALL_FORMATS,
                                                                                         ("blf", "asc", "log", "mf4"))])
def test_log_formats_are_parsed_once_each_in_order(text, formats):
    assert recorder.parse_log_formats(text) == formats


@pytest.mark.parametrize("text", ["", "blf,csv", "mdf", ","])
def test_an_unknown_log_format_is_refused_naming_it(text):
    with pytest.raises(ValueError, match="--log-format: .*expected a comma-separated list of blf, asc, log, mf4"):
        recorder.parse_log_formats(text)


def test_mf4_brings_can_blf_its_source():
    assert recorder.streamed_formats(("mf4",)) == ("blf",)
    assert recorder.streamed_formats(("asc", "mf4")) == ("blf", "asc")
    assert recorder.streamed_formats(("log",)) == ("log",)


def test_a_bad_log_format_on_the_command_line_is_exit_2_and_no_run_directory(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "--lockstep", "--duration", "0.1", "--log-format", "blf,trc", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "trc" in err and not out.exists()


def test_mf4_without_asammdf_is_one_line_naming_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "asammdf", None)
    out = tmp_path / "run"
    assert cli.main(["run", "--lockstep", "--duration", "0.1", "--log-format", "mf4", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.rstrip().endswith("pip install 'tcc-hil[mf4]'") and not out.exists()


def test_every_streamed_log_is_readable_up_to_its_last_second_while_it_is_written(tmp_path):
    """Never stopped (as a killed node): can.blf, can.asc (no End TriggerBlock) and can.log each hold every
    frame up to the last second of frame time, with their timestamps; at stop, all of them."""
    t0 = 1_800_000_000.25
    frames = [can.Message(arbitration_id=0x100 + i % 3, data=bytes([i % 256] * 8), is_extended_id=False,
                          timestamp=t0 + i * 0.002, is_rx=i % 3 != 0) for i in range(2500)]  # 5 s
    log = recorder.CanLog(recorder.can_log_paths(str(tmp_path), ("blf", "asc", "log")))
    for msg in frames:
        log.on_message_received(msg)
    for name in ("can.blf", "can.asc", "can.log"):
        read = _read(tmp_path / name)
        assert frames[-1].timestamp - t0 - (_times(read)[-1] - _times(read)[0]) <= 1.0, name  # the last second
        assert _frame_keys(read) == _frame_keys(frames[:len(read)]), name
    log.stop()
    assert all(len(_read(tmp_path / name)) == 2500 for name in ("can.blf", "can.asc", "can.log"))


# -- Tx marking -------------------------------------------------------------------------------------------------
def test_logged_bus_marks_what_its_node_sends_tx_and_the_other_end_still_receives_rx():
    kept = []
    channel = LockstepChannel("tx-rx")
    node = recorder.LoggedBus(channel.open(), kept.append)
    other = channel.open()
    node.send(can.Message(arbitration_id=0x200, data=b"\x01\x02", is_extended_id=False, timestamp=1.0))
    other.send(can.Message(arbitration_id=0x100, data=b"\x03", is_extended_id=False, timestamp=1.01))
    got_there, got_here = other.recv(0), node.recv(0)
    assert got_there.is_rx and got_here.is_rx  # what a bus delivers is received
    assert [(m.arbitration_id, m.is_rx) for m in kept] == [(0x200, False), (0x100, True)]
    node.shutdown()
    other.shutdown()


# -- lockstep: every format --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lockstep_dir(tmp_path_factory):
    pytest.importorskip("asammdf")
    out = tmp_path_factory.mktemp("formats") / "run"
    assert cli.main(["run", "--lockstep", "--duration", "3", "--quiet", "--log-format", ALL_FORMATS,
                     "--out", str(out)]) == 0
    return out


def test_lockstep_writes_one_file_per_format(lockstep_dir):
    assert {p.name for p in lockstep_dir.iterdir() if p.name.startswith("can.")} == {
        "can.blf", "can.asc", "can.log", "can.mf4"}


def test_lockstep_text_logs_hold_can_blfs_frames_with_tcu_frames_tx(lockstep_dir):
    blf = _assert_same_frames_as_blf(lockstep_dir)
    _assert_directions(blf, TCU_SENT_IDS)
    assert {m.arbitration_id for m in blf if m.is_rx} == PLANT_SENT_IDS
    assert len(blf) == 300 * 6 + 30  # 3 s: six 10 ms messages each cycle, PT_TransStatus every 100 ms
    assert sum(not m.is_rx for m in blf) == 600


def test_lockstep_mf4_has_the_frames_decoded_signals_and_signals_csv_with_units(lockstep_dir):
    blf = _read(lockstep_dir / "can.blf")
    mdf = _assert_mf4(lockstep_dir, blf, t0_s=0.0)
    assert mdf.get("PressureTrue").unit == "bar" and mdf.get("SlipSpeed").unit == "rpm"
    assert mdf.get("duty_pct").unit == "%" and mdf.get("solenoid_current_A").unit == "A"


def test_the_mf4_replays_as_can_blf_does(lockstep_dir, tmp_path):
    pytest.importorskip("asammdf")
    assert cli.main(["replay", str(lockstep_dir / MF4_FILE), "--out", str(tmp_path / "from-mf4")]) == 0
    assert cli.main(["replay", str(lockstep_dir / "can.blf"), "--out", str(tmp_path / "from-blf")]) == 0
    a = json.loads((tmp_path / "from-mf4" / "summary.json").read_text())["replay"]
    b = json.loads((tmp_path / "from-blf" / "summary.json").read_text())["replay"]
    assert a.pop("log").endswith("can.mf4") and b.pop("log").endswith("can.blf") and a == b
    assert (tmp_path / "from-mf4" / "signals.csv").read_bytes() == (tmp_path / "from-blf" / "signals.csv").read_bytes()


def test_the_default_is_can_blf_alone(tmp_path):
    assert cli.main(["run", "--lockstep", "--duration", "0.5", "--quiet", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("can.")) == ["can.blf"]


def test_a_delayed_frame_is_logged_at_the_time_it_goes_out(tmp_path):
    """A delay fault on PT_Speeds in lockstep: the TCU's can.blf stays in time order and each PT_Speeds frame
    carries the time it was on the wire (a cycle's time: the plant's send that released it)."""
    cfg = load_bench_config(None)
    scenario = with_duration(scenario_from_mapping({
        "name": "delay-log", "target_slip_rpm": 80, "initial_slip_rpm": 80,
        "faults": [{"message": "PT_Speeds", "kind": "delay", "from_s": 1.0, "to_s": 1.5, "delay_ms": 30}]},
        "test"), 2.0)
    run_lockstep(cfg, scenario, str(tmp_path))
    frames = _read(tmp_path / "can.blf")
    assert np.all(np.diff(_times(frames)) >= 0)
    speeds = np.round(_times([m for m in frames if m.arbitration_id == 0x100]), 6)
    assert len(speeds) == 200  # none lost: late, then the held ones together
    assert not np.any((speeds >= 1.0) & (speeds < 1.03))  # the 1.00 s frame went out at 1.03 s, and so on
    assert np.sum(speeds == 1.52) == 4  # the last delayed one (1.49 s) and the three held behind it


# -- the plant alone ---------------------------------------------------------------------------------------------
def test_the_plant_alone_logs_its_frames_tx(tmp_path):
    cfg = load_bench_config(None)
    scenario = load_scenario("slip-steps")
    bus_cfg = dataclasses.replace(cfg.bus, interface="virtual", channel="plant-alone-log")
    run_plant_realtime(cfg, scenario, bus_cfg, 0.5, str(tmp_path), wait_for_tcu=False, log_formats=("blf", "log"))
    blf = _assert_same_frames_as_blf(tmp_path, formats=("log",))
    assert {m.arbitration_id for m in blf} == PLANT_SENT_IDS and not any(m.is_rx for m in blf)
    assert not (tmp_path / "can.asc").exists()


def test_the_plant_writes_no_can_log_by_default(tmp_path):
    cfg = load_bench_config(None)
    bus_cfg = dataclasses.replace(cfg.bus, interface="virtual", channel="plant-alone-none")
    run_plant_realtime(cfg, load_scenario("slip-steps"), bus_cfg, 0.2, str(tmp_path), wait_for_tcu=False)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith("can.")]


# -- real time: two processes over python-can-remote ---------------------------------------------------------
@pytest.mark.two_process
def test_a_two_process_run_logs_every_format_tx_rx_and_in_time_order(tmp_path):
    """The TCU's logs in real time: Tx its own frames, Rx the plant's, every file in time order (before the
    reorder window a 5 s run stepped back up to 1.5 ms), the MF4 on tcu.started's time base."""
    pytest.importorskip("can_remote")
    pytest.importorskip("asammdf")
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--duration", "4", "--quiet",
                           "--log-format", ALL_FORMATS, "--out", str(out)], cwd=PROJECT, capture_output=True,
                          text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert "can.blf, can.asc, can.log, can.mf4" in proc.stdout
    blf = _assert_same_frames_as_blf(out)
    _assert_directions(blf, TCU_SENT_IDS)
    cycles = json.loads((out / "tcu.json").read_text())["cycles"]  # fewer than 400 after a stall of the loaded CPU
    assert sum(not m.is_rx for m in blf) == 2 * cycles and any(m.arbitration_id in PLANT_SENT_IDS for m in blf)
    t0 = json.loads((out / "tcu.started").read_text())["wall_clock_s"]
    _assert_mf4(out, blf, t0_s=t0)
