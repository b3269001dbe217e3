"""SampleInput, the sample admission shared by the differentiator and the controllers."""
from iwip_rise_ros.contract.topics import JOINTS
from iwip_rise_ros.nodes.messages import SampleInput
import rclpy.logging
from sensor_msgs.msg import JointState


class Node:
    def get_logger(self):
        return rclpy.logging.get_logger('test_sample_input')


class Publisher:
    def __init__(self):
        self.sent = []

    def publish(self, msg):
        self.sent.append(msg)


def sample(seconds: int, names=JOINTS) -> JointState:
    msg = JointState(name=list(names), position=[0.1, 0.0], velocity=[0.0, 0.0])
    msg.header.stamp.sec = seconds
    return msg


def make():
    restarts = []
    pub = Publisher()
    return SampleInput(Node(), 'joint_states', pub, lambda: restarts.append(1)), pub, restarts


def test_new_samples_are_admitted_with_their_dt_and_repeats_get_the_last_answer():
    gate, pub, _ = make()
    ns, pos, vel, dt = gate.admit(sample(5))
    assert ns == 5_000_000_000 and pos['pendulum_joint'] == 0.1 and dt is None
    gate.answer(ns, 'answer 5')
    assert gate.admit(sample(5)) is None and pub.sent == ['answer 5', 'answer 5']
    assert gate.admit(sample(7))[3] == 2.0


def test_malformed_and_backwards_samples_are_dropped_and_counted():
    gate, pub, restarts = make()
    gate.answer(gate.admit(sample(5))[0], 'answer 5')
    assert gate.admit(sample(6, names=['a', 'b'])) is None
    assert gate.admit(sample(4)) is None
    assert gate.drops.total == 2 and not restarts and pub.sent == ['answer 5']


def test_a_run_of_backwards_samples_is_a_restart_of_the_source():
    gate, _, restarts = make()
    gate.answer(gate.admit(sample(100))[0], 'answer 100')
    admitted = [gate.admit(sample(k)) for k in range(SampleInput.RESTART_AFTER)]
    assert admitted[:-1] == [None] * (SampleInput.RESTART_AFTER - 1)
    assert admitted[-1] is not None and restarts == [1]
    gate.answer(admitted[-1][0], 'answer after the restart')
    assert gate.admit(sample(SampleInput.RESTART_AFTER))[3] == 1.0
