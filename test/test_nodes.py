"""
The ROS 2 nodes as separate OS processes over DDS (issue 3, part 6).

Each node runs as ``python -m iwip_rise_ros.nodes.<module>`` on the session's private
ROS_DOMAIN_ID (test/conftest.py); a monitor node in this process watches the topics and
calls the parameter services. Closed-loop runs use lockstep, so they are deterministic
and faster than real time, with /clock every 10th sample (``clock_decimation``: each of
its readers costs every sample, 17 % of a test's time here), as ``iwip experiment`` runs;
the default (every sample) runs in the realtime tests. Nothing here asserts a speed (see
benchmarks/).
"""
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from conftest import shm_mapped
from iwip_rise_ros.contract.joint_state_cdr import decode
from iwip_rise_ros.contract.stamps import stamp_ns, to_seconds
from iwip_rise_ros.core.controllers import RiseController, RiseGains
from iwip_rise_ros.core.presets import controller_preset, KINDS
from iwip_rise_ros.nodes.messages import to_stamp
from iwip_rise_ros.recording.bag_read import read_bag
import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

REPO = Path(__file__).resolve().parent.parent

MODULES = {
    'plant': ['iwip_rise_ros.nodes.plant'],
    'levant_differentiator': ['iwip_rise_ros.nodes.differentiator'],
    **{kind.node: ['iwip_rise_ros.nodes.controller', name] for name, kind in KINDS.items()},
    'composed': ['iwip_rise_ros.nodes.composed'],
    'bag_recorder': ['iwip_rise_ros.nodes.bag_recorder'],
    'command_watchdog': ['iwip_rise_ros.nodes.command_watchdog'],
    'visualizer': ['iwip_rise_ros.nodes.visualizer'],
    'ros2_control_stand_in': ['iwip_rise_ros.nodes.ros2_control_stand_in'],
}
SIM = ['-p', 'use_sim_time:=true']
LOCKSTEP = ['-p', 'mode:=lockstep', '-p', 'exit_when_done:=true', '-p', 'clock_decimation:=10',
            '-p', 'ground_truth_subscribers:=1']      # the monitor
JOINTS = ['pendulum_joint', 'wheel_joint']
UPRIGHT = 1e-3      # rad: |theta1| bound of the closed-loop tests
SETTLE = 6.0        # s of sim time from 0.2 rad
PAUSE = 0.02        # s between the callbacks of a Monitor(samples=False)


class Children:
    """Node processes of one test, logged to files; stopped by SIGINT at the end."""

    def __init__(self, log_dir: Path):
        """Start nothing yet."""
        self.log_dir = log_dir
        self.procs = {}
        self.shm_before = set(Path('/dev/shm').glob('fastrtps_*'))
        self.env = dict(os.environ)
        self.env['PYTHONPATH'] = os.pathsep.join(
            [str(REPO)] + [p for p in self.env.get('PYTHONPATH', '').split(os.pathsep) if p])

    def start(self, label: str, node: str, *ros_args, extra=()):
        """Start ``node``'s module as ``label`` with ``--ros-args ros_args``."""
        log = open(self.log_dir / f'{label}.log', 'w')
        cmd = [sys.executable, '-m', *MODULES[node], *extra, '--ros-args', *ros_args]
        proc = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self.procs[label] = proc
        return proc

    def log(self, label: str) -> str:
        """Return what ``label`` wrote so far."""
        return (self.log_dir / f'{label}.log').read_text(errors='replace')

    def wait_log(self, label: str, text: str, monitor=None, timeout: float = 30.0):
        """Wait until ``label``'s log contains ``text`` (spinning ``monitor`` meanwhile)."""
        end = time.monotonic() + timeout
        while text not in self.log(label):
            assert self.procs[label].poll() is None, self.log(label)
            assert time.monotonic() < end, f'{label} never logged {text!r}:\n{self.log(label)}'
            if monitor is not None:
                monitor.spin(0.05)
            else:
                time.sleep(0.05)

    def stop(self, label: str, sig=signal.SIGINT, timeout: float = 10.0) -> int:
        """Signal ``label`` and wait for it; SIGKILL (and fail) if it hangs."""
        proc = self.procs[label]
        if proc.poll() is None:
            proc.send_signal(sig)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise AssertionError(f'{label} did not exit within {timeout} s of {sig!r}')

    def stop_all(self):
        """SIGINT everything still running, SIGKILL stragglers, clean their shm segments."""
        killed = False
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                killed = True
        if killed:
            mapped = shm_mapped()
            for path in set(Path('/dev/shm').glob('fastrtps_*')) - self.shm_before:
                if str(path) not in mapped:
                    path.unlink(missing_ok=True)


