"""
Benchmark: the machine's floor for a 1 kHz loop, the yardstick of bench_switch's missed periods.

A bare Python loop, no ROS in it, steps to absolute deadlines with the plant's own rule
(``core.realtime.DeadlineSchedule``: a step a whole period late misses periods) and the
process's timer slack at 1 us, as the nodes set it (``nodes.runtime.reduce_timer_slack``).
Each step busy-waits ``--work-ms``, the composed swap loop's CPU a sample (0.5-0.8 ms,
bench_switch). It runs ``--seconds`` alone, then as long again with what bench_switch adds
to the machine: an rclpy process at the command line's nice (``tools.cli.CLIENT_NICE``)
started every 2 s, as ``iwip switch`` is. Prints the steps a second and the missed periods
of each. Run alone under the exclusive machine lock:
``scripts/with-ros python benchmarks/bench_floor.py``
"""
import argparse
import os
import subprocess
import sys
import time

from iwip_rise_ros.core.realtime import DeadlineSchedule
from iwip_rise_ros.nodes.runtime import reduce_timer_slack
from iwip_rise_ros.tools.cli import CLIENT_NICE

PERIOD_NS = 1_000_000
CLIENT = ('import time, rclpy; rclpy.init(); node = rclpy.create_node("_bench_floor_client"); '
          'time.sleep(0.5); node.destroy_node(); rclpy.shutdown()')
CLIENT_EVERY = 2.0      # s (wall), bench_switch's pause between two `iwip switch`
WORK_MS = 0.55          # ms of busy CPU a step: the composed swap loop's (0.5-0.8)


def run_loop(seconds: float, work_s: float, clients: bool) -> tuple:
    """Step for ``seconds``; return (steps, missed periods, client processes started)."""
    now = time.monotonic_ns()
    schedule = DeadlineSchedule(PERIOD_NS, now)
    end = now + int(seconds * 1e9)
    spawn_at = now + int(1e9)
    procs = []
    while True:
        now = time.monotonic_ns()
        wait = schedule.wait_ns(now)
        if wait > 0:
            time.sleep(wait * 1e-9)
            now = time.monotonic_ns()
        if now >= end:
            break
        schedule.step(now)
        busy_until = time.perf_counter() + work_s
        while time.perf_counter() < busy_until:
            pass
        if clients and now >= spawn_at:
            spawn_at = now + int(CLIENT_EVERY * 1e9)
            procs.append(subprocess.Popen(
                ['nice', '-n', str(CLIENT_NICE), sys.executable, '-c', CLIENT],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    for proc in procs:
        proc.wait()
    return schedule.steps, schedule.missed, len(procs)


def floor(seconds: float, work_ms: float, clients: bool) -> tuple:
    """Run the bare loop with the nodes' timer slack; return (its line, % periods missed)."""
    reduce_timer_slack()
    steps, missed, started = run_loop(seconds, work_ms * 1e-3, clients)
    percent = 100.0 * missed / (steps + missed)
    label = (f'with an rclpy process at nice {CLIENT_NICE} every {CLIENT_EVERY:g} s '
             f'({started} started)' if clients else 'alone')
    return (f'bare loop, {work_ms:g} ms of work a step, {label}: {steps / seconds:.1f} '
            f'steps/s, {missed} missed periods ({percent:.3f} %)'), percent


def main() -> int:
    """Print the floor, alone and with the client starts."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--work-ms', type=float, default=WORK_MS,
                        help='busy CPU a step [ms] (the composed swap loop: 0.5-0.8)')
    args = parser.parse_args()
    print('load average before: %.2f %.2f' % os.getloadavg()[:2])
    for clients in (False, True):
        print(floor(args.seconds, args.work_ms, clients)[0])
    print('load average after: %.2f %.2f' % os.getloadavg()[:2])
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
