"""
A managed controller without ROS: law, lifecycle, hand-over, failover, fallback estimate.

:class:`ManagedController` is everything a ``rise_controller`` or ``smc_controller`` node
decides (paper eqs. 37-48; the SMC baseline), as events in and outputs out, so that one
process can run N of them through the same rules the nodes follow (``docs/contract.md``):

- built from ``kind`` ('rise' or 'smc'), ``params`` (the frozen view of its parameter
  table, ``CONTROLLER_TABLES[kind].view(values)``) and ``name`` (its ``controller_state``
  frame_id, a node's fully qualified name); ``gains_for(kind, params)`` and
  ``survival_problem(kind, params)`` check a set before it is applied;
- lifecycle: ``configure()``, ``activate()``, ``deactivate()``, ``cleanup()``,
  ``shutdown()`` return '' when done, else the reason of the refusal (the state is then
  unchanged); ``refusal(transition_id, label)`` says why a lifecycle request is not
  available from ``lifecycle`` ('unconfigured', 'inactive', 'active', 'finalized');
- ``set_params(params, gains)``: a new set (a gain change is bumpless);
- inputs: ``estimate(ns, (theta1, theta1_dot, theta2, wheel_speed), applied)`` for an
  admitted ``estimated_joint_states`` sample, ``joint_states(ns, theta1, theta2,
  wheel_speed, dt, applied)``
  for an admitted ``joint_states`` one (``applied``: the wheel torque the sample reports
  applied, NaN if none; ``dt`` None after a resync), both returning an :class:`Output`;
  ``peer(name, stamp, values)`` for a peer's ``controller_state`` ({label: value});
  ``effort(value)`` for an ``effort`` seen, read only while ``watches_efforts``;
  ``peer_claims()``: a peer has claimed the loop (no zero of contract.watchdog C2 then);
  ``restart_primary()`` / ``restart_fallback()`` when a source restarted (StampGate);
- ``report()``: the diagnostics (level, message, key-values).

It makes its own lifecycle changes (a failover activates it, a yield deactivates it) at
once and lists them in ``Output.requests``: done already, for a node to bring its
lifecycle state machine in line without calling ``activate()`` or ``deactivate()`` again.
"""
from dataclasses import asdict, dataclass
import math

from .admission import Bounds
from .checks import finite_output
from .differentiators import make_estimator
from .presets import KINDS
from .run_description import law_of, model_of
from .systems import node_table
from ..contract.estimate_source import EstimateSource, FALLBACK, PRIMARY
from ..contract.handover import Handover
from ..contract.parameters import GAINS, LEVANT
from ..contract.topics import ESTIMATED_JOINT_STATES, JOINT_STATES

LABELS = {name: ('theta1d', 'e1', *(('v_f' if s == 'vf' else s) for s in kind.signals),
                 'raw_torque', 'torque', 'saturated', 'applied', 'active', 'since')
          for name, kind in KINDS.items()}
# The lifecycle transitions available from each primary state: (id, label, goal), the
# ids of lifecycle_msgs/msg/Transition (the ROS 2 managed-node design).
TRANSITIONS = {
    'unconfigured': ((1, 'configure', 'inactive'), (5, 'shutdown', 'finalized')),
    'inactive': ((2, 'cleanup', 'unconfigured'), (3, 'activate', 'active'),
                 (6, 'shutdown', 'finalized')),
    'active': ((4, 'deactivate', 'inactive'), (7, 'shutdown', 'finalized')),
    'finalized': (),
}


def gains_for(kind: str, params):
    """Return the gain set of ``params`` (ValueError when a gain is invalid)."""
    return KINDS[kind].gains(**{name: getattr(params, name) for name in GAINS[kind].specs})


def survival_problem(kind: str, params, gains=None):
    """Return why the nominal loop cannot survive the gains of ``params``, or None."""
    check = KINDS[kind].survival
    if check is None or params.system != 'iwip':     # its bounds are eq. 28's
        return None
    gains = gains or gains_for(kind, params)
    problem = check(gains, model_of(asdict(params)), 1.0 / params.rate)
    if problem is None:
        return None
    return (f'ks {gains.ks:g}, alpha1 {gains.alpha1:g}, torque_scale '
            f'{gains.torque_scale:g}: {problem}')


