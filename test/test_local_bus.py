"""
nodes.local_bus, ROS-free: the in-process hand-off of ``composed`` (no rclpy context).

What each kind of local reader gets of each kind of message, in publication order; a
reader taken off, a drain that runs out of time, a loop that catches up past the plant's
deadline, a reader that publishes (no recursion), the outside writers, and the node
mixin's routing by topic. The composed executable over DDS is in test_nodes, test_switch
and test_bag_completeness.
"""
from iwip_rise_ros.contract.joint_state_cdr import decode, encode
from iwip_rise_ros.nodes.local_bus import (LOCAL_TOPICS, LocalBus, LocalPublisher, OnBus,
                                           RECORDER_TOPICS)
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

FOREVER = 2 ** 62   # ns: a drain that never runs out of time
RAW = encode(5_000_000, ('pendulum_joint', 'wheel_joint'), (0.1, 0.2), (0.3, 0.4), (0.0, 1.5))
EFFORT = Float64(data=1.25)


class FakePublisher:
    """Stands in for an rclpy publisher: keeps what it was given."""

    def __init__(self):
        """Start with nothing published."""
        self.sent = []

    def publish(self, msg):
        """Keep ``msg``."""
        self.sent.append(msg)

    def get_subscription_count(self) -> int:
        """Return a count, as rclpy's does."""
        return 3


def _as_fields(msg):
    """Return a delivered JointState (bytes or typed) as comparable fields."""
    if isinstance(msg, bytes):
        msg = decode(msg)
        return msg.stamp_ns, msg.name, msg.position, msg.velocity, msg.effort
    return (msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec, tuple(msg.name),
            tuple(msg.position), tuple(msg.velocity), tuple(msg.effort))


@pytest.mark.parametrize('published, publisher_type, reader_type, raw, expected', [
    (EFFORT, Float64, Float64, False, EFFORT),                         # the same message
    (EFFORT, Float64, Float64, True, serialize_message(EFFORT)),       # its CDR bytes
    (EFFORT, Float64, JointState, False, None),                        # another type: none
    (RAW, JointState, JointState, True, RAW),                          # the bytes as sent
    (RAW, JointState, JointState, False, _as_fields(RAW)),             # deserialized
    (RAW, JointState, Float64, True, None),
])
def test_a_reader_gets_a_message_of_its_type_in_the_form_it_asked_for(
        published, publisher_type, reader_type, raw, expected):
    """A raw reader gets bytes, a typed one a message, a reader of another type nothing."""
    bus, got = LocalBus(), []
    bus.subscribe('/t', reader_type, got.append, raw)
    bus.post('/t', publisher_type, published)
    bus.drain(FOREVER)
    if expected is None:
        assert got == []
    elif reader_type is JointState and not raw:
        assert [_as_fields(m) for m in got] == [expected]
    else:
        assert got == [expected] and (raw or got[0] is published)


def test_deliveries_keep_publication_order_across_topics_and_readers():
    """Every reader of a topic, the publisher's own node included, in publication order."""
    bus, got = LocalBus(), []
    for name in ('a', 'b'):
        bus.subscribe('/x', Float64, lambda m, name=name: got.append((name, '/x', m.data)),
                      False)
    bus.subscribe('/y', Float64, lambda m: got.append(('c', '/y', m.data)), False)
    for topic, value in (('/x', 1.0), ('/y', 2.0), ('/x', 3.0), ('/z', 4.0)):
        bus.post(topic, Float64, Float64(data=value))
    bus.drain(FOREVER)
    assert got == [('a', '/x', 1.0), ('b', '/x', 1.0), ('c', '/y', 2.0), ('a', '/x', 3.0),
                   ('b', '/x', 3.0)]
    assert not bus.queue


def test_a_reader_taken_off_gets_nothing_more_not_even_what_was_queued():
    """Unsubscribing drops the reader's queued messages; a second time is refused."""
    bus, kept, gone = LocalBus(), [], []
    bus.subscribe('/x', Float64, kept.append, False)
    reader = bus.subscribe('/x', Float64, gone.append, False)
    bus.post('/x', Float64, EFFORT)
    assert bus.unsubscribe(reader) is True and bus.unsubscribe(reader) is False
    bus.post('/x', Float64, EFFORT)
    bus.drain(FOREVER)
    assert kept == [EFFORT, EFFORT] and gone == []


