"""
Hostile input and lost nodes in the realtime loop at 1 kHz (issue 13).

Plant (realtime), levant_differentiator and rise_controller run as processes over DDS
(test_nodes' Children/Monitor); the pendulum is settled first (from 0.02 rad). After
each injection: |theta1| < 1e-2 rad within 1 s and never above 0.05 rad; a refused
input is logged once (the warnings are throttled to one a second).

Fast DDS runs on UDP over loopback (test/conftest.py, config/fastdds_udp_loopback.xml):
with its shared-memory transport, a SIGKILLed reader stalled the writers (the plant) for
1.5 s to over 30 s on this machine, a DDS matter outside the nodes (docs/reliability.md).
"""
from pathlib import Path
import signal
import time

from conftest import shm_mapped
from iwip_rise_ros.contract.joint_state_cdr import decode
from iwip_rise_ros.nodes.messages import to_stamp
import pytest
import rclpy
from sensor_msgs.msg import JointState
from test_nodes import Children, JOINTS, Monitor, SIM

RECOVERED = 1e-2     # rad, within RECOVERY s of the injection
RECOVERY = 1.0       # s
EXCURSION = 0.05     # rad, never above


class LoopMonitor(Monitor):
    """Also keeps (t, applied torque) and the last sample stamp of the plant."""

    def reset(self):
        """Forget what was recorded."""
        super().reset()
        self.torques = []
        self.stamp = None

    def _on_truth(self, raw: bytes):
        super()._on_truth(raw)
        msg = decode(raw)
        self.stamp = to_stamp(msg.stamp_ns)
        self.torques.append((self.truth[-1][0], msg.effort[1]))

    def now(self) -> float:
        """Return the sim time of the last sample [s]."""
        return self.truth[-1][0] if self.truth else 0.0


@pytest.fixture(scope='module')
def monitor():
    """One monitor node for the module, on its own rclpy context."""
    context = rclpy.Context()
    rclpy.init(context=context)
    mon = LoopMonitor(context)
    yield mon
    mon.node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.fixture
def loop(tmp_path, monitor):
    """Start a realtime loop and settle it: |theta1| < 1e-3 rad for the last 0.2 s."""
    kids = Children(tmp_path)
    monitor.reset()
    kids.start('levant_differentiator', 'levant_differentiator', *SIM)
    kids.start('rise', 'rise_controller', *SIM)
    kids.wait_log('levant_differentiator', 'levant with', monitor)
    kids.wait_log('rise', 'rise:', monitor)
    kids.start('plant', 'plant', '-p', 'theta0:=0.02', '-p', 'ground_truth_subscribers:=1')
    monitor.spin_until(lambda: monitor.now() > 1.0 and
                       max(abs(th) for _, th in monitor.truth[-200:]) < 1e-3, 60.0,
                       'the pendulum to settle')
    monitor.spin_until(lambda: monitor.js_pub.get_subscription_count() >= 3
                       and monitor.est_pub.get_subscription_count() >= 1, 20.0,
                       'the test inputs to be matched')
    yield kids
    kids.stop_all()
    mapped = shm_mapped()       # segments left by a SIGKILLed node of this test
    for path in set(Path('/dev/shm').glob('fastrtps_*')) - kids.shm_before:
        if str(path) not in mapped:
            path.unlink(missing_ok=True)


def _assert_recovered(monitor, since: float, kids=None):
    """|theta1| < RECOVERED within RECOVERY s of ``since``, never above EXCURSION."""
    monitor.spin_until(lambda: monitor.now() > since + RECOVERY + 0.5, 30.0, 'sim time')
    after = [(t, abs(th)) for t, th in monitor.truth if t >= since]
    peak = max(th for _, th in after)
    late = max(th for t, th in after if t >= since + RECOVERY)
    assert monitor.fallen is False
    assert peak < EXCURSION, f'peak |theta1| {peak:.3g} rad after the injection'
    assert late < RECOVERED, f'|theta1| {late:.3g} rad {RECOVERY} s after the injection'
    if kids is not None:
        assert kids.procs['plant'].poll() is None


def _sample(stamp, theta1=0.0, theta1_dot=0.0) -> JointState:
    msg = JointState(name=list(JOINTS), position=[theta1, 0.0],
                     velocity=[theta1_dot, 0.0], effort=[0.0, 0.0])
    msg.header.stamp = stamp
    return msg


