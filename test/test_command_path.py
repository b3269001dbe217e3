"""
The safe command path over DDS (issue 21 point 2): a killed controller leaves zero torque.

The realtime 1 kHz loop with the ``command_watchdog`` between the controller and the plant:
the controller's ``effort`` is remapped to ``controller/effort``, the watchdog forwards it
to ``effort``, the plant's input (as it would to a JointGroupEffortController's
``commands``). A listener in this process notes when each message of the two arrives.
The rules themselves are tested without ROS (test_watchdog); this proves the wiring. Then
the hardware profile (issue 21) through a stand-in of ros2_control (joint_state_broadcaster
and a JointGroupEffortController that holds the last command for ever).
"""
import math
import os
import signal
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
import test_nodes
from test_nodes import SIM

children = test_nodes.children
pytestmark = pytest.mark.ros
TIMEOUT = 0.02      # s: the watchdog's command_timeout here
MARGIN = 0.25       # s: bound of the zero's arrival after the last command (TIMEOUT and
#                     the deliveries to this process, on two loaded cores)
FOUND = 0.9         # share of the plant's commands found among RISE's as this process saw
#                     them: it can miss some (the writers keep DATA_DEPTH; 1 of 1000 once)


class Listener:
    """(arrival time [s, monotonic], value) of each message on ``topics``."""

    def __init__(self, topics, angles=None):
        """
        Subscribe reliably, deep enough for a run.

        ``angles``: (JointState topic, joint): also note (arrival, position) of that joint.
        """
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('command_listener', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.got = {topic: [] for topic in topics}
        for topic in topics:
            self.node.create_subscription(
                Float64, topic, lambda msg, seen=self.got[topic]: seen.append(
                    (time.monotonic(), msg.data)), QoSProfile(depth=10000))
        self.angles = []
        if angles is not None:
            topic, joint = angles
            self.node.create_subscription(JointState, topic, lambda msg: self.angles.append(
                (time.monotonic(), msg.position[list(msg.name).index(joint)])),
                QoSProfile(depth=10000))

    def spin(self, seconds: float):
        """Take messages for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        """Destroy the node, shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def test_a_killed_controller_leaves_the_wheel_at_zero_through_the_watchdog(children):
    """
    SIGKILL of RISE: one zero within TIMEOUT (W3), and nothing more; at SIGINT one more (W4).

    Before the kill the commands the plant got are the ones RISE sent (W1), as far as this
    process saw them (FOUND).
    """
    listener = Listener(['controller/effort', 'effort'])
    try:
        children.start('levant_differentiator', 'levant_differentiator', *SIM)
        children.start('rise', 'rise_controller', *SIM, '-r', 'effort:=controller/effort')
        children.start('watchdog', 'command_watchdog', '-p', f'command_timeout:={TIMEOUT}',
                       '-r', 'effort:=controller/effort', '-r', 'command:=effort')
        children.wait_log('rise', 'rise:')
        children.wait_log('watchdog', 'effort ->')
        children.start('plant', 'plant', '-p', 'mode:=realtime', '-p', 'theta0:=0.05')
        end = time.monotonic() + 60.0
        while len(listener.got['effort']) < 1000:
            assert time.monotonic() < end, children.log('plant')
            listener.spin(0.1)
        children.stop('rise', signal.SIGKILL)
        listener.spin(1.0)
        sent, wheel = listener.got['controller/effort'], listener.got['effort']
        last = sent[-1][0]
        after = [value for t, value in wheel if t > last]
        assert after and after[-1] == 0.0, after[-5:]
        assert after.count(0.0) == 1, after                  # one zero, nothing after it
        commands = {v for _, v in sent}
        forwarded = [v for _, v in wheel if v != 0.0]
        found = sum(v in commands for v in forwarded) / len(forwarded)
        assert found >= FOUND, found
        zero_at = next(t for t, v in wheel if t > last and v == 0.0)
        assert zero_at - last < MARGIN, zero_at - last
        assert 'no command for 20 ms: sent 0' in children.log('watchdog')
        assert children.stop('watchdog') == 0, children.log('watchdog')
        count = len(wheel)
        listener.spin(0.5)
        assert [v for _, v in wheel[count:]] == [0.0], wheel[count:]
        print(f'zero {1e3 * (zero_at - last):.1f} ms after the last of {len(sent)} commands '
              f"(command_timeout {TIMEOUT * 1e3:g} ms); {found:.1%} of the plant's found")
    finally:
        listener.close()


URDF = ['-p', 'unactuated_joint:=iwip/pendulum', '-p', 'actuated_joint:=iwip/wheel']
WALL_TIME = ['-p', 'use_sim_time:=false']       # as config/hardware.yaml has it
UP = 0.1        # rad: |theta1| bound while RISE balances through the stand-in, from 0.05
SETTLED = 1e-2  # rad: ... and over its last 1000 samples before the kill (2-3 s on)


def _window(received, start: float, end: float = math.inf) -> list:
    """Return the values of ``received`` ((arrival, value)) that arrived in (start, end)."""
    return [value for t, value in received if start < t < end]


def test_the_hardware_profile_balances_through_ros2_control_and_zeroes_when_it_stops(children):
    """
    Realtime 1 kHz through the stand-in: URDF names, a rate sensor, Float64MultiArray.

    The plant feeds the stand-in (``plant/joint_states``, ``plant/effort``); the stand-in
    broadcasts ``/joint_states`` and writes the held command; the differentiator (measured
    theta1_dot), RISE and the watchdog (``float64_multi_array`` to the effort controller's
    ``commands``) run as ``launch/hardware.launch.py`` starts them, on wall time. RISE keeps
    the body within UP and settles. Then RISE's own zero (contract.watchdog): one when its
    input stops for input_timeout (the plant stopped, C1), one when it is deactivated and
    one when it stops (SIGINT, C2); the stand-in holds the last, so the torques written
    from then on are zero.
    """
    from iwip_rise_ros.tools.helpers.ros_session import RosSession
    from lifecycle_msgs.msg import Transition
    listener = Listener(['plant/effort', 'controller/effort'],
                        angles=('/joint_states', 'iwip/pendulum'))
    session = RosSession()
    try:
        children.start('stand_in', 'ros2_control_stand_in')
        children.start('levant_differentiator', 'levant_differentiator', *URDF, *WALL_TIME,
                       '-p', 'pendulum_velocity:=measured')
        children.start('rise', 'rise_controller', *URDF, *WALL_TIME,
                       '-r', 'effort:=controller/effort')
        children.start('watchdog', 'command_watchdog', '-p', f'command_timeout:={TIMEOUT}',
                       '-p', 'output:=float64_multi_array', '-r', 'effort:=controller/effort',
                       '-r', 'command:=/effort_controller/commands')
        for label, text in (('rise', 'rise:'), ('watchdog', 'effort ->'),
                            ('stand_in', 'holding')):
            children.wait_log(label, text)
        plant = children.start('plant', 'plant', '-p', 'mode:=realtime', '-p', 'theta0:=0.05',
                               *URDF, '-p', 'pendulum_rate_sensor:=true',
                               '-r', 'joint_states:=plant/joint_states',
                               '-r', 'effort:=plant/effort')
        end = time.monotonic() + 60.0
        while len(listener.got['plant/effort']) < 3000:
            assert time.monotonic() < end, children.log('plant')
            listener.spin(0.1)
        angles = [abs(theta1) for _, theta1 in listener.angles]
        assert len(angles) > 2000 and max(angles) < UP, (len(angles), max(angles))
        assert max(angles[-1000:]) < SETTLED, max(angles[-1000:])
        sent = listener.got['controller/effort']
        paused = time.monotonic()                      # C1: no input for input_timeout
        os.kill(plant.pid, signal.SIGSTOP)
        listener.spin(0.3)
        resumed = time.monotonic()
        os.kill(plant.pid, signal.SIGCONT)
        listener.spin(0.5)
        assert _window(sent, paused, resumed).count(0.0) == 1, _window(sent, paused, resumed)
        assert any(v != 0.0 for v in _window(sent, resumed)), 'RISE did not answer again'
        deactivated = time.monotonic()                 # C2: a deactivation
        session.transition('/rise_controller', Transition.TRANSITION_DEACTIVATE,
                           'deactivate', 'inactive', 10.0)
        listener.spin(0.3)
        after = _window(sent, deactivated)
        assert after.count(0.0) == 1 and after[-1] == 0.0, after[-5:]
        session.transition('/rise_controller', Transition.TRANSITION_ACTIVATE, 'activate',
                           'active', 10.0)
        listener.spin(0.3)
        stopped = time.monotonic()                     # C2: a stop
        assert children.stop('rise') == 0, children.log('rise')
        listener.spin(1.0)
        after = _window(sent, stopped)
        assert after.count(0.0) == 1 and after[-1] == 0.0, after[-5:]
        # This process reads three 1 kHz topics and lags: the torques written last, not
        # those that arrived after a time, are the ones after the stop.
        written = [value for _, value in listener.got['plant/effort']]
        held = len(written) - max(i for i, v in enumerate(written) if v != 0.0) - 1
        assert held > 100, written[-5:]
        log = children.log('rise')
        for why in ('no sample answered for input_timeout 0.05 s', 'deactivated', 'stopping'):
            assert f'{why}: sent one zero torque' in log, (why, log)
        assert 'dropped command' not in children.log('stand_in')
        print(f'max |theta1| {max(angles):.2e} rad over {len(angles)} samples through the '
              f'stand-in, {max(angles[-1000:]):.2e} rad over the last 1000; the last {held} '
              'torques written are zero')
    finally:
        session.close()
        listener.close()