class Monitor:
    """A node in the test process: records the plant's topics, publishes test input."""

    def __init__(self, context, samples: bool = True):
        """
        Subscribe to the plant's outputs and the effort; create test publishers.

        With ``samples`` false only ``/clock`` (the last one, as ``sim_time``) and
        ``fallen`` are read, and the spins pause PAUSE between callbacks: three 1 kHz
        topics, or one handled by a SingleThreadedExecutor as it comes, cost the test
        process most of a core, which a realtime loop of five nodes on two cores does
        not have.
        """
        self.pause = 0.0 if samples else PAUSE
        self.samples = samples
        self.node = rclpy.create_node('test_monitor', context=context)
        self.clients = {}      # (type, name) -> client (call)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.readers = []
        self.reset()
        self.js_pub = self.node.create_publisher(JointState, 'joint_states', 10)
        self.est_pub = self.node.create_publisher(JointState, 'estimated_joint_states', 10)
        self.effort_pub = self.node.create_publisher(Float64, 'effort', 10)

    def reset(self):
        """
        Forget what was recorded, and read through new subscriptions.

        The old readers may still hold up to a queue of an earlier run's samples (the tail
        published after the last spin); new, volatile readers get none of them. Call it
        with no plant running.
        """
        self.truth = []        # (t, theta1)
        self.applied = []      # wheel torque the plant reports as applied
        self.efforts = []
        self.fallen = None
        self.measured_names = set()    # the joint names seen on joint_states
        self.sim_time = -1.0   # s: the last /clock (samples=False)
        for reader in self.readers:
            self.node.destroy_subscription(reader)
        deep = QoSProfile(depth=1000)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        subscribe = self.node.create_subscription
        if self.samples:
            self.readers = [     # the JointStates raw: the monitor is part of the loop's CPU
                subscribe(JointState, 'ground_truth/joint_states', self._on_truth, deep,
                          raw=True),
                subscribe(JointState, 'joint_states', self._on_measured, deep, raw=True),
                subscribe(Float64, 'effort', self._on_effort, deep)]
        else:
            self.readers = [subscribe(ClockMsg, '/clock', self._on_clock, 1)]
        self.readers.append(subscribe(Bool, 'fallen', self._on_fallen, latched))

    def _on_truth(self, raw: bytes):
        msg = decode(raw)
        self.truth.append((to_seconds(msg.stamp_ns), msg.position[0]))

    def _on_clock(self, msg):
        self.sim_time = to_seconds(stamp_ns(msg.clock))

    def _on_measured(self, raw: bytes):
        msg = decode(raw)
        self.measured_names.add(msg.name)
        if len(msg.effort) == 2 and list(msg.name) == JOINTS:
            self.applied.append(msg.effort[1])

    def _on_effort(self, msg):
        self.efforts.append(msg.data)

    def _on_fallen(self, msg):
        self.fallen = msg.data

    def spin(self, seconds: float):
        """Process callbacks for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            time.sleep(self.pause)

    def spin_until(self, predicate, timeout: float, what: str):
        """Spin until ``predicate()``; fail after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < end, f'timed out waiting for {what}'
            self.executor.spin_once(timeout_sec=0.01)
            time.sleep(self.pause)

    def call(self, srv_type, name: str, request, timeout: float = 20.0):
        """
        Call service ``name`` and return the response.

        The client is made once per name and kept: every new client is a discovery round
        for each participant of a running loop (a storm of them stalls a realtime loop).
        """
        key = (srv_type, name)
        if key not in self.clients:
            self.clients[key] = self.node.create_client(srv_type, name)
        client = self.clients[key]
        assert client.wait_for_service(timeout_sec=timeout), f'no service {name}'
        future = client.call_async(request)
        self.spin_until(future.done, timeout, name)
        return future.result()

    def set_params(self, node: str, params, atomically: bool = False):
        """Set ``params`` (rclpy Parameters) on ``node``; return the SetParametersResult(s)."""
        msgs = [p.to_parameter_msg() for p in params]
        if atomically:
            request = SetParametersAtomically.Request(parameters=msgs)
            return self.call(SetParametersAtomically, f'/{node}/set_parameters_atomically',
                             request).result
        request = SetParameters.Request(parameters=msgs)
        return self.call(SetParameters, f'/{node}/set_parameters', request).results

    def get_params(self, node: str, names) -> dict:
        """Values of ``names`` on ``node``."""
        response = self.call(GetParameters, f'/{node}/get_parameters',
                             GetParameters.Request(names=list(names)))
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, response.values)}


@pytest.fixture(scope='module')
def monitor():
    """One monitor node for the module, on its own rclpy context."""
    context = rclpy.Context()
    rclpy.init(context=context)
    mon = Monitor(context)
    yield mon
    mon.node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.fixture
def children(tmp_path):
    """Child node processes, stopped after the test."""
    kids = Children(tmp_path)
    yield kids
    kids.stop_all()


def _start_loop(children, monitor, controller='rise', *plant_args, every=(),
                differentiator=()):
    """Forget the monitor's records; start differentiator, controller, lockstep plant."""
    monitor.reset()
    children.start('levant_differentiator', 'levant_differentiator', *SIM, *every,
                   *differentiator)
    children.start(controller, f'{controller}_controller', *SIM, *every)
    return children.start('plant', 'plant', *LOCKSTEP, *plant_args, *every)


