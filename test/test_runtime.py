"""nodes.runtime, ROS-free: the timer slack of a loop process (no rclpy context)."""
import ctypes
import threading

from iwip_rise_ros.nodes.runtime import reduce_timer_slack, TIMER_SLACK_NS
import pytest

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
