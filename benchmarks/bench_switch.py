"""
Benchmark of controller hand-overs at 1 kHz realtime (issue 8): gap, torque jump, failover.

Runs plant (realtime), levant_differentiator, rise_controller (active), smc_controller
(standby, ``failover:=true``; ``--mutual``: on both) and the bag_recorder as processes;
switches RISE <-> SMC ``--switches`` times with ``iwip switch`` every 2 s of sim time from
a settled loop, then
SIGKILLs the active controller; prints, from the bag (``recording.switches``), the samples
without an answer at each switch (the gap), samples answered twice, the torque jump at each
switch, the failover gap in periods, the failovers each controller logged (one is the
SIGKILL's; more are false ones), the peak |theta1|, and the CPU per sample of each
process from the settled loop to the kill (``cpu_budget``; the ``iwip switch`` processes
are not in it), and issue 22's swap-loop targets, MET or NOT MET.

``--composed`` runs plant, differentiator, both controllers and the recorder as one
``composed`` process (``--controller rise --standby smc --record``: the loop topics handed
over in process; ``--recorder-apart``: the recorder as a process beside it); there is no
controller process to SIGKILL then. ``--reader`` adds one more
outside reader of ``ground_truth/joint_states`` at 1 kHz (typed, as ``ros2 topic echo`` or
a plot reads it), not counted in the loop's CPU. First, for ``--floor`` seconds (0: not),
the machine's floor in this invocation: bench_floor's bare loop with the client starts, the
yardstick of the missed periods (as the ring is bench_lockstep's).

Usage: ``PYTHONPATH=. python benchmarks/bench_switch.py [--switches N] [--composed
[--recorder-apart]] [--reader] [--floor S]``. Runs on a private ROS_DOMAIN_ID, Fast DDS on
UDP over loopback only.
"""
import argparse
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

import bench_floor
from cpu_budget import CpuMeter, verdict
from iwip_rise_ros.contract.topics import FAILOVER_TIMEOUT
from iwip_rise_ros.recording.bag_read import read_bag
from iwip_rise_ros.recording.switches import answers
import numpy as np

REPO = Path(__file__).resolve().parent.parent

SIM = ['-p', 'use_sim_time:=true']
PLANT = {'theta0': 0.05, 'clock_decimation': 10}
READER = """
import rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('outside_reader')
node.create_subscription(JointState, 'ground_truth/joint_states', lambda msg: None, 10)
executor = EventsExecutor()
executor.add_node(node)
try:
    while rclpy.ok():      # EventsExecutor.spin() kept a core busy here
        executor.spin_once(timeout_sec=0.1)
except KeyboardInterrupt:
    pass
"""


def ros_params(values: dict) -> list:
    """Return ``values`` as ROS arguments: ``-p name:=value`` each."""
    return [arg for key, value in values.items() for arg in ('-p', f'{key}:={value}')]


def bag_losses(data) -> dict:
    """Return {stamped JointState topic: (samples, missing between its ends)} of the bag."""
    losses = {}
    for topic in ('joint_states', 'estimated_joint_states', 'ground_truth/joint_states'):
        stamps = np.unique(np.round(data.get(topic).t * 1e3).astype(int))
        missing = int(stamps[-1] - stamps[0] + 1 - len(stamps)) if len(stamps) else -1
        losses[topic] = len(stamps), missing
    return losses


def targets(rate: float, loop_ms: float, lost: int, missing: int, switched: int, asked: int,
            false_failovers: int, kill_gap) -> list:
    """
    Return issue 22's swap-loop targets, each MET or NOT MET with this run's figure.

    ``kill_gap``: the periods from the SIGKILL to the failover (inf: none), None in composed.
    """
    lines = [verdict('>= 999 samples/s (< 0.1 % missed)', rate >= 999.0,
                     f'{rate:.1f} ({max(0.0, 100.0 * (1.0 - rate / 1000.0)):.2f} % missed)'),
             verdict('0 lost before a controller, 0 missing in the bag',
                     lost == 0 and missing == 0, f'{lost} and {missing}'),
             verdict(f'iwip switch {asked}/{asked}', switched == asked, f'{switched}/{asked}'),
             verdict('0 false failovers', false_failovers == 0, str(false_failovers)),
             verdict('<= 1.0 core-ms a sample, the whole loop', loop_ms <= 1.0,
                     f'{loop_ms:.3f}')]
    if kill_gap is not None:        # processes: the active controller was SIGKILLed
        lines.append(verdict('SIGKILL caught within 20 periods', kill_gap <= 20,
                             f'{kill_gap} periods' if kill_gap < math.inf else 'not caught'))
    return lines