def _run_lockstep(children, monitor, controller='rise', duration=7.0, composed=False,
                  plant=(), every=(), differentiator=()):
    """
    Run a lockstep loop until the plant is done; return the plant's log.

    ``plant``, ``differentiator``: ROS arguments of that node; ``every``: of every node.
    """
    if composed:
        monitor.reset()
        label = 'composed'
        plant = children.start(label, 'composed', *SIM, *LOCKSTEP, '-p', f'duration:={duration}',
                               extra=['--controller', controller])
    else:
        label = 'plant'
        plant = _start_loop(children, monitor, controller, '-p', f'duration:={duration}',
                            *plant, every=every, differentiator=differentiator)
    monitor.spin_until(lambda: plant.poll() is not None, 180.0, 'the plant to finish')
    monitor.spin(0.5)
    assert plant.returncode == 0, children.log(label)
    return children.log(label)


def _assert_upright(monitor, log, duration):
    """Ground truth started tilted, ended within UPRIGHT from SETTLE s on, never fell."""
    assert f'done: {int(round(duration * 1000))} cycles' in log, log
    assert 'fallen False' in log and monitor.fallen is False
    early = [abs(th) for t, th in monitor.truth if t < 0.5]
    late = [abs(th) for t, th in monitor.truth if t >= SETTLE]
    assert early and max(early) > 0.1, 'the run did not start from 0.2 rad'
    assert len(late) > 0.9 * (duration - SETTLE) * 1000, 'too few samples after SETTLE s'
    assert max(late) < UPRIGHT, f'max |theta1| after {SETTLE} s: {max(late):.2e} rad'


URDF_JOINTS = ('iwip/pendulum', 'iwip/wheel')     # a hardware's names, not the contract's


def test_lockstep_three_processes_bring_the_pendulum_upright(children, monitor):
    """Three processes (plant, differentiator, RISE): 0.2 rad to < 1e-3 rad in 6 s."""
    log = _run_lockstep(children, monitor, 'rise')
    assert 'lockstep timeouts 0' in log, log
    assert monitor.measured_names == {tuple(JOINTS)}
    _assert_upright(monitor, log, 7.0)


def test_the_hardware_profile_balances_on_a_urdfs_joint_names_and_a_rate_sensor(
        children, monitor, tmp_path):
    """
    Issue 21's hardware profile, SMC in lockstep: a URDF's names and a measured theta1_dot.

    Every node has ``unactuated_joint``/``actuated_joint`` set: joint_states and
    estimated_joint_states carry those names (ground truth keeps the contract's); the
    plant reports the true theta1_dot (a rate sensor) and the differentiator, with
    ``pendulum_velocity:=measured``, passes it on as given.
    """
    bag = tmp_path / 'estimates'
    children.start('recorder', 'bag_recorder', *SIM, '-p', f'bag_path:={bag}',
                   '-p', 'topics:=["joint_states", "estimated_joint_states"]')
    children.wait_log('recorder', 'recording')
    every = ['-p', f'unactuated_joint:={URDF_JOINTS[0]}', '-p',
             f'actuated_joint:={URDF_JOINTS[1]}']
    log = _run_lockstep(children, monitor, 'smc', every=every,
                        plant=['-p', 'pendulum_rate_sensor:=true'],
                        differentiator=['-p', 'pendulum_velocity:=measured'])
    assert 'lockstep timeouts 0' in log, log
    assert monitor.measured_names == {URDF_JOINTS}
    _assert_upright(monitor, log, 7.0)
    assert children.stop('recorder') == 0, children.log('recorder')
    data = read_bag(bag)
    measured, estimated = data.get('joint_states'), data.get('estimated_joint_states')
    assert set(measured.names) == set(estimated.names) == set(URDF_JOINTS)
    rate = dict(zip(measured.t.tolist(), measured.joint('velocity', URDF_JOINTS[0])))
    passed = dict(zip(estimated.t.tolist(), estimated.joint('velocity', URDF_JOINTS[0])))
    common = set(rate) & set(passed)
    assert len(common) > 6000, len(common)
    assert all(passed[t] == rate[t] and math.isfinite(rate[t]) for t in common)


def test_composed_brings_the_pendulum_upright(children, monitor):
    """
    The composed executable (one process, one executor) does the same.

    Its nodes hand the loop topics over in process (nodes.local_bus): the monitor, an
    outside reader, still gets efforts; its writers of joint_states, estimates and
    effort (unused) are not heard, and each is named in the log.
    """
    log = _run_lockstep(children, monitor, 'rise', composed=True)
    _assert_upright(monitor, log, 7.0)
    # In lockstep the loop waits for no reader but a recorder (test_bag_completeness: every
    # message): the monitor reads what it keeps up with.
    assert len(monitor.efforts) > 1000 and max(map(abs, monitor.efforts)) <= 5.0
    for topic in ('/effort', '/estimated_joint_states', '/joint_states'):
        assert f'{topic} has a writer outside this process: it is not heard' in log, log


