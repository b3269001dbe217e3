"""
The ``rise_controller`` and ``smc_controller`` nodes (paper eqs. 37-48; SMC baseline).

Subscribe ``estimated_joint_states``, publish ``effort`` (std_msgs/Float64, N m), one
answer per sample, in order (``python -m iwip_rise_ros.nodes.controller [rise|smc]``
runs one). dt comes from the stamps (``rate`` gives the first one). The
gains are parameters; a change builds a whole new RiseGains/SmcGains and swaps it with
``set_gains``, effective at the next sample.
"""
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .messages import SampleInput
from .parameters import ParameterTable
from .runtime import run_nodes
from ..contract.parameters import CONTROLLER_TABLES, GAINS
from ..contract.topics import EFFORT, ESTIMATED_JOINT_STATES, SUBSCRIPTION_DEPTH
from ..core.checks import finite_output
from ..core.controllers import RiseController, RiseGains, SmcController, SmcGains
from ..core.model import LumpedParams

KINDS = {'rise': (RiseGains, RiseController), 'smc': (SmcGains, SmcController)}


class ControllerNode(Node):
    """Runs a core RiseController or SmcController on the estimated joint states."""

    def __init__(self, kind: str = 'rise', name: str = None, **kwargs):
        """Declare the parameters, build the controller, subscribe."""
        super().__init__(name or f'{kind}_controller', **kwargs)
        gains_cls, controller_cls = KINDS[kind]
        gain_names = list(GAINS[kind].specs)

        def build(v):
            return (gains_cls(**{n: v[n] for n in gain_names}), v['input_timeout'])

        self.params = ParameterTable(self, CONTROLLER_TABLES[kind], build, self._apply)
        v = self.params.values
        model = LumpedParams(I0=v['model_I0'], m0=v['model_m0'], i2=v['model_i2'],
                             g=v['model_g'])
        gains, self.input_timeout = self.params.current
        self.controller = controller_cls(gains, model)
        self.first_dt = 1.0 / v['rate']
        self.sim_time = self.get_parameter('use_sim_time').value
        self.input = SampleInput(self, ESTIMATED_JOINT_STATES.name,
                                 self.create_publisher(Float64, EFFORT.name, EFFORT.depth),
                                 restart=self.controller.reset)
        self.create_subscription(JointState, ESTIMATED_JOINT_STATES.name, self._on_sample,
                                 SUBSCRIPTION_DEPTH)
        self.get_logger().info(f'{kind}: {gains}')

    def _apply(self, built: tuple):
        gains, self.input_timeout = built
        self.controller.set_gains(gains)

    def _stale(self, ns: int) -> bool:
        if not self.sim_time or self.input_timeout <= 0.0:
            return False
        now = self.get_clock().now().nanoseconds
        return now > 0 and (now - ns) * 1e-9 > self.input_timeout

    def _on_sample(self, msg: JointState):
        sample = self.input.admit(msg)
        if sample is None:
            return
        ns, pos, vel, dt = sample
        if self._stale(ns):
            self.input.drop(f'older than input_timeout {self.input_timeout:g} s')
            return
        estimate = (pos['pendulum_joint'], vel['pendulum_joint'], vel['wheel_joint'])
        try:
            torque = self.controller.step(estimate, dt or self.first_dt)
            finite_output(torque)
        except (ValueError, ArithmeticError) as exc:
            self.controller.reset()      # an overflowed integral state is not kept
            self.input.drop(f'controller: {exc}')
            return
        self.input.answer(ns, Float64(data=float(torque)))


def main_rise(args=None) -> int:
    """Run the RISE controller node (``ros2 run iwip_rise_ros rise_controller``)."""
    return run_nodes([lambda: ControllerNode('rise')], args)


def main_smc(args=None) -> int:
    """Run the SMC controller node (``ros2 run iwip_rise_ros smc_controller``)."""
    return run_nodes([lambda: ControllerNode('smc')], args)


if __name__ == '__main__':
    import sys
    raise SystemExit(main_smc() if sys.argv[1:2] == ['smc'] else main_rise())
