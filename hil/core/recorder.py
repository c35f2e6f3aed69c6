"""Run directory: ``signals.csv`` (one row per TCU cycle), ``can.blf`` (python-can writer), ``summary.json``."""
from __future__ import annotations

import csv
import json
import math
import os

import can
import numpy as np

from tcu_emulator.node import SIGNAL_COLUMNS

CAN_LOG_FILE = "can.blf"


class CanLog(can.Listener):
    """The bench's CAN log: python-can's writer for the file's extension (BLF, ASC, candump .log...).

    The bench is one bus, logged as channel 1: a transport's channel name (a virtual channel, a
    python-can-remote URL) is dropped, since BLF would read trailing digits of it as a channel number.
    """

    def __init__(self, path: str):
        self.path = path
        self.writer = can.Logger(path)

    def on_message_received(self, msg: can.Message) -> None:
        msg.channel = None
        self.writer.on_message_received(msg)

    def stop(self) -> None:
        self.writer.stop()


def _csv_row(row: tuple) -> list:
    return ["" if isinstance(v, float) and math.isnan(v) else (f"{v:.6g}" if isinstance(v, float) else v)
            for v in row]


def write_signals_csv(path: str, rows: list[tuple], columns=SIGNAL_COLUMNS) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in rows:
            writer.writerow(_csv_row(row))


class SignalLog:
    """``signals.csv`` written as the run goes: ``flush(rows)`` appends the rows not yet written, so a run
    that is killed keeps everything up to its last flush."""

    def __init__(self, path: str, columns=SIGNAL_COLUMNS):
        self._fh = open(path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._fh)
        self._writer.writerow(columns)
        self.written = 0

    def flush(self, rows: list[tuple]) -> None:
        for row in rows[self.written:]:
            self._writer.writerow(_csv_row(row))
        self.written = len(rows)
        self._fh.flush()

    def close(self, rows: list[tuple]) -> None:
        self.flush(rows)
        self._fh.close()


def read_signals_csv(path: str) -> dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = [[float(x) if x != "" else math.nan for x in row] for row in reader]
    arr = np.asarray(data, dtype=float).reshape(-1, len(header))
    return {name: arr[:, i] for i, name in enumerate(header)}


def frame_statistics(tx: int, receive_stats: list, saturated: int = 0) -> dict:
    """Merge the nodes' frame counters into the summary's ``frames`` object. ``receive_stats``: each node's
    ``codec.ReceiveStats``, or its ``{"accepted", "lost", "rejected_by_reason"}`` as a node process writes
    it; ``saturated``: signal values sent clamped to their DBC range (see ``codec.FrameSender``)."""
    by_reason: dict[str, int] = {}
    rx = lost = 0
    for stats in receive_stats:
        if isinstance(stats, dict):
            accepted, n_lost, reasons = (stats.get("accepted", 0), stats.get("lost", 0),
                                         stats.get("rejected_by_reason", {}))
        else:
            accepted, n_lost, reasons = stats.accepted, stats.lost, stats.rejected_by_reason
        rx += accepted + sum(reasons.values())
        lost += n_lost
        for reason, n in reasons.items():
            by_reason[reason] = by_reason.get(reason, 0) + n
    return {"tx": tx, "rx": rx, "rejected": sum(by_reason.values()), "rejected_by_reason": by_reason,
            "lost": lost, "saturated": saturated}


def write_json(path: str, data: dict) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2, sort_keys=False)
        fh.write("\n")
    os.replace(tmp, path)
