"""Run directory: the CAN logs (python-can's writers, crash-safe), ``signals.csv`` read back, ``summary.json``.

``signals.csv`` itself (one row per TCU cycle) is written as the run goes by ``hil.core.signal_log``; the MF4
measurement file (decoded channels and ``signals.csv``) is made from them at the end (``hil.core.mf4_export``).
"""
from __future__ import annotations

import csv
import io
import json
import math
import operator
import os
import re
from collections.abc import Sequence

import can
import numpy as np

from tcc_can.codec import IGNORE_REASONS

CAN_LOG_STEM = "can"
CAN_LOG_FILE = "can.blf"
STREAMED_FORMATS = ("blf", "asc", "log")  # CAN logs written as the run goes, by python-can's writers
MF4_FORMAT = "mf4"  # made at the end from can.blf and signals.csv (hil.core.mf4_export)
LOG_FORMATS = (*STREAMED_FORMATS, MF4_FORMAT)
DEFAULT_LOG_FORMATS = ("blf",)
FLUSH_EVERY_S = 1.0  # the CAN log reaches the file at least once a second of frame time
# how much later than a frame stamped after it a frame may reach the log and still be written in time order:
# a node reads the frames that reached the wire while it computed at its next cycle, after it logged what it
# sent (by up to a cycle, 10 ms, plus a stall); a python-can-remote server's threads stamp and deliver the
# frames of two senders in either order (by up to the interpreter's 5 ms thread switch)
REORDER_WINDOW_S = 0.1
_TIMESTAMP = operator.attrgetter("timestamp")  # a frame's time (s), the CAN log's sort key


def parse_log_formats(text: str) -> tuple[str, ...]:
    """``"blf,asc"`` -> ``("blf", "asc")``: the formats of ``--log-format``, each once, in ``LOG_FORMATS``
    order; ``ValueError`` naming an unknown one."""
    names = [name.strip().lower() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in LOG_FORMATS]
    if unknown or not names:
        raise ValueError(f"--log-format: {', '.join(unknown) or repr(text)}: expected a comma-separated list of "
                         f"{', '.join(LOG_FORMATS)}")
    return tuple(name for name in LOG_FORMATS if name in names)


def streamed_formats(formats: Sequence[str]) -> tuple[str, ...]:
    """The CAN logs written as the run goes for ``formats``: the streamed ones asked for, and ``blf`` when
    ``mf4`` is (the MF4 is made from can.blf at the end)."""
    wanted = set(formats) | ({"blf"} if MF4_FORMAT in formats else set())
    return tuple(name for name in STREAMED_FORMATS if name in wanted)


def can_log_paths(out_dir: str, formats: Sequence[str] = DEFAULT_LOG_FORMATS) -> list[str]:
    """``[out_dir/can.blf, out_dir/can.asc, ...]``: the streamed CAN logs of ``formats``."""
    return [os.path.join(out_dir, f"{CAN_LOG_STEM}.{name}") for name in streamed_formats(formats)]


