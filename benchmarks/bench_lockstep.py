"""
Benchmark of the node loop: lockstep cycles/s and realtime 1 kHz timing (issues 3 and 12).

Prints, from one run on this machine:

- the rate of a bare rclpy ring of three processes relaying a JointState (the ceiling
  of a three-process loop with this rclpy and executor);
- lockstep cycles per wall second of plant + levant_differentiator + rise_controller as
  three processes, and as the ``composed`` executable, with /clock published every sample
  and every 10th (plant parameter ``clock_decimation``), and with SCHED_FIFO;
- realtime mode at 1 kHz for ``--realtime`` s: periods stepped per wall second, missed
  periods, loop latency p50/p99 (plant publish to effort arrival) and step lateness, as
  the plant reports them: 3 processes, with SCHED_FIFO (parameter ``realtime_priority``),
  without deferring the plant's non-critical outputs (``defer_outputs:=false``),
  ``composed``, and under load (one CPU-bound background process that the benchmark
  starts and stops), normal and SCHED_FIFO;
- with every run, the CPU (user + system) of each process per sample, from the plant's start
  line to its exit (issue 22);
- the issue 12 targets, met or not;
- with ``--composed-runs N``, only N realtime runs of ``composed`` and whether any fell.

Usage: ``PYTHONPATH=. python benchmarks/bench_lockstep.py [--cycles N] [--realtime S]
[--composed-runs N]``.
Runs on a private ROS_DOMAIN_ID, localhost only.
"""
import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

from cpu_budget import cpu_seconds, reaped_cpu_seconds, verdict

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DONE = re.compile(r'done: (\d+) cycles in ([\d.]+) s wall = ([\d.]+) cycles/s; latency p50 '
                  r'([\d.na]+) ms p99 ([\d.na]+) ms; missed periods (\d+)')
TIMING = re.compile(r'realtime: lateness p50 ([\d.na]+) ms p99 ([\d.na]+) ms max ([\d.na]+) ms; '
                    r'(\d+) steps more than one period late; ([\d.na]+)x real time')
FIFO = ['-p', 'realtime_priority:=50']
STARTED = ' Hz from q1 = '    # the plant's start line, after its set-up
LOAD = 'while True:\n    pass\n'     # one CPU-bound background process

RING = """
import os, sys, time
import rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
role, n = int(sys.argv[1]), int(sys.argv[2])
if sys.argv[3:] == ['fifo']:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))   # before DDS's threads
rclpy.init()
node = rclpy.create_node(f'ring{role}')
pub = node.create_publisher(JointState, f'ring{(role + 1) % 3}', 10)
state = {'k': 0, 't0': None}
def relay(msg):
    if role == 0:
        state['k'] += 1
        if state['t0'] is None:
            state['t0'] = time.monotonic()
        if state['k'] > n:
            wall = time.monotonic() - state['t0']
            print(f'ring: {n} cycles in {wall:.3f} s = {n / wall:.1f} cycles/s', flush=True)
            rclpy.try_shutdown()
            return
        msg.header.stamp.nanosec = state['k'] % 1000000000
    pub.publish(msg)
node.create_subscription(JointState, f'ring{role}', relay, 10)
ex = EventsExecutor()
ex.add_node(node)
seed = JointState(name=['pendulum_joint', 'wheel_joint'], position=[0.2, 0.0],
                  velocity=[0.0, 0.0], effort=[0.0, 0.0])
last = 0.0
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.1)
        if role == 0 and state['t0'] is None and time.monotonic() - last > 0.2:
            last = time.monotonic()
            pub.publish(seed)
except Exception:
    pass
"""


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = REPO + os.pathsep + env.get('PYTHONPATH', '')
    env.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    return env


