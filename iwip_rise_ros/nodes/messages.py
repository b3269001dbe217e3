"""
Message handling shared by the nodes.

Stamps, JointState parsing, dropped-input counting, and the admission of samples
answered once each, in order, within physical bounds and the stamp rules (contract.topics;
the rules themselves are ROS-free, in core.admission).
"""
import math
import time

from builtin_interfaces.msg import Time

from ..contract.joint_state_cdr import decode, JointStateFields
from ..contract.parameters import check_joint_names
from ..contract.stamps import split_ns
from ..contract.topics import JOINTS
from ..core.admission import Bounds, quote, RateMeter, StampGate


def to_stamp(ns: int) -> Time:
    """Convert integer nanoseconds to a builtin_interfaces/Time (contract.stamps)."""
    sec, nanosec = split_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


def parse_joint_state(msg: JointStateFields, velocity_required=JOINTS, joints=JOINTS) -> tuple:
    """
    Check a decoded JointState of the contract; return (stamp_ns, positions, velocities).

    ``joints`` are the (unactuated, actuated) names the message must have, exactly, in any
    order (a URDF's: parameters unactuated_joint, actuated_joint); positions and velocities
    are dicts by the contract's names, pendulum_joint and wheel_joint. Raises ValueError
    naming the fault (the first word is the kind it is counted under): other names,
    array lengths that do not match the names, or a non-finite value (velocities only for
    ``velocity_required``). The cheap checks come first, so that a flood of foreign
    messages costs little; bad input is quoted truncated.
    """
    names = msg.name
    if len(names) != len(joints) or sorted(names) != sorted(joints):
        raise ValueError(f'joint names {quote(list(names))}, expected {list(joints)!r}')
    n = len(names)
    if len(msg.position) != n or len(msg.velocity) != n or len(msg.effort) not in (0, n):
        raise ValueError(f'array lengths position {len(msg.position)}, velocity '
                         f'{len(msg.velocity)}, effort {len(msg.effort)} for {n} names')
    if joints != JOINTS:
        names = [JOINTS[joints.index(name)] for name in names]
    positions = dict(zip(names, msg.position))
    velocities = dict(zip(names, msg.velocity))
    if not all(math.isfinite(v) for v in positions.values()):
        raise ValueError('non-finite position')
    if not all(math.isfinite(velocities[j]) for j in velocity_required):
        raise ValueError('non-finite velocity')
    if not all(math.isfinite(v) for v in msg.effort):
        raise ValueError('non-finite effort')
    return msg.stamp_ns, positions, velocities


def reason_kind(reason: str) -> str:
    """Return the kind a drop is counted under: the reason up to a colon, digit or quote."""
    for i, char in enumerate(reason):
        if char.isdigit() or char in ':[(\'"|':
            return reason[:i].strip() or 'other'
    return reason


class DropCounter:
    """
    Counts dropped messages by kind and warns, at most once a second per kind.

    ``counts`` is keyed by the reason's kind (``reason_kind``), at most ``MAX_KINDS`` of
    them, so its size stays bounded whatever the input; the warning quotes the reason.
    """

    MAX_KINDS = 64
    THROTTLE = 1.0      # s between two warnings of one kind

    def __init__(self, node):
        """Warn through ``node``'s logger."""
        self._logger = node.get_logger()
        self.counts = {}
        self.total = 0
        self._warned = {}

    def note(self, kind: str, text: str):
        """Count an event of ``kind`` that is not a drop; log ``text`` once a second."""
        self.counts[kind] = self.counts.get(kind, 0) + 1
        now = time.monotonic()
        if now - self._warned.get(kind, -math.inf) >= self.THROTTLE:
            self._warned[kind] = now
            self._logger.warning(f'{text} ({self.counts[kind]} times so far)')

    def drop(self, what: str, reason: str):
        """Count one dropped ``what`` message, for ``reason``."""
        kind = reason_kind(reason)
        if kind not in self.counts and len(self.counts) >= self.MAX_KINDS:
            kind = 'other'
        self.counts[kind] = self.counts.get(kind, 0) + 1
        self.total += 1
        now = time.monotonic()
        if now - self._warned.get(kind, -math.inf) >= self.THROTTLE:
            self._warned[kind] = now
            self._logger.warning(f'dropped {what}: {reason} ({self.counts[kind]} of this '
                                 f'kind, {self.total} dropped so far)')