@pytest.mark.parametrize('scheduler', ['normal', 'fifo'])
def test_realtime_1khz_holds_its_deadlines_and_reports_lateness(children, monitor,
                                                                scheduler, tmp_path):
    """
    Realtime at 1 kHz, three processes: upright; lateness logged every second.

    The plant is stopped (SIGSTOP) for 40 ms after its first report: late steps are
    logged with their lateness, and the summary counts the stall and says how much slower
    than real time the run went. With ``fifo`` every node asks for SCHED_FIFO (granted to
    root) and says so. The ground truth is recorded by a bag_recorder (the monitor, a
    SingleThreadedExecutor, does not keep up with 1 kHz on a loaded machine).
    """
    fifo = ['-p', 'realtime_priority:=50'] if scheduler == 'fifo' else []
    bag = tmp_path / 'truth'
    children.start('recorder', 'bag_recorder', '-p', f'bag_path:={bag}',
                   '-p', 'topics:=["ground_truth/joint_states"]')
    children.start('levant_differentiator', 'levant_differentiator', *SIM, *fifo)
    children.start('rise', 'rise_controller', *SIM, *fifo)
    plant = children.start('plant', 'plant', '-p', 'mode:=realtime', '-p', 'duration:=7.0',
                           '-p', 'ground_truth_subscribers:=2', *fifo)   # monitor, recorder
    children.wait_log('plant', 'timing:', monitor)     # 1 s after the start, wall time
    os.kill(plant.pid, signal.SIGSTOP)
    monitor.spin(0.04)
    os.kill(plant.pid, signal.SIGCONT)
    children.wait_log('plant', 'done:', monitor, timeout=60.0)
    monitor.spin(1.0)         # the plant stays (its writers too) until the recorder caught up
    assert children.stop('plant') == 0 and children.stop('recorder') == 0
    children.stop_all()
    monitor.reset()           # new readers: this run's backlog never reaches the next test
    log = children.log('plant')
    assert 'done: 7000 cycles' in log and 'fallen False' in log
    truth = read_bag(bag).get('ground_truth/joint_states')
    theta1 = np.abs(truth.joint('position', 'pendulum_joint'))
    # Under SCHED_FIFO the loop outranks the recorder; on a machine loaded by other jobs
    # it can then lag past the writer's 1000-sample history and lose some samples. The run
    # must still be there from 0 to 7 s, and every sample recorded after SETTLE upright.
    assert truth.t[0] == 0.0 and truth.t[-1] == 7.0 and len(truth.t) > 3500, len(truth.t)
    assert np.max(theta1[truth.t < 0.5]) > 0.1, 'the run did not start from 0.2 rad'
    assert np.max(theta1[truth.t >= SETTLE]) < UPRIGHT, np.max(theta1[truth.t >= SETTLE])
    windows = re.findall(r'timing: (\d+) steps in ([\d.]+) s', log)
    assert len(windows) >= 6, log
    assert all(0.99 <= float(wall) < 1.5 for _, wall in windows[:-1]), windows
    # Late steps are warned about (throttled to one a second) with their lateness; the
    # summary has the run's maximum (the stall) and the slowdown it caused.
    assert re.search(r'step \d+ was [\d.]+ ms late: \d+ periods missed', log), log
    summary = re.search(r'realtime: lateness p50 [\d.]+ ms p99 [\d.]+ ms max ([\d.]+) ms; '
                        r'(\d+) steps more than one period late; ([\d.]+)x real time '
                        r'\(([\d.]+) % slower than real time\)', log)
    assert summary, log
    assert float(summary.group(1)) >= 35.0, 'the 40 ms stall is not in the lateness'
    assert int(summary.group(2)) >= 1 and float(summary.group(3)) < 1.0
    assert float(summary.group(4)) >= 100 * 35 / 7035, 'the 40 ms stall is not in the factor'
    for label in ('plant', 'levant_differentiator', 'rise'):
        granted = 'SCHED_FIFO priority 50 on every thread' in children.log(label)
        assert granted == (scheduler == 'fifo' and os.geteuid() == 0), children.log(label)


