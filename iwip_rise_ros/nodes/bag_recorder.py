"""
The ``bag_recorder`` node: record topics into a rosbag2 (metadata v9) with ``rosbags``.

Its parameters are the table ``contract.parameters.RECORDER`` (docs/parameters.md):
``bag_path``, ``storage`` (mcap or sqlite3), ``topics`` (``name`` for a topic of the
contract, ``name:pkg/msg/Type`` for any other; quote it on the command line:
``-p 'topics:=["/chatter:std_msgs/msg/String"]'``), ``qos_depth`` and ``flush_period``
(mcap: how often the pending chunk is written to disk, bounding what a SIGKILL loses;
``iwip recover``; refused with the reason when the installed rosbags is not a tested
one, ``bag_write.flush_support``).

Messages are taken as serialized CDR (raw subscriptions) and written as is. Bag
timestamps: the header stamp of messages that begin with a std_msgs/Header (sim time);
for the others (std_msgs/Float64), the node's ROS clock at reception, which is sim time
from /clock when ``use_sim_time`` is true. Offered QoS profiles are those DDS discovery
reports for the topic's publishers when it first delivers (history ``unknown``, depth 0,
as ``ros2 bag record`` writes them), else the subscription's. SIGINT and SIGTERM close
the bag: metadata written, all readable, with Jazzy's ``ros_distro`` and mcap
``topic_type_hash`` (``bag_metadata.finish_bag``).

Given a topic whose messages carry a header, the recorder acknowledges what it wrote: every
``ACK_PERIOD`` s (steady clock) it publishes on ``recorded`` (std_msgs/Header) the latest
header stamp written, frame_id its name; a lockstep plant waits for it
(``contract.lockstep``), so a bag of a lockstep run loses nothing at any loop speed.
The plant holds sample 0 until ``ground_truth/joint_states`` has its subscribers; the
recorder subscribes to that topic last, once DDS has matched every writer the graph shows
on its other topics (at most ``MATCH_TIMEOUT`` s, then with a warning naming the others),
so that a writer matched late (the differentiator's estimates, 0.7 s into a run once) does
not miss the start of the run.

In ``composed --record`` it runs in the loop's process, on its nodes.local_bus: the loop's
1 kHz topics and its acknowledgements go by the bus, not DDS (its readers are sinks,
served to the end of the run), the ground truth is subscribed at once (the bus has no
late match: sample 0 is in the bag without ``ground_truth_subscribers``), and a recording
stopped early (a full disk) ends the run.
"""
import datetime
import errno
import importlib
import os
from pathlib import Path
import signal
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Header

from .local_bus import OnBus
from .parameters import ParameterTable
from ..contract.lockstep import ACK_PERIOD, RECORDED
from ..contract.parameters import RECORDER
from ..contract.stamps import header_stamp_ns
from ..contract.topics import GROUND_TRUTH
from ..recording import bag_format, bag_metadata, bag_write


def message_class(msgtype: str):
    """Import and return the Python class of ``pkg/msg/Type``; ValueError if there is none."""
    package, kind, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'unknown message type {msgtype}') from None


def parse_topics(entries) -> dict:
    """Map ``name`` / ``name:pkg/msg/Type`` entries to {name: type}; ValueError if unknown."""
    topics = {}
    for entry in entries:
        name, _, msgtype = entry.partition(':')
        msgtype = msgtype or bag_format.DEFAULT_TOPICS.get(name.lstrip('/'))
        if not msgtype or msgtype.count('/') != 2:
            raise ValueError(f'topic {entry!r}: give its type as name:pkg/msg/Type')
        topics[name] = msgtype
    return topics


def bag_qos(profile):
    """Convert an rclpy ``QoSProfile`` to a rosbags ``Qos``."""
    return bag_write.qos(profile.depth, int(profile.history), int(profile.reliability),
                         int(profile.durability), profile.deadline.nanoseconds,
                         profile.lifespan.nanoseconds, int(profile.liveliness),
                         profile.liveliness_lease_duration.nanoseconds,
                         profile.avoid_ros_namespace_conventions)


