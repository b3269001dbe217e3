"""
CPU per sample of each process of a loop (issue 22): utime + stime from ``/proc``.

``CpuMeter`` reads the CPU seconds of each process at two instants; the plant's ``timing:``
lines (one a wall second, with its step count) give its rate between them, so the samples.
``verdict`` is the line a benchmark prints for each target of an issue.
"""
import math
import os
from pathlib import Path
import re
import resource
import time

TICK = os.sysconf('SC_CLK_TCK')
TIMING = re.compile(r'\[INFO\] \[(\d+\.\d+)\] \[plant\]: timing: (\d+) steps in')


def cpu_seconds(pid: int) -> float:
    """Return the user + system CPU seconds of process ``pid`` so far."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK     # fields 14 and 15 of stat(5)


def reaped_cpu_seconds() -> float:
    """Return the user + system CPU seconds of this process's children waited for so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sample_rate(plant_log: str, start: float, end: float) -> float:
    """Return the mean steps a wall second of the plant's ``timing:`` lines in (start, end]."""
    counts = [int(steps) for stamp, steps in TIMING.findall(plant_log)
              if start < float(stamp) <= end]
    return sum(counts) / len(counts) if counts else math.nan


class CpuMeter:
    """CPU of each process between :meth:`start` and :meth:`stop`."""

    def __init__(self, procs: dict):
        """``procs``: {label: Popen} of the loop."""
        self.procs = procs

    def _read(self) -> dict:
        return {label: cpu_seconds(proc.pid) for label, proc in self.procs.items()
                if proc.poll() is None}

    def start(self):
        """Note the time and the CPU of every process."""
        self.t0, self.first = time.time(), self._read()

    def stop(self):
        """Note the time and the CPU of every process."""
        self.t1, self.last = time.time(), self._read()

    def per_sample(self, plant_log: str) -> tuple:
        """Return (span [s], samples/s, {label: core-ms a sample}) from start to stop."""
        span = self.t1 - self.t0
        rate = sample_rate(plant_log, self.t0, self.t1)
        per = {label: (self.last[label] - self.first[label]) / (span * rate) * 1e3
               for label in self.first if label in self.last}
        return span, rate, per

    def table(self, plant_log: str) -> str:
        """Return the CPU per sample [core-ms] of each process and of the whole loop."""
        span, rate, per = self.per_sample(plant_log)
        cells = ', '.join(f'{label} {ms:.3f}' for label, ms in per.items())
        return (f'cpu per sample [core-ms] over {span:.1f} s at {rate:.1f} samples/s: {cells}; '
                f'loop {sum(per.values()):.3f}')


def verdict(name: str, ok: bool, figure: str) -> str:
    """Return a target's line: MET or NOT MET, its name, the figure measured."""
    return f"  {'MET    ' if ok else 'NOT MET'} {name}: {figure}"
