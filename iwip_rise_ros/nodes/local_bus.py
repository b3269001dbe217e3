"""
The in-process hand-off of ``composed``: its nodes hear one another without DDS.

rclpy has no intra-process transport: a message between two nodes of one process goes
through DDS and one executor wake-up per reader (issue 22's profile: 8 a cycle in composed
lockstep). The nodes on a :class:`LocalBus` still publish every message, so the topics
keep their contract for outside readers; their own subscriptions of the loop topics
(``LOCAL_TOPICS``: /clock, joint_states, estimated_joint_states, effort, controller_state,
by resolved name, after remapping) are served from the bus instead, in publication order,
from the spin loop (:func:`runtime.spin`), as DDS would: to every reader of the topic and
type, the publishing node included, each keeping the last ``depth`` of its subscription's
QoS (KEEP_LAST: a reader that falls behind loses the oldest, so that it answers fresh
samples rather than a growing backlog). Before it comes to that, the loop catches up: once
a reader of the loop holds half its depth (``catch_up_at``), the loop's deliveries go on
past the plant's next deadline, and the plant steps late instead (issue 22: on two busy
cores the differentiator lost samples in bursts, 1-57 in a minute). A writer of those
topics outside the process is not heard, and is warned about
(:meth:`LocalBus.outside_writers`). With the recorder in the process (``composed
--record``) the bus serves ``RECORDER_TOPICS`` too, and its readers are sinks: served after
the loop's readers, so that a recorder behind never delays a controller, and to the end:
what is queued for them when the loop stops is still delivered
(:meth:`LocalBus.flush_sinks`), so that the bag has the last samples.
"""
from collections import deque
import time

from rclpy.qos import HistoryPolicy
from rclpy.serialization import deserialize_message, serialize_message

from ..contract import lockstep
from ..contract.topics import (CLOCK, CONTROLLER_STATE, DISTURBANCE, EFFORT,
                               ESTIMATED_JOINT_STATES, GROUND_TRUTH, JOINT_STATES)

LOCAL_TOPICS = frozenset(t.name for t in (CLOCK, JOINT_STATES, ESTIMATED_JOINT_STATES, EFFORT,
                                          CONTROLLER_STATE))
# Read in process only by a recorder there: the plant's other 1 kHz topics, its acks.
RECORDER_TOPICS = frozenset(t.name for t in (GROUND_TRUTH, DISTURBANCE, lockstep.RECORDED))


