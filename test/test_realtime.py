"""The realtime schedule and its lateness reports (core.realtime), with a fake clock."""
import math

from iwip_rise_ros.core.realtime import DeadlineSchedule, Histogram, MS, TimingMonitor
import pytest

PERIOD = 1 * MS


def test_deadlines_are_absolute_so_lateness_does_not_drift():
    """Steps taken 0.3 ms late keep the grid: deadline n is start + n period."""
    schedule = DeadlineSchedule(PERIOD, 5 * MS)
    for n in range(1, 1001):
        now = 5 * MS + n * PERIOD + 300_000          # always 0.3 ms late
        assert schedule.wait_ns(now) == -300_000
        assert schedule.step(now) == (300_000, 0)
    assert schedule.deadline_ns == 5 * MS + 1001 * PERIOD and schedule.missed == 0


def test_a_step_more_than_a_period_late_skips_the_missed_deadlines():
    """2.5 periods late: two deadlines missed, the next is the first one still ahead."""
    schedule = DeadlineSchedule(PERIOD, 0)
    assert schedule.wait_ns(400_000) == 600_000
    with pytest.raises(ValueError, match='ahead'):
        schedule.step(400_000)
    assert schedule.step(PERIOD + 2 * PERIOD + PERIOD // 2) == (2 * PERIOD + PERIOD // 2, 2)
    assert schedule.deadline_ns == 4 * PERIOD and schedule.missed == 2
    assert schedule.step(4 * PERIOD) == (0, 0) and schedule.steps == 2
    with pytest.raises(ValueError):
        DeadlineSchedule(0, 0)


def test_histogram_percentiles_in_fixed_memory():
    """A million samples occupy at most bins + 1 counters; percentiles within one bin."""
    hist = Histogram(bin_ns=10_000, bins=100)
    assert math.isnan(hist.percentile(0.5))
    for i in range(1_000_000):
        hist.add((i % 1000) * 1000)          # 0 .. 0.999 ms uniformly
    assert len(hist.counts) <= 101 and hist.total == 1_000_000
    assert 500_000 <= hist.percentile(0.5) <= 510_000
    assert 990_000 <= hist.percentile(0.99) <= 999_000 == hist.max_ns
    hist.add(5 * MS)                          # beyond the last bin: the overflow bin
    assert hist.percentile(1.0) == 5 * MS
    hist.add(-7)
    assert hist.counts[0] >= 1
    hist.clear()
    assert hist.total == 0 and not hist.counts


def test_monitor_reports_each_window_and_the_slowdown():
    """One report per second of steps, with their lateness; the summary says how slow."""
    monitor = TimingMonitor(PERIOD, 0, window_ns=1000 * MS)
    schedule = DeadlineSchedule(PERIOD, 0)
    reports = []
    now = 0
    for n in range(3000):
        now = schedule.deadline_ns + (100_000 if n % 2 else 50_000)
        if n == 1500:
            now += 3 * PERIOD + 200_000      # one stall: 3 periods missed
        report = monitor.step(now, *schedule.step(now))
        if report:
            reports.append(report)
    assert len(reports) == 3, reports          # windows end at 1, 2 and 3 s
    assert reports[0].startswith('timing: 1000 steps in 1.00 s') and '0 missed' in reports[0]
    assert 'p50 0.060 ms p99 0.100 ms max 0.100 ms' in reports[0]
    assert '3 missed periods' in reports[1] and 'max 3.250 ms' in reports[1]
    assert monitor.missed == 3 and monitor.late_steps == 1 and monitor.steps == 3000
    assert monitor.real_time_factor() == pytest.approx(3000 / 3003.1, rel=1e-4)
    summary = monitor.summary()
    assert '1 steps more than one period late' in summary
    assert '0.9990x real time (0.10 % slower than real time)' in summary, summary


def test_no_window_reports_when_disabled():
    """window_ns 0: the monitor only keeps the run's figures."""
    monitor = TimingMonitor(PERIOD, 0, window_ns=0)
    assert all(monitor.step(n * PERIOD, 0, 0) is None for n in range(1, 5000))
    assert monitor.real_time_factor() == pytest.approx(1.0)
