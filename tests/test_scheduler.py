"""100 Hz scheduler on a simulated clock: absolute deadlines, no drift, late cycles counted and skipped."""
import tracemalloc

import numpy as np
import pytest

from tcu_emulator.duration_histogram import DurationHistogramUs
from tcu_emulator.scheduler import PeriodicScheduler, SimClock, period_statistics_us


class JitterClock(SimClock):
    """Simulated clock whose sleeps overshoot by a scripted amount (a noisy OS)."""

    def __init__(self, overshoots_s):
        super().__init__(0.0)
        self.overshoots = list(overshoots_s)

    def sleep_until(self, t_s):
        super().sleep_until(t_s)
        if self.overshoots:
            self.t_s += self.overshoots.pop(0)


def test_no_drift_under_jitter():
    clock = JitterClock([0.0004] * 10_000)  # every wake-up 0.4 ms late
    sched = PeriodicScheduler(0.01, clock, t0_s=0.0)
    for _ in range(10_000):
        timing = sched.wait_next()
    assert timing.due_s == pytest.approx(99.99, abs=1e-9)  # due times stay on the 10 ms grid
    assert clock.now() == pytest.approx(99.99 + 0.0004, abs=1e-9)  # lateness does not accumulate
    assert sched.deadline_misses == 0


def test_late_cycle_counted_and_skipped_without_burst():
    overshoots = [0.0] * 5 + [0.035] + [0.0] * 5  # one 35 ms stall
    clock = JitterClock(overshoots)
    sched = PeriodicScheduler(0.01, clock, t0_s=0.0)
    dues = [sched.wait_next().due_s for _ in range(10)]
    assert sched.deadline_misses == 3
    # after the stall the schedule resumes on the grid: no two cycles inside one period (no catch-up burst)
    starts = [round(d, 6) for d in dues]
    assert all(b - a >= 0.01 - 1e-9 for a, b in zip(starts, starts[1:]))
    assert starts[6] == pytest.approx(0.09)


def test_period_statistics():
    stats = period_statistics_us([10_000.0] * 98 + [10_500.0, 30_000.0])
    assert stats["p50"] == 10_000.0 and stats["max"] == 30_000.0
    assert stats["p99"] == 10_500.0  # nearest rank: index round(0.99 * 99) = 98 of the sorted periods


def test_bad_period_rejected():
    with pytest.raises(ValueError, match="period"):
        PeriodicScheduler(0.0, SimClock())


def test_histogram_quantiles_equal_nearest_rank_of_the_sorted_samples():
    rng = np.random.default_rng(3)
    samples = np.round(rng.normal(10_000.0, 150.0, 20_000)).tolist() + [48_000.0]
    ordered = sorted(samples)
    n = len(ordered)
    histogram = DurationHistogramUs()
    for value in samples:
        histogram.add(value)
    assert histogram.count == n
    for q in (0.5, 0.99):
        assert histogram.quantile_us(q) == ordered[int(round(q * (n - 1)))]
    assert histogram.statistics()["max"] == 48_000.0


def test_histogram_beyond_range_reports_the_exact_maximum():
    histogram = DurationHistogramUs(range_us=1_000)
    for value in (10.0, 2_500.4, 3_000.7):
        histogram.add(value)
    # both quantiles fall beyond the range: reported as the exact maximum, an upper bound (true p50 2,500.4)
    assert histogram.statistics() == {"p50": 3_000.7, "p99": 3_000.7, "max": 3_000.7}
    with pytest.raises(ValueError, match="finite"):
        histogram.add(float("nan"))


class CyclingJitterClock(SimClock):
    """Simulated clock whose sleeps overshoot by 0, 0.1 or 0.3 ms in turn (allocates nothing per sleep)."""

    def __init__(self):
        super().__init__(0.0)
        self.calls = 0

    def sleep_until(self, t_s):
        super().sleep_until(t_s)
        self.calls += 1
        self.t_s += (0.0, 0.0001, 0.0003)[self.calls % 3]


def test_scheduler_memory_is_flat_over_a_long_run():
    """An hour of 100 Hz periods must not be kept one by one (a soak's RSS grew ~3.8 kB/s that way)."""
    sched = PeriodicScheduler(0.01, CyclingJitterClock(), t0_s=0.0)
    for _ in range(1_000):
        sched.wait_next()
    tracemalloc.start()
    before, _ = tracemalloc.get_traced_memory()
    for _ in range(50_000):
        sched.wait_next()
    after, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert after - before < 20_000  # bytes: a list or deque of 50,000 floats would take ~1.6 MB
    assert sched.period_histogram.count == 50_999
    # overshoots 0, 0.1, 0.3 ms in turn: periods 10,100 / 10,200 / 9,700 µs
    assert period_statistics_us(sched.period_histogram) == {"p50": 10_100.0, "p99": 10_200.0, "max": 10_200.0}