@pytest.mark.parametrize('system,controller,joints', [
    ('tora', 'rise', ('cart_joint', 'rotor_joint')),
    ('acrobot', 'smc', ('shoulder_joint', 'elbow_joint')),
])
def test_realtime_1khz_regulates_another_class_one_system(children, monitor, tmp_path,
                                                          system, controller, joints):
    """
    ``system:=tora`` (RISE) and ``system:=acrobot`` (SMC) on every node, realtime at 1 kHz.

    Each node takes its system's defaults (core.systems.node_table): the plant its model,
    start (q1 = 0.02 m or rad) and noise (1e-5, 1e-6), the differentiator its L, the
    controller its route-A law and preset. q1 is brought within 5e-3 (m, rad) after 4 s
    (offline: 1.2e-3 m and 1.4e-4 rad), and joint_states names the system's joints.
    """
    bag = tmp_path / 'truth'
    every = ['-p', f'system:={system}']
    children.start('recorder', 'bag_recorder', '-p', f'bag_path:={bag}',
                   '-p', 'topics:=["ground_truth/joint_states", "joint_states"]')
    children.start('levant_differentiator', 'levant_differentiator', *SIM, *every)
    children.start(controller, f'{controller}_controller', *SIM, *every)
    children.wait_log(controller, f'{controller}:')
    noise = {'tora': 1e-5, 'acrobot': 1e-6}[system]
    children.start('plant', 'plant', '-p', 'mode:=realtime', '-p', 'duration:=5.0',
                   '-p', 'ground_truth_subscribers:=2', '-p', f'noise_std:={noise}', *every)
    children.wait_log('plant', 'done:', monitor, timeout=60.0)
    monitor.spin(1.0)
    assert children.stop('plant') == 0 and children.stop('recorder') == 0
    children.stop_all()
    monitor.reset()
    log = children.log('plant')
    assert f'{system}: realtime at 1000 Hz from q1 = 0.02' in log, log
    assert 'done: 5000 cycles' in log and 'fallen False' in log, log
    data = read_bag(bag)
    truth = data.get('ground_truth/joint_states')
    assert truth.names == joints           # the ground truth in the system's own names
    q1 = np.abs(truth.joint('position', joints[0]))
    assert truth.t[0] == 0.0 and truth.t[-1] == 5.0 and len(truth.t) > 4000, len(truth.t)
    assert q1[0] == 0.02 and np.max(q1[truth.t >= 4.0]) < 5e-3, np.max(q1[truth.t >= 4.0])
    assert set(data.get('joint_states').names) == set(joints)


def test_swap_rise_for_smc_mid_run_keeps_the_pendulum_up(children, monitor):
    """rise_controller is stopped at 2 s of sim time and smc_controller started."""
    plant = _start_loop(children, monitor, 'rise', '-p', 'duration:=8.0',
                        '-p', 'lockstep_timeout:=0.2')
    monitor.spin_until(lambda: monitor.truth and monitor.truth[-1][0] >= 2.0, 120.0,
                       '2 s of sim time')
    assert children.stop('rise', signal.SIGTERM) == 0
    monitor.spin(0.3)                          # the rise answers still in flight
    swapped_at, answers_before = monitor.truth[-1][0], len(monitor.efforts)
    children.start('smc', 'smc_controller', *SIM)
    monitor.spin_until(lambda: plant.poll() is not None, 180.0, 'the plant to finish')
    monitor.spin(0.5)
    log = children.log('plant')
    assert 'lockstep timeouts 0' not in log, 'the swap left no gap?'
    assert swapped_at < 3.0
    # Only smc_controller runs now: it answered (nearly) every sample after the swap; the
    # samples the plant sent while it started went unanswered (the lockstep timeouts, as the
    # plant counts them: this monitor matches the new effort writer later than the plant).
    samples_after = sum(1 for t, _ in monitor.truth if t > swapped_at)
    timeouts = int(re.search(r'lockstep timeouts (\d+)', log).group(1))
    assert samples_after > 4000 and timeouts < 0.05 * samples_after, (timeouts, samples_after)
    assert len(monitor.efforts) - answers_before > 0.5 * samples_after
    assert max(abs(v) for v in monitor.efforts[answers_before:]) <= \
        controller_preset('smc-paper-like').gains.torque_limit
    assert monitor.fallen is False and 'fallen False' in log
    after = [abs(th) for t, th in monitor.truth if t > swapped_at]
    assert max(after) < 0.05, 'the pendulum swung away during the swap'
    assert max(abs(th) for t, th in monitor.truth if t >= 7.0) < UPRIGHT


def _estimate(k: int, theta1=0.05, theta1_dot=0.0, wheel_speed=0.0) -> JointState:
    msg = JointState(name=JOINTS, position=[theta1, 0.0], velocity=[theta1_dot, wheel_speed],
                     effort=[0.0, 0.0])
    msg.header.stamp = to_stamp(k * 1_000_000)
    return msg


def _answer(monitor, k: int) -> float:
    """Publish estimate sample k to the controller and return its effort."""
    count = len(monitor.efforts)
    monitor.est_pub.publish(_estimate(k))
    monitor.spin_until(lambda: len(monitor.efforts) > count, 20.0, f'the effort for {k}')
    return monitor.efforts[-1]


