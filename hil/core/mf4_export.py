"""The run as an ASAM MDF 4 measurement file (``can.mf4``) that asammdf's viewer (and other MDF tools) open
with names and units: made at the end of a run from its CAN log and ``signals.csv`` (``--log-format mf4``).

Channel groups, all on one time base (s from the run's t = 0, the file header's start time):
- ``CAN``: every frame as ASAM MDF bus logging (``CAN_DataFrame``: ID, DLC, data bytes, direction Tx/Rx),
  as python-can's ``MF4Writer`` writes it, so ``can.MF4Reader`` and ``hil replay`` read the frames back;
- one group per DBC message (its name; every message of the DBC, with no sample where the log has none of
  its frames): each signal decoded to its physical value, named, unit and comment from the DBC;
- ``signals.csv``: every column of the TCU's log, named and with its unit (``tcu_emulator.signal_columns``).

The DBC is not attached to the raw frames: asammdf would decode them a second time on opening.
Written at the end, not streamed: an MF4 is only readable once its blocks are complete, and the CAN log it is
made from (``can.blf``) is the crash-safe record (a killed node's last second aside), so ``hil run`` makes the
MF4 from what a killed TCU left too.
"""
from __future__ import annotations

import os
from datetime import datetime, timezone
from typing import Any

import can
import cantools
import numpy as np

from hil.core.extras import require
from hil.core.recorder import LOG_FORMATS, MF4_FORMAT, read_signals_csv
from tcc_can.codec import DEFAULT_DBC_PATH
from tcu_emulator.signal_columns import NOT_ESTIMATOR_NAMES, PUBLISHED, Column, signal_columns

MF4_FILE = "can.mf4"
CAN_GROUP = "CAN"
SIGNALS_GROUP = "signals.csv"
TIME_COLUMN = "t_s"  # signals.csv's node time: the master channel of its group


def check_log_formats(formats) -> None:
    """Before a run: ``ValueError`` for a name not in ``recorder.LOG_FORMATS``; ``MissingExtraError`` naming the
    ``mf4`` extra when ``mf4`` is asked for without asammdf."""
    unknown = [name for name in formats if name not in LOG_FORMATS]
    if unknown:
        raise ValueError(f"log formats {', '.join(unknown)}: expected some of {', '.join(LOG_FORMATS)}")
    if MF4_FORMAT in formats:
        require("asammdf", "--log-format mf4")


def signals_csv_columns(header: list[str]) -> list[Column]:
    """The ``signal_columns.Column`` (name, unit, meaning) of each column of a ``signals.csv`` header: the
    estimators and status columns it holds are read from the names (``pressure_<name>_bar``,
    ``<name>_status``); a column the TCU would not write gets no unit."""
    estimators = [name[len("pressure_"):-len("_bar")] for name in header
                  if name.startswith("pressure_") and name.endswith("_bar")]
    estimators = [name for name in estimators if name not in NOT_ESTIMATOR_NAMES and name not in PUBLISHED]
    statuses = [name[:-len("_status")] for name in header if name.endswith("_status")]
    try:
        known = {c.name: c for c in signal_columns(estimators, [s for s in statuses if s in estimators])}
    except ValueError:
        known = {}
    return [known.get(name, Column(name, "", "")) for name in header]


def _bus_logging_records(frames: list[can.Message]):
    from can.io.mf4 import STD_DTYPE  # python-can's layout of ASAM bus logging; needs asammdf (the mf4 extra)

    records = np.zeros(len(frames), dtype=STD_DTYPE)
    records["CAN_DataFrame.BusChannel"] = 1  # the bench is one bus, channel 1 (as in can.blf)
    records["CAN_DataFrame.ID"] = [m.arbitration_id for m in frames]
    records["CAN_DataFrame.IDE"] = [int(m.is_extended_id) for m in frames]
    records["CAN_DataFrame.DLC"] = [m.dlc for m in frames]
    records["CAN_DataFrame.DataLength"] = [len(m.data) for m in frames]
    records["CAN_DataFrame.Dir"] = [0 if m.is_rx else 1 for m in frames]  # ASAM: 0 Rx, 1 Tx
    data = records["CAN_DataFrame.DataBytes"]
    for i, msg in enumerate(frames):
        data[i, :len(msg.data)] = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    return records


