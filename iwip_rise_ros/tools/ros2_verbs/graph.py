"""
``iwip node`` and ``iwip topic``: the ``ros2 node list`` and ``ros2 topic`` verbs.

``node list``; ``topic list [-t]``, ``topic echo TOPIC [--once] [--field F]``,
``topic hz TOPIC [--window N]`` (the lines ``ros2 topic hz`` prints, once a second, from
the middleware's reception times of the last N intervals) and
``topic info TOPIC [-v]`` (publisher and subscription counts; ``-v``: each endpoint's
node and QoS). They work on any ROS 2 graph of ``ROS_DOMAIN_ID``: message classes are
imported from the type names the graph reports.

Each verb first lets discovery settle (the graph unchanged for ``--spin-time`` s, at most
``--timeout`` s, :meth:`RosSession.settle`), so that it answers on the graph that is there,
not on the part of it a young participant has seen; a verb that names a topic then waits
for it (at most ``--timeout`` s), as ``ros2 topic echo`` does. A topic that never appears
exits 2; ``echo --once`` that got no message before ``--duration`` ends, and ``hz`` that
got none, exit 1.
"""
import importlib
import math
import signal
import sys
import time

from ..cli import UsageError
from ..helpers.ros_session import fully_qualified, RosSession, SETTLE

TOPIC_VERBS = ('list', 'echo', 'hz', 'info')
HZ_DEPTH = 10000      # the least queue depth of hz


def _add_discovery_arguments(parser):
    parser.add_argument('--spin-time', type=float, default=SETTLE,
                        help='discovery has settled once the graph stayed unchanged this '
                        f'many seconds (default {SETTLE:g})')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='wait at most this many seconds for discovery and for the '
                        'topic (default 10)')


def add_node_arguments(parser):
    """Declare ``iwip node list``."""
    parser.add_argument('verb', choices=('list',))
    _add_discovery_arguments(parser)


def add_topic_arguments(parser):
    """Declare the verbs of ``iwip topic``."""
    parser.add_argument('verb', choices=TOPIC_VERBS)
    parser.add_argument('topic', nargs='?', help='topic name (echo, hz, info)')
    parser.add_argument('-t', '--show-types', action='store_true', help='list: with types')
    parser.add_argument('-v', '--verbose', action='store_true', help='info: endpoints, QoS')
    parser.add_argument('--once', action='store_true', help='echo: one message, then exit')
    parser.add_argument('--field', help='echo: print only this field (e.g. position)')
    parser.add_argument('--window', type=int, default=10000,
                        help='hz: number of intervals the statistics use (default 10000)')
    parser.add_argument('--duration', type=float,
                        help='echo/hz: stop after this many seconds (default: Ctrl-C)')
    _add_discovery_arguments(parser)


def message_class(msgtype: str):
    """Import the Python class of ``pkg/msg/Type``; UsageError when it is not installed."""
    try:
        package, kind, name = msgtype.split('/')
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise UsageError(f'message type {msgtype} is not installed') from None


