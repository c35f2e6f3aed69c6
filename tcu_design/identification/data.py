"""Recorded identification data: reading ``t_s, duty_pct, pressure_bar`` from a CSV file onto a uniform grid."""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)


CSV_COLUMNS = ("t_s", "duty_pct", "pressure_bar")


def min_csv_samples(na: int = 10, nb: int = 10) -> int:
    """Fewest samples :func:`read_identification_csv` accepts: ``4 (na + nb) + max(na, nb)`` (90 for 10/10).

    That leaves at least four equations per ARX parameter after the ``max(na, nb)`` start-up samples.
    """
    return 4 * (na + nb) + max(na, nb)


def read_identification_csv(
    path: str | Path,
    *,
    min_samples: int | None = None,
    max_jitter: float = 0.01,
    notes: list[str] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read ``t_s, duty_pct, pressure_bar`` from a CSV file with a header (extra columns are ignored).

    Returns ``(t_s, duty_pct, pressure_bar)`` on a uniform time grid; the model's sample time is then
    ``t_s[1] - t_s[0]`` (any rate is accepted; the observer applies Tustin with that dt).

    Non-uniform sampling: when ``max |dt - median(dt)| / median(dt) > max_jitter`` (1 %), the signals are
    resampled linearly onto ``t0 + k * median(dt)``; a note saying so is appended to ``notes`` (if given)
    and logged at WARNING level. A sample rate other than 100 Hz adds a note as well.

    Raises ``ValueError`` with one line ``"<path>: <what>"`` for: unreadable file, no header, a missing
    column, an empty / non-numeric / NaN / infinite value ("row N" counts data rows from 1; the file line
    is N + 1), fewer than ``min_samples`` rows (default :func:`min_csv_samples` = 90), or time that does
    not strictly increase ("non-monotone time at row N").
    """
    p = Path(path)
    min_n = min_csv_samples() if min_samples is None else int(min_samples)
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise ValueError(f"{p}: empty file (expected a header with {', '.join(CSV_COLUMNS)})")
            names = [h.strip() for h in header]
            cols = {}
            for c in CSV_COLUMNS:
                if c not in names:
                    raise ValueError(f"{p}: missing column '{c}' (header has: {', '.join(names)})")
                cols[c] = names.index(c)
            rows: list[tuple[float, float, float]] = []
            row_numbers: list[int] = []
            for row_no, row in enumerate(reader, start=1):
                if not row or all(not cell.strip() for cell in row):
                    continue
                values = []
                for c in CSV_COLUMNS:
                    j = cols[c]
                    cell = row[j].strip() if j < len(row) else ""
                    try:
                        x = float(cell)
                    except ValueError:
                        raise ValueError(
                            f"{p}: non-numeric value {cell!r} in column '{c}' at row {row_no}"
                        ) from None
                    if math.isnan(x):
                        raise ValueError(f"{p}: NaN in column '{c}' at row {row_no}")
                    if math.isinf(x):
                        raise ValueError(f"{p}: infinite value in column '{c}' at row {row_no}")
                    values.append(x)
                rows.append((values[0], values[1], values[2]))
                row_numbers.append(row_no)
    except OSError as exc:
        raise ValueError(f"{p}: cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a UTF-8 text file") from None
    if len(rows) < min_n:
        raise ValueError(f"{p}: fewer than {min_n} samples (got {len(rows)})")
    data = np.asarray(rows, dtype=float)
    t, u, y = data[:, 0], data[:, 1], data[:, 2]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{p}: non-monotone time at row {row_numbers[i]} (t_s={t[i]!r} after {t[i - 1]!r})")
    dt_med = float(np.median(dt))
    jitter = float(np.max(np.abs(dt - dt_med)) / dt_med)
    msgs: list[str] = []
    if jitter > max_jitter:
        n_new = int(math.floor((t[-1] - t[0]) / dt_med + 1e-9)) + 1
        t_new = t[0] + dt_med * np.arange(n_new)
        u = np.interp(t_new, t, u)
        y = np.interp(t_new, t, y)
        t = t_new
        msgs.append(
            f"{p}: sample time jitter {100.0 * jitter:.1f} % > {100.0 * max_jitter:.1f} %: "
            f"resampled linearly to dt = {dt_med:.6g} s ({n_new} samples)"
        )
        if n_new < min_n:
            raise ValueError(f"{p}: fewer than {min_n} samples after resampling (got {n_new})")
    if abs(dt_med - 0.01) > 1e-3 * 0.01:
        msgs.append(
            f"{p}: sample rate {1.0 / dt_med:.6g} Hz, not the TCU's 100 Hz: "
            f"the model's sample_time_s is {dt_med:.6g} s"
        )
    for msg in msgs:
        log.warning("%s", msg)
        if notes is not None:
            notes.append(msg)
    return t, u, y
