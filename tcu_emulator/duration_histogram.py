"""Fixed-size histogram of durations in µs: p50 / p99 / max of any number of samples in constant memory.

A real-time run of hours keeps its period (and compute-time) statistics here instead of a list of samples,
so the nodes' memory stays flat however long they run. Samples are counted in 1 µs bins from 0 to
``range_us``; the quantiles are nearest-rank on those bins (resolution 1 µs), the maximum is exact. A sample
beyond the range is counted in the top bin: a quantile that falls there reports the exact maximum
(an upper bound). A
negative duration (a recorded clock that stepped back) counts as 0 µs.
"""
from __future__ import annotations

import math

import numpy as np


class DurationHistogramUs:
    """Counts of durations (µs, >= 0) in 1 µs bins; ``statistics()`` gives p50 / p99 / max."""

    def __init__(self, range_us: int = 250_000):
        if range_us < 1:
            raise ValueError(f"histogram range must be >= 1 µs, got {range_us}")
        self._counts = np.zeros(range_us + 1, dtype=np.int64)  # the top bin holds everything beyond range_us
        self.count = 0
        self.max_us = 0.0
        self._lowest, self._highest = len(self._counts), -1  # the occupied bins lie within these

    def add(self, duration_us: float) -> None:
        """Count one duration (µs); a non-finite value is a caller's bug (ValueError)."""
        if not math.isfinite(duration_us):
            raise ValueError(f"duration must be finite, got {duration_us} µs")
        top = len(self._counts) - 1
        index = min(top, max(0, int(round(duration_us))))
        self._counts[index] += 1
        self._lowest, self._highest = min(self._lowest, index), max(self._highest, index)
        self.count += 1
        if duration_us > self.max_us:
            self.max_us = duration_us

    def add_many(self, durations_us: np.ndarray) -> None:
        """Count every duration of an array (µs), as ``add`` one by one would."""
        durations = np.asarray(durations_us, dtype=float)
        if durations.size == 0:
            return
        if not np.isfinite(durations).all():
            raise ValueError("durations must be finite")
        top = len(self._counts) - 1
        bins = np.clip(np.rint(durations), 0, top).astype(np.int64)  # rint: round half to even, as round()
        occupied, counts = np.unique(bins, return_counts=True)  # periods fill a few bins of the 250,001
        self._counts[occupied] += counts
        self._lowest, self._highest = min(self._lowest, int(occupied[0])), max(self._highest, int(occupied[-1]))
        self.count += int(durations.size)
        self.max_us = max(self.max_us, float(durations.max()))

    def quantile_us(self, q: float) -> float:
        """Nearest-rank quantile (rank ``round(q * (n - 1))`` of the sorted samples), to 1 µs."""
        return self._quantile_us(q, *self._occupied()) if self.count else 0.0

    def _occupied(self) -> tuple[np.ndarray, np.ndarray]:
        """The non-empty bins and their cumulative counts (the cumulative sum over all bins, at those bins)."""
        occupied = np.flatnonzero(self._counts[self._lowest:self._highest + 1]) + self._lowest
        return occupied, np.cumsum(self._counts[occupied])

    def _quantile_us(self, q: float, occupied: np.ndarray, cumulative: np.ndarray) -> float:
        rank = min(self.count - 1, int(round(q * (self.count - 1))))
        index = int(occupied[np.searchsorted(cumulative, rank + 1)])
        if index >= len(self._counts) - 1:  # in the overflow bin: the exact maximum is the honest figure
            return self.max_us
        return min(float(index), self.max_us)

    def statistics(self) -> dict[str, float]:
        """``{"p50", "p99", "max"}`` in µs (zeros when empty)."""
        if self.count == 0:
            return {"p50": 0.0, "p99": 0.0, "max": 0.0}
        occupied, cumulative = self._occupied()
        return {"p50": round(self._quantile_us(0.5, occupied, cumulative), 1),
                "p99": round(self._quantile_us(0.99, occupied, cumulative), 1), "max": round(self.max_us, 1)}