@pytest.mark.parametrize('depth, expected', [
    (None, [0.0, 1.0, 2.0, 3.0, 4.0]),      # KEEP_ALL
    (10, [0.0, 1.0, 2.0, 3.0, 4.0]),
    (2, [3.0, 4.0]),                       # KEEP_LAST 2: the oldest lost
    (1, [4.0]),
])
def test_a_reader_behind_keeps_the_last_depth_messages_as_dds_would(depth, expected):
    """Five messages queued before a drain: a reader of depth d gets the last d of them."""
    bus, shallow, full = LocalBus(), [], []
    bus.subscribe('/x', Float64, lambda m: shallow.append(m.data), False, depth)
    bus.subscribe('/x', Float64, lambda m: full.append(m.data), False)
    for value in range(5):
        bus.post('/x', Float64, Float64(data=float(value)))
    bus.drain(FOREVER)
    assert shallow == expected and full == [0.0, 1.0, 2.0, 3.0, 4.0]
    bus.post('/x', Float64, Float64(data=5.0))
    bus.drain(FOREVER)
    assert shallow == expected + [5.0] and not bus.queue


def test_a_drain_out_of_time_leaves_the_queue_for_the_next():
    """drain(until) delivers nothing once ``until`` has passed; the messages wait."""
    bus, got = LocalBus(), []
    bus.subscribe('/x', Float64, got.append, False)
    bus.post('/x', Float64, EFFORT)
    bus.drain(0)
    assert got == [] and len(bus.queue) == 1
    bus.drain(FOREVER)
    assert got == [EFFORT]


@pytest.mark.parametrize('depth, sink, catch_up_at', [
    (10, False, 5),         # SUBSCRIPTION_DEPTH: behind at 5 queued, 5 before a loss
    (100, False, 50),
    (3, False, 2),
    (2, False, 2),          # at least 2
    (1, False, None),       # depth 1: pending, never behind
    (None, False, None),    # KEEP_ALL loses nothing
    (10, True, None),       # a sink never holds up the plant
])
def test_a_loop_reader_is_behind_at_half_its_depth(depth, sink, catch_up_at):
    """catch_up_at: the queued messages at which the loop catches up before the plant."""
    bus = LocalBus()
    assert bus.subscribe('/x', Float64, print, False, depth, sink).catch_up_at == catch_up_at


@pytest.mark.parametrize('posts, behind, delivered', [
    (4, False, 0),      # 4 of 10 queued: the plant's deadline holds
    (5, True, 5),       # half the depth: the loop's backlog goes past the deadline
    (12, True, 10),     # too late for 2 of them: the oldest lost as before
])
def test_a_drain_past_the_deadline_only_while_the_loop_is_behind(posts, behind, delivered):
    """drain(until passed, catch_up later) serves a behind loop to the end; no sink."""
    bus, got, sunk = LocalBus(), [], []
    bus.subscribe('/x', Float64, got.append, False, 10)
    bus.subscribe('/x', Float64, sunk.append, False, 10, sink=True)
    for value in range(posts):
        bus.post('/x', Float64, Float64(data=float(value)))
    assert bus.behind == behind
    bus.drain(0, FOREVER)
    assert len(got) == delivered and sunk == [] and not bus.behind
    bus.drain(0)                # nothing behind: the deadline holds again
    assert len(got) == delivered
    bus.drain(FOREVER)
    assert len(got) == min(posts, 10) and len(sunk) == min(posts, 10) and not bus.pending()


def test_a_reader_that_publishes_is_answered_after_it_returns_not_inside_it():
    """A loop (effort -> sample -> effort ...) queues each hand-off: no recursion."""
    bus, depth, trace = LocalBus(), [0], []
    publisher = LocalPublisher(FakePublisher(), bus, '/loop', Float64)

    def on_message(msg):
        depth[0] += 1
        trace.append((msg.data, depth[0]))
        if msg.data < 5:
            publisher.publish(Float64(data=msg.data + 1))
        depth[0] -= 1
    bus.subscribe('/loop', Float64, on_message, False)
    publisher.publish(Float64(data=0.0))
    bus.drain(FOREVER)
    assert trace == [(float(k), 1) for k in range(6)]
    assert [m.data for m in publisher.publisher.sent] == [float(k) for k in range(6)]


