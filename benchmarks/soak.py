"""
Realtime soak: RSS growth of each node of the 1 kHz swap loop over N minutes (issues 13, 22).

Starts the swap loop of ``bench_switch`` as processes on a private ROS_DOMAIN_ID: plant
(realtime), levant_differentiator, rise_controller (active), smc_controller (standby,
``failover:=true``, the default ``failover_timeout``) and bag_recorder (its default topics,
into a temporary bag); samples each one's VmRSS every 10 s, and prints the growth from
the end of the first minute (start-up allocations excluded) to the end, that growth scaled
to 60 minutes, and the recorder's closing line. ``--composed``: the same loop as one
``composed --controller rise --standby smc --record`` process. A benchmark, not a test.

    scripts/with-ros python benchmarks/soak.py --minutes 60 [--composed]
"""
import argparse
import json
from pathlib import Path
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / 'test')]

import conftest  # noqa: E402,F401  (private ROS_DOMAIN_ID, localhost discovery)
from test_nodes import Children, SIM  # noqa: E402

WARMUP = 60.0     # s excluded from the growth
PERIOD = 10.0     # s between RSS samples


def rss_mb(pid: int) -> float:
    """Return the resident set size of ``pid`` [MiB]."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return float('nan')


def main() -> int:
    """Run the soak and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=60.0)
    parser.add_argument('--composed', action='store_true',
                        help='the loop and its recorder in one composed process')
    args = parser.parse_args()
    if not args.minutes * 60.0 > WARMUP + PERIOD:
        parser.error(f'--minutes must be above {(WARMUP + PERIOD) / 60:.2f}')
    with tempfile.TemporaryDirectory(prefix='iwip-soak-') as tmp:
        kids = Children(Path(tmp))
        plant = ('-p', 'theta0:=0.02', '-p', 'clock_decimation:=10')
        # the logs of the plant, the standby and the recorder
        logs = dict.fromkeys(('plant', 'smc', 'bag_recorder'), 'composed') if args.composed \
            else {label: label for label in ('plant', 'smc', 'bag_recorder')}
        try:
            if args.composed:
                params = Path(tmp) / 'params.yaml'
                params.write_text(json.dumps(      # JSON is YAML
                    {'smc_controller': {'ros__parameters': {'failover': True}}}))
                kids.start('composed', 'composed', *SIM, *plant, '-p', f'bag_path:={tmp}/bag',
                           '--params-file', str(params),
                           extra=['--controller', 'rise', '--standby', 'smc', '--record'])
            else:
                kids.start('bag_recorder', 'bag_recorder', *SIM, '-p', f'bag_path:={tmp}/bag')
                kids.start('levant_differentiator', 'levant_differentiator', *SIM)
                kids.start('rise', 'rise_controller', *SIM)
                kids.start('smc', 'smc_controller', *SIM, '-p', 'autostart:=false',
                           '-p', 'failover:=true')
                for label, line in (('rise', 'rise:'), ('smc', 'smc:'),
                                    ('bag_recorder', 'recording')):
                    kids.wait_log(label, line)
                kids.start('plant', 'plant', *plant)
            start = time.monotonic()
            samples = {label: [] for label in kids.procs}
            while time.monotonic() - start < args.minutes * 60.0:
                time.sleep(PERIOD)
                t = time.monotonic() - start
                for label, proc in kids.procs.items():
                    assert proc.poll() is None, kids.log(label)
                    samples[label].append((t, rss_mb(proc.pid)))
            fell = 'fell' in kids.log(logs['plant'])
        finally:
            kids.stop_all()
        closed = [line for line in kids.log(logs['bag_recorder']).splitlines()
                  if 'closed' in line]
        failovers = kids.log(logs['smc']).count('failing over')
    minutes = args.minutes
    print(f'soak: {minutes:g} min realtime at 1 kHz; pendulum fell: {fell}; failovers of '
          f'the standby: {failovers}; {closed[-1] if closed else "the recorder did not close"}')
    print(f'{"node":<24}{"RSS at 1 min":>14}{"RSS at end":>12}{"growth":>10}{"per 60 min":>12}')
    for label, rows in samples.items():
        base = next(r for t, r in rows if t >= WARMUP)
        end_t, end = rows[-1]
        growth = end - base
        per_hour = growth * 3600.0 / (end_t - WARMUP) if end_t > WARMUP else float('nan')
        print(f'{label:<24}{base:>11.1f} MB{end:>9.1f} MB{growth:>7.2f} MB{per_hour:>9.1f} MB')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
