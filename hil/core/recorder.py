"""Run directory: ``signals.csv`` (one row per TCU cycle), ``can.blf`` (python-can writer), ``summary.json``."""
from __future__ import annotations

import csv
import json
import math
import os

import can
import numpy as np

from tcc_can.enums import TccMode
from tcu_emulator.node import SIGNAL_COLUMNS

SLIP_SETTLE_S = 2.0  # slip error statistics exclude the first seconds (start-up transient)
STEADY_AFTER_STEP_S = 3.0  # "steady" slip error: samples whose target has not changed for this long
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
        self.writer.stop()  # slip error statistics exclude the first seconds (start-up transient)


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


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def _max_abs(x: np.ndarray) -> float | None:
    return float(np.max(np.abs(x))) if x.size else None


def error_statistics(rows: list[tuple]) -> dict:
    """Pressure errors of each estimator against the bench truth, and the slip tracking error."""
    if not rows:
        empty = {"rms": None, "max_abs": None}
        return {"pressure_error_bar": dict(empty), "slip_error_rpm": dict(empty)}
    a = np.asarray(rows, dtype=float)
    col = {name: a[:, i] for i, name in enumerate(SIGNAL_COLUMNS)}
    have_truth = np.isfinite(col["pressure_true_bar"]) & (col["inputs_valid"] > 0)
    pressure = {}
    for key, name in (("est", "pressure_est_bar"), ("pred", "pressure_pred_bar"), ("luen", "pressure_luen_bar"),
                      ("kf", "pressure_kf_bar")):
        err = (col[name] - col["pressure_true_bar"])[have_truth]
        pressure[key] = {"rms": _rms(err), "max_abs": _max_abs(err)}
    in_control = (col["mode"] == TccMode.SLIP_CONTROL) & (col["t_s"] >= col["t_s"][0] + SLIP_SETTLE_S)
    slip_err = (col["slip_rpm"] - col["target_slip_rpm"])[in_control]
    target = col["target_slip_rpm"]
    t = col["t_s"]
    last_change = np.maximum.accumulate(np.where(np.r_[True, np.abs(np.diff(target)) > 1e-9], t, -np.inf))
    steady = in_control & (t - last_change >= STEADY_AFTER_STEP_S)
    steady_err = (col["slip_rpm"] - target)[steady]
    return {
        "pressure_error_bar": {**pressure["est"], "samples": int(have_truth.sum()),
                               "predictor": pressure["pred"], "luenberger": pressure["luen"],
                               "kalman": pressure["kf"]},
        "slip_error_rpm": {"rms": _rms(slip_err), "max_abs": _max_abs(slip_err),
                           "mean": float(np.mean(slip_err)) if slip_err.size else None,
                           "from_s": SLIP_SETTLE_S, "samples": int(slip_err.size),
                           "steady_rms": _rms(steady_err), "steady_max_abs": _max_abs(steady_err),
                           "steady_after_step_s": STEADY_AFTER_STEP_S, "steady_samples": int(steady_err.size)},
    }


def frame_statistics(tx: int, receive_stats: list, saturated: int = 0) -> dict:
    """Merge the nodes' frame counters into the summary's ``frames`` object (``saturated``: signal values
    sent clamped to their DBC range, see ``codec.FrameSender``)."""
    by_reason: dict[str, int] = {}
    rx = lost = 0
    for stats in receive_stats:
        rx += stats.accepted + stats.rejected
        lost += stats.lost
        for reason, n in stats.rejected_by_reason.items():
            by_reason[reason] = by_reason.get(reason, 0) + n
    return {"tx": tx, "rx": rx, "rejected": sum(by_reason.values()), "rejected_by_reason": by_reason,
            "lost": lost, "saturated": saturated}


def write_json(path: str, data: dict) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2, sort_keys=False)
        fh.write("\n")
    os.replace(tmp, path)