class SampleInput:
    """
    Admits the JointState samples of a node that answers each sample once, in order.

    Malformed, implausible (``Bounds``) and mis-stamped samples (``StampGate``: ahead of
    the clock, jumping ahead, going backwards) are dropped, counted by kind and warned
    about; a repeated sample gets the last answer again without a second update. A
    consistent run of backwards samples within the clock is a restart of the source (a
    new plant, a replayed bag): ``restart()`` is called and the stamps start over; a
    consistent run far ahead is a stream resuming after a gap (stamps start over, no
    restart). ``rate``/``junk_rate`` (messages/s) and ``drops.counts`` are the counters
    for diagnostics; a junk rate above ``JUNK_WARN`` is logged as a flood.
    """

    JUNK_WARN = 200.0   # rejected messages/s logged as a flood (docs/reliability.md)

    def __init__(self, node, topic: str, publisher, restart, velocity_required=JOINTS,
                 values: dict = None):
        """
        Read ``topic``; answers go out on ``publisher``; ``restart`` resets the algorithm.

        ``values`` are the node's parameter values (PLAUSIBILITY, STAMP_RULES, ``rate``,
        ``use_sim_time``); the defaults without them.
        """
        self.node = node
        self.restart = restart
        self.topic = topic
        self.publisher = publisher
        self.velocity_required = velocity_required
        self.drops = DropCounter(node)
        self.meter = RateMeter()
        self.last_out = None
        self.gate = StampGate()
        self.bounds = Bounds()
        self.joints = JOINTS        # the (unactuated, actuated) names of the input
        self.sim_time = False
        self._clock = (None, 0)     # (sim time, wall time when it last changed) [ns]
        self.configure(values or {})

    def configure(self, values: dict):
        """Take joint names, bounds, stamp rules from parameter ``values`` (missing: unchanged)."""
        if 'unactuated_joint' in values:
            self.joints = check_joint_names(values['unactuated_joint'], values['actuated_joint'])
        if 'max_angle' in values:
            self.bounds = Bounds.from_values(values)
        gate = self.gate
        if 'rate' in values:
            gate.period_ns = int(round(1e9 / values['rate']))
        if 'future_tolerance' in values:
            gate.future_ns = int(round(values['future_tolerance'] * 1e9))
            gate.max_jump = values['max_stamp_jump']
        if 'use_sim_time' in values:
            self.sim_time = values['use_sim_time']

    @property
    def rate(self) -> float:
        """Return the messages/s received over the last second."""
        return self.meter.rate

    @property
    def junk_rate(self) -> float:
        """Return the dropped messages/s over the last second."""
        return self.meter.junk_rate

    def _now(self) -> tuple:
        """
        Return (sim time, wall ns since it last moved), or (None, 0) without sim time.

        After a stall a node handles queued samples before the queued /clock: its clock
        then lags the samples by the stall (0.6 s seen under load), not by their age.
        """
        if not self.sim_time:
            return None, 0
        now, wall = self.node.get_clock().now().nanoseconds, time.monotonic_ns()
        if now != self._clock[0]:
            self._clock = (now, wall)
        return now, wall - self._clock[1]

    def admit(self, raw: bytes):
        """
        Return (stamp_ns, positions, velocities, dt, fields) of a new sample, else None.

        ``raw`` is a JointState's CDR bytes (a ``raw=True`` subscription's message);
        ``fields`` is what :func:`contract.joint_state_cdr.decode` read from it.
        """
        try:
            msg = decode(raw)
            ns, pos, vel = parse_joint_state(msg, self.velocity_required, self.joints)
        except ValueError as exc:
            return self.drop(str(exc))
        reason = self.bounds.violation(pos['pendulum_joint'], vel['pendulum_joint'],
                                       vel['wheel_joint'], msg.effort)
        if reason:
            return self.drop(f'implausible {reason}')
        kind, value = self.gate.classify(ns, *self._now())
        if kind == 'reject':
            return self.drop(value)
        self._count(False)
        if kind == 'restart':
            self.node.get_logger().warning(
                f'{self.topic}: {StampGate.RUN} consistent samples in a row went backwards '
                'with the clock; taking it for a restart of the source')
            self.restart()
            self.gate.forget()
            self.last_out = None
        elif kind == 'resync':
            self.drops.note('resync', f'{self.topic}: the stream resumed after a gap of '
                                      f'{value:.3f} s' if value is not None else
                                      f'{self.topic}: the stream resumed below an accepted '
                                      'stamp that was ahead of it (junk)')
            self.last_out = None
        elif kind == 'repeat':
            if self.last_out is not None:
                self.publisher.publish(self.last_out)
            return None
        return ns, pos, vel, value if kind in ('new', 'resync') else None, msg

    def _count(self, junk: bool):
        if self.meter.count(time.monotonic(), junk) and self.meter.junk_rate > self.JUNK_WARN:
            self.node.get_logger().warning(
                f'{self.topic}: flood of {self.meter.junk_rate:.0f} rejected messages/s '
                f'({self.meter.rate:.0f} messages/s in all); the loop may degrade')

    def drop(self, reason: str):
        """Count and warn about one dropped sample; return None."""
        self._count(True)
        self.drops.drop(self.topic, reason)

    def skip(self, ns: int):
        """Take sample ``ns`` as handled without an answer on this input; repeats get none."""
        self.gate.accept(ns)
        self.last_out = None

    def answer(self, ns: int, out):
        """Publish the answer to sample ``ns`` and remember it for repeats."""
        self.gate.accept(ns)
        self.last_out = out
        self.publisher.publish(out)
