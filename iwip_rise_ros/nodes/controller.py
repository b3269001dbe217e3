"""
The ``rise_controller`` and ``smc_controller`` nodes (paper eqs. 37-48; SMC baseline).

Subscribe ``estimated_joint_states``, publish ``effort`` (std_msgs/Float64, N m), one
answer per sample, in order (``python -m iwip_rise_ros.nodes.controller [rise|smc]``
runs one). dt comes from the stamps (``rate`` gives the first one). The
gains are parameters; a change builds a whole new RiseGains/SmcGains and swaps it with
``set_gains``, effective at the next sample.

Fallback: the node also subscribes ``joint_states`` and runs its own Levant estimator
(core ``make_estimator``, the LEVANT defaults) on it. When ``estimated_joint_states`` lags
``joint_states`` by more than ``estimate_timeout`` (stamps: the differentiator died or
stalled), the fallback estimate drives the controller, which keeps its state (no torque
step). When the estimates come back and agree with the fallback within
``handback_tolerance`` for ``handback_time``, they drive it again. Each stamp is answered
once, from whichever source has it first in the current mode.
"""
from collections import OrderedDict

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .messages import SampleInput
from .parameters import ParameterTable
from .runtime import run_nodes
from ..contract.parameters import CONTROLLER_TABLES, GAINS, LEVANT
from ..contract.topics import EFFORT, ESTIMATED_JOINT_STATES, JOINT_STATES, SUBSCRIPTION_DEPTH
from ..core.admission import Bounds
from ..core.checks import finite_output
from ..core.controllers import RiseController, RiseGains, SmcController, SmcGains
from ..core.differentiators import make_estimator
from ..core.model import LumpedParams