class BagRecorder(OnBus, Node):
    """Subscribe to the topics and write every message into the bag."""

    BUS_SINK = True     # on a bus: it publishes nothing the loop reads but its acks

    def __init__(self, **kwargs):
        """Declare the parameters, open the bag and subscribe."""
        super().__init__('bag_recorder', **kwargs)
        v = ParameterTable(self, RECORDER, dict, lambda values: None).values
        stamp = datetime.datetime.now().strftime('%Y_%m_%d-%H_%M_%S')
        path = v['bag_path'] or f'rosbag2_{stamp}'
        storage, depth, flush_period = v['storage'], v['qos_depth'], v['flush_period']
        topics = parse_topics(v['topics'])
        self.qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                              reliability=ReliabilityPolicy.RELIABLE)
        self.path = Path(path)
        if self.path.exists():
            raise bag_format.BagError(f'{self.path} exists already; not overwriting it')
        self.store = bag_format.typestore()
        self.types = {}
        self.connections = {}
        self.counts = {}
        self.written = None        # the latest header stamp written [ns]
        stamped = False
        self.subscriptions_by_topic = {}
        self.deferred = None        # (topic, class, callback) of the ground truth, if held
        for name, msgtype in topics.items():
            cls = message_class(msgtype)
            if msgtype not in self.store.types:
                raise ValueError(f'{msgtype} is not in the rosbags Jazzy type store')
            fields = list(cls.get_fields_and_field_types().items())
            has_header = bool(fields) and fields[0] == ('header', 'std_msgs/Header')
            topic = self.resolve_topic_name(name)
            self.types[topic] = msgtype
            self.counts[topic] = 0
            stamped = stamped or has_header
            callback = self._callback(topic, msgtype, has_header)
            if topic == self.resolve_topic_name(GROUND_TRUTH.name) and len(topics) > 1 \
                    and not self.bus_serves(name):      # the bus matches at once
                self.deferred = (topic, cls, callback)
            else:
                self.subscriptions_by_topic[topic] = self.create_subscription(
                    cls, name, callback, self.qos, raw=True)    # as named: a bus serves it
        if self.deferred:
            self.match_deadline = time.monotonic() + self.MATCH_TIMEOUT
            self.match_timer = self.create_timer(self.MATCH_POLL, self._subscribe_deferred,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        if storage == 'mcap' and flush_period > 0.0:
            reason = bag_write.flush_support()
            if reason:
                raise ValueError(f'flush_period: cannot flush mcap chunks: {reason}; '
                                 'set flush_period:=0.0 to record without flushing')
            self.create_timer(flush_period, self.flush,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        if stamped:
            self.acked = None
            self.ack_pub = self.create_publisher(Header, RECORDED.name, RECORDED.depth)
            self.create_timer(ACK_PERIOD, self._acknowledge,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.opened_ns = time.time_ns()
        self.writer = bag_write.open_writer(self.path, storage)
        self.stopped = ''           # why recording stopped early (a full disk), '' if not
        self.get_logger().info(f'recording {len(topics)} topics into {self.path} ({storage})')

    MATCH_TIMEOUT = 10.0    # s (wall) to match the writers before the ground truth anyway
    MATCH_POLL = 0.02       # s (wall)

    def unmatched(self) -> list:
        """Return the recorded topics with writers in the graph that DDS has not matched."""
        return [topic for topic, sub in self.subscriptions_by_topic.items()
                if sub.get_publisher_count() < self.count_publishers(topic)]

    def _subscribe_deferred(self):
        """Subscribe to the ground truth once its writer is there and the others matched."""
        topic, cls, callback = self.deferred
        missing = self.unmatched()
        if time.monotonic() <= self.match_deadline and (
                self.count_publishers(topic) == 0 or missing):
            return
        if missing:
            self.get_logger().warning(
                f'writers of {", ".join(missing)} still not matched after '
                f'{self.MATCH_TIMEOUT:g} s: recording {topic} anyway (the start of those '
                'topics may be missing)')
        self.match_timer.cancel()
        self.subscriptions_by_topic[topic] = self.create_subscription(
            cls, topic, callback, self.qos, raw=True)
        self.deferred = None

    def _callback(self, topic: str, msgtype: str, has_header: bool):
        def record(raw):
            if has_header:
                stamp = header_stamp_ns(raw)
                if self.write(topic, msgtype, stamp, raw) and (self.written or 0) < stamp:
                    self.written = stamp
            else:
                self.write(topic, msgtype, self.get_clock().now().nanoseconds, raw)
        return record

    def _acknowledge(self):
        """Publish the latest header stamp written, when it changed (0 until one is)."""
        if self.acked is not None and self.written == self.acked:
            return
        self.acked = self.written
        msg = Header(frame_id=self.get_fully_qualified_name())
        msg.stamp.sec, msg.stamp.nanosec = divmod(self.written or 0, 1_000_000_000)
        self.ack_pub.publish(msg)

    def write(self, topic: str, msgtype: str, stamp: int, raw: bytes) -> bool:
        """
        Write one serialized message (registering its topic on first use); True if written.

        Every ``SPACE_CHECK`` messages the free space is checked: under ``RESERVE`` bytes
        (a pending chunk of up to 1 MiB, the summary and metadata.yaml must still fit), recording
        stops and main() closes the bag; an ENOSPC from the writer stops it too.
        """
        if self.stopped:
            return False
        total = sum(self.counts.values())
        if total % self.SPACE_CHECK == 0:
            stat = os.statvfs(self.path)
            free = stat.f_bavail * stat.f_frsize
            if free < self.RESERVE:
                return self._stop(f'{self.path}: disk nearly full ({free / 2**20:.1f} MiB '
                                  'free)')
        conn = self.connections.get(topic)
        try:
            if conn is None:
                conn = self.connections[topic] = self._connect(topic, msgtype)
            self.writer.write(conn, stamp, raw)
        except OSError as exc:
            if exc.errno != errno.ENOSPC:
                raise
            return self._stop(f'{self.path}: no space left on device')
        self.counts[topic] += 1
        return True

    SPACE_CHECK = 20
    RESERVE = 4 * 2**20

    def _stop(self, reason: str) -> bool:
        self.stopped = reason
        if self._bus is not None:   # in the loop's process: the run ends with its record
            self.get_logger().error(f'{reason}: stopped recording; ending the run')
            self.context.try_shutdown()
        return False

    def _connect(self, topic: str, msgtype: str, graph: bool = True):
        offered = [bag_qos(info.qos_profile)
                   for info in (self.get_publishers_info_by_topic(topic) if graph else ())]
        return bag_write.add_topic(self.writer, topic, msgtype, offered or [bag_qos(self.qos)],
                                   self.store)

    def flush(self) -> None:
        """Write the pending mcap chunk to disk (not once the recorder stopped)."""
        if not self.stopped:
            bag_write.flush_mcap(self.writer)

    def close(self) -> int:
        """
        Register topics that never delivered, write metadata, close; return the count.

        Runs after shutdown too (no graph then): those topics get the subscription's QoS.
        """
        for topic, msgtype in self.types.items():
            if topic not in self.connections:
                self.connections[topic] = self._connect(topic, msgtype, graph=False)
        self.writer.close()
        bag_metadata.finish_bag(self.path, self.opened_ns)
        return sum(self.counts.values())


def main(args=None) -> int:
    """
    Run the recorder until SIGINT, SIGTERM or shutdown, then close the bag.

    The signal handlers only raise a flag that the spin loop checks every 0.1 s: an
    exception raised inside a write (KeyboardInterrupt) would corrupt the pending chunk.
    """
    stop = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda number, frame: stop.append(number))
    node, code = None, 0
    try:
        node = BagRecorder()
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop and not node.stopped:  # spin() busy-waits
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    except ValueError as exc:  # a bad parameter or an existing bag (bag_format.BagError)
        print(f'bag_recorder: {exc}', file=sys.stderr)
        code = 2
    except OSError as exc:     # a read-only or missing output directory
        print(f'bag_recorder: cannot write {exc.filename or ""}: {exc.strerror or exc}',
              file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            code = close_and_report(node) or code
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def close_and_report(node) -> int:
    """Close the bag (metadata for what was written); print one line; return 1 on trouble."""
    try:
        total = node.close()
    except OSError as exc:
        print(f'bag_recorder: could not close {node.path}: {exc.strerror or exc}',
              file=sys.stderr)
        return 1
    if node.stopped:
        print(f'bag_recorder: {node.stopped}: stopped recording; closed the bag with the '
              f'{total} messages written', file=sys.stderr)
        return 1
    print(f'bag_recorder: closed {node.path}: {total} messages', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
