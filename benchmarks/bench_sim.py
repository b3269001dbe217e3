"""
Benchmark: wall time of the default offline run (RISE + Levant, nominal, 10 s at 1 kHz).

Run: scripts/with-ros python benchmarks/bench_sim.py
"""
import contextlib
import io
import statistics
import time

from iwip_rise_ros.tools.cli import main


def main_bench(repeats: int = 5):
    """Print the wall time of ``iwip sim --json`` run in-process ``repeats`` times."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            main(['sim', '--json'])
        times.append(time.perf_counter() - start)
    print(f'iwip sim default run: median {statistics.median(times):.3f} s, '
          f'min {min(times):.3f} s, max {max(times):.3f} s over {repeats} runs '
          f'(target < 2 s)')


if __name__ == '__main__':
    main_bench()
