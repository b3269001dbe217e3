"""
Benchmark of the node loop: lockstep cycles/s and realtime 1 kHz timing (issue 3, part 7).

Prints, from one run on this machine:

- the rate of a bare rclpy ring of three processes relaying a JointState (the ceiling
  of a three-process loop with this rclpy and executor);
- lockstep cycles per wall second of plant + levant_differentiator + rise_controller as
  three processes, and as the ``composed`` executable, with /clock published every sample
  and every 10th (plant parameter ``clock_decimation``);
- realtime mode at 1 kHz for 30 s: achieved rate, loop latency p50/p99 (plant publish
  to effort arrival) and missed periods, as the plant reports them.

Usage: ``PYTHONPATH=. python benchmarks/bench_lockstep.py [--cycles N] [--realtime S]``.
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

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DONE = re.compile(r'done: (\d+) cycles in ([\d.]+) s wall = ([\d.]+) cycles/s; latency p50 '
                  r'([\d.na]+) ms p99 ([\d.na]+) ms; missed periods (\d+)')

RING = """
import sys, time
import rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
role, n = int(sys.argv[1]), int(sys.argv[2])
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


def ring(cycles: int) -> float:
    """Cycles/s of the bare three-process JointState ring."""
    with tempfile.TemporaryFile('w+') as log:
        procs = [_start(['-c', RING, str(role), str(cycles)], log) for role in (2, 1)]
        head = _start(['-c', RING, '0', str(cycles)], log)
        head.wait(600)
        _stop(procs)
        log.seek(0)
        text = log.read()
    match = re.search(r'= ([\d.]+) cycles/s', text)
    if not match:
        raise RuntimeError('ring failed:\n' + text)
    return float(match.group(1))


def _loop(plant_args, cycles, composed=False, realtime=None):
    """Run the loop until the plant is done; return the plant's figures."""
    sim = ['-p', 'use_sim_time:=true']
    mode = ['-p', 'mode:=realtime', '-p', f'duration:={realtime}'] if realtime else \
        ['-p', 'mode:=lockstep', '-p', f'duration:={cycles / 1000.0}']
    tail = ['-p', 'exit_when_done:=true'] + mode + plant_args
    with tempfile.TemporaryFile('w+') as log:
        if composed:
            procs = []
            plant = _start(['-m', 'iwip_rise_ros.nodes.composed', '--ros-args'] + sim + tail,
                           log)
        else:
            procs = [_start(['-m', 'iwip_rise_ros.nodes.differentiator', '--ros-args'] + sim,
                            log),
                     _start(['-m', 'iwip_rise_ros.nodes.controller', 'rise', '--ros-args']
                            + sim, log)]
            time.sleep(2.0)   # let the others come up: realtime starts stepping at once
            plant = _start(['-m', 'iwip_rise_ros.nodes.plant', '--ros-args'] + tail, log)
        plant.wait(600)
        _stop(procs)
        log.seek(0)
        text = log.read()
    match = DONE.search(text)
    if not match:
        raise RuntimeError('loop failed:\n' + text)
    cycles_done, wall, rate, p50, p99, missed = match.groups()
    return {'cycles': int(cycles_done), 'wall': float(wall), 'rate': float(rate),
            'p50_ms': float(p50), 'p99_ms': float(p99), 'missed': int(missed),
            'fallen': 'fallen True' in text}


def main() -> int:
    """Run the benchmarks and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cycles', type=int, default=20000, help='lockstep cycles per run')
    parser.add_argument('--realtime', type=float, default=30.0, help='realtime run length [s]')
    args = parser.parse_args()
    bare = ring(args.cycles)
    print(f'bare rclpy 3-process JointState ring (EventsExecutor): {bare:.0f} cycles/s')
    for decimation in (1, 10):
        clock = ['-p', f'clock_decimation:={decimation}']
        three = _loop(clock, args.cycles)
        print(f'lockstep, 3 processes, /clock every {decimation} sample(s): '
              f"{three['rate']:.0f} cycles/s ({100 * three['rate'] / bare:.0f} % of the ring; "
              f"{three['rate'] / 1000:.2f}x real time at 1 kHz)")
        composed = _loop(clock, args.cycles, composed=True)
        print(f'lockstep, composed (1 process), /clock every {decimation} sample(s): '
              f"{composed['rate']:.0f} cycles/s ({composed['rate'] / 1000:.2f}x real time)")
    if args.realtime > 0:
        real = _loop([], 0, realtime=args.realtime)
        print(f"realtime 1 kHz for {args.realtime:g} s, 3 processes: {real['rate']:.1f} "
              f"periods/s achieved, latency p50 {real['p50_ms']:.3f} ms, p99 "
              f"{real['p99_ms']:.3f} ms, missed periods {real['missed']}, fallen "
              f"{real['fallen']}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
