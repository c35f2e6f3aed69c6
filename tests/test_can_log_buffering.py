"""The CAN log off the cycle path: a frame is only kept until the once-a-second flush, and the file is
byte for byte what writing every frame at once and committing at the same frames gives."""
import can

from hil.core import recorder


def _frames(n, t0=50.0, period_s=0.002):
    return [can.Message(arbitration_id=0x100 + i % 4, data=bytes([i % 256] * (8 - i % 3)), is_extended_id=False,
                        timestamp=t0 + i * period_s, channel="lockstep-x") for i in range(n)]


def test_frames_reach_the_writer_only_at_a_flush(tmp_path, monkeypatch):
    written = []
    original = recorder.DurableBLFWriter.on_message_received
    monkeypatch.setattr(recorder.DurableBLFWriter, "on_message_received",
                        lambda self, msg: (written.append(msg.timestamp), original(self, msg)))
    log = recorder.CanLog(str(tmp_path / "can.blf"))
    frames = _frames(1200)  # 2.4 s at 500 frames/s: flushes at the first frame, then about 1 s and 2 s later
    counts = []
    for msg in frames:
        log.on_message_received(msg)
        counts.append(len(written))
    steps = [i for i in range(len(counts)) if counts[i] != (counts[i - 1] if i else 0)]
    assert steps == [0, 500, 1000] or steps == [0, 501, 1001]  # 1.0 s of frame time (float rounding)
    assert all(counts[i] == i + 1 for i in steps)  # each flush writes every frame kept so far
    log.stop()
    assert written == [m.timestamp for m in frames]


def test_file_bytes_equal_writing_each_frame_at_once(tmp_path):
    frames = _frames(1700)
    log = recorder.CanLog(str(tmp_path / "buffered.blf"))
    for msg in frames:
        log.on_message_received(msg)
    log.stop()
    direct = recorder.DurableBLFWriter(str(tmp_path / "direct.blf"))
    next_flush = -1e9
    for msg in _frames(1700):
        msg.channel = None
        direct.on_message_received(msg)
        if msg.timestamp >= next_flush:
            direct.commit()
            next_flush = msg.timestamp + recorder.FLUSH_EVERY_S
    direct.stop()
    assert (tmp_path / "buffered.blf").read_bytes() == (tmp_path / "direct.blf").read_bytes()
    assert len(list(can.BLFReader(str(tmp_path / "buffered.blf")))) == 1700