def _open_writer(path: str) -> can.Listener:
    """python-can's writer for ``path``'s extension: BLF (``DurableBLFWriter``), ASC, candump ``.log``, or
    whatever ``can.Logger`` picks for another one."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".blf":
        return DurableBLFWriter(path)
    if suffix == ".asc":
        return can.ASCWriter(path)
    if suffix == ".log":
        return can.CanutilsLogWriter(path)
    return can.Logger(path)


class DurableBLFWriter(can.BLFWriter):
    """python-can's BLF writer, made crash-safe: ``commit()`` writes the frames buffered so far as a log
    container and rewrites the file header (object count, start and stop time), so the file on disk is a
    complete BLF file after every commit.

    python-can's writer buffers up to 128 kB of frames (~2,700 frames, several seconds of the bench) per
    compressed container and writes the header, with the absolute start time the timestamps count from,
    only at ``stop()``: a killed process leaves the last seconds unwritten and a header without a start time
    (its frames then read as starting at 0). Each commit costs one compressed container and a 144-byte
    header write.
    """

    def commit(self) -> None:
        while self._buffer_size > 0:
            self._flush()
        end = self.file.tell()
        self.file.seek(0)
        self._write_header(end)
        self.file.seek(end)
        self.file.flush()  # to the operating system: what a killed process wrote stays


class CanLog(can.Listener):
    """The bench's CAN log: one file per path in ``paths`` (``can.blf``, ``can.asc``, ``can.log``), each
    written by python-can's writer for its extension (``_open_writer``), the same frames in each. A frame
    keeps its direction: ``is_rx`` False for a frame the node sent (``LoggedBus`` marks it), so BLF's
    direction flag, ASC's ``Tx``/``Rx`` and candump's ``T``/``R`` say who sent it.

    Time order: frames come in the order the node sees them, which is not always the order of their
    timestamps (``REORDER_WINDOW_S``: a received frame stamped on the wire before the node's own frame of a
    cycle is read after it). Off the cycle path, a frame is only kept (appended to a list); a flush writes,
    in time order (a stable sort: frames of equal time keep the order they came in), the frames stamped at
    least ``reorder_window_s`` before the newest one, and keeps the others for the next flush. So every
    file's timestamps never step back; a frame that comes later still than that is written all the same,
    out of order, and counted (``late_frames``).

    Flushes: at the first frame, then whenever the newest frame is ``flush_every_s`` after what the last
    flush wrote up to; with ``defer_flushes`` (the real-time nodes) the frame only marks the flush due and the
    task runs it after its cycle's work (``flush_if_due``), so it is not in the cycle's compute time. Crash-safe: each flush leaves every file complete (a BLF file with its header,
    ``DurableBLFWriter``; a text log flushed), so a killed node loses at most the last ``flush_every_s`` of
    frame time and leaves readable files with absolute timestamps. The bench is one bus, logged as
    channel 1: a transport's channel name (a virtual channel, a python-can-remote URL) is dropped, since BLF
    would read trailing digits of it as a channel number. The files are opened with the first frame
    written, so a bench that fails to build leaves none behind.
    """

    def __init__(self, paths: str | Sequence[str], flush_every_s: float = FLUSH_EVERY_S,
                 reorder_window_s: float = REORDER_WINDOW_S, defer_flushes: bool = False):
        self.paths = [paths] if isinstance(paths, str) else list(paths)
        if not self.paths:
            raise ValueError("CanLog needs at least one file")
        self.path = self.paths[0]
        self.flush_every_s = flush_every_s
        self.reorder_window_s = reorder_window_s
        self.writers: list[can.Listener] = []
        self.late_frames = 0  # frames written out of time order: they came after a later one was written
        self.reordered_frames = 0  # frames that came after a frame stamped later (put in order, or late)
        self.max_reorder_s = 0.0  # how much earlier than the newest frame seen a frame came, at most (s)
        self._pending: list[can.Message] = []
        self._newest_s = -math.inf  # the latest timestamp seen
        self._next_flush_s = -math.inf
        self._written_to_s = -math.inf  # the timestamp of the last frame written
        # a real-time task flushes after its cycle's work (flush_if_due), not inside it: the once-a-second
        # flush (~1 ms) was the TCU's compute p99 (1.4 ms with it, 0.4-0.7 ms without, idle machine)
        self.defer_flushes = defer_flushes
        self.flush_due = False

    def on_message_received(self, msg: can.Message) -> None:
        msg.channel = None
        self._pending.append(msg)
        if msg.timestamp > self._newest_s:
            self._newest_s = msg.timestamp
            if msg.timestamp >= self._next_flush_s:
                if self.defer_flushes:
                    self.flush_due = True
                else:
                    self.flush()
        elif msg.timestamp < self._newest_s:
            self.reordered_frames += 1
            if self._newest_s - msg.timestamp > self.max_reorder_s:
                self.max_reorder_s = self._newest_s - msg.timestamp

    def _write_pending(self, up_to_s: float) -> None:
        """Write the kept frames stamped up to ``up_to_s`` (s), in time order; keep the rest."""
        pending = self._pending
        if not pending:
            return
        pending.sort(key=_TIMESTAMP)
        n = 0
        while n < len(pending) and pending[n].timestamp <= up_to_s:
            n += 1
        if n == 0:
            return
        ready, self._pending = pending[:n], pending[n:]
        late = 0
        while late < n and ready[late].timestamp < self._written_to_s:
            late += 1
        self.late_frames += late
        if not self.writers:
            self.writers = [_open_writer(path) for path in self.paths]
        for writer in self.writers:
            write = writer.on_message_received
            for msg in ready:
                write(msg)
        self._written_to_s = max(self._written_to_s, ready[-1].timestamp)

    def flush(self) -> None:
        """The frames stamped ``reorder_window_s`` or more before the newest one onto the files, each left
        complete (a BLF file with its header)."""
        up_to_s = self._newest_s - self.reorder_window_s
        self._write_pending(up_to_s)
        self._next_flush_s = up_to_s + self.flush_every_s
        for writer in self.writers:
            if isinstance(writer, DurableBLFWriter):
                writer.commit()
                continue
            file = getattr(writer, "file", None)  # python-can's text writers (ASC, candump .log...)
            if file is not None:
                file.flush()

    def flush_if_due(self) -> bool:
        """With ``defer_flushes``: the flush a frame made due, now (after the cycle's work); whether one ran."""
        if not self.flush_due:
            return False
        self.flush_due = False
        self.flush()
        return True

    def stop(self) -> None:
        self._write_pending(math.inf)
        for writer in self.writers:
            writer.stop()

    def order_statistics(self) -> dict:
        """``{"reordered_frames", "max_reorder_ms", "late_frames"}``: the frames that came after a frame stamped
        later (the log put them in order), by how much at most (ms), and those it could not (written late)."""
        return {"reordered_frames": self.reordered_frames, "max_reorder_ms": round(self.max_reorder_s * 1e3, 3),
                "late_frames": self.late_frames}


class LoggedBus(can.BusABC):
    """A node's bus with its CAN log on it: every frame the node receives or sends goes to ``log`` (a
    ``can.Listener``), in the order they cross; a frame the node sends is marked sent (``is_rx`` False)
    and logged as it leaves for the wire, behind any fault-injecting bus (``hil.core.faults``), so the log
    holds the wire's frames. Shutting it down shuts down the bus it wraps."""

    def __init__(self, bus: can.BusABC, log: can.Listener):
        self.bus = bus
        self.log = log
        # the listener's own method where calling it is only that (can.Listener.__call__): one call less a frame
        self._log_frame = log.on_message_received if type(log).__call__ is can.Listener.__call__ else log
        self.channel_info = f"{bus.channel_info} (logged)"
        super().__init__(channel=bus.channel_info)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.bus.send(msg, timeout)
        msg.is_rx = False  # the node's own frame (python-can's buses copy what they deliver, marked Rx)
        self._log_frame(msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if self.filters is not None:  # python-can's own loop applies them
            return super().recv(timeout)
        msg = self.bus.recv(timeout)  # the cycle path: no second timeout loop around the wrapped bus's
        if msg is not None:
            self._log_frame(msg)
        return msg

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self.bus.recv(timeout)
        if msg is not None:
            self._log_frame(msg)
        return msg, True

    def shutdown(self) -> None:
        super().shutdown()
        self.bus.shutdown()


def read_signals_csv(path: str) -> dict[str, np.ndarray]:
    """``signals.csv`` (or any CSV of a header and numbers) by column name, a float per row, an empty field NaN.

    A file of plain numbers (what ``signal_log.CsvSignalSink`` writes: no quotes, every row as long as the
    header) is parsed by numpy's C reader (``_numeric_table``: ~2x faster, its floats Python's ``float()``
    of each field, bit for bit); any other goes through ``csv.reader`` and ``float()`` field by field
    (``_rows_table``), the answer or the error that reader gives."""
    with open(path, newline="", encoding="utf-8") as fh:
        text = fh.read()
    table = _numeric_table(text)
    header, arr = table if table is not None else _rows_table(text)
    return {name: arr[:, i] for i, name in enumerate(header)}


# what _numeric_table parses itself: digits, signs, dots, exponents, nan and inf, separators (after CRLF -> LF)
_PLAIN_NUMBERS = re.compile(r"[0-9eE.,+\-nNaAiIfF\n]*")


def _rows_table(text: str) -> tuple[list[str], np.ndarray]:
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader)
    data = [[float(x) if x != "" else math.nan for x in row] for row in reader]
    return header, np.asarray(data, dtype=float).reshape(-1, len(header))


def _numeric_table(text: str) -> tuple[list[str], np.ndarray] | None:
    """``(header, rows x columns)`` of a CSV of plain numbers with at least two columns and one row, every row
    as long as the header; None for anything else (quotes, blank lines, other characters, ragged rows)."""
    header_line, _, body = text.partition("\n")
    header_line = header_line[:-1] if header_line.endswith("\r") else header_line
    body = body.replace("\r\n", "\n")
    body = body[:-1] if body.endswith("\n") else body
    header = header_line.split(",")
    if '"' in header_line or "\r" in header_line or len(header) < 2 or not body or "\n\n" in body \
            or not _PLAIN_NUMBERS.fullmatch(body):
        return None
    lines = body.split("\n")
    if any(line.count(",") != len(header) - 1 for line in lines):
        return None
    # an empty field (between two commas, first or last on its line) reads as NaN: ",," twice covers a run
    body = f"\n{body}\n".replace(",,", ",nan,").replace(",,", ",nan,").replace("\n,", "\nnan,").replace(",\n", ",nan\n")
    try:
        arr = np.loadtxt(body[1:-1].split("\n"), delimiter=",", comments=None, dtype=float, ndmin=2)
    except ValueError:  # a field that is no number: csv.reader and float() say which
        return None
    return (header, arr) if arr.shape == (len(lines), len(header)) else None


def frame_statistics(tx: int, receive_stats: list, saturated: int = 0) -> dict:
    """Merge the nodes' frame counters into the summary's ``frames`` object. ``receive_stats``: each node's
    ``codec.ReceiveStats``, or its ``{"accepted", "lost", "rejected_by_reason", "ignored_by_reason"}`` as a
    node process writes it; ``saturated``: signal values sent clamped to their DBC range (see
    ``codec.FrameSender``). ``ignored_by_reason`` always holds every ``codec.IGNORE_REASONS`` key."""
    by_reason: dict[str, int] = {}
    ignored: dict[str, int] = dict.fromkeys(IGNORE_REASONS, 0)
    rx = lost = 0
    for stats in receive_stats:
        if isinstance(stats, dict):
            accepted, n_lost, reasons, ignored_reasons = (
                stats.get("accepted", 0), stats.get("lost", 0), stats.get("rejected_by_reason", {}),
                stats.get("ignored_by_reason", {}))
        else:
            accepted, n_lost, reasons, ignored_reasons = (stats.accepted, stats.lost, stats.rejected_by_reason,
                                                          stats.ignored_by_reason)
        rx += accepted + sum(reasons.values())
        lost += n_lost
        for reason, n in reasons.items():
            by_reason[reason] = by_reason.get(reason, 0) + n
        for reason, n in ignored_reasons.items():
            ignored[reason] = ignored.get(reason, 0) + n
    return {"tx": tx, "rx": rx, "rejected": sum(by_reason.values()), "rejected_by_reason": by_reason,
            "lost": lost, "saturated": saturated, "ignored_by_reason": ignored}


def write_json(path: str, data: dict) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2, sort_keys=False)
        fh.write("\n")
    os.replace(tmp, path)