def _lines(kids, label: str, text: str) -> int:
    return sum(text in line for line in kids.log(label).splitlines())


def test_an_absurd_estimate_with_a_fresh_stamp_is_refused(loop, monitor):
    """One estimated_joint_states sample at 1e308 rad: the controller logs it, no torque."""
    since = monitor.now()
    monitor.est_pub.publish(_sample(monitor.stamp, theta1=1e308))
    _assert_recovered(monitor, since, loop)
    assert _lines(loop, 'rise', 'implausible angle') == 1, loop.log('rise')
    assert max(abs(u) for t, u in monitor.torques if t >= since) < 0.5


@pytest.mark.parametrize('count', [1, 20])
def test_future_stamped_samples_are_refused(loop, monitor, count):
    """joint_states stamped at sec = 2^31 - 1, once or a burst of 20 5 ms apart."""
    since = monitor.now()
    stamp = type(monitor.stamp)(sec=2 ** 31 - 1, nanosec=0)
    for _ in range(count):
        monitor.js_pub.publish(_sample(stamp, theta1=0.01))
        monitor.spin(0.005)
    _assert_recovered(monitor, since, loop)
    for label in ('levant_differentiator', 'rise'):
        assert _lines(loop, label, 'ahead of the clock') == 1, loop.log(label)
        assert 'restart of the source' not in loop.log(label)
    assert max(abs(u) for t, u in monitor.torques if t >= since) < 0.5


def test_a_killed_differentiator_is_replaced_by_the_fallback_and_rejoins_smoothly(
        loop, monitor):
    """SIGKILL of the differentiator: the fallback takes over; a restart hands back."""
    steps_before = [abs(b - a) for (_, a), (_, b) in zip(monitor.torques[-500:],
                                                         monitor.torques[-499:])]
    since, logged = monitor.now(), len(loop.log('rise').splitlines())
    loop.procs['levant_differentiator'].send_signal(signal.SIGKILL)
    loop.procs['levant_differentiator'].wait(10)
    loop.wait_log('rise', 'fallback estimator takes over', monitor)
    _assert_recovered(monitor, since, loop)
    restarted = monitor.now()
    loop.start('levant_differentiator_2', 'levant_differentiator', *SIM)
    loop.wait_log('rise', 'handed back', monitor, timeout=60.0)
    handed = monitor.now()
    _assert_recovered(monitor, restarted, loop)
    around = [u for t, u in monitor.torques if handed - 0.5 <= t <= handed + 0.5]
    step = max(abs(b - a) for a, b in zip(around, around[1:]))
    assert step < max(0.02, 5 * max(steps_before)), f'torque step {step:.3g} N m'
    new = loop.log('rise').splitlines()[logged:]
    assert any('takes over' in line for line in new) and 'restart of the source' not in \
        loop.log('rise')


FLOOD_RATE = 1000   # foreign JointStates/s on joint_states the loop survives (docs/reliability.md)


def test_a_flood_at_the_survivable_rate_keeps_the_pendulum_up_and_is_logged(loop, monitor):
    """2 s of foreign JointStates at FLOOD_RATE: |theta1| < 1e-2 rad, a flood warning."""
    junk = _sample(monitor.stamp)
    junk.name = ['foreign_a', 'foreign_b']
    since = monitor.now()
    start, sent = time.monotonic(), 0
    while time.monotonic() < start + 2.0:
        due = int((time.monotonic() - start) * FLOOD_RATE)
        while sent < due:
            monitor.js_pub.publish(junk)
            sent += 1
        monitor.executor.spin_once(timeout_sec=0.0)
    assert sent > 0.5 * 2.0 * FLOOD_RATE, f'the flood reached only {sent / 2.0:.0f}/s'
    monitor.spin_until(lambda: monitor.now() > since + 1.0, 30.0, 'sim time')
    assert max(abs(th) for t, th in monitor.truth if t >= since) < RECOVERED
    for label in ('levant_differentiator', 'rise'):
        assert 'flood of' in loop.log(label), loop.log(label)
        assert _lines(loop, label, 'joint names') <= 4, loop.log(label)   # once a second