def test_a_local_publisher_publishes_for_outside_readers_too():
    """Every message goes to the rclpy publisher as well; its other attributes pass through."""
    bus, got = LocalBus(), []
    bus.subscribe('/x', Float64, got.append, False)
    inner = FakePublisher()
    publisher = bus.publisher(inner, '/x', Float64)
    publisher.publish(EFFORT)
    bus.drain(FOREVER)
    assert inner.sent == [EFFORT] and got == [EFFORT]
    assert publisher.get_subscription_count() == 3 + 1 and bus.writers == {'/x': 1}
    assert bus.readers['/x'][0].get_publisher_count() == 1
    bus.unpublish(publisher)
    assert bus.writers == {'/x': 0}


def test_a_publishers_readers_are_dds_readers_and_local_readers_of_its_type():
    """get_subscription_count: DDS's (3 here) and the bus's readers of its topic and type."""
    bus = LocalBus()
    publisher = bus.publisher(FakePublisher(), '/x', Float64)
    counts = [publisher.get_subscription_count()]
    for reader_type in (Float64, JointState, Float64):
        bus.subscribe('/x', reader_type, print, False)
        counts.append(publisher.get_subscription_count())
    assert counts == [3, 4, 4, 5]


@pytest.mark.parametrize('reader_sink, expected', [(True, [1.0, 2.0]), (False, [])])
def test_once_the_loop_stopped_the_sinks_get_what_was_queued_and_the_rest_is_dropped(
        reader_sink, expected):
    """flush_sinks: a recorder gets the last samples; a controller, nothing more."""
    bus, got, other = LocalBus(), [], []
    bus.subscribe('/x', Float64, lambda m: got.append(m.data), False, sink=reader_sink)
    bus.subscribe('/x', Float64, lambda m: other.append(m.data), False, sink=not reader_sink)
    publisher = bus.publisher(FakePublisher(), '/x', Float64)
    for value in (1.0, 2.0):
        publisher.publish(Float64(data=value))
    bus.flush_sinks()
    assert got == expected and other == [1.0, 2.0][:2 - len(expected)] and not bus.pending()
    assert all(not reader.queued for reader in bus.readers['/x'])


def test_the_loops_readers_are_served_before_the_sinks_each_in_publication_order():
    """A recorder behind (sink entries queued first) delays no controller; nor in a slice."""
    bus, order = LocalBus(), []
    bus.subscribe('/x', Float64, lambda m: order.append(('sink', m.data)), False, sink=True)
    bus.subscribe('/x', Float64, lambda m: order.append(('loop', m.data)), False)
    publisher = bus.publisher(FakePublisher(), '/x', Float64)
    for value in (1.0, 2.0):
        publisher.publish(Float64(data=value))
    bus.drain(0)                                    # out of time: nothing
    assert order == [] and bus.pending()
    bus.drain(FOREVER)
    assert order == [('loop', 1.0), ('loop', 2.0), ('sink', 1.0), ('sink', 2.0)]
    assert not bus.pending()


class GraphNode:
    """Answers count_publishers as the ROS graph would."""

    def __init__(self, counts: dict):
        """Take the publishers per topic in the whole graph."""
        self.counts = counts

    def count_publishers(self, topic: str) -> int:
        """Return the graph's publishers of ``topic``."""
        return self.counts.get(topic, 0)


@pytest.mark.parametrize('graph, expected', [
    ({'/effort': 1, '/joint_states': 1}, []),                  # only the local writers
    ({'/effort': 2, '/joint_states': 1}, ['/effort']),         # one more, outside
    ({'/effort': 1, '/joint_states': 3}, ['/joint_states']),
    ({'/effort': 0, '/joint_states': 0}, []),                  # not discovered yet
])
def test_outside_writers_are_the_graphs_writers_beyond_the_local_ones(graph, expected):
    """A local topic with more writers in the graph than in the process is named, once."""
    bus = LocalBus()
    for topic in ('/effort', '/joint_states'):
        bus.subscribe(topic, Float64, lambda m: None, False)
        bus.publisher(FakePublisher(), topic, Float64)
    assert bus.outside_writers(GraphNode(graph)) == expected
    assert bus.outside_writers(GraphNode(graph)) == []


