"""100 Hz scheduler on a simulated clock: absolute deadlines, no drift, late cycles counted and skipped."""
import pytest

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
