"""
The ``rise_controller`` and ``smc_controller`` lifecycle nodes (paper eqs. 37-48; SMC).

Subscribe ``estimated_joint_states``; publish ``controller_state`` for every sample and
``effort`` (std_msgs/Float64, N m) for the samples they answer, one answer per sample, in
order (``python -m iwip_rise_ros.nodes.controller [rise|smc]`` runs one). dt comes from
the stamps (``rate`` gives the first one). Lifecycle, hand-over, conflicts and failover
follow the topic contract (:mod:`iwip_rise_ros.contract.topics`). The gains are
parameters; a change builds a whole new gain set, refused when the nominal loop cannot
survive it, and swaps it with ``set_gains``: bumpless from the next sample.

Fallback: the node also subscribes ``joint_states`` and runs its own Levant estimator
(core ``make_estimator``, the LEVANT defaults) on it. When ``estimated_joint_states`` lags
``joint_states`` by more than ``estimate_timeout`` (stamps: the differentiator died or
stalled), the fallback estimate drives the controller, which keeps its state (no torque
step). When the estimates come back and agree with the fallback within
``handback_tolerance`` for ``handback_time``, they drive it again. Each stamp is handled
once (answered, or tracked by a standby), from whichever source has it first in the
current mode.
"""
from collections import OrderedDict
import math

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .diagnostics import Diagnostics
from .messages import SampleInput, stamp_ns
from .parameters import ParameterTable
from .runtime import run_nodes
from ..contract.parameters import CONTROLLER_TABLES, GAINS, LEVANT
from ..contract.topics import (CONTROLLER_STATE, EFFORT, ESTIMATED_JOINT_STATES,
                               HANDOVER_LEAD, JOINT_STATES, PEER_WINDOW, SUBSCRIPTION_DEPTH)
from ..core.admission import Bounds
from ..core.checks import finite_output
from ..core.controllers import (rise_survival_problem, RiseController, RiseGains,
                                SmcController, SmcGains)
from ..core.differentiators import make_estimator
from ..core.model import LumpedParams

KINDS = {'rise': (RiseGains, RiseController), 'smc': (SmcGains, SmcController)}
FAILOVER_ARMING = 1000    # efforts seen before a standby may fail over (start-up jitter)
FALLBACK_KEPT = 256     # fallback estimates kept by stamp, for the hand-back comparison
SIGNALS = {'rise': ('e2', 'vf'), 'smc': ('s', 'blend')}
LABELS = {kind: ('theta1d', 'e1', *(('v_f' if s == 'vf' else s) for s in signals),
                 'raw_torque', 'torque', 'saturated', 'applied', 'active', 'since')
          for kind, signals in SIGNALS.items()}


def _model(v: dict) -> LumpedParams:
    return LumpedParams(I0=v['model_I0'], m0=v['model_m0'], i2=v['model_i2'], g=v['model_g'])


