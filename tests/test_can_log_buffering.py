"""The CAN log off the cycle path: a frame is only kept until a flush, which writes in time order what is
older than the reorder window (0.1 s before the newest frame); the file is byte for byte what writing every
frame at once, in time order, and committing at the same frames gives."""
import dataclasses
import random

import can
import numpy as np
import pytest

from hil.core import recorder
from hil.core.signal_log import CsvSignalSink

WINDOW_S = recorder.REORDER_WINDOW_S


def _frames(n, t0=50.0, period_s=0.002):
    return [can.Message(arbitration_id=0x100 + i % 4, data=bytes([i % 256] * (8 - i % 3)), is_extended_id=False,
                        timestamp=t0 + i * period_s, channel="lockstep-x") for i in range(n)]


def test_frames_reach_the_writer_only_at_a_flush(tmp_path, monkeypatch):
    written = []
    original = recorder.DurableBLFWriter.on_message_received
    monkeypatch.setattr(recorder.DurableBLFWriter, "on_message_received",
                        lambda self, msg: (written.append(msg.timestamp), original(self, msg)))
    log = recorder.CanLog(str(tmp_path / "can.blf"))
    frames = _frames(1200)  # 2.4 s at 500 frames/s: flushes at the first frame (nothing older than the window),
    counts = []             # then when the newest frame is 1 s after what the last one wrote: 50.9 s, 51.8 s
    for msg in frames:
        log.on_message_received(msg)
        counts.append(len(written))
    steps = [i for i in range(len(counts)) if counts[i] != (counts[i - 1] if i else 0)]
    assert steps == [450, 900] or steps == [451, 901]  # 0.9 s and 1.8 s of frame time (float rounding)
    for i in steps:  # each flush writes every frame kept so far that is older than the window, none younger
        assert counts[i] == sum(m.timestamp <= frames[i].timestamp - WINDOW_S for m in frames)
    log.stop()
    assert written == [m.timestamp for m in frames]


def test_file_bytes_equal_writing_each_frame_at_once(tmp_path):
    frames = _frames(1700)
    log = recorder.CanLog(str(tmp_path / "buffered.blf"))
    for msg in frames:
        log.on_message_received(msg)
    log.stop()
    direct = recorder.DurableBLFWriter(str(tmp_path / "direct.blf"))
    next_flush, n_written = -1e9, 0
    reference = _frames(1700)
    for msg in reference:
        if msg.timestamp >= next_flush:  # a flush: the frames up to the window before this one, then commit
            while n_written < len(reference) and reference[n_written].timestamp <= msg.timestamp - WINDOW_S:
                reference[n_written].channel = None
                direct.on_message_received(reference[n_written])
                n_written += 1
            if n_written:
                direct.commit()
            next_flush = msg.timestamp - WINDOW_S + recorder.FLUSH_EVERY_S
    for msg in reference[n_written:]:
        msg.channel = None
        direct.on_message_received(msg)
    direct.stop()
    assert (tmp_path / "buffered.blf").read_bytes() == (tmp_path / "direct.blf").read_bytes()
    assert len(list(can.BLFReader(str(tmp_path / "buffered.blf")))) == 1700


def test_frames_that_come_out_of_time_order_are_written_in_it(tmp_path):
    """Frames handed over up to 50 ms out of order (less than the window) are written sorted, the equal ones in
    the order they came; none is counted late."""
    frames = _frames(3000, t0=1_800_000_000.0)
    rng = random.Random(7)
    shuffled = sorted(frames, key=lambda m: m.timestamp + rng.uniform(0.0, 0.05))
    log = recorder.CanLog(str(tmp_path / "can.blf"))
    for msg in shuffled:
        log.on_message_received(msg)
    log.stop()
    read = list(can.BLFReader(str(tmp_path / "can.blf")))
    assert [(m.arbitration_id, bytes(m.data)) for m in read] == [(m.arbitration_id, bytes(m.data)) for m in frames]
    assert np.all(np.diff([m.timestamp for m in read]) >= 0) and log.late_frames == 0
    times = np.array([m.timestamp for m in shuffled])
    behind = np.maximum.accumulate(times) - times  # how far behind the newest frame so far each one came
    stats = log.order_statistics()
    assert stats["reordered_frames"] == int(np.sum(behind > 0)) > 1000 and stats["late_frames"] == 0
    assert 40.0 < stats["max_reorder_ms"] == round(behind.max() * 1e3, 3) < 50.0


