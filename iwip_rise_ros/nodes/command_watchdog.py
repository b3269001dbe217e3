"""
The ``command_watchdog`` node: between a controller and the wheel (contract.watchdog, W1-W4).

Subscribes ``effort`` (``std_msgs/Float64``, a controller's), publishes ``command``: the same
torque, zero for a bad one, and one zero once none came for ``command_timeout`` or when the
node stops (SIGINT, SIGTERM). With ``output:=float64_multi_array`` the command is a
``Float64MultiArray`` of one joint, for a ros2_control ``JointGroupEffortController``::

    ros2 run iwip_rise_ros command_watchdog --ros-args -r command:=/effort_controller/commands

Time is the steady clock, also under ``use_sim_time``: the wheel's torque lasts in real time.
"""
import time

from rclpy.duration import Duration
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray

from .parameters import ParameterTable
from .runtime import run_nodes
from ..contract.parameters import COMMAND_WATCHDOG
from ..contract.stamps import from_seconds
from ..contract.topics import COMMAND, EFFORT, SUBSCRIPTION_DEPTH
from ..contract.watchdog import CommandWatchdog

STOP_ACK_TIMEOUT = 0.5   # s: the last zero is waited for, so that it is not lost at exit


class CommandWatchdogNode(Node):
    """Forwards ``effort`` to ``command`` through a :class:`CommandWatchdog`."""

    def __init__(self, name: str = 'command_watchdog', **kwargs):
        """Declare the parameters, subscribe ``effort``, publish ``command``."""
        super().__init__(name, **kwargs)
        self.params = ParameterTable(self, COMMAND_WATCHDOG, lambda view: view, self._apply,
                                     typed=True)
        view = self.params.view
        self.watchdog = CommandWatchdog(from_seconds(view.command_timeout), view.torque_limit)
        self.array = view.output == 'float64_multi_array'
        self.pub = self.create_publisher(Float64MultiArray if self.array else Float64,
                                         COMMAND.name, COMMAND.depth)
        self.create_subscription(Float64, EFFORT.name, self._on_effort, SUBSCRIPTION_DEPTH)
        self.get_logger().info(f'{EFFORT.name} -> {self.pub.topic_name} ({view.output}): zero '
                               f'after {view.command_timeout * 1e3:g} ms without a command')

    def _apply(self, view):
        self.watchdog.timeout_ns = from_seconds(view.command_timeout)
        self.watchdog.limit = view.torque_limit

    def _send(self, value: float):
        self.pub.publish(Float64MultiArray(data=[value]) if self.array else Float64(data=value))

    def _on_effort(self, msg: Float64):
        value, reason = self.watchdog.command(time.monotonic_ns(), msg.data)
        self._send(value)
        if reason:
            self.get_logger().warning(reason, throttle_duration_sec=1.0)

    def deadline_ns(self):
        """When the zero of rule W3 is due (runtime.spin calls ``on_deadline`` then)."""
        return self.watchdog.deadline_ns()

    def on_deadline(self, now_ns: int):
        """Send the zero of W3 if it is due."""
        if self.watchdog.tick(now_ns) is not None:
            self._send(0.0)
            self.get_logger().warning(
                f'no command for {self.watchdog.timeout_ns / 1e6:g} ms: sent 0')

    def on_stop(self):
        """Send the zero of W4 and wait until it is acknowledged (at most STOP_ACK_TIMEOUT)."""
        if self.watchdog.stop() is not None:
            self._send(0.0)
            self.pub.wait_for_all_acked(Duration(seconds=STOP_ACK_TIMEOUT))


def main(args=None) -> int:
    """Run the watchdog node (``ros2 run iwip_rise_ros command_watchdog``)."""
    return run_nodes([CommandWatchdogNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