class ControllerNode(LifecycleNode):
    """Runs a core RiseController or SmcController as a managed (lifecycle) node."""

    def __init__(self, kind: str = 'rise', name: str = None, **kwargs):
        """Declare the parameters, build the controller; configure (and activate)."""
        super().__init__(name or f'{kind}_controller', **kwargs)
        self.kind = kind
        gains_cls, controller_cls = KINDS[kind]
        gain_names = list(GAINS[kind].specs)

        started = []

        def build(v):
            gains = gains_cls(**{n: v[n] for n in gain_names})
            problem = rise_survival_problem(gains, _model(v), 1.0 / v['rate']) \
                if kind == 'rise' else None
            if problem:
                text = (f'ks {gains.ks:g}, alpha1 {gains.alpha1:g}, torque_scale '
                        f'{gains.torque_scale:g}: {problem}')
                if started:             # a live change: refused
                    raise ValueError(f'refused: {text}')
                # At start-up (a preset kept to show a fall, e.g. table5-theta0): warn.
                self.get_logger().warning(text)
            return gains, dict(v)

        self.params = ParameterTable(self, CONTROLLER_TABLES[kind], build, self._apply)
        started.append(True)
        v = self.params.values
        gains, self.settings = self.params.current
        self.controller = controller_cls(gains, _model(v))
        self.first_dt = 1.0 / v['rate']
        self.sim_time = self.get_parameter('use_sim_time').value
        self.active = False
        self.since = None            # claim: the first sample stamp answered [ns]
        self.take_over = False       # the next answered sample holds the applied torque
        self.failing_over = False
        self.peers = {}              # frame_id -> (stamp, answered, since or None, seen) [ns]
        self.last_effort = None      # stamp [ns] handled when the last effort came
        self.efforts_seen = 0
        self.input = self.fallback_input = None
        self.fallback = make_estimator('levant', LEVANT['lipschitz'].default,
                                       tuple(LEVANT[f'lambda{i}'].default for i in range(3)))
        self.fallback_estimates = OrderedDict()   # stamp -> (theta1, theta1_dot)
        self.using_fallback = False
        self.takeovers = 0          # times the fallback took over (for diagnostics)
        self.handled_ns = None      # last stamp handled (answered or tracked), either source
        self.primary_ns = None      # last estimated_joint_states stamp admitted
        self.first_js_ns = None     # first joint_states stamp (before any estimate)
        self.agree_since = None     # stamp since which the estimates agree with the fallback
        self._subs, self._pubs = [], []
        self._effort_sub = None      # effort, read only with failover:=true
        self.watchdog = 'no input yet'
        self.diagnostics = Diagnostics(self, self._report,
                                       lambda: self.input.drops if self.input else None)
        change_state = self._service_change_state
        self._change_state = change_state.callback
        change_state.callback = self._checked_change_state
        self.trigger_configure()
        if v['autostart']:
            self.trigger_activate()
        self.get_logger().info(f'{kind}: {gains}')

    # --- lifecycle ------------------------------------------------------------------------

    def _checked_change_state(self, request, response):
        """Refuse a transition unavailable from the current state, with a logged reason."""
        available = {(t[0], t[1]) for t in self._state_machine.available_transitions}
        wanted = request.transition
        if not any(wanted.id == i if not wanted.label else wanted.label == label
                   for i, label in available):
            state = self._state_machine.current_state[1]
            what = wanted.label or f'transition id {wanted.id}'
            self.get_logger().error(
                f'refused {what!r}: not available from {state!r} (available: '
                f'{", ".join(sorted(label for _, label in available))})')
            response.success = False
            return response
        return self._change_state(request, response)

    def on_configure(self, state) -> TransitionCallbackReturn:
        """Create the publishers and subscriptions; the controller starts afresh."""
        effort = self.create_publisher(Float64, EFFORT.name, EFFORT.depth)
        self.state_pub = self.create_publisher(JointState, CONTROLLER_STATE.name,
                                               CONTROLLER_STATE.depth)
        self._pubs = [effort, self.state_pub]
        values = {**self.params.values, 'use_sim_time': self.sim_time}
        self.input = SampleInput(self, ESTIMATED_JOINT_STATES.name, effort,
                                 restart=self._restart_primary, values=values)
        self.fallback_input = SampleInput(self, JOINT_STATES.name, effort,
                                          restart=self._restart_fallback,
                                          velocity_required=('wheel_joint',), values=values)
        self._configure_inputs()
        self._subs = [
            self.create_subscription(JointState, ESTIMATED_JOINT_STATES.name,
                                     self._on_sample, SUBSCRIPTION_DEPTH),
            self.create_subscription(JointState, JOINT_STATES.name, self._on_joint_states,
                                     SUBSCRIPTION_DEPTH),
            self.create_subscription(JointState, CONTROLLER_STATE.name, self._on_peer,
                                     SUBSCRIPTION_DEPTH)]
        self._restart()
        self.using_fallback = False
        self.peers = {}
        self._watch_efforts()
        return TransitionCallbackReturn.SUCCESS

    def _watch_efforts(self):
        """
        Subscribe ``effort`` while ``failover`` is set (its only use), else not.

        Every reader of ``effort`` costs the answering controller's publish (DDS delivers
        to each one), so a node that will not fail over does not read it.
        """
        wanted = self.settings['failover'] and self.input is not None
        if wanted and self._effort_sub is None:
            self.last_effort, self.efforts_seen = None, 0
            self._effort_sub = self.create_subscription(Float64, EFFORT.name, self._on_effort,
                                                        SUBSCRIPTION_DEPTH)
        elif not wanted and self._effort_sub is not None:
            self.destroy_subscription(self._effort_sub)
            self._effort_sub = None

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Destroy the publishers and subscriptions."""
        for sub in self._subs:
            self.destroy_subscription(sub)
        for pub in self._pubs:
            self.destroy_publisher(pub)
        self._subs, self._pubs, self.input, self.fallback_input = [], [], None, None
        self._watch_efforts()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Take the active role: the claim is placed at the next sample (contract)."""
        self.active, self.since, self.take_over = True, None, True
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Become a standby: track the loop, publish no effort."""
        self.active, self.since, self.failing_over = False, None, False
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Stop answering."""
        self.active = False
        return TransitionCallbackReturn.SUCCESS

    @property
    def lifecycle_state(self) -> str:
        """Return the label of the current lifecycle state."""
        return self._state_machine.current_state[1]

    def _report(self):
        """Diagnostics: lifecycle state, role, claim, failover, watchdog."""
        state = self.lifecycle_state
        role = ('answering' if self.active and self.since is not None else
                'claiming' if self.active else 'standby' if state == 'inactive' else state)
        level = 'warn' if self.watchdog != 'ok' and state == 'active' else 'ok'
        return level, f'{state}, {role}', {
            'lifecycle state': state, 'role': role,
            'since [s]': 'none' if self.since is None else f'{self.since * 1e-9:.3f}',
            'failover': str(self.settings['failover']), 'watchdog': self.watchdog,
            'estimate source': JOINT_STATES.name + ' (fallback)' if self.using_fallback
            else ESTIMATED_JOINT_STATES.name, 'fallback takeovers': str(self.takeovers)}

    # --- parameters, inputs ---------------------------------------------------------------

    def _configure_inputs(self):
        """Give both inputs the current bounds, stamp rules and input_timeout."""
        v = {**self.params.values, 'use_sim_time': self.sim_time}
        self.bounds = Bounds.from_values(v)
        for sample_input in (self.input, self.fallback_input):
            if sample_input is not None:
                sample_input.configure(v)
                sample_input.gate.max_age_ns = int(round(v['input_timeout'] * 1e9)) \
                    if self.sim_time else 0

    def _apply(self, built: tuple):
        gains, self.settings = built
        self.controller.set_gains(gains)
        self._configure_inputs()
        self._watch_efforts()

    def _restart(self):
        """Start the law afresh and place the claim again: the source restarted."""
        self.controller.reset()
        self.fallback.reset()
        self.fallback_estimates.clear()
        self.handled_ns = self.primary_ns = self.first_js_ns = self.agree_since = None
        self.last_effort, self.efforts_seen = None, 0    # failover armed again
        if self.active:
            self.since, self.take_over = None, True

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

    def _on_effort(self, msg: Float64):
        if math.isfinite(msg.data) and self.handled_ns is not None:
            self.last_effort = self.handled_ns
            self.efforts_seen += 1

    def _on_peer(self, msg: JointState):
        name = msg.header.frame_id
        if name == self.get_fully_qualified_name() or 'since' not in msg.name:
            return
        values = dict(zip(msg.name, msg.position))
        since = None if math.isnan(values['since']) else int(round(values['since'] * 1e9))
        stamp = stamp_ns(msg.header.stamp)
        old = self.peers.get(name)
        # The stamp at which this claim was first seen: a claim ahead of it is a planned
        # hand-over; one not ahead of it is honoured once the peer answers (contract).
        seen = old[3] if old is not None and old[2] == since else stamp
        self.peers[name] = (stamp, values.get('active', 0.0) > 0.5, since, seen)

    def _current_peers(self, ns: int, period_ns: int):
        """Return the peers whose last state is within PEER_WINDOW periods of sample ``ns``."""
        return {name: peer for name, peer in self.peers.items()
                if peer[0] >= ns - PEER_WINDOW * period_ns}

    def _failover_due(self, ns: int) -> bool:
        """
        Whether sample ``ns`` is more than failover_timeout after the last effort seen.

        An effort is dated by the stamp of the last sample handled when it arrived (the
        sample it answers, or one before): time in sample stamps, the loop's sim time,
        whatever the rate of /clock and in lockstep as in realtime.
        """
        if not self.settings['failover'] or self.lifecycle_state != 'inactive':
            return False
        if self.efforts_seen < FAILOVER_ARMING:
            return False                    # armed once efforts have been flowing
        return (ns - self.last_effort) * 1e-9 > self.settings['failover_timeout']

    # --- the sample -----------------------------------------------------------------------

    def _claim(self, ns: int, period_ns: int):
        """Place the claim of a controller just activated (contract, hand-over)."""
        peers = self._current_peers(ns, period_ns)
        at = int(round(self.settings['handover_at'] * 1e9))
        if at > ns and not self.failing_over:
            self.since = at
        elif self.failing_over or all(peer[2] is None for peer in peers.values()):
            self.since = ns
            return
        else:
            self.since = ns + HANDOVER_LEAD * period_ns
        self.get_logger().info(f'claiming the loop from t = {self.since * 1e-9:.3f} s')

    def _yield_to(self, ns: int, period_ns: int):
        """Return the peer with a newer claim reached at sample ``ns``, else None."""
        mine = (self.since, self.get_fully_qualified_name())
        for name, (_, answered, since, seen) in self._current_peers(ns, period_ns).items():
            if since is not None and since <= ns and (since, name) > mine \
                    and (since > seen or answered):
                return name
        return None

    def _on_joint_states(self, msg: JointState):
        """Run the fallback estimator; drive the controller from it while the estimates lag."""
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
        estimates = self.fallback_estimates
        estimates[ns] = (theta1, theta1_dot)
        while len(estimates) > FALLBACK_KEPT:
            estimates.popitem(last=False)
        if self.first_js_ns is None:
            self.first_js_ns = ns
        timeout = self.settings['estimate_timeout']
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
            self._command(ns, (theta1, theta1_dot, vel['wheel_joint']), self.fallback_input,
                          msg)
        else:
            self.fallback_input.skip(ns)

    def _agrees(self, ns: int, theta1: float, theta1_dot: float) -> bool:
        fallback = self.fallback_estimates.get(ns)
        tol = self.settings['handback_tolerance']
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
            elif (ns - self.agree_since) * 1e-9 >= self.settings['handback_time']:
                self.using_fallback = False
                self.get_logger().info(f'{ESTIMATED_JOINT_STATES.name} agrees with the '
                                       'fallback estimator again: handed back to it')
            self.input.skip(ns)
            return
        self._command(ns, estimate, self.input, msg)

    def _command(self, ns: int, estimate: tuple, source: SampleInput, msg: JointState):
        """
        Handle sample ``ns`` once: step the law on ``estimate``; answer it on ``source``.

        A standby (or a controller whose claim is not reached yet) steps the law holding
        the applied torque (effort[1] of the sample) and answers nothing (contract).
        """
        if self.handled_ns is not None and ns <= self.handled_ns:
            source.skip(ns)         # handled already from the other source
            return
        self.diagnostics.sample()
        self.watchdog = 'ok'
        dt = self.first_dt
        if self.handled_ns is not None and ns - self.handled_ns <= source.gate.jump_ns:
            dt = (ns - self.handled_ns) * 1e-9
        period_ns = int(round(dt * 1e9))
        applied = msg.effort[list(msg.name).index('wheel_joint')] if msg.effort else math.nan
        if self._failover_due(ns):
            self.get_logger().warning(
                f'no effort for {self.settings["failover_timeout"]:g} s: failing over at '
                f't = {ns * 1e-9:.3f} s')
            self.failing_over = True
            self.trigger_activate()
        if self.active and self.since is None:
            self._claim(ns, period_ns)
        answering = self.active and ns >= self.since
        if answering:
            winner = self._yield_to(ns, period_ns)
            if winner is not None:
                self.get_logger().info(f'yielding to {winner} at t = {ns * 1e-9:.3f} s')
                self.trigger_deactivate()
                answering = False
        try:
            if not answering or self.take_over:
                if answering and ns == 0:
                    self.controller.reset()       # a loop's start: the paper's start
                elif math.isfinite(applied):
                    self.controller.hold(applied)
            torque = self.controller.step(estimate, dt)
            finite_output(torque)
        except (ValueError, ArithmeticError) as exc:
            self.controller.reset()      # an overflowed integral state is not kept
            source.drop(f'controller: {exc}')
            return
        self.handled_ns = ns
        if answering:
            self.take_over = False
        self._publish_state(msg, applied, answering)
        if answering:
            source.answer(ns, Float64(data=float(torque)))
        else:
            source.skip(ns)

    def _publish_state(self, msg: JointState, applied: float, answering: bool):
        last = self.controller.last
        values = [last['theta1d'], last['e1'], *(last[s] for s in SIGNALS[self.kind]),
                  last['raw_torque'], last['torque'], float(last['saturated']), applied,
                  float(answering), self.since * 1e-9 if self.since is not None else math.nan]
        out = JointState(name=list(LABELS[self.kind]), position=[float(x) for x in values])
        out.header.stamp = msg.header.stamp
        out.header.frame_id = self.get_fully_qualified_name()
        self.state_pub.publish(out)


def main_rise(args=None) -> int:
    """Run the RISE controller node (``ros2 run iwip_rise_ros rise_controller``)."""
    return run_nodes([lambda: ControllerNode('rise')], args)


def main_smc(args=None) -> int:
    """Run the SMC controller node (``ros2 run iwip_rise_ros smc_controller``)."""
    return run_nodes([lambda: ControllerNode('smc')], args)


if __name__ == '__main__':
    import sys
    raise SystemExit(main_smc() if sys.argv[1:2] == ['smc'] else main_rise())
