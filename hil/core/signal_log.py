"""Where the TCU's log rows go (``tcu_emulator.signal_columns.SignalSink``): a streaming ``signals.csv``, or
an in-memory column store for runs that write no files.

Neither keeps a row it has written: the CSV sink holds none (a run of any length keeps its memory flat), and
the column store, chosen explicitly by a caller that writes no files (studies, Monte Carlo), is the one place
rows are kept: 8 bytes a value, about 180 bytes a cycle.
"""
from __future__ import annotations

import csv
import math
from array import array
from collections.abc import Callable, Iterable
from typing import Any, TextIO

import numpy as np

SIGNALS_FILE = "signals.csv"
FLUSH_EVERY_S = 1.0  # the CSV reaches the disk at least once a second of node time
TIME_TOLERANCE_S = 1e-6  # node times are sums of periods


CSV_LINE_END = "\r\n"  # csv.writer's default (the excel dialect), the file opened with newline=""


def csv_fields(row: tuple) -> list:
    """One row as ``signals.csv`` writes it: floats with 6 significant digits, NaN empty, integers as they are."""
    return ["" if isinstance(v, float) and math.isnan(v) else (f"{v:.6g}" if isinstance(v, float) else v)
            for v in row]


def _prints_digits_only(value_type: type) -> bool:
    """Whether ``str()`` of every value of ``value_type`` is an integer's digits (or ``True``/``False``): int,
    bool, and IntEnum-like types whose ``__str__`` is the int's (Python >= 3.11's IntEnum)."""
    if value_type is bool:
        return True
    if not issubclass(value_type, int):
        return False
    return value_type.__str__ is int.__repr__ or (value_type.__str__ is object.__str__
                                                  and value_type.__repr__ is int.__repr__)


class CsvRowFormat:
    """``line(row)``: the line ``csv.writer`` writes for ``csv_fields(row)``, made by one ``%`` format per row.

    The template is built once per row *shape* (the tuple of the values' types): ``%.6g`` for a float (the
    f-string's formatting exactly), ``%s`` for an integer, and each NaN, printed ``nan`` by ``%.6g``, made an
    empty field by removing ``nan`` from the line (no integer field can print it). A row of any other value
    (a string, None...) or of one field (``csv.writer`` quotes a lone empty field) has no template:
    ``line`` returns None and the caller writes the row through ``csv.writer``.
    """

    def __init__(self) -> None:
        self._templates: dict[tuple[type, ...], str | None] = {}

    def line(self, row: tuple) -> str | None:
        if type(row) is not tuple:  # % takes its values from a tuple only
            row = tuple(row)
        shape = tuple(map(type, row))
        try:
            template = self._templates[shape]
        except KeyError:
            template = self._templates[shape] = self._template(shape)
        if template is None:
            return None
        return (template % row).replace("nan", "")

    @staticmethod
    def _template(shape: tuple[type, ...]) -> str | None:
        if len(shape) < 2:
            return None
        fields = []
        for value_type in shape:
            if issubclass(value_type, float):
                fields.append("%.6g")
            elif _prints_digits_only(value_type):
                fields.append("%s")
            else:
                return None
        return ",".join(fields) + CSV_LINE_END


class CsvSignalSink:
    """``signals.csv`` written as the run goes: the header at ``start``, each row as it comes, flushed to the
    file at least once a second of node time (the first column, ``t_s``) and at ``close``. A run that is
    killed keeps everything up to its last flush. ``defer_flushes``: a row only marks the flush due and the
    real-time task runs it after its cycle's work (``flush_if_due``)."""

    def __init__(self, path: str, flush_every_s: float = FLUSH_EVERY_S, defer_flushes: bool = False):
        self.path = path
        self.flush_every_s = flush_every_s
        self.defer_flushes = defer_flushes  # real time: flush_if_due() after the cycle's work, not inside it
        self.flush_due = False
        self.rows_written = 0
        self._fh: TextIO | None = None
        self._writerow: Callable[[Iterable[Any]], Any] = self._not_started
        self._write: Callable[[str], Any] = self._not_started
        self._row_format = CsvRowFormat()  # the rows' lines, as csv.writer would write them
        self._flush: Callable[[], None] = self._not_started
        self._next_flush_s = -math.inf

    def _not_started(self, *_: object) -> None:
        raise RuntimeError(f"{self.path}: the signal log was not started (start(columns) first)")

    def start(self, columns: tuple[str, ...]) -> None:
        if self._fh is not None:
            raise RuntimeError(f"{self.path}: the signal log was started already")
        if columns[0] != "t_s":
            raise ValueError(f"{self.path}: the first column must be t_s, got {columns[0]!r}")
        fh = self._fh = open(self.path, "w", newline="", encoding="utf-8")
        writer = csv.writer(fh)
        writer.writerow(columns)
        self._writerow = writer.writerow
        self._write = fh.write
        self._flush = fh.flush

    def append(self, row: tuple) -> None:
        line = self._row_format.line(row)
        if line is None:
            self._writerow(csv_fields(row))
        else:
            self._write(line)
        self.rows_written += 1
        t_s = row[0]
        if t_s >= self._next_flush_s:
            if self.defer_flushes:
                self.flush_due = True
            else:
                self._flush()
            self._next_flush_s = t_s + self.flush_every_s - TIME_TOLERANCE_S

    def flush_if_due(self) -> bool:
        """With ``defer_flushes``: the flush a row made due, now (after the cycle's work); whether one ran."""
        if not self.flush_due:
            return False
        self.flush_due = False
        self._flush()
        return True

    def close(self) -> None:
        """Flush and close the file (again: nothing happens); a sink never started has no file."""
        if self._fh is not None and not self._fh.closed:
            self._fh.close()


class SignalStore:
    """The in-memory column store: every value as a float (8 bytes), ``signals()`` by column name."""

    def __init__(self) -> None:
        self.columns: tuple[str, ...] = ()
        self._values = array("d")

    def start(self, columns: tuple[str, ...]) -> None:
        if self.columns:
            raise RuntimeError("the signal store was started already")
        self.columns = tuple(columns)

    def append(self, row: tuple) -> None:
        self._values.extend(row)

    @property
    def rows_written(self) -> int:
        return len(self._values) // len(self.columns) if self.columns else 0

    def signals(self) -> dict[str, np.ndarray]:
        """``{column: values}``, one float per cycle (a copy), as ``recorder.read_signals_csv`` returns a file's."""
        table = np.array(self._values, dtype=float).reshape(-1, len(self.columns))
        return {name: table[:, i] for i, name in enumerate(self.columns)}

    def close(self) -> None:
        """Nothing to close (the same call as the CSV sink's)."""
