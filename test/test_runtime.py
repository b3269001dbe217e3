"""
nodes.runtime, ROS-free: no rclpy context, no DDS.

The timer slack of a loop process, and the spin loop's turns between a node's deadline and
a bus's deliveries, on a simulated clock.
"""
import ctypes
import threading

from iwip_rise_ros.nodes import local_bus, runtime
from iwip_rise_ros.nodes.runtime import reduce_timer_slack, TIMER_SLACK_NS
import pytest
from std_msgs.msg import Float64

PR_GET_TIMERSLACK = 30


@pytest.mark.parametrize('ns', [TIMER_SLACK_NS, 50_000])
def test_reduce_timer_slack_sets_the_calling_threads_slack(ns):
    """The slack read back is the one set, in the calling thread (its own thread here)."""
    libc = ctypes.CDLL(None, use_errno=True)
    seen = []

    def probe():
        seen.append((reduce_timer_slack(ns), libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)))
    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    assert seen == [(True, ns)]


class SimulatedClock:
    """time.monotonic_ns for the spin loop and the bus: moved on by the test's callbacks."""

    def __init__(self):
        """Start at 0 ns."""
        self.ns = 0

    def monotonic_ns(self) -> int:
        """Return the simulated time [ns]."""
        return self.ns


class Plant:
    """A node with one deadline at 1 ms: records the deliveries made before its step."""

    def __init__(self, delivered):
        """Share ``delivered`` (the reader's list) with the test."""
        self.delivered, self.stepped_after = delivered, None

    def deadline_ns(self):
        """Return 1 ms until stepped, then None (no more deadlines)."""
        return 1_000_000 if self.stepped_after is None else None

    def on_deadline(self, now_ns):
        """Step: note how many messages the loop's reader had got by then."""
        self.stepped_after = len(self.delivered)

    def count_publishers(self, topic):
        """Return no writer (the bus's outside-writer check)."""
        return 0


class Executor:
    """Stands in for the executor: its one spin ends the loop."""

    def __init__(self, stop):
        """Append to ``stop`` when spun."""
        self.stop = stop

    def spin_once(self, timeout_sec):
        """End the spin loop."""
        self.stop.append(True)


@pytest.mark.parametrize('posts, before_the_step', [
    (4, 3),     # not behind: 0.4 ms a delivery, the drain stops at the deadline (1 ms)
    (5, 5),     # half the depth: the whole backlog before the plant's step, 2 ms late
    (12, 10),   # the last 10 (2 lost on posting, as before), 4 ms late
])
def test_spin_drains_past_a_deadline_only_while_the_bus_is_behind(monkeypatch, posts,
                                                                  before_the_step):
    """A reader of depth 10 with ``posts`` queued; the plant's step waits only when behind."""
    clock = SimulatedClock()
    monkeypatch.setattr(runtime, 'time', clock)
    monkeypatch.setattr(local_bus, 'time', clock)
    monkeypatch.setattr(runtime.rclpy, 'ok', lambda: True)
    bus, delivered, sunk, stop = local_bus.LocalBus(), [], [], []

    def read(msg):
        delivered.append(msg.data)
        clock.ns += 400_000
    bus.subscribe('/x', Float64, read, False, 10)
    bus.subscribe('/x', Float64, sunk.append, False, 10, sink=True)
    for value in range(posts):
        bus.post('/x', Float64, Float64(data=float(value)))
    plant = Plant(delivered)
    runtime.spin(Executor(stop), [plant], stop, bus)
    assert plant.stepped_after == before_the_step
    assert delivered == [float(v) for v in range(max(0, posts - 10), posts)]
    assert len(sunk) == min(posts, 10)      # the sinks after the step, never before it