KINDS = {'rise': (RiseGains, RiseController), 'smc': (SmcGains, SmcController)}
FALLBACK_KEPT = 256     # fallback estimates kept by stamp, for the hand-back comparison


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
        effort = self.create_publisher(Float64, EFFORT.name, EFFORT.depth)
        values = {**v, 'use_sim_time': self.sim_time}
        self.input = SampleInput(self, ESTIMATED_JOINT_STATES.name, effort,
                                 restart=self._restart_primary, values=values)
        self.fallback_input = SampleInput(self, JOINT_STATES.name, effort,
                                          restart=self._restart_fallback,
                                          velocity_required=('wheel_joint',), values=values)
        self.fallback = make_estimator('levant', LEVANT['lipschitz'].default,
                                       tuple(LEVANT[f'lambda{i}'].default for i in range(3)))
        self.fallback_estimates = OrderedDict()   # stamp -> (theta1, theta1_dot)
        self.using_fallback = False
        self.takeovers = 0          # times the fallback took over (for diagnostics)
        self.answered_ns = None     # last stamp answered, from either source
        self.primary_ns = None      # last estimated_joint_states stamp admitted
        self.first_js_ns = None     # first joint_states stamp (before any estimate)
        self.agree_since = None     # stamp since which the estimates agree with the fallback
        self._configure()
        self.create_subscription(JointState, ESTIMATED_JOINT_STATES.name, self._on_sample,
                                 SUBSCRIPTION_DEPTH)
        self.create_subscription(JointState, JOINT_STATES.name, self._on_joint_states,
                                 SUBSCRIPTION_DEPTH)
        self.get_logger().info(f'{kind}: {gains}')

    def _configure(self):
        v = self.params.values
        self.bounds = Bounds.from_values(v)
        for sample_input in (self.input, self.fallback_input):
            sample_input.configure({**v, 'use_sim_time': self.sim_time})
            sample_input.gate.max_age_ns = int(round(self.input_timeout * 1e9)) \
                if self.sim_time else 0

    def _apply(self, built: tuple):
        gains, self.input_timeout = built
        self.controller.set_gains(gains)
        self._configure()

    def _restart(self):
        """Start the controller afresh: a new run (restarted plant, replayed bag)."""
        self.controller.reset()
        self.fallback.reset()
        self.fallback_estimates.clear()
        self.answered_ns = self.primary_ns = self.first_js_ns = self.agree_since = None

    def _restart_primary(self):
        if not self.using_fallback:
            self._restart()

    def _restart_fallback(self):
        if self.using_fallback:
            self._restart()
        else:
            self.fallback.reset()
            self.fallback_estimates.clear()
            self.first_js_ns = None

    def _on_joint_states(self, msg: JointState):
        """Run the fallback estimator; answer from it while the estimates are stale."""
        sample = self.fallback_input.admit(msg)
        if sample is None:
            return
        ns, pos, vel, dt = sample
        try:
            theta1, theta1_dot, _ = self.fallback.update(pos['pendulum_joint'],
                                                         dt or self.first_dt)
            finite_output(theta1, theta1_dot)
            reason = self.bounds.violation(theta1, theta1_dot, vel['wheel_joint'])
            if reason:
                raise ArithmeticError(f'implausible estimate {reason}')
        except (ValueError, ArithmeticError) as exc:
            self.fallback.reset()
            self.fallback_input.drop(f'fallback estimator: {exc}')
            return
        self.fallback_input.seen(ns)
        estimates = self.fallback_estimates
        estimates[ns] = (theta1, theta1_dot)
        while len(estimates) > FALLBACK_KEPT:
            estimates.popitem(last=False)
        if self.first_js_ns is None:
            self.first_js_ns = ns
        timeout = self.params.values['estimate_timeout']
        if not self.using_fallback and timeout > 0.0:
            lag = ns - (self.primary_ns if self.primary_ns is not None else self.first_js_ns)
            if lag * 1e-9 > timeout:
                self.using_fallback = True
                self.takeovers += 1
                self.agree_since = None
                self.get_logger().warning(
                    f'{ESTIMATED_JOINT_STATES.name} lags {JOINT_STATES.name} by '
                    f'{lag * 1e-9:.3f} s > estimate_timeout {timeout:g} s: the fallback '
                    'estimator takes over')
        if self.using_fallback:
            self._command(ns, (theta1, theta1_dot, vel['wheel_joint']), self.fallback_input)

    def _agrees(self, ns: int, theta1: float, theta1_dot: float) -> bool:
        fallback = self.fallback_estimates.get(ns)
        tol = self.params.values['handback_tolerance']
        return fallback is not None and abs(fallback[0] - theta1) < tol \
            and abs(fallback[1] - theta1_dot) < tol

    def _on_sample(self, msg: JointState):
        sample = self.input.admit(msg)
        if sample is None:
            return
        ns, pos, vel, _ = sample
        self.primary_ns = ns
        estimate = (pos['pendulum_joint'], vel['pendulum_joint'], vel['wheel_joint'])
        if self.using_fallback:
            if not self._agrees(ns, estimate[0], estimate[1]):
                self.agree_since = None
            elif self.agree_since is None:
                self.agree_since = ns
            elif (ns - self.agree_since) * 1e-9 >= self.params.values['handback_time']:
                self.using_fallback = False
                self.get_logger().info(f'{ESTIMATED_JOINT_STATES.name} agrees with the '
                                       'fallback estimator again: handed back to it')
            self.input.seen(ns)
            return
        if self.answered_ns is not None and ns <= self.answered_ns:
            self.input.seen(ns)     # answered already from the fallback
            return
        self._command(ns, estimate, self.input)

    def _command(self, ns: int, estimate: tuple, source: SampleInput):
        """Step the controller on ``estimate`` of sample ``ns`` and answer it on ``source``."""
        if self.answered_ns is not None and ns <= self.answered_ns:
            return
        dt = self.first_dt
        if self.answered_ns is not None and \
                ns - self.answered_ns <= source.gate.jump_ns:
            dt = (ns - self.answered_ns) * 1e-9
        try:
            torque = self.controller.step(estimate, dt)
            finite_output(torque)
        except (ValueError, ArithmeticError) as exc:
            self.controller.reset()      # an overflowed integral state is not kept
            source.drop(f'controller: {exc}')
            return
        self.answered_ns = ns
        source.answer(ns, Float64(data=float(torque)))


def main_rise(args=None) -> int:
    """Run the RISE controller node (``ros2 run iwip_rise_ros rise_controller``)."""
    return run_nodes([lambda: ControllerNode('rise')], args)


def main_smc(args=None) -> int:
    """Run the SMC controller node (``ros2 run iwip_rise_ros smc_controller``)."""
    return run_nodes([lambda: ControllerNode('smc')], args)


if __name__ == '__main__':
    import sys
    raise SystemExit(main_smc() if sys.argv[1:2] == ['smc'] else main_rise())
