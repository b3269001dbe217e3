"""The rules of ``RosSession``: when the graph counts as settled, where a Ctrl-C comes out."""
import os
import signal
import time

from iwip_rise_ros.tools.helpers.ros_session import deferred_sigint, Settling
import pytest

EMPTY = ((), (), ())
ONE = (('/plant',), (), ())
TWO = (('/plant', '/rise_controller'), (), ())
FIRST = 3.0     # s: the announcement period of the case named so (0 in the others)

# (settle [s], timeout [s], looks, [(time, graph, known, verdict), ...]) from time 0
CASES = {
    'unchanged for settle s over the looks: settled': (0.5, 10.0, 2, [
        (0.0, ONE, True, None), (0.3, ONE, True, None), (0.5, ONE, True, True)]),
    'a change restarts the wait': (0.5, 10.0, 2, [
        (0.0, ONE, True, None), (0.4, TWO, True, None), (0.6, TWO, True, None),
        (0.8, TWO, True, None), (0.9, TWO, True, True)]),
    'too few looks (a starved process): not yet': (0.5, 10.0, 3, [
        (0.0, ONE, True, None), (1.0, ONE, True, None), (2.0, ONE, True, None),
        (2.1, ONE, True, True)]),
    'an endpoint of an unknown node keeps it open': (0.5, 10.0, 2, [
        (0.0, ONE, False, None), (0.5, ONE, False, None), (1.0, ONE, False, None),
        (1.1, ONE, True, True)]),
    'an empty graph is given the whole timeout': (0.5, 3.0, 2, [
        (0.0, EMPTY, True, None), (1.0, EMPTY, True, None), (2.9, EMPTY, True, None),
        (3.0, EMPTY, True, False)]),
    'nodes appearing late in an empty graph are waited for': (0.5, 10.0, 2, [
        (0.0, EMPTY, True, None), (1.5, ONE, True, None), (1.8, ONE, True, None),
        (2.0, ONE, True, True)]),
    'a graph that keeps changing times out': (0.5, 1.0, 2, [
        (0.0, ONE, True, None), (0.4, TWO, True, None), (0.8, ONE, True, None),
        (1.0, TWO, True, False)]),
    'unknown nodes until the timeout: timed out': (0.5, 2.0, 2, [
        (0.0, ONE, False, None), (2.0, ONE, False, False)]),
    'not before one announcement period': (0.5, 10.0, 2, [
        (0.0, ONE, True, None), (1.0, ONE, True, None), (FIRST - 0.1, ONE, True, None),
        (FIRST, ONE, True, True)]),
}


@pytest.mark.parametrize('name', CASES)
def test_settling(name):
    """Each look's verdict: None (keep spinning), True (settled), False (timed out)."""
    settle, timeout, looks, steps = CASES[name]
    rule = Settling(settle, timeout, 0.0, looks, FIRST if 'announcement' in name else 0.0)
    assert [rule.update(t, graph, known) for t, graph, known, _ in steps] == \
        [verdict for *_, verdict in steps]


def _interrupt_inside(handler):
    """Send SIGINT to this process inside ``deferred_sigint``; return what ran and came out."""
    ran, previous = [], signal.signal(signal.SIGINT, handler)
    try:
        with deferred_sigint():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)        # the signal is handled at the next bytecode, here
            ran.append('the rest of the block')
    except KeyboardInterrupt:
        ran.append('KeyboardInterrupt after it')
    finally:
        restored = signal.getsignal(signal.SIGINT) is handler
        signal.signal(signal.SIGINT, previous)
    return ran, restored


def _record(signum, frame):
    CALLED.append(signum)


CALLED = []
# handler -> (what ran, the handler called after the block)
DEFERRED = {
    "Python's default: the block ends, then KeyboardInterrupt": (
        signal.default_int_handler, ['the rest of the block', 'KeyboardInterrupt after it'],
        []),
    'a handler of our own: called once, after the block': (
        _record, ['the rest of the block'], [signal.SIGINT]),
    'ignored: stays ignored': (signal.SIG_IGN, ['the rest of the block'], []),
}


@pytest.mark.parametrize('name', DEFERRED)
def test_a_ctrl_c_inside_rclpy_comes_out_after_it(name):
    """``deferred_sigint``: the executor is never interrupted inside a message conversion."""
    handler, ran, called = DEFERRED[name]
    CALLED.clear()
    assert _interrupt_inside(handler) == (ran, True)
    assert CALLED == called