def _decoded_groups(frames: list[can.Message], times_s: np.ndarray, db) -> list[tuple[Any, np.ndarray, list]]:
    """Per DBC message: (message, timestamps s, decoded values per frame); a frame the DBC cannot decode
    (e.g. cut short by a ``wrong_dlc`` fault) is left out of its message's group (the CAN group holds it)."""
    by_id: dict[int, list[int]] = {}
    for i, msg in enumerate(frames):
        if not msg.is_extended_id:
            by_id.setdefault(msg.arbitration_id, []).append(i)
    out = []
    for message in db.messages:
        kept, values = [], []
        for i in by_id.get(message.frame_id, ()):
            try:
                values.append(message.decode(bytes(frames[i].data), decode_choices=False))
            except (cantools.database.DecodeError, ValueError, KeyError):
                continue
            kept.append(i)
        out.append((message, times_s[kept], values))
    return out


def write_mf4(path: str, can_log_path: str, signals_path: str | None = None, t0_s: float | None = None,
              dbc_path: str = DEFAULT_DBC_PATH) -> dict:
    """Write ``path`` (MF4) from the CAN log ``can_log_path`` (any python-can reader: can.blf) and, if given
    and present, ``signals.csv``. ``t0_s``: the absolute time (s) of the run's t = 0, which the CAN log's
    timestamps count from (lockstep 0.0; real time the wall-clock time of the TCU's first cycle); ``None``:
    the first frame's. Returns ``{"frames", "undecoded", "signal_rows"}``. Needs asammdf (the ``mf4`` extra)."""
    require("asammdf", "--log-format mf4")
    from asammdf import MDF, Signal  # optional heavy dependency (the mf4 extra; imports pandas): only here
    from asammdf.blocks.v4_blocks import SourceInformation
    from asammdf.blocks.v4_constants import BUS_TYPE_CAN, SOURCE_BUS

    with can.LogReader(can_log_path) as reader:
        frames = [m for m in reader if not (m.is_error_frame or m.is_remote_frame)]
    if t0_s is None:
        t0_s = frames[0].timestamp if frames else 0.0
    times_s = np.array([m.timestamp for m in frames], dtype=float) - t0_s
    mdf = MDF(version="4.10")
    mdf.header.start_time = datetime.fromtimestamp(t0_s, timezone.utc)
    mdf.header.comment = (f"tcc-hil run: CAN frames from {os.path.basename(can_log_path)}, decoded with "
                          f"{os.path.basename(dbc_path)}" + (", and signals.csv" if signals_path else ""))
    mdf.append(Signal(name="CAN_DataFrame", samples=_bus_logging_records(frames), timestamps=times_s,
                      source=SourceInformation(source_type=SOURCE_BUS, bus_type=BUS_TYPE_CAN)),
               acq_name=CAN_GROUP, comment="every CAN frame of the log (ASAM MDF bus logging)")
    with open(dbc_path, "rb") as fh:
        dbc_bytes = fh.read()
    db = cantools.database.load_string(dbc_bytes.decode("utf-8"), database_format="dbc")
    decoded = 0
    for message, times, values in _decoded_groups(frames, times_s, db):
        decoded += len(times)
        signals = [Signal(samples=np.array([v[s.name] for v in values], dtype=float), timestamps=times,
                          name=s.name, unit=s.unit or "", comment=s.comment or "",
                          display_names={f"{message.name}.{s.name}": "message_name"})
                   for s in message.signals]
        mdf.append(signals, acq_name=message.name,
                   comment=f"{message.name} (0x{message.frame_id:X}): {message.comment or ''}".rstrip(": "))
    rows = 0
    if signals_path and os.path.exists(signals_path):
        rows = _append_signals_csv(mdf, Signal, signals_path)
    mdf.attach(dbc_bytes, file_name=os.path.basename(dbc_path), comment="the DBC the groups were decoded with",
               embedded=True)  # as a file attachment of the measurement, not of the raw frames
    mdf.save(path, overwrite=True, compression=2)  # transposed deflate, as python-can's MF4Writer
    mdf.close()
    return {"frames": len(frames), "undecoded": sum(1 for m in frames if not m.is_extended_id) - decoded,
            "signal_rows": rows}


def _append_signals_csv(mdf, signal_class, path: str) -> int:
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = read_signals_csv(path)
    times = data[TIME_COLUMN] if TIME_COLUMN in data else np.arange(len(next(iter(data.values()), [])), dtype=float)
    signals = [signal_class(samples=data[c.name], timestamps=times, name=c.name, unit=c.unit, comment=c.meaning)
               for c in signals_csv_columns(header) if c.name != TIME_COLUMN]
    if signals:
        mdf.append(signals, acq_name=SIGNALS_GROUP, comment="the TCU's log, one row per 100 Hz cycle")
    return int(times.size)
