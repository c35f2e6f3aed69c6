"""A periodic task's execution-time telemetry: compute time per cycle and |period deviation|, in constant memory.

``compute_us`` is the time from the start of a cycle (the moment the scheduler woke it) to the end of its
work, as Simulink Real-Time's task execution time (TET); ``period_deviation_us`` is the start-to-start
period's distance from the nominal one, |period - T|. Both are counted in ``DurationHistogramUs`` (1 µs bins,
exact maximum), so an hours-long run keeps a few MB at most; ``statistics`` gives ``{p50, p99, max}``.
"""
from __future__ import annotations

from tcu_emulator.duration_histogram import DurationHistogramUs


class CycleTelemetry:
    """Compute time and |period deviation| of a task with period ``period_s`` (clock times in s, figures in µs)."""

    def __init__(self, period_s: float):
        self.period_s = period_s
        self.compute = DurationHistogramUs()
        self.period_deviation = DurationHistogramUs()
        self._last_start_s: float | None = None

    def started(self, start_s: float) -> None:
        """A cycle started at ``start_s`` (s): counts |start-to-start period - T| from the second cycle on."""
        if self._last_start_s is not None:
            self.period_deviation.add(abs(start_s - self._last_start_s - self.period_s) * 1e6)
        self._last_start_s = start_s

    def worked(self, start_s: float, end_s: float) -> None:
        """The cycle that started at ``start_s`` finished its work at ``end_s`` (s, the same clock)."""
        self.compute.add((end_s - start_s) * 1e6)

    def compute_us(self) -> dict[str, float]:
        """``{p50, p99, max}`` of the compute time per cycle, µs (zeros before the first cycle)."""
        return self.compute.statistics()

    def period_deviation_us(self) -> dict[str, float]:
        """``{p50, p99, max}`` of |period - T|, µs (zeros before the second cycle)."""
        return self.period_deviation.statistics()