@dataclass(frozen=True)
class Output:
    """What the controller does with one sample of one input."""

    answer: float = None        # the effort to publish as this sample's answer, or None
    state: tuple = None         # controller_state values (LABELS[kind]), None: no state
    drop: str = ''              # drop the sample for this reason ('' : not dropped)
    counted: bool = False       # the sample reached the law (diagnostics' sample count)
    requests: tuple = ()        # lifecycle changes it made of itself: 'activate', ...
    logs: tuple = ()            # (level, text): 'info', 'warning'


SKIP = Output()


class ManagedController:
    """One controller of the loop; see the module docstring for its API."""

    def __init__(self, kind: str, params, name: str, gains=None):
        """Unconfigured, with the gains of ``params`` (or ``gains``, already built)."""
        self.kind = kind
        self.name = name
        self.controller = law_of(kind, gains or gains_for(kind, params), asdict(params))
        levant = node_table(LEVANT.node, params.system)
        self.fallback = make_estimator('levant', levant['lipschitz'].default,
                                       tuple(levant[f'lambda{i}'].default for i in range(3)))
        self.handover = Handover(name)
        self.source = EstimateSource()
        self.lifecycle = 'unconfigured'
        self.handled = None         # last stamp handled (answered or tracked), either input
        self.watchdog = 'no input yet'
        self.watches_efforts = False
        self.set_params(params, self.controller.gains)

    # --- parameters -----------------------------------------------------------------------

    def set_params(self, params, gains=None):
        """Apply a whole parameter set; the gains bumpless from the next sample."""
        self.params = params
        self.controller.set_gains(gains or gains_for(self.kind, params))
        self.first_dt = 1.0 / params.rate
        self.jump_ns = params.max_stamp_jump * int(round(1e9 / params.rate))
        self.bounds = Bounds.from_values(asdict(params))
        handover, source = self.handover, self.source
        handover.failover = params.failover
        handover.failover_timeout = params.failover_timeout
        handover.handover_at = params.handover_at
        source.estimate_timeout = params.estimate_timeout
        source.handback_time = params.handback_time
        source.handback_tolerance = params.handback_tolerance
        self._watch()

    def _watch(self):
        """Read efforts while failover is set and configured; arm afresh when it starts."""
        wanted = self.params.failover and self.lifecycle in ('inactive', 'active')
        if wanted and not self.watches_efforts:
            self.handover.disarm()
        self.watches_efforts = wanted

    # --- lifecycle ------------------------------------------------------------------------

    def refusal(self, transition_id: int = 0, label: str = '') -> str:
        """Return why a transition (by label, else by id) is unavailable now, '' if it is."""
        available = TRANSITIONS[self.lifecycle]
        if any(label == name if label else transition_id == i for i, name, _ in available):
            return ''
        what = label or f'transition id {transition_id}'
        return (f'refused {what!r}: not available from {self.lifecycle!r} (available: '
                f'{", ".join(sorted(name for _, name, _ in available))})')

    def _transition(self, label: str) -> str:
        reason = self.refusal(label=label)
        if not reason:
            self.lifecycle = next(goal for _, name, goal in TRANSITIONS[self.lifecycle]
                                  if name == label)
        return reason

    def configure(self) -> str:
        """Start afresh: the law, both estimates, the peers; failover armed again."""
        reason = self._transition('configure')
        if not reason:
            self._restart()
            self.source.source = PRIMARY
            self.handover.peers = {}
            self._watch()
        return reason

    def cleanup(self) -> str:
        """Back to unconfigured: no efforts read."""
        reason = self._transition('cleanup')
        self._watch()
        return reason

    def activate(self) -> str:
        """Take the active role: the claim is placed at the next sample (rule 1)."""
        reason = self._transition('activate')
        if not reason:
            self.handover.activate()
        return reason

    def deactivate(self) -> str:
        """Become a standby: track the loop, answer nothing."""
        reason = self._transition('deactivate')
        if not reason:
            self.handover.deactivate()
        return reason

    def shutdown(self) -> str:
        """Stop: nothing is handled any more."""
        reason = self._transition('shutdown')
        if not reason:
            self.handover.deactivate()
            self._watch()
        return reason

    # --- events ---------------------------------------------------------------------------

    def _restart(self):
        """Start the law afresh and place the claim again: the source restarted."""
        self.controller.reset()
        self.fallback.reset()
        self.source.restart()
        self.handled = None
        self.handover.restart()

    def restart_primary(self):
        """Restart for ``estimated_joint_states`` (its stamps went back with the clock)."""
        if not self.source.fallback:
            self._restart()

    def restart_fallback(self):
        """``joint_states`` restarted: restart all while it drives, else its estimator."""
        if self.source.fallback:
            self._restart()
        else:
            self.fallback.reset()
            self.source.forget_fallback()

    def effort(self, value: float):
        """Take an ``effort`` seen (the failover watch)."""
        if self.watches_efforts and math.isfinite(value):
            self.handover.effort(self.handled)

    def peer(self, name: str, stamp: int, values: dict) -> tuple:
        """
        Take the ``controller_state`` of controller ``name`` for sample ``stamp`` [ns].

        Return the logs: the first state of a peer is one (discovery decides when it comes,
        and the conflict rule can act only from then on).
        """
        if 'since' not in values:
            return ()
        since = values['since']
        new = name not in self.handover.peers
        self.handover.peer(name, stamp, values.get('active', 0.0) > 0.5,
                           None if math.isnan(since) else int(round(since * 1e9)))
        return (('info', f'first controller_state of {name}: t = {stamp * 1e-9:.3f} s'),) \
            if new else ()

    def peer_claims(self) -> bool:
        """Whether a peer has claimed the loop, as of the last sample handled."""
        return self.handled is not None and self.handover.peer_claimed(
            self.handled, int(round(1e9 / self.params.rate)))

    # --- samples --------------------------------------------------------------------------

    def estimate(self, ns: int, estimate: tuple, applied: float) -> Output:
        """Take an ``estimated_joint_states`` sample: it drives, or is compared (hand-back)."""
        if self.lifecycle not in ('inactive', 'active'):
            return SKIP
        decision = self.source.primary_sample(ns, estimate[0], estimate[1])
        if decision.drive:
            return self._command(ns, estimate, applied)
        if decision.switch:
            return Output(logs=(('info', f'{ESTIMATED_JOINT_STATES.name} agrees with the '
                                 'fallback estimator again: handed back to it'),))
        return SKIP

    def joint_states(self, ns: int, theta1: float, theta2: float, wheel_speed: float, dt,
                     applied: float):
        """Take a ``joint_states`` sample: run the fallback; drive from it while it leads."""
        if self.lifecycle not in ('inactive', 'active'):
            return SKIP
        try:
            theta1, theta1_dot, _ = self.fallback.update(theta1, dt or self.first_dt)
            finite_output(theta1, theta1_dot)
            reason = self.bounds.violation(theta1, theta1_dot, wheel_speed)
            if reason:
                raise ArithmeticError(f'implausible estimate {reason}')
        except (ValueError, ArithmeticError) as exc:
            self.fallback.reset()
            return Output(drop=f'fallback estimator: {exc}')
        decision = self.source.fallback_sample(ns, theta1, theta1_dot)
        logs = ()
        if decision.switch == FALLBACK:
            logs = (('warning', f'{ESTIMATED_JOINT_STATES.name} lags {JOINT_STATES.name} by '
                     f'{decision.lag * 1e-9:.3f} s > estimate_timeout '
                     f'{self.source.estimate_timeout:g} s: the fallback estimator takes over'),)
        if decision.drive:
            return self._command(ns, (theta1, theta1_dot, theta2, wheel_speed), applied, logs)
        return Output(logs=logs)

    def _command(self, ns: int, estimate: tuple, applied: float, logs=()) -> Output:
        """
        Handle sample ``ns`` once: step the law on ``estimate``; answer it if decided.

        A standby (or a controller whose claim is not reached yet) steps the law holding
        the applied torque and answers nothing; at stamp 0 an answering one starts as the
        paper does (v_f = 0, e2(0) taken).
        """
        if self.handled is not None and ns <= self.handled:
            return Output(logs=logs)        # handled already from the other input
        self.watchdog = 'ok'
        dt = self.dt(ns)
        decision = self.handover.sample(ns, int(round(dt * 1e9)))
        logs, requests = list(logs), []
        if decision.fail_over:
            logs.append(('warning', f'no effort for {self.params.failover_timeout:g} s: '
                                    f'failing over at t = {ns * 1e-9:.3f} s'))
            self.lifecycle = 'active'
            requests.append('activate')
        if decision.announce:
            logs.append(('info', f'claiming the loop from t = {decision.claim * 1e-9:.3f} s'))
        if decision.yield_to is not None:
            logs.append(('info', f'yielding to {decision.yield_to} at t = {ns * 1e-9:.3f} s'))
            self.lifecycle = 'inactive'
            requests.append('deactivate')
        done = {'counted': True, 'requests': tuple(requests), 'logs': tuple(logs)}
        try:
            self.start_from(decision, ns, applied)
            torque = self.controller.step(estimate, dt)
            finite_output(torque)
        except (ValueError, ArithmeticError) as exc:
            self.controller.reset()      # an overflowed integral state is not kept
            return Output(drop=f'controller: {exc}', **done)
        self.handled = ns
        self.handover.stepped(decision)
        return Output(answer=float(torque) if decision.answer else None,
                      state=self._state(applied, decision.answer), **done)

    def dt(self, ns: int) -> float:
        """Return dt [s] to sample ``ns``: from the stamps, ``1/rate`` first and after a gap."""
        if self.handled is not None and ns - self.handled <= self.jump_ns:
            return (ns - self.handled) * 1e-9
        return self.first_dt

    def start_from(self, decision, ns: int, applied: float):
        """
        Start the law's step (bumpless transfer): hold the applied torque, unless answering.

        A standby holds it at every sample (its state follows the loop), a controller taking
        over at its first answered sample; at stamp 0 it starts as the paper does instead.
        """
        if not decision.answer or decision.take_over:
            if decision.answer and ns == 0:
                self.controller.reset()       # a loop's start: the paper's start
            elif math.isfinite(applied):
                self.controller.hold(applied)

    def _state(self, applied: float, answered: bool) -> tuple:
        """
        Return the controller_state values of the last step (LABELS[kind]).

        Its theta1d is the reference the law tracks: eq. 38's theta1d on the IWIP, q2d on
        route A (the TORA, the acrobot).
        """
        last = self.controller.last
        since = self.handover.since
        return tuple(float(x) for x in (
            last['theta1d'] if self.controller.outer is None else last['q2d'], last['e1'],
            *(last[s] for s in KINDS[self.kind].signals),
            last['raw_torque'], last['torque'], float(last['saturated']), applied,
            float(answered), since * 1e-9 if since is not None else math.nan))

    def report(self) -> tuple:
        """Return the diagnostics: (level, message, key-values)."""
        state = self.lifecycle
        active, since = self.handover.active, self.handover.since
        role = ('answering' if active and since is not None else 'claiming' if active
                else 'standby' if state == 'inactive' else state)
        level = 'warn' if self.watchdog != 'ok' and state == 'active' else 'ok'
        return level, f'{state}, {role}', {
            'lifecycle state': state, 'role': role,
            'since [s]': 'none' if since is None else f'{since * 1e-9:.3f}',
            'failover': str(self.params.failover), 'watchdog': self.watchdog,
            'estimate source': JOINT_STATES.name + ' (fallback)' if self.source.fallback
            else ESTIMATED_JOINT_STATES.name, 'fallback takeovers': str(self.source.takeovers)}
