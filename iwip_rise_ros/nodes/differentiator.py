"""
The ``levant_differentiator`` node: estimates theta1 and theta1_dot (paper eqs. 22-26).

Subscribes ``joint_states``, publishes ``estimated_joint_states`` with the same stamp and
joint names (``unactuated_joint``, ``actuated_joint``); dt is taken from the stamps. With
``pendulum_velocity:=measured`` a hardware rate sensor's theta1_dot is passed on as given.
The estimator comes from core ``differentiators.make_estimator``.
"""
from rclpy.node import Node
from sensor_msgs.msg import JointState

from .diagnostics import Diagnostics
from .local_bus import OnBus
from .messages import SampleInput
from .parameters import for_system, ParameterTable
from .runtime import run_nodes
from ..contract.joint_state_cdr import encode, JointStateFields
from ..contract.parameters import check_joint_names, LEVANT
from ..contract.topics import ESTIMATED_JOINT_STATES, JOINT_STATES, JOINTS, SUBSCRIPTION_DEPTH
from ..core.checks import finite_output
from ..core.differentiators import LevantDifferentiator, make_estimator


def _levant_settings(v: dict) -> tuple:
    """(L, lambdas) after the core has validated them and the joint names (ValueError)."""
    check_joint_names(v['unactuated_joint'], v['actuated_joint'])
    lambdas = (v['lambda0'], v['lambda1'], v['lambda2'])
    LevantDifferentiator(v['lipschitz'], lambdas)
    return v['lipschitz'], lambdas


class DifferentiatorNode(OnBus, Node):
    """Feeds the measured pendulum angle to the estimator; passes the wheel through."""

    def __init__(self, name: str = 'levant_differentiator', **kwargs):
        """Declare the parameters, build the estimator, subscribe."""
        super().__init__(name, **kwargs)
        self.params = ParameterTable(self, for_system(self, LEVANT), _levant_settings,
                                     self._apply)
        v = self.params.values
        self.estimator = make_estimator(v['method'], *self.params.current)
        self.initial = v['initial_estimate'] if v['use_initial_estimate'] else None
        self.measured = v['pendulum_velocity'] == 'measured'
        self._restart()
        self.input = SampleInput(
            self, JOINT_STATES.name,
            self.create_publisher(JointState, ESTIMATED_JOINT_STATES.name,
                                  ESTIMATED_JOINT_STATES.depth),
            restart=self._restart,
            velocity_required=JOINTS if self.measured else ('wheel_joint',),
            values={**v, 'use_sim_time': self.get_parameter('use_sim_time').value})
        self.first_dt = 1.0 / v['rate']
        self.create_subscription(JointState, JOINT_STATES.name, self._on_sample,
                                 SUBSCRIPTION_DEPTH, raw=True)
        what = 'measured theta1_dot' if self.measured else v['method']
        self.diagnostics = Diagnostics(self, lambda: ('ok', what, {}), self.input.drops)
        self.get_logger().info(f"{v['method']} with L = {v['lipschitz']:g}, lambdas = "
                               f'{self.params.current[1]}')

    def _restart(self):
        """Start the estimate afresh, from theta1_hat(0) if one is set."""
        self.estimator.reset(self.initial)

    def _apply(self, settings: tuple):
        """Swap L and the lambdas together (the estimator keeps its state); new input rules."""
        if isinstance(self.estimator, LevantDifferentiator):
            self.estimator.lipschitz, self.estimator.lambdas = settings
        self.input.configure(self.params.values)

    def _on_sample(self, raw: bytes):
        sample = self.input.admit(raw)
        if sample is None:
            return
        ns, pos, vel, dt, msg = sample
        self.diagnostics.sample()
        if self.measured:
            self._answer(ns, msg, pos['pendulum_joint'], vel['pendulum_joint'], pos, vel)
            return
        try:
            theta1, theta1_dot, _ = self.estimator.update(pos['pendulum_joint'],
                                                          dt or self.first_dt)
            finite_output(theta1, theta1_dot)
        except (ValueError, ArithmeticError) as exc:
            # An absurd (huge) angle can overflow the estimator: restart it from the next
            # sample rather than carry a broken state.
            self.estimator.reset()
            self.input.drop(f'estimator: {exc}')
            return
        self._answer(ns, msg, theta1, theta1_dot, pos, vel)

    def _answer(self, ns: int, msg: JointStateFields, theta1: float, theta1_dot: float,
                pos: dict, vel: dict):
        """Publish the estimate of sample ``ns``, the wheel and effort as they came."""
        joints = self.input.joints
        self.input.answer(ns, encode(
            ns, joints, (theta1, pos['wheel_joint']), (theta1_dot, vel['wheel_joint']),
            [msg.effort[msg.name.index(j)] for j in joints] if msg.effort else ()))


def main(args=None) -> int:
    """Run the differentiator node (``ros2 run iwip_rise_ros levant_differentiator``)."""
    return run_nodes([DifferentiatorNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
