"""
``iwip bag info BAG`` and ``iwip bag play BAG``: the ``ros2 bag`` verbs on the pip route.

``info`` prints the fields of ``ros2 bag info`` (files, size, storage, distro, duration,
start, end, messages, and per topic type, count, serialisation format) plus each topic's
offered QoS. ``play`` publishes the recorded serialised messages as they are (no
deserialisation), with the first offered reliability and durability of each topic (keep
last, depth at least 1000), at the recorded pace divided by ``--rate``; a player that
falls behind (descheduled) slips its schedule instead of bursting, since a burst would
overflow the nodes' depth-10 queues. ``--clock`` publishes ``/clock`` with the bag time
of each message before it, so nodes with ``use_sim_time`` follow the bag.

Nothing is lost to discovery: before the first message, ``play`` lets discovery settle and
waits until each of its publishers has matched every subscription of its topic already in
the graph (at most ``--timeout`` s; a subscription still unmatched then, such as one of an
incompatible QoS, is named in a warning); ``--wait-for-subscribers`` also waits for topics
that have none yet. At the end it keeps its publishers until every reliable subscription
has acknowledged every message (at most ``--timeout`` s, else exit 1).
"""
import time

from ..cli import UsageError
from ...contract.topics import CLOCK, DATA_DEPTH
from ...recording.bag_summary import messages, qos_text, summarize


def add_arguments(parser):
    """Declare ``iwip bag info|play``."""
    parser.add_argument('verb', choices=('info', 'play'))
    parser.add_argument('bag', help='rosbag2 directory')
    parser.add_argument('--rate', type=float, default=1.0, help='play: speed factor')
    parser.add_argument('--clock', action='store_true', help='play: publish /clock')
    parser.add_argument('--topics', nargs='+', help='play: only these topics')
    parser.add_argument('--loop', action='store_true', help='play: start over at the end')
    parser.add_argument('--start-offset', type=float, default=0.0,
                        help='play: skip this many seconds from the start')
    parser.add_argument('--delay', type=float, default=0.0,
                        help='play: wait this many seconds after creating the publishers '
                             '(discovery)')
    parser.add_argument('--wait-for-subscribers', type=float, metavar='TIMEOUT',
                        help='play: first wait (at most TIMEOUT s) until every topic has a '
                             'matched subscription, so that no first message is lost')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='play: wait at most this many seconds for discovery, for the '
                             'subscriptions already there to match, and for their '
                             'acknowledgements at the end (default 10)')


def _size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024


def _time(ns: int) -> str:
    sec, nsec = divmod(ns, 1_000_000_000)
    text = time.strftime('%b %e %Y %H:%M:%S', time.localtime(sec))
    return f'{text}.{nsec:09d} ({sec}.{nsec:09d})'


def info_text(summary) -> str:
    """Return the ``ros2 bag info`` text of a ``BagSummary`` (QoS added to each topic)."""
    topics = [f'Topic: {t.name} | Type: {t.msgtype} | Count: {t.count} | Serialization '
              f'Format: {t.serialization_format} | QoS: '
              f'{"; ".join(qos_text(q) for q in t.qos) or "none"}' for t in summary.topics]
    lines = [
        f'Files:             {", ".join(summary.files)}',
        f'Bag size:          {_size(summary.size)}',
        f'Storage id:        {summary.storage}',
        f'ROS Distro:        {summary.ros_distro}',
        f'Duration:          {summary.duration_ns / 1e9:.9f}s',
        f'Start:             {_time(summary.start_ns)}',
        f'End:               {_time(summary.end_ns)}',
        f'Messages:          {summary.message_count}',
        'Topic information: ' + ('\n' + ' ' * 19).join(topics),
    ]
    return '\n'.join(lines)


def run(args) -> int:
    """Run ``info`` or ``play``."""
    if args.verb == 'info':
        print(info_text(summarize(args.bag)))
        return 0
    if not args.rate > 0.0:
        raise UsageError(f'--rate must be > 0, got {args.rate}')
    if args.start_offset < 0.0 or args.delay < 0.0 or not args.timeout > 0.0:
        raise UsageError('--start-offset and --delay must be >= 0, --timeout > 0')
    topics = None if not args.topics else {t if t.startswith('/') else '/' + t
                                           for t in args.topics}
    summary = summarize(args.bag)    # a broken bag fails here, before any publisher exists
    missing = sorted((topics or set()) - {t.name for t in summary.topics})
    if missing:
        raise UsageError(f'{args.bag}: no topic {missing[0]} in the bag (it has '
                         f'{", ".join(t.name for t in summary.topics)})')
    return play(args.bag, args.rate, args.clock, topics, args.loop,
                int(round(args.start_offset * 1e9)), args.delay, args.wait_for_subscribers,
                args.timeout)