def test_controller_parameters_through_the_service(children, monitor):
    """Gains set atomically change the torque at the next sample; bad values are rejected."""
    monitor.reset()
    # Wall time, samples far apart: no zero of its own between them (input_timeout 0: none).
    children.start('rise', 'rise_controller', '-p', 'input_timeout:=0.0')
    children.wait_log('rise', 'rise:', monitor)
    monitor.spin_until(lambda: monitor.node.count_subscribers('estimated_joint_states') > 0,
                       20.0, 'the controller subscription')
    # The first sample is repeated until answered (discovery), as the plant does.
    for _ in range(200):
        monitor.est_pub.publish(_estimate(0))
        monitor.spin(0.1)
        if monitor.efforts:
            break
    monitor.spin(0.5)
    assert monitor.efforts and len(set(monitor.efforts)) == 1, 'repeats answered differently'
    torques = [monitor.efforts[0]]
    monitor.efforts.clear()
    torques += [_answer(monitor, k) for k in range(1, 10)]

    base = controller_preset('table2-theta0').gains
    new = RiseGains(**{**base.__dict__, 'torque_scale': 0.0184, 'alpha1': 20.0})
    result = monitor.set_params('rise_controller', [
        Parameter('torque_scale', value=0.0184), Parameter('alpha1', value=20.0)],
        atomically=True)
    assert result.successful, result.reason

    rejected = [
        ('out of range', [Parameter('alpha1', value=-1.0)]),
        ('out of range', [Parameter('alpha2', value=0.0)]),   # the core needs alpha2 > 0
        ('read-only', [Parameter('model_I0', value=1.0)]),
        ('give it as 100.0', [Parameter('ks', value=100)]),
    ]
    for reason, params in rejected:
        (res,) = monitor.set_params('rise_controller', params)
        assert not res.successful and reason in res.reason, (reason, res.reason)
    res = monitor.set_params('rise_controller', [Parameter('alpha1', value=30.0),
                                                 Parameter('beta', value=-1.0)],
                             atomically=True)
    assert not res.successful and 'beta' in res.reason
    values = monitor.get_params('rise_controller',
                                ['alpha1', 'alpha2', 'ks', 'beta', 'torque_scale'])
    assert values == {'alpha1': 20.0, 'alpha2': base.alpha2, 'ks': base.ks,
                      'beta': base.beta, 'torque_scale': 0.0184}
    torques += [_answer(monitor, k) for k in range(10, 20)]

    expected_ctrl = RiseController(base)
    expected = []
    for k in range(20):
        if k == 10:
            expected_ctrl.set_gains(new)
        expected.append(expected_ctrl.step((0.05, 0.0, 0.0, 0.0), 1e-3))
    assert torques == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert torques[10] == torques[9]         # bumpless: the change holds the last torque
    unchanged = RiseController(base)
    old = [unchanged.step((0.05, 0.0, 0.0, 0.0), 1e-3) for _ in range(20)]
    assert torques[11] - torques[10] > 1.5 * (old[11] - old[10]) > 0.0   # new gains from then

    (res,) = monitor.set_params('rise_controller', [Parameter('torque_scale', value=0.0092)])
    assert res.successful, res.reason          # the `ros2 param set` path
    expected_ctrl.set_gains(RiseGains(**{**new.__dict__, 'torque_scale': 0.0092}))
    assert _answer(monitor, 20) == pytest.approx(expected_ctrl.step((0.05, 0.0, 0.0, 0.0), 1e-3),
                                                 rel=1e-12)


def test_params_files_load(children, monitor, tmp_path):
    """Preset and default files load with --params-file; an integer for a double is refused."""
    custom = tmp_path / 'custom.yaml'
    custom.write_text('rise_controller:\n  ros__parameters:\n    ks: 50.0\n'
                      '    input_timeout: 0.2\n')
    children.start('rise', 'rise_controller', '--params-file',
                   str(REPO / 'config' / 'preset-table2-theta0-no-e2.yaml'),
                   '--params-file', str(custom))
    children.start('smc', 'smc_controller', '--params-file',
                   str(REPO / 'config' / 'preset-smc-paper-like.yaml'))
    children.start('plant', 'plant', '--params-file', str(REPO / 'config' / 'plant.yaml'),
                   '-p', 'theta0:=0.1', '-p', 'mode:=lockstep')
    children.start('diff', 'levant_differentiator', '--params-file',
                   str(REPO / 'config' / 'levant-table5.yaml'))
    assert monitor.get_params('rise_controller', ['ks', 'use_initial_e2', 'input_timeout']) \
        == {'ks': 50.0, 'use_initial_e2': False, 'input_timeout': 0.2}
    smc = controller_preset('smc-paper-like').gains
    assert monitor.get_params('smc_controller', ['boundary_layer', 'surface_slope']) == \
        {'boundary_layer': smc.boundary_layer, 'surface_slope': smc.surface_slope}
    assert monitor.get_params('plant', ['theta0', 'mode', 'added_mass_intervals']) == \
        {'theta0': 0.1, 'mode': 'lockstep', 'added_mass_intervals': [10.5, 16.5, 21.0, 26.0]}
    assert monitor.get_params('levant_differentiator', ['lipschitz', 'lambda0']) == \
        {'lipschitz': 1.0, 'lambda0': 110.0}

    bad = tmp_path / 'bad.yaml'
    bad.write_text('rise_controller:\n  ros__parameters:\n    ks: 50\n')
    proc = children.start('bad', 'rise_controller', '--params-file', str(bad))
    assert proc.wait(30) == 2
    log = children.log('bad')
    assert "'ks'" in log and 'a double' in log, log


