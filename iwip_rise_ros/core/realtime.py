"""
Realtime timing of the loop, free of ROS: absolute deadlines, lateness in fixed memory.

:class:`DeadlineSchedule` places step n at ``start + n period`` of a steady clock (the next
deadline is the last one plus the period, never "now plus the period", so lateness does
not accumulate into drift); a step later than a whole period skips the deadlines it
missed. :class:`Histogram` keeps durations in fixed bins (percentiles without keeping the
samples). :class:`TimingMonitor` turns step lateness into a report per window and a run
summary (how much slower than real time the run went). Times are integer nanoseconds.
"""
import math

MS = 1_000_000   # ns


class DeadlineSchedule:
    """Deadlines ``start_ns + n period_ns``; ``step`` takes the one due and skips missed ones."""

    def __init__(self, period_ns: int, start_ns: int):
        """First deadline one period after ``start_ns``."""
        if period_ns <= 0:
            raise ValueError(f'period must be positive; got {period_ns} ns')
        self.period_ns = period_ns
        self.start_ns = start_ns
        self.deadline_ns = start_ns + period_ns
        self.steps = 0
        self.missed = 0          # deadlines passed without a step

    def wait_ns(self, now_ns: int) -> int:
        """Return the time left until the next deadline (<= 0: a step is due)."""
        return self.deadline_ns - now_ns

    def step(self, now_ns: int) -> tuple:
        """
        Take the step due at ``now_ns``; return (lateness_ns, missed periods).

        A step ``late`` ns after its deadline stands for it; the ``late // period``
        deadlines that passed meanwhile are missed, and the next deadline is the first
        one of the grid still ahead.
        """
        late = now_ns - self.deadline_ns
        if late < 0:
            raise ValueError(f'no step is due: the deadline is {-late} ns ahead')
        missed = late // self.period_ns
        self.missed += missed
        self.steps += 1
        self.deadline_ns += (missed + 1) * self.period_ns
        return late, missed


class Histogram:
    """
    Counts of durations in bins of ``bin_ns`` up to ``bins`` bins (an overflow bin beyond).

    Fixed memory: at most ``bins + 1`` counters, however many durations are added (only
    the bins in use are kept, so a percentile costs little).
    """

    def __init__(self, bin_ns: int = 10_000, bins: int = 5000):
        """Empty; the default resolves 10 us up to 50 ms."""
        self.bin_ns = bin_ns
        self.bins = bins
        self.counts = {}
        self.total = 0
        self.max_ns = 0

    def add(self, ns: int):
        """Count one duration (negative ones count as 0)."""
        ns = max(0, int(ns))
        i = min(ns // self.bin_ns, self.bins)
        self.counts[i] = self.counts.get(i, 0) + 1
        self.total += 1
        if ns > self.max_ns:
            self.max_ns = ns

    def clear(self):
        """Forget every count."""
        self.counts = {}
        self.total = 0
        self.max_ns = 0

    def percentile(self, q: float) -> float:
        """
        Return the upper edge of the bin holding quantile ``q`` [ns] (NaN when empty).

        It overestimates by less than one bin, never beyond the maximum; in the overflow
        bin it is the maximum.
        """
        if not self.total:
            return math.nan
        rank = max(1, math.ceil(q * self.total))
        seen = 0
        for i in sorted(self.counts):
            seen += self.counts[i]
            if seen >= rank:
                break
        if i == self.bins:
            return float(self.max_ns)
        return float(min((i + 1) * self.bin_ns, self.max_ns))

    def text(self) -> str:
        """Return 'p50 .. ms p99 .. ms max .. ms'."""
        return (f'p50 {self.percentile(0.5) / MS:.3f} ms p99 {self.percentile(0.99) / MS:.3f} '
                f'ms max {self.max_ns / MS:.3f} ms')


class TimingMonitor:
    """
    Lateness of the steps of one realtime run: per report window and for the whole run.

    ``step(now_ns, late_ns, missed)`` records one step (as DeadlineSchedule.step returns
    it); it returns the report of the window that ends with it once ``window_ns`` has
    passed since the last report (None otherwise; ``window_ns`` 0: never).
    """

    def __init__(self, period_ns: int, start_ns: int, window_ns: int):
        """Start the run (sim time 0) at ``start_ns``."""
        self.period_ns = period_ns
        self.start_ns = start_ns
        self.window_ns = window_ns
        self.run = Histogram()
        self.window = Histogram()
        self.window_start_ns = start_ns
        self.window_missed = 0
        self.steps = 0
        self.missed = 0
        self.late_steps = 0       # steps later than one period
        self.last_ns = start_ns

    def step(self, now_ns: int, late_ns: int, missed: int):
        """Record one step; return a one-line window report when one is due, else None."""
        self.steps += 1
        self.missed += missed
        self.window_missed += missed
        self.late_steps += missed > 0
        self.last_ns = now_ns
        self.run.add(late_ns)
        self.window.add(late_ns)
        if not self.window_ns or now_ns - self.window_start_ns < self.window_ns:
            return None
        wall = (now_ns - self.window_start_ns) * 1e-9
        text = (f'timing: {self.window.total} steps in {wall:.2f} s '
                f'({self.window.total / wall:.1f}/s), lateness {self.window.text()}, '
                f'{self.window_missed} missed periods')
        self.window.clear()
        self.window_missed = 0
        self.window_start_ns = now_ns
        return text

    def real_time_factor(self) -> float:
        """Return sim time over wall time so far (1: real time; 0.5: twice slower)."""
        wall = self.last_ns - self.start_ns
        return self.steps * self.period_ns / wall if wall > 0 else math.nan

    def summary(self) -> str:
        """Return the run's timing in one line (the plant's final report)."""
        factor = self.real_time_factor()
        slower = (1.0 / factor - 1.0) * 100.0 if factor > 0 else math.nan
        return (f'lateness {self.run.text()}; {self.late_steps} steps more than one period '
                f'late; {factor:.4f}x real time ({slower:.2f} % slower than real time)')