class LocalSubscription:
    """A subscription served by the bus: the callback, its type, raw (CDR bytes) or typed."""

    def __init__(self, bus: 'LocalBus', topic_name: str, msg_type, callback, raw: bool,
                 depth: int = None, sink: bool = False):
        """
        Read ``topic_name`` (resolved) of ``msg_type``; ``raw``: the callback takes bytes.

        ``depth``: the messages kept for it at most (None: all, KEEP_ALL). ``sink``: a
        reader that publishes nothing (a recorder), served to the end.
        """
        self.bus = bus
        self.topic_name = topic_name
        self.msg_type = msg_type
        self.callback = callback
        self.raw = raw
        self.depth = depth
        self.sink = sink
        self.queued = deque()   # its entries of the bus's queue, oldest first
        # Queued messages at which the loop is behind: half the depth, at least 2 (a
        # reader of depth 1 is never behind, only pending); none for a sink or KEEP_ALL.
        self.catch_up_at = None if sink or depth is None or depth < 2 else max(2, depth // 2)

    def get_publisher_count(self) -> int:
        """Return the writers it hears: the local ones of its topic, as rclpy's would."""
        return self.bus.writers.get(self.topic_name, 0)

    def deliver(self, msg):
        """Call the callback with ``msg`` (bytes or a message) in the form it asked for."""
        if isinstance(msg, bytes):
            self.callback(msg if self.raw else deserialize_message(msg, self.msg_type))
        else:
            self.callback(serialize_message(msg) if self.raw else msg)


class LocalPublisher:
    """An rclpy publisher whose messages also go to the bus's readers of its topic."""

    def __init__(self, publisher, bus: 'LocalBus', topic_name: str, msg_type):
        """Wrap ``publisher`` of ``msg_type`` on ``topic_name`` (resolved)."""
        self.publisher = publisher
        self.bus = bus
        self.topic_name = topic_name
        self.msg_type = msg_type

    def publish(self, msg):
        """Publish ``msg`` (a message or its CDR bytes) to DDS and to the local readers."""
        self.publisher.publish(msg)
        self.bus.post(self.topic_name, self.msg_type, msg)

    def get_subscription_count(self) -> int:
        """Return its readers: DDS's (outside the process) and the bus's of its type."""
        local = sum(reader.msg_type is self.msg_type
                    for reader in self.bus.readers.get(self.topic_name, ()))
        return self.publisher.get_subscription_count() + local

    def __getattr__(self, name):
        """Return the rclpy publisher's attribute (wait_for_all_acked, ...)."""
        return getattr(self.publisher, name)


class LocalBus:
    """The queue of local deliveries, and the readers and writers of each local topic."""

    def __init__(self, topics=LOCAL_TOPICS):
        """Serve ``topics`` (as nodes name them); no readers, writers or queue yet."""
        self.topics = frozenset(topics)
        self.readers = {}     # resolved topic name -> [LocalSubscription]
        self.writers = {}     # resolved topic name -> number of local publishers
        self.queue = deque()  # [LocalSubscription, message] in publication order; a
        #                       dropped entry's reader is None
        self.sink_queue = deque()   # the same, for the sinks
        self.behind = False   # a loop reader reached its catch_up_at since the queue emptied
        self.warned = set()

    def serves(self, topic: str) -> bool:
        """Return whether ``topic`` (as a node names it, before remapping) goes by the bus."""
        return topic in self.topics

    def subscribe(self, topic_name: str, msg_type, callback, raw: bool,
                  depth: int = None, sink: bool = False) -> LocalSubscription:
        """Add a reader of ``topic_name`` keeping ``depth`` messages; return its handle."""
        subscription = LocalSubscription(self, topic_name, msg_type, callback, raw, depth, sink)
        self.readers.setdefault(topic_name, []).append(subscription)
        return subscription

    def unsubscribe(self, subscription: LocalSubscription) -> bool:
        """Remove a reader; what was queued for it is dropped. Return whether it was there."""
        readers = self.readers.get(subscription.topic_name, [])
        if subscription not in readers:
            return False
        readers.remove(subscription)
        while subscription.queued:
            subscription.queued.popleft()[0] = None
        return True

    def publisher(self, publisher, topic_name: str, msg_type) -> LocalPublisher:
        """Return ``publisher`` wrapped so that its messages also reach the local readers."""
        self.writers[topic_name] = self.writers.get(topic_name, 0) + 1
        return LocalPublisher(publisher, self, topic_name, msg_type)

    def unpublish(self, publisher: LocalPublisher):
        """Count one local writer of its topic less."""
        self.writers[publisher.topic_name] -= 1

    def post(self, topic_name: str, msg_type, msg):
        """
        Queue ``msg`` for every local reader of ``topic_name`` of the same type.

        A reader with ``depth`` messages queued loses its oldest (left in the queue, dead);
        one holding its ``catch_up_at`` puts the bus ``behind``.
        """
        for reader in self.readers.get(topic_name, ()):
            if reader.msg_type is msg_type:     # DDS matches no reader of another type
                entry = [reader, msg]
                queued = reader.queued
                if reader.depth is not None and len(queued) >= reader.depth:
                    queued.popleft()[0] = None
                queued.append(entry)
                (self.sink_queue if reader.sink else self.queue).append(entry)
                if reader.catch_up_at is not None and len(queued) >= reader.catch_up_at:
                    self.behind = True

    def pending(self) -> bool:
        """Return whether anything is queued."""
        return bool(self.queue or self.sink_queue)

    def drain(self, until_ns: int, catch_up_ns: int = None):
        """
        Deliver in order until nothing is queued or ``until_ns``: the loop's, then sinks'.

        While the bus is ``behind``, the loop's go on until ``catch_up_ns`` (if later), and
        the bus is no longer behind once the loop's queue is empty.
        """
        queue = self.queue
        catch_up_ns = until_ns if catch_up_ns is None else max(until_ns, catch_up_ns)
        while queue and time.monotonic_ns() < (catch_up_ns if self.behind else until_ns):
            self._deliver(queue.popleft())
        if not queue:
            self.behind = False
        while self.sink_queue and time.monotonic_ns() < until_ns:
            self._deliver(self.sink_queue.popleft())

    @staticmethod
    def _deliver(entry):
        reader, msg = entry
        if reader is not None:
            reader.queued.popleft()
            reader.deliver(msg)

    def flush_sinks(self):
        """Once the loop stopped: drop what is queued for its readers; serve the sinks."""
        for reader, _ in self.queue:
            if reader is not None:
                reader.queued.clear()
        self.queue.clear()
        self.drain(2 ** 63)

    def outside_writers(self, node) -> list:
        """
        Return the local topics with a writer outside the process, each named once.

        ``node`` asks the ROS graph; a topic is named the first time only.
        """
        found = []
        for topic_name in sorted(self.readers):
            if topic_name not in self.warned and \
                    node.count_publishers(topic_name) > self.writers.get(topic_name, 0):
                self.warned.add(topic_name)
                found.append(topic_name)
        return found


class OnBus:
    """
    Node mixin: with ``bus`` (``composed``), the loop topics go through a :class:`LocalBus`.

    Without one the node's publishers and subscriptions are rclpy's own, unchanged. A node
    that only records sets ``BUS_SINK``: its readers are sinks.
    """

    BUS_SINK = False

    def __init__(self, *args, bus: LocalBus = None, **kwargs):
        """Keep ``bus`` before rclpy's Node is made (its TimeSource subscribes /clock)."""
        self._bus = bus
        super().__init__(*args, **kwargs)

    def bus_serves(self, topic: str) -> bool:
        """Return whether ``topic`` (as the node names it) goes by the node's bus."""
        return self._bus is not None and self._bus.serves(topic)

    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        """Create the rclpy publisher; on the bus, wrapped to reach the local readers too."""
        publisher = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        if not self.bus_serves(topic):
            return publisher
        return self._bus.publisher(publisher, self.resolve_topic_name(topic), msg_type)

    def create_subscription(self, msg_type, topic, callback, qos_profile, *, raw=False,
                            **kwargs):
        """Subscribe through DDS, or, for a loop topic on the bus, through the bus only."""
        if not self.bus_serves(topic):
            return super().create_subscription(msg_type, topic, callback, qos_profile,
                                               raw=raw, **kwargs)
        if isinstance(qos_profile, int):        # a history depth, as rclpy takes it
            depth = qos_profile
        else:
            depth = None if qos_profile.history == HistoryPolicy.KEEP_ALL else qos_profile.depth
        return self._bus.subscribe(self.resolve_topic_name(topic), msg_type, callback, raw,
                                   depth, self.BUS_SINK)

    def destroy_publisher(self, publisher) -> bool:
        """Destroy a publisher, a wrapped one included."""
        if isinstance(publisher, LocalPublisher):
            self._bus.unpublish(publisher)
            publisher = publisher.publisher
        return super().destroy_publisher(publisher)

    def destroy_subscription(self, subscription) -> bool:
        """Destroy a subscription, or take a bus reader off the bus."""
        if isinstance(subscription, LocalSubscription):
            return self._bus.unsubscribe(subscription)
        return super().destroy_subscription(subscription)
