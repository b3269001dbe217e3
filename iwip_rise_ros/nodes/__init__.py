"""
ROS 2 nodes of iwip_rise_ros: thin wrappers of the ROS-free core, and their topic contract.

The nodes only move messages, parameters and time; every algorithm call goes to the core
(``plant``, ``differentiators``, ``controllers``, ``presets``). Topics are relative, so a
namespace or remapping moves a whole loop::

    +-------+ joint_states  +-----------------------+ estimated_joint_states +------------+
    | plant |-------------->| levant_differentiator |----------------------->| rise_ or   |
    |       |<--------------------------------------------------------------| smc_       |
    +-------+                        effort (std_msgs/Float64)               | controller |
        |-- ground_truth/joint_states, disturbance, fallen, /clock           +------------+

``plant`` (the clock source; publishes ``/clock`` and stamps everything in sim time):

- publishes ``joint_states`` (sensor_msgs/JointState), names ``[pendulum_joint, wheel_joint]``:
  position = measured [theta1, theta2] after the sensor model (noise, encoder); velocity =
  [NaN, measured wheel speed theta2_dot] (no speed sensor on the pendulum; the true
  theta1_dot with ``pendulum_rate_sensor``, for the simulation scenarios); effort =
  [0, wheel torque applied over the period that ends at this sample] (N m);
- publishes ``ground_truth/joint_states`` (for evaluation only), same names: position =
  true [theta1, theta2], velocity = true [theta1_dot, theta2_dot] (theta2 is the wheel
  angle relative to the body), effort as above;
- publishes ``disturbance`` (std_msgs/Float64, N m): the pendulum disturbance at the sample;
- publishes ``fallen`` (std_msgs/Bool, transient-local, on change): False at start, True
  once |theta1| exceeds ``fall_limit``; the state is then frozen (samples keep coming with
  the held state), and the fall is logged as an error;
- subscribes ``effort`` (std_msgs/Float64, N m, wheel torque); non-finite values are
  dropped, the torque is clamped to ``torque_limit``, and zero is applied when the last
  effort is older than ``command_timeout`` (sim time).

``levant_differentiator`` subscribes ``joint_states`` and publishes
``estimated_joint_states``: pendulum position and velocity estimated (parameter ``method``:
levant, levant-euler, levant-taylor, levant-implicit, finite-difference), wheel position
and speed passed through, effort passed through.

``rise_controller`` and ``smc_controller`` subscribe ``estimated_joint_states`` and publish
``effort``. Swapping controllers means stopping one and starting the other. With
``use_sim_time``, a sample older than ``input_timeout`` on the controller's clock is
dropped and not answered: the controller stops commanding.

Time: the plant is the clock source and ignores ``use_sim_time`` for its own timers
(steady wall clock); the other nodes take dt from the stamps and should run with
``use_sim_time:=true`` (their config files set it). Parameters: every node's defaults
are in ``config/<node>.yaml``, the presets in ``config/preset-*.yaml`` and
``config/levant-*.yaml``, all loadable with ``--ros-args --params-file``.

Stamps and lockstep. Every JointState output carries the ``header.stamp`` of the sample it
was computed from. ``effort`` is a Float64 without a header, so in lockstep the plant
matches efforts to samples by order: the differentiator and the controller answer every
well-formed sample exactly once, in order, and the plant takes the first finite effort
after publishing sample k as the answer to k. A sample repeated with the same stamp is
answered again with the same output (no second update); the plant repeats sample 0 until
its first answer arrives (and, with ``ground_truth_subscribers`` = N, until N subscribers,
e.g. a recorder, match ``ground_truth/joint_states``), so a lockstep run starts
deterministically once the loop is connected. The true state of sample 0 is published
at that start; in realtime mode the wall timer starts then too. If no answer comes
within ``lockstep_timeout`` (wall time), the plant advances holding the last torque; an
answer arriving after that timeout is taken for the next sample (one period of delay
until the next timeout). In realtime mode the plant applies, at each tick, the latest
effort received (normally the answer to the previous sample: one period of delay).

Malformed input (NaN or inf where a number is needed, unknown or missing joint names,
mismatched array lengths, stamps going backwards) is dropped, counted and warned about,
at most once a second.
"""
import math
import signal
import sys

from builtin_interfaces.msg import Time
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException

JOINTS = ('pendulum_joint', 'wheel_joint')
# Reliable history depth of the data topics: a recorder lagging up to 1 s at 1 kHz loses nothing.
DATA_DEPTH = 1000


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

    def answer(self, ns: int, out):
        """Publish the answer to sample ``ns`` and remember it for repeats."""
        self.order.last_ns = ns
        self.last_out = out
        self.publisher.publish(out)


def make_executor():
    """Return an EventsExecutor (2-4x the SingleThreadedExecutor here), else single-threaded."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - rclpy without the experimental executor
        return rclpy.executors.SingleThreadedExecutor()
    return EventsExecutor()


def run_nodes(factories, args=None) -> int:
    """
    Create the nodes from ``factories`` and spin them on one executor until shut down.

    The Jazzy main() pattern: spin (as a spin_once loop); KeyboardInterrupt (SIGINT) and
    ExternalShutdownException (SIGTERM, or a node ending the run) end it; nodes are
    destroyed; try_shutdown. SIGINT is restored to Python's handler when a non-interactive
    shell started the process with it ignored. Invalid parameters at start-up print the
    reason and return 2.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    rclpy.init(args=args)
    nodes = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # EventsExecutor.spin() fires no callbacks with this rclpy (7.1.5, PyPI);
        # spin_once in a loop does, and returns within 0.1 s of a shutdown.
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if rclpy.ok():
                    raise
                # SIGTERM shut the context down under a running callback (its publish
                # failed): that is the end of the run, not an error.
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:
        print(f'error: {exc}', file=sys.stderr)
        code = 2
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