def test_a_frame_later_than_the_window_is_kept_and_counted(tmp_path):
    frames = _frames(1500, t0=1_800_000_000.0)  # 3 s
    late = frames.pop(100)  # stamped at 50.2 s, handed over last
    log = recorder.CanLog(str(tmp_path / "can.blf"))
    for msg in [*frames, late]:
        log.on_message_received(msg)
    log.stop()
    read = list(can.BLFReader(str(tmp_path / "can.blf")))
    assert len(read) == 1500 and log.late_frames == 1
    times = np.array([m.timestamp for m in read])
    back = np.flatnonzero(np.diff(times) < 0) + 1
    assert len(back) == 1 and abs(times[back[0]] - late.timestamp) < 1e-5  # at its own time: one step back


def test_deferred_flushes_run_only_when_the_task_asks(tmp_path):
    """A real-time node's logs flush after its cycle's work (flush_if_due), never inside a frame's log call:
    the once-a-second flush was the TCU's compute p99."""
    log = recorder.CanLog(str(tmp_path / "can.blf"), defer_flushes=True)
    log.on_message_received(can.Message(arbitration_id=0x100, data=bytes(8), timestamp=100.0))
    assert log.flush_due and log.flush_if_due() and not log.flush_due  # the first frame's flush (nothing old yet)
    for k in range(1, 11):  # 100.1 .. 101.0 s: the frame at 101.0 s makes the next flush due
        log.on_message_received(can.Message(arbitration_id=0x100, data=bytes(8), timestamp=100.0 + 0.1 * k))
    assert log.flush_due and not (tmp_path / "can.blf").exists()  # due, not done inside the log call
    assert log.flush_if_due() and not log.flush_due
    stamps = [m.timestamp for m in can.BLFReader(str(tmp_path / "can.blf"))]
    assert len(stamps) == 10 and np.diff(stamps) == pytest.approx([0.1] * 9, abs=1e-6)  # 100.0..100.9 s: up to
    # the reorder window before the newest frame
    assert not log.flush_if_due()  # nothing due: nothing done
    sink = CsvSignalSink(str(tmp_path / "signals.csv"), defer_flushes=True)
    sink.start(("t_s", "x"))
    sink.append((0.0, 1.0))
    assert sink.flush_due and (tmp_path / "signals.csv").read_text() == ""
    assert sink.flush_if_due() and (tmp_path / "signals.csv").read_text() == "t_s,x\n0,1\n"
    sink.close()
    log.stop()


def test_lockstep_flushes_its_logs_after_the_period_not_inside_a_node(tmp_path, monkeypatch):
    """``hil run --lockstep`` as the real-time nodes: the logs' once-a-second flushes run after the period's work,
    outside the TCU's cycle and the plant's tick, so neither's ``compute_us`` holds them (one definition)."""
    from hil.core.config import load_bench_config
    from hil.core.scenario import load_scenario
    from hil.engines.lockstep import run_lockstep
    from plant_sim.node import PlantNode
    from tcu_emulator.node import TcuNode

    inside: list[str] = []
    flushes: list[tuple[str, tuple]] = []

    def within(cls, name):
        original = getattr(cls, name)

        def wrapped(self, *args, **kwargs):
            inside.append(name)
            try:
                return original(self, *args, **kwargs)
            finally:
                inside.pop()
        monkeypatch.setattr(cls, name, wrapped)

    def counted(cls, name, log):
        original = getattr(cls, name)
        monkeypatch.setattr(cls, name, lambda self, *a: (flushes.append((log, tuple(inside))), original(self, *a))[1])

    within(TcuNode, "cycle")
    within(PlantNode, "tick")
    counted(recorder.CanLog, "flush", "can")
    start = CsvSignalSink.start

    def started(self, columns):  # the sink's flush is its file's, bound when it starts
        start(self, columns)
        flush = self._flush
        self._flush = lambda: (flushes.append(("csv", tuple(inside))), flush())[1]
    monkeypatch.setattr(CsvSignalSink, "start", started)
    scenario = load_scenario("slip-steps")
    run_lockstep(load_bench_config(), dataclasses.replace(scenario, duration_s=3.0), str(tmp_path / "run"))
    during = [log for log, where in flushes if where]
    assert during == []  # none inside a node's work
    # 3 s of node time: at the first frame and row, then at 1 s and 2 s; the CAN log once more when it stops (the
    # CSV's close flushes as it closes the file, not through _flush)
    assert [log for log, _ in flushes] == ["can", "csv", "can", "csv", "can", "csv", "can"]
