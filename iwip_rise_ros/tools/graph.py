"""
``iwip node`` and ``iwip topic``: the ``ros2 node list`` and ``ros2 topic`` verbs.

``node list``; ``topic list [-t]``, ``topic echo TOPIC [--once] [--field F]``,
``topic hz TOPIC [--window N]`` (the lines ``ros2 topic hz`` prints, once a second, from
the middleware's reception times of the last N intervals) and
``topic info TOPIC [-v]`` (publisher and subscription counts; ``-v``: each endpoint's
node and QoS). They work on any ROS 2 graph of ``ROS_DOMAIN_ID``: message classes are
imported from the type names the graph reports.
"""
import importlib
import math
import signal
import sys
import time

from .cli import UsageError
from .ros_session import fully_qualified, NotFound, RosSession

TOPIC_VERBS = ('list', 'echo', 'hz', 'info')


def add_node_arguments(parser):
    """Declare ``iwip node list``."""
    parser.add_argument('verb', choices=('list',))
    parser.add_argument('--spin-time', type=float, default=1.0,
                        help='seconds of discovery before answering (default 1)')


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
    parser.add_argument('--spin-time', type=float, default=1.0,
                        help='seconds of discovery before answering (default 1)')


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


def run_node(args) -> int:
    """Print the visible nodes, one a line."""
    with RosSession() as session:
        session.spin(args.spin_time)
        for name in session.node_names():
            print(name)
    return 0


def run_topic(args) -> int:
    """Run one ``iwip topic`` verb."""
    if args.verb != 'list' and not args.topic:
        raise UsageError(f'usage: iwip topic {args.verb} TOPIC')
    if args.window < 1:
        raise UsageError(f'--window must be >= 1, got {args.window}')
    with RosSession() as session:
        if args.verb == 'list':
            session.spin(args.spin_time)
            for name, types in sorted(session.node.get_topic_names_and_types()):
                print(f'{name} [{", ".join(types)}]' if args.show_types else name)
            return 0
        topic = fully_qualified(args.topic)
        if args.verb == 'info':
            session.spin(args.spin_time)          # let discovery report every endpoint
        msgtype = _wait_for_type(session, topic, args.spin_time)
        if args.verb == 'info':
            return _info(session, topic, msgtype, args.verbose)
        if args.verb == 'echo':
            return _echo(session, topic, msgtype, args)
        return _hz(session, topic, msgtype, args)


def _wait_for_type(session, topic: str, timeout: float) -> str:
    def types():
        return dict(session.node.get_topic_names_and_types()).get(topic)
    if not session.spin_until(types, max(timeout, 0.1)):
        raise NotFound(f'topic {topic} not found')
    return types()[0]


def _qos_text(profile) -> str:
    def policy(value):
        return value.name.lower()
    return (f'Reliability: {policy(profile.reliability)}, History (Depth): '
            f'{policy(profile.history)} ({profile.depth}), Durability: '
            f'{policy(profile.durability)}, Lifespan: {profile.lifespan.nanoseconds} ns, '
            f'Deadline: {profile.deadline.nanoseconds} ns, Liveliness: '
            f'{policy(profile.liveliness)}')


def _info(session, topic: str, msgtype: str, verbose: bool) -> int:
    def named():
        return all(not info.node_name.startswith('_NODE_NAME_UNKNOWN')
                   for info in session.node.get_publishers_info_by_topic(topic)
                   + session.node.get_subscriptions_info_by_topic(topic))
    session.spin_until(named, 2.0)
    pubs = session.node.get_publishers_info_by_topic(topic)
    subs = [s for s in session.node.get_subscriptions_info_by_topic(topic)
            if not s.node_name.startswith('_iwip_cli_')]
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
    pubs = session.node.get_publishers_info_by_topic(topic)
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
            session.executor.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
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
    # A deep queue: a CLI process descheduled for a while loses no sample it should count.
    session.node.create_subscription(message_class(msgtype), topic, on_message,
                                     _subscription_qos(session, topic, 10000), raw=True)
    end = math.inf if args.duration is None else time.monotonic() + args.duration
    report = time.monotonic() + 1.0
    try:
        while time.monotonic() < end:
            session.executor.spin_once(timeout_sec=0.01)
            if time.monotonic() >= report:
                report += 1.0
                del stamps[:-args.window - 1]
                stats = hz_statistics(stamps, args.window)
                print(hz_lines(stats) if stats else 'no new messages', flush=True)
    except KeyboardInterrupt:
        pass
    return 0