def main() -> int:
    """Run the loop, switch, kill, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--switches', type=int, default=10)
    parser.add_argument('--failover-timeout', type=float, default=FAILOVER_TIMEOUT,
                        help="the controllers' failover_timeout [s] (default: the "
                        f"parameter's, {FAILOVER_TIMEOUT:g})")
    parser.add_argument('--mutual', action='store_true',
                        help='failover:=true on both controllers (mutual backup), not only '
                        'on the standby')
    parser.add_argument('--composed', action='store_true',
                        help='plant, differentiator, both controllers and the recorder in '
                        'one process')
    parser.add_argument('--recorder-apart', action='store_true',
                        help='with --composed: the recorder in a process of its own')
    parser.add_argument('--shm', action='store_true',
                        help="Fast DDS's default transports (shared memory) instead of UDP")
    parser.add_argument('--reader', action='store_true',
                        help='one more outside reader of ground_truth/joint_states')
    parser.add_argument('--floor', type=float, default=30.0,
                        help="seconds of the machine's floor first (bench_floor; 0: none)")
    args = parser.parse_args()
    floor = None
    if args.floor > 0:
        line, floor = bench_floor.floor(args.floor, bench_floor.WORK_MS, clients=True)
        print(f"the machine's floor: {line}", flush=True)
    # UDP over loopback, as the tests (config/fastdds_udp_loopback.xml): with shared memory
    # the SIGKILLed controller stalled the plant's writers for 1 s, which was the failover.
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 80),
               ROS_AUTOMATIC_DISCOVERY_RANGE='SYSTEM_DEFAULT',
               FASTRTPS_DEFAULT_PROFILES_FILE=str(REPO / 'config' / 'fastdds_udp_loopback.xml'),
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    if args.shm:
        del env['FASTRTPS_DEFAULT_PROFILES_FILE']
    work = Path(tempfile.mkdtemp(prefix='bench_switch_'))
    procs = {}

    def start(label, *cmd):
        log = open(work / f'{label}.log', 'w')
        procs[label] = subprocess.Popen([sys.executable, *cmd], env=env, stdout=log,
                                        stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    bag = work / 'bag'
    if args.recorder_apart or not args.composed:
        start('recorder', '-m', 'iwip_rise_ros.nodes.bag_recorder', '--ros-args', *SIM,
              '-p', f'bag_path:={bag}')
    failover = {'failover': True, 'failover_timeout': args.failover_timeout}
    plant = {**PLANT, 'ground_truth_subscribers': 1 + args.reader}    # the recorder, reader
    if args.reader:
        start('reader', '-c', READER)
    if args.composed:
        params = work / 'params.yaml'
        params.write_text(json.dumps({
            'plant': {'ros__parameters': plant},
            'rise_controller': {'ros__parameters': failover if args.mutual else {}},
            'smc_controller': {'ros__parameters': failover},
            'bag_recorder': {'ros__parameters': {'bag_path': str(bag)}}}))  # JSON is YAML
        record = [] if args.recorder_apart else ['--record']
        start('composed', '-m', 'iwip_rise_ros.nodes.composed', '--controller', 'rise',
              '--standby', 'smc', *record, '--ros-args', *SIM, '--params-file', str(params))
    else:
        flags = ros_params(failover)
        start('diff', '-m', 'iwip_rise_ros.nodes.differentiator', '--ros-args', *SIM)
        start('rise', '-m', 'iwip_rise_ros.nodes.controller', 'rise', '--ros-args', *SIM,
              *(flags if args.mutual else []))
        start('smc', '-m', 'iwip_rise_ros.nodes.controller', 'smc', '--ros-args', *SIM,
              '-p', 'autostart:=false', *flags)
        time.sleep(4.0)
        start('plant', '-m', 'iwip_rise_ros.nodes.plant', '--ros-args', *ros_params(plant))
    loop = {label: proc for label, proc in procs.items() if label != 'reader'}
    meter = CpuMeter(loop)
    failed = []      # the `iwip switch` runs that did not exit 0
    try:
        time.sleep(5.0)
        meter.start()
        active = 'rise'
        for _ in range(args.switches):
            active = 'smc' if active == 'rise' else 'rise'
            done = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'switch', '--to',
                                   active, '--controllers', 'rise_controller,smc_controller'],
                                  env=env, capture_output=True, text=True, timeout=60)
            if done.returncode:
                failed.append(f'--to {active}: exit {done.returncode}: '
                              f'{done.stderr.strip().splitlines()[-1:]}')
            time.sleep(2.0)
        meter.stop()
        if not args.composed:
            procs[active].send_signal(signal.SIGKILL)
            time.sleep(3.0)
    finally:
        for label in ('plant', 'composed', 'diff', 'rise', 'smc', 'reader', 'recorder'):
            proc = procs.get(label)
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(15)
                except subprocess.TimeoutExpired:
                    proc.kill()
    data = read_bag(bag)
    result = answers(data)
    switches = result.switches[:args.switches]
    failover = result.switches[args.switches:]
    truth = data.get('ground_truth/joint_states')
    settled = truth.t >= (switches[0].t - 1.0 if switches else 0.0)
    theta = np.abs(truth.joint('position', 'pendulum_joint')[settled])
    print(f'iwip switch: {args.switches - len(failed)}/{args.switches} exited 0'
          + ''.join(f'\n  {line}' for line in failed))
    print(f'samples {result.samples}; switches {len(switches)} (asked {args.switches}); '
          f'unanswered {len(result.unanswered)} (lost before a controller '
          f'{len(result.lost)}, hand-over gaps {len(result.gaps)}); answered twice '
          f'{len(result.doubled)}')
    if switches:
        gaps = [s.gap for s in switches]
        jumps = np.array([s.jump for s in switches])
        print(f'switch gap [periods]: max {max(gaps)}, all {gaps}')
        print(f'torque jump [N m]: median {np.median(jumps):.2e}, max {jumps.max():.2e}')
    killed = 0 if args.composed else 1
    if failover and killed:
        print(f'failover after SIGKILL: gap {failover[-1].gap} periods, jump '
              f'{failover[-1].jump:.2e} N m (failover_timeout {args.failover_timeout:g} s; '
              f'{len(failover)} switch(es) after the asked ones)')
    elif killed:
        print('failover: none seen in the bag')
    else:
        print(f'composed: no SIGKILL; {len(failover)} switch(es) after the asked ones')
    logs = {label: (work / f'{label}.log').read_text() for label in procs}
    lines = [line for text in logs.values() for line in text.splitlines()
             if 'failing over' in line]
    logged = {kind: sum(f'[{kind}_controller]' in line for line in lines)
              for kind in ('rise', 'smc')}
    print(f"failovers logged: rise {logged['rise']}, smc {logged['smc']} (the SIGKILL's: "
          f'{killed}; false ones: {sum(logged.values()) - killed})')
    print(f'peak |theta1| from 1 s before the first switch: {theta.max():.2e} rad')
    losses = bag_losses(data)
    print(f'bag: {bag}: ' + '; '.join(f'{topic} {count} samples, {missing} missing'
                                      for topic, (count, missing) in losses.items()))
    plant_log = logs['composed' if args.composed else 'plant']
    print(meter.table(plant_log))
    _, rate, per = meter.per_sample(plant_log)
    print('issue 22 swap-loop targets:')
    kill_gap = None if args.composed else failover[-1].gap if failover else math.inf
    for line in targets(rate, sum(per.values()), len(result.lost),
                        sum(missing for _, missing in losses.values()),
                        args.switches - len(failed), args.switches,
                        sum(logged.values()) - killed, kill_gap):
        print(line)
    if floor is not None:
        print(f"  (the machine's floor in this invocation: {floor:.2f} % missed)")
    print(f'logs and bag in {work}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