class BaseNode:
    """Stands in for rclpy's Node: the calls OnBus makes of it, recorded."""

    def __init__(self, name):
        """Record the creations and destructions."""
        self.calls = []

    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        """Return a fake publisher; remember the call."""
        self.calls.append(('publisher', topic))
        return FakePublisher()

    def create_subscription(self, msg_type, topic, callback, qos_profile, raw=False, **kwargs):
        """Return a token for a DDS subscription; remember the call."""
        self.calls.append(('subscription', topic, raw))
        return ('dds', topic)

    def destroy_publisher(self, publisher) -> bool:
        """Remember the call."""
        self.calls.append(('destroy publisher', type(publisher).__name__))
        return True

    def destroy_subscription(self, subscription) -> bool:
        """Remember the call."""
        self.calls.append(('destroy subscription', subscription))
        return True

    def resolve_topic_name(self, topic: str) -> str:
        """Expand as a node in namespace /ns would (no remapping)."""
        return topic if topic.startswith('/') else f'/ns/{topic}'


class Node(OnBus, BaseNode):
    """A node on the bus, or not."""


@pytest.mark.parametrize('qos, depth', [
    (10, 10), (QoSProfile(depth=1), 1), (QoSProfile(history=HistoryPolicy.KEEP_ALL), None)])
def test_a_bus_reader_keeps_the_depth_of_its_qos(qos, depth):
    """The depth of a history depth or a KEEP_LAST profile; a KEEP_ALL one keeps all."""
    node = Node('n', bus=LocalBus())
    assert node.create_subscription(Float64, 'effort', print, qos).depth == depth


@pytest.mark.parametrize('topic', sorted(LOCAL_TOPICS) + ['ground_truth/joint_states'])
def test_on_a_bus_the_loop_topics_go_through_it_and_the_others_through_dds(topic):
    """On the bus: the loop topics are bus readers and wrapped writers, the rest DDS's."""
    bus = LocalBus()
    node = Node('n', bus=bus)
    publisher = node.create_publisher(Float64, topic, 10)
    subscription = node.create_subscription(Float64, topic, lambda m: None, 10, raw=True)
    resolved = node.resolve_topic_name(topic)
    local = topic in LOCAL_TOPICS
    assert isinstance(publisher, LocalPublisher) is local
    assert (subscription == ('dds', topic)) is not local
    assert node.calls == [('publisher', topic)] + ([] if local else [('subscription', topic,
                                                                      True)])
    if local:
        assert publisher.topic_name == resolved and bus.readers[resolved] == [subscription]
    node.destroy_subscription(subscription)
    node.destroy_publisher(publisher)
    assert node.calls[-1] == ('destroy publisher', 'FakePublisher')
    assert bus.readers.get(resolved, []) == [] and bus.writers.get(resolved, 0) == 0


@pytest.mark.parametrize('topics, served', [
    (LOCAL_TOPICS, False),                      # composed
    (LOCAL_TOPICS | RECORDER_TOPICS, True),     # composed --record
])
def test_the_recorders_topics_go_by_the_bus_only_with_the_recorder_in_process(topics,
                                                                              served):
    """The ground truth, disturbance and acknowledgements: on the bus with --record."""
    bus = LocalBus(topics)
    node = Node('n', bus=bus)
    for topic in ('ground_truth/joint_states', 'disturbance', 'recorded'):
        subscription = node.create_subscription(Float64, topic, print, 10)
        assert (subscription != ('dds', topic)) is served, topic


class Recorder(OnBus, BaseNode):
    """A node that only records: its bus readers are sinks."""

    BUS_SINK = True


def test_a_recording_nodes_bus_readers_are_sinks_and_the_others_are_not():
    """Every reader a node makes on the bus has its BUS_SINK (OnBus)."""
    bus = LocalBus()
    assert Recorder('r', bus=bus).create_subscription(Float64, 'effort', print, 10).sink
    assert not Node('n', bus=bus).create_subscription(Float64, 'effort', print, 10).sink


def test_without_a_bus_every_topic_goes_through_dds():
    """A node made without ``bus`` (a process of its own) is rclpy's as it was."""
    node = Node('n')
    publisher = node.create_publisher(Float64, 'effort', 10)
    assert isinstance(publisher, FakePublisher)
    assert node.create_subscription(Float64, 'effort', print, 10) == ('dds', 'effort')
