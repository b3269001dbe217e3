"""
Message handling shared by the nodes.

Stamps, JointState parsing, dropped-input counting, and the admission of samples
answered once each, in order (contract.topics).
"""
import math

from builtin_interfaces.msg import Time

from ..contract.topics import JOINTS


def stamp_ns(stamp) -> int:
    """Convert a builtin_interfaces/Time to integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def to_stamp(ns: int) -> Time:
    """Convert integer nanoseconds to a builtin_interfaces/Time."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def parse_joint_state(msg, velocity_required=JOINTS) -> tuple:
    """
    Check a JointState of the contract; return (stamp_ns, positions, velocities).

    Positions and velocities are dicts by joint name. Raises ValueError naming the fault:
    names other than exactly pendulum_joint and wheel_joint, array lengths that do not
    match the names, or a non-finite value (velocities only for ``velocity_required``).
    """
    names = list(msg.name)
    if sorted(names) != sorted(JOINTS):
        raise ValueError(f'joint names {names!r}, expected {list(JOINTS)!r}')
    n = len(names)
    if len(msg.position) != n or len(msg.velocity) != n or len(msg.effort) not in (0, n):
        raise ValueError(f'array lengths position {len(msg.position)}, velocity '
                         f'{len(msg.velocity)}, effort {len(msg.effort)} for {n} names')
    positions = dict(zip(names, msg.position))
    velocities = dict(zip(names, msg.velocity))
    if not all(math.isfinite(v) for v in positions.values()):
        raise ValueError('non-finite position')
    if not all(math.isfinite(velocities[j]) for j in velocity_required):
        raise ValueError('non-finite velocity')
    if not all(math.isfinite(v) for v in msg.effort):
        raise ValueError('non-finite effort')
    return stamp_ns(msg.header.stamp), positions, velocities


def finite_estimate(*values):
    """Raise ArithmeticError unless every value is finite (a core output gone to inf/NaN)."""
    if not all(math.isfinite(v) for v in values):
        raise ArithmeticError(f'non-finite output {values!r}')


class DropCounter:
    """Counts dropped messages by reason and warns, at most once a second per node."""

    def __init__(self, node):
        """Warn through ``node``'s logger."""
        self._logger = node.get_logger()
        self.counts = {}

    @property
    def total(self) -> int:
        """Return the number of messages dropped so far."""
        return sum(self.counts.values())

    def drop(self, what: str, reason: str):
        """Count one dropped ``what`` message, for ``reason``."""
        self.counts[reason] = self.counts.get(reason, 0) + 1
        self._logger.warning(f'dropped {what}: {reason} ({self.total} dropped so far)',
                             throttle_duration_sec=1.0)


class SampleOrder:
    """
    Stamp bookkeeping shared by the differentiator and the controllers.

    ``classify(ns)`` returns ``('first', None)``, ``('new', dt)``, ``('repeat', None)`` for
    the stamp already answered, or ``('backwards', None)``.
    """

    def __init__(self):
        """No sample seen yet."""
        self.last_ns = None

    def classify(self, ns: int) -> tuple:
        """Place sample stamp ``ns`` relative to the last one accepted."""
        if self.last_ns is None:
            return 'first', None
        if ns == self.last_ns:
            return 'repeat', None
        if ns < self.last_ns:
            return 'backwards', None
        return 'new', (ns - self.last_ns) * 1e-9


class SampleInput:
    """
    Admits the JointState samples of a node that answers each sample once, in order.

    Malformed and backwards samples are dropped (counted, warned); a repeated sample gets the
    last answer again without a second update. ``RESTART_AFTER`` backwards samples in a row
    mean the source restarted (a new plant, a replayed bag): ``restart()`` is called and the
    stamps start over.
    """

    RESTART_AFTER = 10

    def __init__(self, node, topic: str, publisher, restart, velocity_required=JOINTS):
        """Read ``topic``; answers go out on ``publisher``; ``restart`` resets the algorithm."""
        self.node = node
        self.restart = restart
        self.backwards = 0
        self.topic = topic
        self.publisher = publisher
        self.velocity_required = velocity_required
        self.order = SampleOrder()
        self.drops = DropCounter(node)
        self.last_out = None

    def admit(self, msg):
        """Return (stamp_ns, positions, velocities, dt) of a new sample, else None."""
        try:
            ns, pos, vel = parse_joint_state(msg, self.velocity_required)
        except ValueError as exc:
            self.drop(str(exc))
            return None
        kind, dt = self.order.classify(ns)
        if kind == 'backwards':
            self.backwards += 1
            if self.backwards < self.RESTART_AFTER:
                self.drop('stamp went backwards')
                return None
            self.node.get_logger().warning(
                f'{self.topic}: {self.backwards} samples in a row went backwards; '
                'taking it for a restart of the source')
            self.restart()
            self.order = SampleOrder()
            self.last_out = None
            kind, dt = self.order.classify(ns)
        self.backwards = 0
        if kind == 'repeat':
            if self.last_out is not None:
                self.publisher.publish(self.last_out)
            return None
        return ns, pos, vel, dt

    def drop(self, reason: str):
        """Count and warn about one dropped sample."""
        self.drops.drop(self.topic, reason)

    def skip(self, ns: int):
        """Take sample ``ns`` as handled without an answer (a standby); repeats get none."""
        self.order.last_ns = ns
        self.last_out = None

    def answer(self, ns: int, out):
        """Publish the answer to sample ``ns`` and remember it for repeats."""
        self.order.last_ns = ns
        self.last_out = out
        self.publisher.publish(out)