def test_a_systems_params_file_loads_and_an_unknown_system_is_refused(children, monitor):
    """
    config/system-tora.yaml gives each node the TORA's rows; ``system`` is read-only.

    A node on an unknown system, and the adaptive RISE on the TORA, exit 2 with the reason.
    """
    tora = str(REPO / 'config' / 'system-tora.yaml')
    children.start('plant', 'plant', '--params-file', tora, '-p', 'mode:=lockstep')
    children.start('rise', 'rise_controller', '--params-file', tora)
    assert monitor.get_params('plant', ['system', 'k', 'theta0', 'unactuated_joint']) == \
        {'system': 'tora', 'k': 186.3, 'theta0': 0.02, 'unactuated_joint': 'cart_joint'}
    assert monitor.get_params('rise_controller', ['model_k', 'outer_gain1', 'ks']) == \
        {'model_k': 186.3, 'outer_gain1': 4.0, 'ks': 19.0}
    result = monitor.set_params('plant', [Parameter('system', value='acrobot')])
    assert not result[0].successful and 'read-only' in result[0].reason, result
    result = monitor.set_params('rise_controller', [Parameter('ks', value=30.0)])
    assert result[0].successful, result       # a live gain, bumpless as on the IWIP
    for label, node, args, reason in (
            ('bad_plant', 'plant', ['-p', 'system:=cartpole'],
             "system must be one of iwip, tora, acrobot; got 'cartpole'"),
            ('bad_adaptive', 'adaptive_rise_controller', ['-p', 'system:=tora'],
             "system must be one of iwip; got 'tora'")):
        proc = children.start(label, node, *args)
        assert proc.wait(30) == 2, children.log(label)
        assert reason in children.log(label), children.log(label)


def _malformed() -> list:
    """Return messages that break the JointState contract in each way nodes must survive."""
    def sample(**fields):
        msg = JointState(name=JOINTS, position=[0.1, 0.0], velocity=[math.nan, 0.0],
                         effort=[0.0, 0.0])
        msg.header.stamp.sec = 10 ** 6
        for key, value in fields.items():
            setattr(msg, key, value)
        return msg
    backwards = sample()
    backwards.header.stamp.sec = 0
    return [sample(position=[math.nan, 0.0]), sample(position=[math.inf, 0.0]),
            sample(velocity=[0.0, math.nan]), sample(name=['a', 'b']),
            sample(name=['pendulum_joint']), sample(position=[0.1]),
            sample(effort=[math.nan, 0.0]), sample(name=JOINTS + ['extra_joint']), backwards]


def test_malformed_input_is_dropped_and_nothing_crashes(children, monitor):
    """Malformed JointStates and NaN efforts mid-run: all nodes live, torques stay finite."""
    plant = _start_loop(children, monitor, 'rise', '-p', 'duration:=8.0')
    monitor.spin_until(lambda: monitor.truth and monitor.truth[-1][0] >= 0.5, 120.0,
                       '0.5 s of sim time')
    # Writers matched: joint_states and effort by the monitor itself and by their node.
    monitor.spin_until(lambda: monitor.js_pub.get_subscription_count() >= 2
                       and monitor.est_pub.get_subscription_count() >= 1
                       and monitor.effort_pub.get_subscription_count() >= 2, 20.0,
                       'the test inputs to be matched')
    logs = ('levant_differentiator', 'rise', 'plant')
    for _ in range(20):       # repeat until every node has seen (and dropped) some
        for msg in _malformed():
            monitor.js_pub.publish(msg)
            monitor.est_pub.publish(msg)
        for value in (math.nan, math.inf, -math.inf):
            monitor.effort_pub.publish(Float64(data=value))
        monitor.spin(0.2)
        if all('dropped' in children.log(label) for label in logs):
            break
    monitor.effort_pub.publish(Float64(data=7.0))     # plausible: clamped
    monitor.effort_pub.publish(Float64(data=1e30))    # implausible: dropped
    monitor.spin_until(lambda: plant.poll() is not None, 180.0, 'the plant to finish')
    monitor.spin(0.5)
    assert plant.returncode == 0, children.log('plant')
    for label in ('levant_differentiator', 'rise'):
        assert children.procs[label].poll() is None, children.log(label)
        assert 'dropped' in children.log(label), children.log(label)
    assert 'dropped effort' in children.log('plant')
    assert monitor.applied and all(math.isfinite(v) and abs(v) <= 5.0
                                   for v in monitor.applied)
    assert 5.0 in monitor.applied, 'the 7 N m effort was not clamped to the limit'
    assert monitor.fallen is False