def _qos(offered):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DATA_DEPTH)
    if offered:
        first = offered[0]
        reliability, durability = first.reliability.value, first.durability.value
        if reliability in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
            profile.reliability = ReliabilityPolicy(reliability)
        if durability in (DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE):
            profile.durability = DurabilityPolicy(durability)
        profile.depth = max(int(first.depth), DATA_DEPTH)
    return profile


def play(bag, rate: float, clock: bool, topics, loop: bool, start_offset_ns: int,
         delay: float, wait_for_subscribers: float = None, timeout: float = 10.0) -> int:
    """Publish the bag's messages in real time / ``rate``; return the exit code."""
    import sys
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from .graph import message_class
    from ..helpers.ros_session import RosSession
    with RosSession() as session:
        publishers = {}
        clock_pub = session.node.create_publisher(
            Clock, CLOCK.name, QoSProfile(depth=CLOCK.depth)) if clock else None
        for topic in (t for t in summarize(bag).topics
                      if topics is None or t.name in topics):
            if clock and topic.name == CLOCK.name:
                continue
            publishers[topic.name] = session.node.create_publisher(
                message_class(topic.msgtype), topic.name, _qos(topic.qos))
        every = dict(publishers, **({CLOCK.name: clock_pub} if clock_pub else {}))
        if wait_for_subscribers is not None:
            def matched():
                return all(p.get_subscription_count() > 0 for p in publishers.values())
            if not session.spin_until(matched, wait_for_subscribers):
                lonely = [t for t, p in publishers.items() if not p.get_subscription_count()]
                raise UsageError(f'no subscriber matched {", ".join(lonely)} within '
                                 f'{wait_for_subscribers:g} s')
        session.settle(timeout=timeout)
        unmatched = _wait_for_matches(session, every, timeout)
        if unmatched:
            print(f'iwip bag play: warning: not every subscription of {", ".join(unmatched)} '
                  f'matched within {timeout:g} s (incompatible QoS?)', file=sys.stderr)
        session.spin(delay)
        total = 0
        try:
            while True:
                total += _play_once(bag, rate, topics, start_offset_ns, publishers, clock_pub)
                if not loop:
                    break
        except KeyboardInterrupt:
            pass
        # Keep the publishers until the reliable subscriptions have every message.
        end = Duration(nanoseconds=int(timeout * 1e9))
        unacked = [t for t, p in every.items() if not p.wait_for_all_acked(end)]
        print(f'played {total} messages')
        if unacked:
            print(f'iwip bag play: {", ".join(unacked)}: not acknowledged by every '
                  f'subscription within {timeout:g} s', file=sys.stderr)
            return 1
    return 0


def _wait_for_matches(session, publishers: dict, timeout: float) -> list:
    """Wait until each publisher matched the subscriptions its topic has in the graph."""
    def unmatched():
        return [t for t, p in publishers.items()
                if p.get_subscription_count() < len(session.endpoints(t)[1])]
    session.spin_until(lambda: not unmatched(), timeout)
    return unmatched()


def _play_once(bag, rate, topics, start_offset_ns, publishers, clock_pub) -> int:
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from ..helpers.ros_session import deferred_sigint
    start_wall, first, last_clock, count = time.monotonic(), None, None, 0
    for topic, _, _, stamp, raw in messages(bag, topics, start_offset_ns):
        if topic not in publishers:
            continue
        first = stamp if first is None else first
        wait = start_wall + (stamp - first) * 1e-9 / rate - time.monotonic()
        if wait > 0.0:
            time.sleep(wait)
        else:
            start_wall -= wait        # late (descheduled): slip, rather than burst to catch up
        with deferred_sigint():     # Ctrl-C between messages, never inside a publish
            if clock_pub is not None and (last_clock is None or stamp > last_clock):
                sec, nanosec = divmod(stamp, 1_000_000_000)
                clock_pub.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
                last_clock = stamp
            publishers[topic].publish(raw)
        count += 1
    return count