def _start(args, log):
    return subprocess.Popen([sys.executable] + args, env=_env(), stdout=log,
                            stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _stop(procs):
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def ring(cycles: int, fifo: bool = False) -> float:
    """Return the cycles/s of the bare three-process JointState ring; SCHED_FIFO if fifo."""
    tail = ['fifo'] if fifo else []
    with tempfile.TemporaryFile('w+') as log:
        procs = [_start(['-c', RING, str(role), str(cycles)] + tail, log) for role in (2, 1)]
        head = _start(['-c', RING, '0', str(cycles)] + tail, log)
        head.wait(600)
        _stop(procs)
        log.seek(0)
        text = log.read()
    match = re.search(r'= ([\d.]+) cycles/s', text)
    if not match:
        raise RuntimeError('ring failed:\n' + text)
    return float(match.group(1))


def _started(path: str, proc) -> bool:
    """Wait until the plant has logged its start line (its loop begins); False if it exited."""
    while proc.poll() is None:
        with open(path) as text:
            if STARTED in text.read():
                return True
        time.sleep(0.01)
    return False


def _loop(plant_args, cycles, composed=False, realtime=None, node_args=()):
    """Run the loop until the plant is done; return the plant's figures and CPU per sample."""
    sim = ['-p', 'use_sim_time:=true', *node_args]
    mode = ['-p', 'mode:=realtime', '-p', f'duration:={float(realtime)}'] if realtime else \
        ['-p', 'mode:=lockstep', '-p', f'duration:={cycles / 1000.0}']
    tail = ['-p', 'exit_when_done:=true'] + mode + list(plant_args)
    with tempfile.NamedTemporaryFile('w+') as log:
        if composed:
            procs = {}
            plant = _start(['-m', 'iwip_rise_ros.nodes.composed', '--ros-args'] + sim + tail,
                           log)
        else:
            procs = {'levant_differentiator': _start(
                ['-m', 'iwip_rise_ros.nodes.differentiator', '--ros-args'] + sim, log),
                'rise_controller': _start(
                ['-m', 'iwip_rise_ros.nodes.controller', 'rise', '--ros-args'] + sim, log)}
            time.sleep(2.0)   # let the others come up first
            plant = _start(['-m', 'iwip_rise_ros.nodes.plant', '--ros-args'] + tail, log)
        # CPU from the plant's start line to its exit: not the imports and set-up of any.
        started = _started(log.name, plant)
        first = {label: cpu_seconds(proc.pid) for label, proc in
                 [('plant', plant)] + list(procs.items()) if started}
        reaped = reaped_cpu_seconds()
        plant.wait(600)
        used = {label: cpu_seconds(proc.pid) - first[label] for label, proc in procs.items()
                if started}
        used['plant'] = reaped_cpu_seconds() - reaped - first.get('plant', 0.0)
        _stop(procs.values())
        log.seek(0)
        text = log.read()
    match = DONE.search(text)
    if not match:
        raise RuntimeError('loop failed:\n' + text)
    if not started:     # the CPU figures count from that line
        raise RuntimeError(f'no start line {STARTED!r} in the log:\n' + text)
    cycles_done, wall, rate, p50, p99, missed = match.groups()
    out = {'cycles': int(cycles_done), 'wall': float(wall), 'rate': float(rate),
           'p50_ms': float(p50), 'p99_ms': float(p99), 'missed': int(missed),
           'fallen': 'fallen True' in text, 'refused': 'refused' in text,
           'warnings': text.count('periods missed ('),
           'cpu_ms': {label: 1e3 * seconds / max(int(cycles_done), 1)
                      for label, seconds in used.items()}}
    timing = TIMING.search(text)
    if timing:
        late50, late99, late_max, late_steps, factor = timing.groups()
        out.update(late_p50_ms=float(late50), late_p99_ms=float(late99),
                   late_max_ms=float(late_max), late_steps=int(late_steps),
                   factor=float(factor))
    return out


def _cpu(figures: dict) -> str:
    """Return the CPU per sample of each process of a run and of the whole loop [core-ms]."""
    cells = ', '.join(f'{label} {ms:.3f}' for label, ms in figures['cpu_ms'].items())
    return f"cpu per sample [core-ms] {cells}; loop {sum(figures['cpu_ms'].values()):.3f}"


def _realtime_row(label: str, seconds: float, real: dict) -> str:
    periods = seconds * 1000.0
    return (f"realtime 1 kHz {seconds:g} s, {label}: {periods / real['wall']:.1f} periods/s "
            f"achieved ({real['factor']:.4f}x real time), missed periods {real['missed']} "
            f"({100 * real['missed'] / (periods + real['missed']):.2f} %), loop latency p50 "
            f"{real['p50_ms']:.3f} ms p99 {real['p99_ms']:.3f} ms, step lateness p99 "
            f"{real['late_p99_ms']:.3f} ms max {real['late_max_ms']:.3f} ms, "
            f"{real['late_steps']} steps > 1 period late ({real['warnings']} warnings "
            f"logged), fallen {real['fallen']}" + (', SCHED_FIFO REFUSED' if real['refused']
                                                   else '') + f'; {_cpu(real)}')


def composed_runs(count: int, seconds: float) -> int:
    """Run ``composed`` in realtime ``count`` times for ``seconds``; print each and the falls."""
    falls = 0
    for k in range(count):
        real = _loop([], 0, realtime=seconds, composed=True)
        falls += real['fallen']
        print(f"run {k + 1}: fallen {real['fallen']}; "
              + _realtime_row('composed', seconds, real), flush=True)
    print(f'load average after: {os.getloadavg()[0]:.2f}')
    print(verdict(f'realtime composed: {count} runs of {seconds:g} s without a fall',
                  falls == 0, f'{falls} fell'))
    return 0


def main() -> int:
    """Run the benchmarks and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cycles', type=int, default=20000, help='lockstep cycles per run')
    parser.add_argument('--realtime', type=float, default=30.0, help='realtime run length [s]')
    parser.add_argument('--composed-runs', type=int, default=0,
                        help='only this many realtime composed runs of --realtime s each, '
                             'and their falls (issue 22: 10 runs of 30 s without one)')
    args = parser.parse_args()
    print(f'load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs', flush=True)
    if args.composed_runs:
        return composed_runs(args.composed_runs, args.realtime)
    bare = {False: ring(args.cycles), True: ring(args.cycles, fifo=True)}
    print(f'bare rclpy 3-process JointState ring (EventsExecutor): {bare[False]:.0f} '
          f'cycles/s; with SCHED_FIFO: {bare[True]:.0f} cycles/s', flush=True)
    lockstep = {}
    for label, plant_args, node_args, fifo in (
            ('/clock every sample', [], [], False),
            ('/clock every 10th sample', ['-p', 'clock_decimation:=10'], [], False),
            ('/clock every sample, SCHED_FIFO', FIFO, FIFO, True),
            ('/clock every 10th sample, SCHED_FIFO', FIFO + ['-p', 'clock_decimation:=10'],
             FIFO, True)):
        three = _loop(plant_args, args.cycles, node_args=node_args)
        composed = _loop(plant_args, args.cycles, composed=True)
        lockstep[label] = (three['rate'], composed['rate'], bare[fifo])
        print(f"lockstep, 3 processes, {label}: {three['rate']:.0f} cycles/s "
              f"({100 * three['rate'] / bare[fifo]:.0f} % of the ring"
              f"{' with SCHED_FIFO' if fifo else ''}); composed: "
              f"{composed['rate']:.0f} cycles/s; 3 processes {_cpu(three)}; composed "
              f'{_cpu(composed)}', flush=True)
    rows = {}
    if args.realtime > 0:
        runs = (('3 processes', {}),
                ('3 processes, SCHED_FIFO', {'plant_args': FIFO, 'node_args': FIFO}),
                ('3 processes, outputs not deferred',
                 {'plant_args': ['-p', 'defer_outputs:=false']}),
                ('composed', {'composed': True}),
                ('composed, SCHED_FIFO', {'composed': True, 'plant_args': FIFO}))
        for label, kwargs in runs:
            rows[label] = _loop(kwargs.pop('plant_args', []), 0, realtime=args.realtime,
                                **kwargs)
            print(_realtime_row(label, args.realtime, rows[label]), flush=True)
        for label, kwargs in (('3 processes, under load', {}),
                              ('3 processes, SCHED_FIFO, under load',
                               {'plant_args': FIFO, 'node_args': FIFO})):
            hog = subprocess.Popen([sys.executable, '-c', LOAD])
            try:
                rows[label] = _loop(kwargs.pop('plant_args', []), 0, realtime=args.realtime,
                                    **kwargs)
            finally:
                hog.kill()
                hog.wait()
            print(_realtime_row(label, args.realtime, rows[label]), flush=True)
    print(f'load average after: {os.getloadavg()[0]:.2f}')
    print('issue 12 targets:')
    for label, (rate, _, ring_rate) in lockstep.items():
        print(verdict(f'lockstep 3 processes ({label}) >= 85 % of the ring',
                      rate >= 0.85 * ring_rate, f'{100 * rate / ring_rate:.0f} %'))
    best = max(rate for rate, _, _ in lockstep.values())
    print(verdict('lockstep 3 processes >= 2000 cycles/s', best >= 2000, f'{best:.0f}'))
    best_composed = max(rate for _, rate, _ in lockstep.values())
    print(verdict('composed >= 8000 cycles/s', best_composed >= 8000, f'{best_composed:.0f}'))
    print('issue 22 targets (lockstep):')
    normal = max(rate for label, (_, rate, _) in lockstep.items() if 'SCHED_FIFO' not in label)
    print(verdict('composed >= 5000 cycles/s (normal scheduler)', normal >= 5000,
                  f'{normal:.0f}'))
    for label, (rate, composed, _) in lockstep.items():
        print(verdict(f'composed no slower than 3 processes ({label})', composed >= rate,
                      f'{composed:.0f} against {rate:.0f} cycles/s'))
    for label, real in rows.items():
        if 'load' in label:
            continue
        periods = args.realtime * 1000.0
        rate = periods / real['wall']
        lost = 100 * real['missed'] / (periods + real['missed'])
        ok = rate >= 999 and lost < 0.1 and real['p99_ms'] < 1.0
        print(verdict(f'realtime ({label}) >= 999/s, < 0.1 % missed, p99 < 1 ms', ok,
                      f"{rate:.1f}/s, {lost:.2f} %, p99 {real['p99_ms']:.3f} ms"))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
