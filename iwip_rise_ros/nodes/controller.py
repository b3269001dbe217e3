"""
The controller lifecycle nodes, one a kind of presets.KINDS (paper eqs. 37-48; SMC).

``rise_controller``, ``smc_controller`` and ``adaptive_rise_controller``
(docs/adaptive-rise.md).

An adapter, as control_toolbox's PidROS is around Pid: topics, parameters, lifecycle
transitions and time in, around a :class:`~iwip_rise_ros.core.managed.ManagedController`
that decides everything (the law, hand-over, failover, fallback estimate; the rules in
``docs/contract.md``). ``python -m iwip_rise_ros.nodes.controller [KIND]`` runs one (default
rise).

Subscribes ``estimated_joint_states``, ``joint_states`` (the fallback estimator),
``controller_state`` (the peers) and, with ``failover:=true`` only, ``effort``; publishes
``controller_state`` for every sample handled and ``effort`` for those it answers. A
parameter change is validated as a whole set (a gain set the nominal loop cannot survive
is refused) and applied bumpless from the next sample. Without sim time (hardware, where
the last command holds) it also sends its own zero (contract.watchdog, rules C1-C3);
``effort_output:=float64_multi_array`` publishes ``effort`` as a Float64MultiArray of one
joint, for a JointGroupEffortController's commands.
"""
import math
import time

from lifecycle_msgs.srv import ChangeState
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from .diagnostics import Diagnostics
from .local_bus import OnBus
from .messages import DropCounter, SampleInput
from .parameters import for_system, ParameterTable
from .runtime import log, run_nodes
from ..contract.joint_state_cdr import decode, encode, frame_id, JointStateFields
from ..contract.parameters import check_joint_names, CONTROLLER_TABLES
from ..contract.stamps import from_seconds
from ..contract.topics import (CONTROLLER_STATE, EFFORT, ESTIMATED_JOINT_STATES, JOINT_STATES,
                               SUBSCRIPTION_DEPTH)
from ..contract.watchdog import ControllerZero
from ..core.managed import gains_for, KINDS, LABELS, ManagedController, survival_problem

__all__ = ['ControllerNode', 'KINDS', 'LABELS', 'main', 'main_adaptive_rise', 'main_rise',
           'main_smc']

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE
STOP_ACK_TIMEOUT = 0.5   # s: the zero of a stop is waited for, so that it is not lost at exit


def _applied(msg: JointStateFields, actuated: str) -> float:
    """Return the wheel torque a sample reports applied (NaN if it reports none)."""
    return msg.effort[msg.name.index(actuated)] if msg.effort else math.nan