def to_plain(msg):
    """Turn a ROS message into dicts, lists and numbers (for YAML)."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {field: to_plain(getattr(msg, field))
                for field in msg.get_fields_and_field_types()}
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    if hasattr(msg, '__len__') and not isinstance(msg, str):
        return [to_plain(v) for v in msg]
    if hasattr(msg, 'item'):
        return msg.item()
    return msg


def field_of(msg, path: str):
    """Return ``msg.a.b`` for path ``a.b``; UsageError naming a missing field."""
    value = msg
    for part in path.split('.'):
        if not hasattr(value, part):
            raise UsageError(f'the message has no field {path!r}')
        value = getattr(value, part)
    return value


def hz_statistics(stamps, window: int) -> tuple:
    """Return (rate, min, max, std dev, n) of the last ``window`` intervals of ``stamps``."""
    last = stamps[-window - 1:]
    intervals = [b - a for a, b in zip(last, last[1:])]
    if not intervals:
        return None
    mean = sum(intervals) / len(intervals)
    std = math.sqrt(sum((d - mean) ** 2 for d in intervals) / len(intervals))
    return 1.0 / mean if mean > 0 else math.inf, min(intervals), max(intervals), std, \
        len(intervals)


def hz_lines(stats) -> str:
    """Return the two lines ``ros2 topic hz`` prints for ``stats``."""
    rate, low, high, std, n = stats
    return f'average rate: {rate:.3f}\n\tmin: {low:.3f}s max: {high:.3f}s std dev: ' \
           f'{std:.5f}s window: {n}'


def _settled_session(args) -> RosSession:
    """Return a session whose discovery has settled (at most ``--timeout`` s)."""
    if not (args.spin_time >= 0.0 and args.timeout > 0.0):
        raise UsageError('--spin-time must be >= 0 and --timeout > 0')
    session = RosSession()
    try:
        session.settle(args.spin_time, args.timeout)   # else: answer on what was seen
    except BaseException:
        session.close()
        raise
    return session


def run_node(args) -> int:
    """Print the visible nodes, one a line."""
    with _settled_session(args) as session:
        for name in session.node_names():
            print(name)
    return 0


def run_topic(args) -> int:
    """Run one ``iwip topic`` verb."""
    if args.verb != 'list' and not args.topic:
        raise UsageError(f'usage: iwip topic {args.verb} TOPIC')
    if args.window < 1:
        raise UsageError(f'--window must be >= 1, got {args.window}')
    if args.duration is not None and not args.duration > 0.0:
        raise UsageError(f'--duration must be > 0, got {args.duration}')
    with _settled_session(args) as session:
        if args.verb == 'list':
            for name, types in sorted(session.topic_types().items()):
                print(f'{name} [{", ".join(types)}]' if args.show_types else name)
            return 0
        topic = fully_qualified(args.topic)
        msgtype = session.wait_for_topic(topic, args.timeout)
        if args.verb == 'info':
            session.settle(args.spin_time, args.timeout, first=0.0)   # its endpoints
            return _info(session, topic, msgtype, args.verbose)
        if args.verb == 'echo':
            return _echo(session, topic, msgtype, args)
        return _hz(session, topic, msgtype, args)


def _qos_text(profile) -> str:
    def policy(value):
        return value.name.lower()
    return (f'Reliability: {policy(profile.reliability)}, History (Depth): '
            f'{policy(profile.history)} ({profile.depth}), Durability: '
            f'{policy(profile.durability)}, Lifespan: {profile.lifespan.nanoseconds} ns, '
            f'Deadline: {profile.deadline.nanoseconds} ns, Liveliness: '
            f'{policy(profile.liveliness)}')


def _info(session, topic: str, msgtype: str, verbose: bool) -> int:
    pubs, subs = session.endpoints(topic)
    subs = [s for s in subs if not s.node_name.startswith('_iwip_cli_')]
    print(f'Type: {msgtype}')
    for label, endpoints in (('Publisher', pubs), ('Subscription', subs)):
        print(f'{label} count: {len(endpoints)}')
        if verbose:
            for info in endpoints:
                print(f'  Node name: {info.node_name}\n  Node namespace: {info.node_namespace}'
                      f'\n  Endpoint type: {label.upper()}\n  QoS profile: '
                      f'{_qos_text(info.qos_profile)}')
    return 0


def _subscription_qos(session, topic: str, depth: int = 1000):
    """Reliable unless a publisher is best effort; transient local if every one is."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    pubs = session.endpoints(topic)[0]
    best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
    latched = pubs and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                           for p in pubs)
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                      else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _echo(session, topic: str, msgtype: str, args) -> int:
    import yaml
    cls = message_class(msgtype)
    received = []

    def on_message(msg):
        value = field_of(msg, args.field) if args.field else msg
        plain = to_plain(value)
        text = yaml.safe_dump(plain, sort_keys=False, default_flow_style=False) \
            if isinstance(plain, (dict, list)) else f'{plain}\n'
        sys.stdout.write(text + '---\n')
        sys.stdout.flush()
        received.append(True)

    _interruptible()
    session.node.create_subscription(cls, topic, on_message, _subscription_qos(session, topic))
    end = math.inf if args.duration is None else time.monotonic() + args.duration
    try:
        while time.monotonic() < end and not (args.once and received):
            session.spin_once(0.05)
    except KeyboardInterrupt:
        pass
    if args.once and not received:
        print(f'iwip topic echo: no message on {topic}', file=sys.stderr)
        return 1
    return 0


def _interruptible():
    """Let SIGINT end echo and hz even when a non-interactive shell started us ignoring it."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _hz(session, topic: str, msgtype: str, args) -> int:
    """Rates from the middleware's reception stamps, so a busy CLI process does not bias them."""
    stamps = []

    def on_message(raw, info):
        stamps.append(info['received_timestamp'] * 1e-9)

    _interruptible()
    # A queue as deep as the window (10000 at least): a CLI process descheduled for a while
    # loses no sample it should count.
    depth = max(HZ_DEPTH, args.window + 1)
    session.node.create_subscription(message_class(msgtype), topic, on_message,
                                     _subscription_qos(session, topic, depth), raw=True)
    end = math.inf if args.duration is None else time.monotonic() + args.duration
    report = time.monotonic() + 1.0
    try:
        while time.monotonic() < end:
            session.spin_once(0.01)
            if time.monotonic() >= report:
                report += 1.0
                del stamps[:-args.window - 1]
                stats = hz_statistics(stamps, args.window)
                print(hz_lines(stats) if stats else 'no new messages', flush=True)
    except KeyboardInterrupt:
        pass
    if not stamps:
        print(f'iwip topic hz: no message on {topic}', file=sys.stderr)
        return 1
    return 0