def test_stale_effort_and_stale_input_stop_the_torque(children, monitor):
    """
    Plant: zero torque once the effort is older than command_timeout; controller: no answer.

    The plant (lockstep, 10 ms timeout) gets one effort of 1 N m and then none; the
    controller (sim time) gets a sample 9 s older than its clock.
    """
    monitor.reset()
    plant = children.start('plant', 'plant', *LOCKSTEP, '-p', 'duration:=0.2',
                           '-p', 'lockstep_timeout:=0.01', '-p', 'command_timeout:=0.005')
    monitor.spin_until(lambda: monitor.effort_pub.get_subscription_count() >= 2, 20.0,
                       'the plant effort subscription')
    for _ in range(100):
        monitor.effort_pub.publish(Float64(data=1.0))
        monitor.spin(0.2)
        if 1.0 in monitor.applied:
            break
    monitor.spin_until(lambda: plant.poll() is not None, 60.0, 'the plant to finish')
    monitor.spin(0.3)
    assert 'lockstep timeouts' in children.log('plant')
    held = monitor.applied.index(1.0)
    assert 1.0 in monitor.applied[held:held + 6] and set(monitor.applied[held + 10:]) == {0.0}

    clock_pub = monitor.node.create_publisher(ClockMsg, '/clock', 10)
    children.start('rise', 'rise_controller', *SIM)
    monitor.spin_until(lambda: monitor.est_pub.get_subscription_count() >= 1, 20.0,
                       'the controller subscription')
    monitor.efforts.clear()
    for _ in range(100):                       # a fresh sample is answered
        clock_pub.publish(ClockMsg(clock=_estimate(10_000).header.stamp))
        monitor.spin(0.1)
        monitor.est_pub.publish(_estimate(10_000))
        monitor.spin(0.1)
        if monitor.efforts:
            break
    assert monitor.efforts
    clock_pub.publish(ClockMsg(clock=_estimate(20_000).header.stamp))
    monitor.spin(0.5)
    count = len(monitor.efforts)
    monitor.est_pub.publish(_estimate(11_000))
    children.wait_log('rise', 'older than input_timeout', monitor)
    monitor.spin(0.3)
    assert len(monitor.efforts) == count
    monitor.node.destroy_publisher(clock_pub)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_every_executable_exits_cleanly_on_a_signal(children, monitor, sig):
    """Each node process exits with status 0 soon after SIGINT or SIGTERM, no FATAL."""
    ready = {'plant': 'realtime at', 'levant_differentiator': 'levant with',
             'rise_controller': 'rise:', 'smc_controller': 'smc:', 'composed': 'rise:',
             'command_watchdog': 'effort ->', 'visualizer': 'drawing ',
             'ros2_control_stand_in': 'holding'}
    for node in ready:
        # composed in its own namespace, so that its plant does not feed the other nodes
        extra = ['-r', '__ns:=/composed_test'] if node == 'composed' else []
        children.start(node, node, '-p', 'duration:=0.5', *extra)
    for node, text in ready.items():
        children.wait_log(node, text)
    for node in ready:
        assert children.stop(node, sig) == 0, children.log(node)
        log = children.log(node)
        assert 'FATAL' not in log and 'Traceback' not in log, log


def test_the_visualizer_draws_the_running_loop(children, monitor):
    """
    The visualizer beside a lockstep loop: MarkerArrays of the body, wheel and spoke.

    Its markers are built by core.scene (test_visualizer tables the geometry); here only
    the wiring: it reads ground truth, publishes on ``markers`` in frame ``iwip``, every
    value finite, and exits cleanly.
    """
    from visualization_msgs.msg import MarkerArray
    arrays = []
    sub = monitor.node.create_subscription(MarkerArray, 'markers', arrays.append, 10)
    try:
        children.start('visualizer', 'visualizer', '-p', 'use_sim_time:=true')
        children.wait_log('visualizer', 'drawing ')
        _run_lockstep(children, monitor, 'rise', duration=3.0)
        monitor.spin_until(lambda: any(len([m for m in a.markers if m.action == m.ADD]) >= 4
                                       for a in arrays), 10.0, 'markers of the loop')
    finally:
        monitor.node.destroy_subscription(sub)
    drawn = [a for a in arrays if any(m.ns == 'body' and m.action == m.ADD for m in a.markers)]
    assert drawn, [[(m.ns, m.action) for m in a.markers] for a in arrays[-3:]]
    parts = {m.ns for a in drawn for m in a.markers if m.action == m.ADD}
    assert {'body', 'wheel', 'spoke'} <= parts, parts
    for array in drawn:
        for marker in array.markers:
            assert marker.header.frame_id == 'iwip'
            values = [marker.pose.position.x, marker.pose.position.z, marker.scale.x,
                      *[c for p in marker.points for c in (p.x, p.y, p.z)]]
            assert all(math.isfinite(v) for v in values), marker
    assert children.stop('visualizer') == 0, children.log('visualizer')
    log = children.log('visualizer')
    assert 'FATAL' not in log and 'Traceback' not in log, log