class ControllerNode(OnBus, LifecycleNode):
    """Runs a core controller of ``kind`` (presets.KINDS) as a managed (lifecycle) node."""

    def __init__(self, kind: str = 'rise', name: str = None, **kwargs):
        """Declare the parameters, build the controller; configure (and activate)."""
        super().__init__(name or f'{kind}_controller', **kwargs)
        self.kind = kind
        started = []

        def build(params):
            check_joint_names(params.unactuated_joint, params.actuated_joint)
            gains = gains_for(kind, params)
            problem = survival_problem(kind, params, gains)
            if problem and started:             # a live change: refused
                raise ValueError(f'refused: {problem}')
            if problem:     # at start-up (a preset kept to show a fall, e.g. table5-theta0)
                self.get_logger().warning(problem)
            return gains

        self.params = ParameterTable(self, for_system(self, CONTROLLER_TABLES[kind]), build,
                                     self._apply, typed=True)
        started.append(True)
        self.sim_time = self.get_parameter('use_sim_time').value
        # Where the command holds (no sim time: hardware), the controller's own zero.
        self.zero = None if self.sim_time else ControllerZero(
            from_seconds(self.params.view.input_timeout))
        self.effort_pub = None
        self.core = ManagedController(kind, self.params.view, self.get_fully_qualified_name(),
                                      self.params.current)
        self.input = self.fallback_input = None
        self._subs, self._pubs, self._effort_sub = [], [], None
        self._following = False     # a transition the core made of itself
        self._labels = LABELS[kind]
        self.peer_drops = DropCounter(self)     # malformed controller_state messages
        self.diagnostics = Diagnostics(self, self.core.report,
                                       lambda: self.input.drops if self.input else None)
        self._guard_change_state()
        self.trigger_configure()
        if self.params.view.autostart:
            self.trigger_activate()
        self.get_logger().info(f'{kind}: {self.core.controller.gains}')

    # --- lifecycle ------------------------------------------------------------------------

    def _guard_change_state(self):
        """
        Refuse a ``~/change_state`` request unavailable from the current state, logged.

        rclpy 7 (Jazzy) lets the RCLError of such a transition escape the service callback
        and the executor, ending the node (ros2/rclpy#1209; caught in rolling by #1319, not
        in Jazzy): the request is checked against the core's lifecycle state first.
        """
        service = next(s for s in self.services if s.srv_type is ChangeState)
        forward = service.callback

        def guarded(request, response):
            reason = self.core.refusal(request.transition.id, request.transition.label)
            if not reason:
                return forward(request, response)
            self.get_logger().error(reason)
            response.success = False
            return response
        service.callback = guarded

    def _done(self, reason: str) -> TransitionCallbackReturn:
        """Return SUCCESS, or FAILURE with the logged reason of the core's refusal."""
        if reason:
            self.get_logger().error(reason)
            return FAILURE
        return SUCCESS

    def on_configure(self, state) -> TransitionCallbackReturn:
        """Create the publishers and subscriptions; the controller starts afresh."""
        reason = self.core.configure()
        if reason:
            return self._done(reason)
        array = self.params.view.effort_output == 'float64_multi_array'
        self._effort = (lambda value: Float64MultiArray(data=[value])) if array else \
            (lambda value: Float64(data=value))
        effort = self.effort_pub = self.create_publisher(
            Float64MultiArray if array else Float64, EFFORT.name, EFFORT.depth)
        self.state_pub = self.create_publisher(JointState, CONTROLLER_STATE.name,
                                               CONTROLLER_STATE.depth)
        self._pubs = [effort, self.state_pub]
        self.input = SampleInput(self, ESTIMATED_JOINT_STATES.name, effort,
                                 restart=self.core.restart_primary)
        self.fallback_input = SampleInput(self, JOINT_STATES.name, effort,
                                          restart=self.core.restart_fallback,
                                          velocity_required=('wheel_joint',))
        self._configure_inputs()
        self._subs = [self.create_subscription(JointState, topic.name, callback,
                                               SUBSCRIPTION_DEPTH, raw=True)
                      for topic, callback in ((ESTIMATED_JOINT_STATES, self._on_sample),
                                              (JOINT_STATES, self._on_joint_states),
                                              (CONTROLLER_STATE, self._on_peer))]
        self._watch_efforts()
        return SUCCESS

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Destroy the publishers and subscriptions."""
        reason = self.core.cleanup()
        if not reason:
            for sub in self._subs:
                self.destroy_subscription(sub)
            for pub in self._pubs:
                self.destroy_publisher(pub)
            self._subs, self._pubs, self.input, self.fallback_input = [], [], None, None
            self.effort_pub = None
            self._watch_efforts()
        return self._done(reason)

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Take the active role: the claim is placed at the next sample (contract)."""
        return self._done('' if self._following else self.core.activate())

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Become a standby: track the loop, publish no effort (one zero first: C2)."""
        if self._following:
            return SUCCESS
        reason = self.core.deactivate()
        if not reason:
            self._stop_zero('deactivated')
        return self._done(reason)

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Stop answering (one zero first: C2)."""
        self._stop_zero('shut down')
        reason = self.core.shutdown()
        self._watch_efforts()
        return self._done(reason)

    # --- the controller's own zero (hardware: contract.watchdog C1-C3) ---------------------

    def _send_zero(self, why: str):
        self.effort_pub.publish(self._effort(0.0))
        self.get_logger().warning(f'{why}: sent one zero torque')

    def _stop_zero(self, why: str):
        """Send the C2 zero if one is owed and no peer has claimed the loop."""
        if self.zero is not None and self.effort_pub is not None and \
                self.zero.stop(self.core.peer_claims()) is not None:
            self._send_zero(why)

    def deadline_ns(self):
        """When the C1 zero is due (runtime.spin calls ``on_deadline`` then)."""
        return self.zero.deadline_ns() if self.zero is not None else None

    def on_deadline(self, now_ns: int):
        """Send the C1 zero: nothing answered for input_timeout."""
        if self.zero.tick(now_ns) is not None and self.effort_pub is not None:
            self._send_zero(f'no sample answered for input_timeout '
                            f'{self.params.view.input_timeout:g} s')

    def on_stop(self):
        """At SIGINT or SIGTERM (runtime.run_nodes): the C2 zero, waited for until acked."""
        if self.effort_pub is not None:
            self._stop_zero('stopping')
            self.effort_pub.wait_for_all_acked(Duration(seconds=STOP_ACK_TIMEOUT))

    # --- parameters, inputs ---------------------------------------------------------------

    def _apply(self, gains):
        """Install a validated set: the core's, the inputs' rules, the failover watch."""
        self.core.set_params(self.params.view, gains)
        if self.zero is not None:
            self.zero.timeout_ns = from_seconds(self.params.view.input_timeout)
        self._configure_inputs()
        self._watch_efforts()

    def _configure_inputs(self):
        """Give both inputs the current bounds, stamp rules and input_timeout."""
        values = {**self.params.values, 'use_sim_time': self.sim_time}
        max_age = from_seconds(self.params.view.input_timeout) if self.sim_time else 0
        for sample_input in (self.input, self.fallback_input):
            if sample_input is not None:
                sample_input.configure(values)
                sample_input.gate.max_age_ns = max_age

    def _watch_efforts(self):
        """
        Subscribe ``effort`` while the core reads it (failover set, configured), else not.

        Every reader of ``effort`` costs the answering controller's publish (DDS delivers
        to each one), so a node that will not fail over does not read it.
        """
        wanted = self.core.watches_efforts
        if wanted and self._effort_sub is None:
            self._effort_sub = self.create_subscription(
                Float64, EFFORT.name, lambda msg: self.core.effort(msg.data),
                SUBSCRIPTION_DEPTH)
        elif not wanted and self._effort_sub is not None:
            self.destroy_subscription(self._effort_sub)
            self._effort_sub = None

    # --- samples --------------------------------------------------------------------------

    def _on_peer(self, raw: bytes):
        """Pass a peer's controller_state to the core; this node's own is left unread."""
        try:
            if frame_id(raw) == self.core.name:
                return
            msg = decode(raw)
        except ValueError as exc:
            self.peer_drops.drop(CONTROLLER_STATE.name, str(exc))
            return
        for level, text in self.core.peer(msg.frame_id, msg.stamp_ns,
                                          dict(zip(msg.name, msg.position))):
            log(self.get_logger(), level, text)

    def _on_sample(self, raw: bytes):
        sample = self.input.admit(raw)
        if sample is not None:
            ns, pos, vel, _, msg = sample
            estimate = (pos['pendulum_joint'], vel['pendulum_joint'], pos['wheel_joint'],
                        vel['wheel_joint'])
            self._follow(ns, self.input, self.core.estimate(
                ns, estimate, _applied(msg, self.input.joints[1])))

    def _on_joint_states(self, raw: bytes):
        sample = self.fallback_input.admit(raw)
        if sample is not None:
            ns, pos, vel, dt, msg = sample
            out = self.core.joint_states(ns, pos['pendulum_joint'], pos['wheel_joint'],
                                         vel['wheel_joint'], dt,
                                         _applied(msg, self.fallback_input.joints[1]))
            self._follow(ns, self.fallback_input, out)

    def _follow(self, ns: int, source: SampleInput, out):
        """Carry out the core's output for sample ``ns`` of ``source``."""
        for level, text in out.logs:
            log(self.get_logger(), level, text)
        if out.counted:
            self.diagnostics.sample()
        if out.state is not None:
            self.state_pub.publish(encode(ns, self._labels, out.state, (), (),
                                          frame_id=self.core.name))
        if out.drop:
            source.drop(out.drop)
        elif out.answer is not None:
            source.answer(ns, self._effort(out.answer))
            if self.zero is not None:
                self.zero.answered(time.monotonic_ns(), out.answer)
        else:
            source.skip(ns)
        if self.zero is not None and 'deactivate' in out.requests:
            self.zero.yielded()
        for request in out.requests:     # made by the core already: follow in rcl
            self._following = True
            try:
                (self.trigger_activate if request == 'activate' else self.trigger_deactivate)()
            finally:
                self._following = False


def main(kind: str, args=None) -> int:
    """Run the ``<kind>_controller`` node until shut down."""
    return run_nodes([lambda: ControllerNode(kind)], args)


def main_rise(args=None) -> int:
    """Run the RISE controller node (``ros2 run iwip_rise_ros rise_controller``)."""
    return main('rise', args)


def main_smc(args=None) -> int:
    """Run the SMC controller node (``ros2 run iwip_rise_ros smc_controller``)."""
    return main('smc', args)


def main_adaptive_rise(args=None) -> int:
    """Run the adaptive RISE node (``ros2 run iwip_rise_ros adaptive_rise_controller``)."""
    return main('adaptive_rise', args)


if __name__ == '__main__':
    import sys
    kind = sys.argv[1] if sys.argv[1:2] and not sys.argv[1].startswith('-') else 'rise'
    if kind not in KINDS:
        print(f'controller: unknown kind {kind!r} (one of {", ".join(KINDS)})', file=sys.stderr)
        raise SystemExit(2)
    raise SystemExit(main(kind))
