"""SampleInput, the sample admission shared by the differentiator and the controllers."""
from iwip_rise_ros.contract.joint_state_cdr import encode
from iwip_rise_ros.contract.topics import JOINTS
from iwip_rise_ros.core.admission import StampGate
from iwip_rise_ros.nodes.messages import SampleInput
import pytest
import rclpy.logging

MS = 1_000_000


class Node:
    def get_logger(self):
        return rclpy.logging.get_logger('test_sample_input')


class Publisher:
    def __init__(self):
        self.sent = []

    def publish(self, msg):
        self.sent.append(msg)


def sample(ms: int, names=JOINTS, theta1=0.1) -> bytes:
    """Return sample ``ms`` as a raw subscription delivers it: CDR bytes."""
    return encode(ms * MS, names, (theta1, 0.0), (0.0, 0.0))


def make():
    restarts = []
    pub = Publisher()
    return SampleInput(Node(), 'joint_states', pub, lambda: restarts.append(1)), pub, restarts


def test_new_samples_are_admitted_with_their_dt_and_repeats_get_the_last_answer():
    gate, pub, _ = make()
    ns, pos, vel, dt, _ = gate.admit(sample(5))
    assert ns == 5 * MS and pos['pendulum_joint'] == 0.1 and dt is None
    gate.answer(ns, 'answer 5')
    assert gate.admit(sample(5)) is None and pub.sent == ['answer 5', 'answer 5']
    assert abs(gate.admit(sample(7))[3] - 2e-3) < 1e-12


def test_malformed_implausible_and_backwards_samples_are_dropped_and_counted_by_kind():
    gate, pub, restarts = make()
    gate.answer(gate.admit(sample(5))[0], 'answer 5')
    assert gate.admit(sample(6, names=['a', 'b'])) is None
    assert gate.admit(sample(6, names=[f'j{i}' for i in range(10_000)])) is None
    assert gate.admit(sample(6)[:40]) is None       # truncated bytes
    assert gate.admit(sample(6, theta1=1e308)) is None
    assert gate.admit(sample(4)) is None
    assert gate.drops.total == 5 and not restarts and pub.sent == ['answer 5']
    assert gate.drops.counts == {'joint names': 1, 'malformed JointState': 2,
                                 'implausible angle': 1, 'stamp went backwards': 1}


def test_a_run_of_backwards_samples_is_a_restart_of_the_source():
    gate, _, restarts = make()
    gate.answer(gate.admit(sample(100))[0], 'answer 100')
    admitted = [gate.admit(sample(k)) for k in range(StampGate.RUN)]
    assert admitted[:-1] == [None] * (StampGate.RUN - 1)
    assert admitted[-1] is not None and restarts == [1]
    gate.answer(admitted[-1][0], 'answer after the restart')
    assert abs(gate.admit(sample(StampGate.RUN))[3] - 1e-3) < 1e-12


class ClockedNode(Node):
    """A node whose sim time the test sets (``now_ms``)."""

    now_ms = 0

    def get_clock(self):
        node = self

        class Clock:
            def now(self):
                return type('Now', (), {'nanoseconds': node.now_ms * MS})()
        return Clock()


def test_going_back_below_junk_ahead_resumes_the_stream_without_a_crash():
    """A resync without a gap (back below an accepted stamp that was ahead) is admitted."""
    node = ClockedNode()
    gate = SampleInput(node, 'joint_states', Publisher(), lambda: None,
                       values={'use_sim_time': True, 'future_tolerance': 1.0,
                               'max_stamp_jump': 50})
    node.now_ms = 1000
    for ms in (1000, 1500):         # 1500: junk ahead, within the clock
        gate.skip(gate.admit(sample(ms))[0])
    admitted = []
    for k in range(StampGate.RUN):
        node.now_ms = 1001 + k
        admitted.append(gate.admit(sample(1001 + k)))
    assert admitted[:-1] == [None] * (StampGate.RUN - 1)
    ns, _, _, dt, _ = admitted[-1]
    assert ns == (1000 + StampGate.RUN) * MS and dt is None
    assert gate.drops.counts == {'resync': 2, 'stamp went backwards': StampGate.RUN - 1}


HARDWARE = {'unactuated_joint': 'iwip/pendulum', 'actuated_joint': 'iwip/wheel'}
# names of the message -> (theta1 read, or the drop kind) with HARDWARE configured
NAMED = {
    'the hardware names': (('iwip/pendulum', 'iwip/wheel'), 0.1),
    'the hardware names the other way round': (('iwip/wheel', 'iwip/pendulum'), 0.0),
    "the contract's names": (JOINTS, 'joint names'),
    'one hardware name missing': (('iwip/pendulum', 'wheel_joint'), 'joint names'),
}


@pytest.mark.parametrize('name', NAMED)
def test_an_input_reads_the_configured_joint_names_into_the_contracts(name):
    """``unactuated_joint``/``actuated_joint``: a URDF's names, read by name (issue 21)."""
    names, want = NAMED[name]
    gate, _, _ = make()
    gate.configure(HARDWARE)
    admitted = gate.admit(sample(5, names))
    if isinstance(want, str):
        assert admitted is None and gate.drops.counts == {want: 1}
    else:
        assert admitted[1] == {'pendulum_joint': want, 'wheel_joint': 0.1 - want}


@pytest.mark.parametrize('unactuated, actuated', [
    ('', 'wheel'), ('pendulum', ' '), ('joint', 'joint')])
def test_joint_names_that_cannot_tell_the_joints_apart_are_refused(unactuated, actuated):
    gate, _, _ = make()
    with pytest.raises(ValueError, match='two different names'):
        gate.configure({'unactuated_joint': unactuated, 'actuated_joint': actuated})
    assert gate.joints == JOINTS
