"""100 Hz task scheduler with absolute deadlines and an injectable clock.

Like python-can's periodic sender, the due time advances by exactly one period each cycle
(``due += period``), so sleeping late never accumulates drift. A cycle that starts more than one
period after its due time is *late*: the missed slots are counted as deadline misses and skipped, the
schedule jumps to the next future slot (no burst of catch-up cycles).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from tcu_emulator.duration_histogram import DurationHistogramUs


class RealClock:
    """Wall clock: monotonic seconds, real sleep."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t_s: float) -> None:
        delay = t_s - time.monotonic()
        if delay > 0:
            time.sleep(delay)


class SimClock:
    """Simulated clock: time moves only when someone sleeps on it (or ``advance`` is called)."""

    def __init__(self, t0_s: float = 0.0):
        self.t_s = t0_s

    def now(self) -> float:
        return self.t_s

    def sleep_until(self, t_s: float) -> None:
        if t_s > self.t_s:
            self.t_s = t_s

    def advance(self, dt_s: float) -> None:
        self.t_s += dt_s


@dataclass
class CycleTiming:
    """One scheduler tick: its index, the slot it was due, when it really started (clock seconds)."""

    index: int
    due_s: float
    start_s: float
    missed_before: int


class PeriodicScheduler:
    """Absolute-deadline periodic scheduler.

    ``wait_next()`` sleeps until the next due slot and returns its ``CycleTiming``. Start-to-start
    periods (µs) of every cycle are counted in a fixed-size histogram (p50/p99 to 1 µs, exact max), so
    the memory stays flat however long the run.
    """

    def __init__(self, period_s: float, clock, t0_s: float | None = None):
        if period_s <= 0:
            raise ValueError(f"scheduler period must be > 0 s, got {period_s}")
        self.period_s = period_s
        self.clock = clock
        self._due_s = clock.now() if t0_s is None else t0_s
        self.index = 0
        self.deadline_misses = 0
        self.period_histogram = DurationHistogramUs()
        self._last_start_s: float | None = None

    def wait_next(self) -> CycleTiming:
        clock = self.clock
        clock.sleep_until(self._due_s)
        start_s = clock.now()
        missed = 0
        lateness_s = start_s - self._due_s
        if lateness_s >= self.period_s:
            missed = int(lateness_s // self.period_s)
            self.deadline_misses += missed
            self._due_s += missed * self.period_s
            self.index += missed
        timing = CycleTiming(self.index, self._due_s, start_s, missed)
        if self._last_start_s is not None:
            self.period_histogram.add((start_s - self._last_start_s) * 1e6)
        self._last_start_s = start_s
        self._due_s += self.period_s
        self.index += 1
        return timing


def period_statistics_us(periods_us) -> dict[str, float]:
    """p50 / p99 / max of start-to-start periods in µs (zeros if fewer than two cycles ran).

    ``periods_us`` is a ``DurationHistogramUs`` or any iterable of periods: one definition for every engine.
    """
    if isinstance(periods_us, DurationHistogramUs):
        return periods_us.statistics()
    histogram = DurationHistogramUs()
    for period_us in periods_us:
        histogram.add(period_us)
    return histogram.statistics()
