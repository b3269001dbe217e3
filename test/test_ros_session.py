"""The rule of ``RosSession.settle``: when the discovered graph counts as settled."""
from iwip_rise_ros.tools.ros_session import EMPTY_SETTLE, Settling
import pytest

EMPTY = ((), (), ())
ONE = (('/plant',), (), ())
TWO = (('/plant', '/rise_controller'), (), ())

# (settle, timeout, [(time, graph, known, verdict), ...]) from start time 0
CASES = {
    'unchanged for settle s: settled': (0.5, 10.0, [
        (0.0, ONE, True, None), (0.3, ONE, True, None), (0.5, ONE, True, True)]),
    'a change restarts the wait': (0.5, 10.0, [
        (0.0, ONE, True, None), (0.4, TWO, True, None), (0.8, TWO, True, None),
        (0.9, TWO, True, True)]),
    'an endpoint of an unknown node keeps it open': (0.5, 10.0, [
        (0.0, ONE, False, None), (1.0, ONE, False, None), (1.1, ONE, True, True)]),
    'an empty graph must stay empty longer': (0.5, 10.0, [
        (0.0, EMPTY, True, None), (0.5, EMPTY, True, None),
        (EMPTY_SETTLE - 0.01, EMPTY, True, None), (EMPTY_SETTLE, EMPTY, True, True)]),
    'nodes appearing late in an empty graph are waited for': (0.5, 10.0, [
        (0.0, EMPTY, True, None), (1.5, ONE, True, None), (2.0, ONE, True, True)]),
    'a graph that keeps changing times out': (0.5, 1.0, [
        (0.0, ONE, True, None), (0.4, TWO, True, None), (0.8, ONE, True, None),
        (1.0, TWO, True, False)]),
    'unknown nodes until the timeout: timed out': (0.5, 2.0, [
        (0.0, ONE, False, None), (2.0, ONE, False, False)]),
    'settle 0: the first known graph': (0.0, 1.0, [(0.0, ONE, True, True)]),
}


@pytest.mark.parametrize('name', CASES)
def test_settling(name):
    """Each step's verdict: None (keep spinning), True (settled), False (timed out)."""
    settle, timeout, steps = CASES[name]
    rule = Settling(settle, timeout, 0.0)
    assert [rule.update(t, graph, known) for t, graph, known, _ in steps] == \
        [verdict for *_, verdict in steps]
