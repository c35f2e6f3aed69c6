"""Run directory: ``can.blf`` (python-can's writer, crash-safe), ``signals.csv`` read back, ``summary.json`` written.

``signals.csv`` itself (one row per TCU cycle) is written as the run goes by ``hil.core.signal_log``.
"""
from __future__ import annotations

import csv
import json
import math
import os

import can
import numpy as np

from tcc_can.codec import IGNORE_REASONS

CAN_LOG_FILE = "can.blf"
FLUSH_EVERY_S = 1.0  # the CAN log reaches the file at least once a second of frame time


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
    """The bench's CAN log: python-can's writer for the file's extension (BLF, ASC, candump .log...).

    The file is opened with the first frame, so a bench that fails to build leaves none behind. The bench
    is one bus, logged as channel 1: a transport's channel name (a virtual channel, a python-can-remote URL)
    is dropped, since BLF would read trailing digits of it as a channel number. Off the cycle path: a frame
    is only kept (appended to a list); the writer packs, compresses and writes what was kept when it is
    flushed, at the first frame and then at the first frame ``flush_every_s`` of frame time after the last
    flush. Crash-safe as before: each flush leaves the file complete (a BLF file with its header,
    ``DurableBLFWriter``; a text log flushed), so a killed node loses at most the last second and leaves a
    readable file with absolute timestamps. The file's bytes are what writing each frame at once gives.
    """

    def __init__(self, path: str, flush_every_s: float = FLUSH_EVERY_S):
        self.path = path
        self.flush_every_s = flush_every_s
        self.writer: can.Listener | None = None
        self._next_flush_s = -math.inf
        self._pending: list[can.Message] = []

    def on_message_received(self, msg: can.Message) -> None:
        msg.channel = None
        self._pending.append(msg)
        if msg.timestamp >= self._next_flush_s:
            self.flush()
            self._next_flush_s = msg.timestamp + self.flush_every_s

    def _write_pending(self) -> None:
        if not self._pending:
            return
        if self.writer is None:
            self.writer = DurableBLFWriter(self.path) if self.path.lower().endswith(".blf") else can.Logger(self.path)
        write = self.writer.on_message_received
        for msg in self._pending:
            write(msg)
        self._pending = []

    def flush(self) -> None:
        """Everything logged so far onto the file (as a complete BLF file for ``.blf``)."""
        self._write_pending()
        if isinstance(self.writer, DurableBLFWriter):
            self.writer.commit()
            return
        file = getattr(self.writer, "file", None)  # python-can's text writers (ASC, candump .log...)
        if file is not None:
            file.flush()

    def stop(self) -> None:
        self._write_pending()
        if self.writer is not None:
            self.writer.stop()


class LoggedBus(can.BusABC):
    """A node's bus with its CAN log on it: every frame the node receives or sends goes to ``log`` (a
    ``can.Listener``), in the order they cross; the frames a node sends are logged as they leave for the
    wire, behind any fault-injecting bus (``hil.core.faults``), so the log holds the wire's frames.
    Shutting it down shuts down the bus it wraps."""

    def __init__(self, bus: can.BusABC, log: can.Listener):
        self.bus = bus
        self.log = log
        self.channel_info = f"{bus.channel_info} (logged)"
        super().__init__(channel=bus.channel_info)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.bus.send(msg, timeout)
        self.log(msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if self.filters is not None:  # python-can's own loop applies them
            return super().recv(timeout)
        msg = self.bus.recv(timeout)  # the cycle path: no second timeout loop around the wrapped bus's
        if msg is not None:
            self.log(msg)
        return msg

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self.bus.recv(timeout)
        if msg is not None:
            self.log(msg)
        return msg, True

    def shutdown(self) -> None:
        super().shutdown()
        self.bus.shutdown()


def read_signals_csv(path: str) -> dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = [[float(x) if x != "" else math.nan for x in row] for row in reader]
    arr = np.asarray(data, dtype=float).reshape(-1, len(header))
    return {name: arr[:, i] for i, name in enumerate(header)}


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
