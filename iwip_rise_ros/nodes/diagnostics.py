"""
``/diagnostics`` (diagnostic_msgs/DiagnosticArray) at 1 Hz, shared by every node.

A node makes one :class:`Diagnostics`, calls ``sample()`` for each input sample it takes,
and passes ``report()``, returning its own key-values (lifecycle state, watchdog, fallen,
...) and a level. The common keys are the sample rate over the last second, the samples
dropped (the node's ``DropCounter``: malformed, stale, ...) and the age of the last input
(wall seconds). The timer runs on the steady clock, so it reports while sim time stands
still.
"""
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from ..contract.topics import DIAGNOSTICS

LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
          'error': DiagnosticStatus.ERROR, 'stale': DiagnosticStatus.STALE}


class Diagnostics:
    """Publish the node's status once a second; ``report()`` gives (level, message, dict)."""

    def __init__(self, node, report, drops=None, period: float = 1.0):
        """Publish for ``node``; ``drops``: a DropCounter (or a callable returning one)."""
        self.node = node
        self.report = report
        self.drops = drops
        self.samples = 0
        self._counted = (0, time.monotonic())
        self.last_input = None
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS.name, DIAGNOSTICS.depth)
        self.timer = node.create_timer(period, self.publish,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def sample(self):
        """Count one input sample taken."""
        self.samples += 1
        self.last_input = time.monotonic()

    def publish(self):
        """Publish one DiagnosticArray with this node's status."""
        now = time.monotonic()
        count, since = self._counted
        self._counted = (self.samples, now)
        level, message, values = self.report()
        drops = self.drops() if callable(self.drops) else self.drops
        common = {'sample rate [1/s]': f'{(self.samples - count) / max(now - since, 1e-9):.1f}',
                  'samples': str(self.samples),
                  'dropped': str(drops.total if drops is not None else 0),
                  'age of last input [s]': 'none' if self.last_input is None
                  else f'{now - self.last_input:.3f}'}
        if drops is not None:
            common.update({f'dropped: {reason}'[:80]: str(n)
                           for reason, n in sorted(drops.counts.items())[:10]})
        status = DiagnosticStatus(
            level=LEVELS[level], name=self.node.get_fully_qualified_name(), message=message,
            hardware_id='iwip_rise_ros',
            values=[KeyValue(key=k, value=str(v)) for k, v in {**common, **values}.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        try:
            self.pub.publish(array)
        except Exception:           # the context went down under the timer (shutdown)
            if self.node.context.ok():
                raise
