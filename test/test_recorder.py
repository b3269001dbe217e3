"""The bag_recorder node against a test publisher: no loss, metrics, signals, recover."""
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from iwip_rise_ros.contract.stamps import from_seconds
from iwip_rise_ros.contract.topics import JOINTS
from iwip_rise_ros.recording import bag_format, bag_read, recorded_metrics
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64


ROOT = Path(__file__).resolve().parents[1]
# conftest's domain (1 + pid % 100) is the range `iwip experiment` and other test sessions
# on this machine also draw from; exact message counts need a domain nobody else uses.
DOMAIN_ID = 101 + os.getpid() % 131
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                 reliability=ReliabilityPolicy.RELIABLE, deadline=Duration(seconds=100))


@pytest.fixture(scope='module')
def publisher():
    """Make a node (private context) with reliable publishers of the default topics, /clock."""
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    node = rclpy.create_node('iwip_test_publisher', context=context)
    pubs = {topic: node.create_publisher(JointState if msgtype == bag_format.JOINT_STATE
                                         else Float64, topic, QOS)
            for topic, msgtype in bag_format.RUN_TOPICS.items()}
    pubs['/clock'] = node.create_publisher(Clock, '/clock', QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, pubs, executor
    node.destroy_node()
    rclpy.shutdown(context=context)


STARTED = []


def recorded(data) -> dict:
    """Return the message count of every default topic in the bag (0 if absent)."""
    return {topic: data.counts.get(topic, 0) for topic in bag_format.DEFAULT_TOPICS}


def expected(sent: int) -> dict:
    """Every data topic of a run ``sent`` times; the others (no publisher here) none."""
    return {topic: sent if topic in bag_format.RUN_TOPICS else 0
            for topic in bag_format.DEFAULT_TOPICS}


@pytest.fixture(autouse=True)
def no_stray_recorder():
    """Stop any recorder a failed test left running (SIGTERM, then SIGKILL)."""
    yield
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()


def start_recorder(tmp_path, name, *params):
    """
    Start bag_recorder recording tmp_path/name in a child that inherits SIGINT ignored.

    As a background job of a non-interactive shell would: the node installs its own
    handlers, so SIGINT still closes the bag.
    """
    args = [sys.executable, '-m', 'iwip_rise_ros.nodes.bag_recorder', '--ros-args',
            '-p', f'bag_path:={tmp_path / name}', '-p', 'use_sim_time:=true']
    for param in params:
        args += ['-p', param]
    child_env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(DOMAIN_ID))
    proc = subprocess.Popen(args, env=child_env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    STARTED.append(proc)
    return proc


def wait_matched(publisher, proc, timeout=30.0):
    """Wait until the recorder subscribes to every publisher."""
    node, pubs, executor = publisher
    deadline = time.monotonic() + timeout
    while any(pub.get_subscription_count() < 1 for topic, pub in pubs.items()
              if topic != '/clock'):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, 'the recorder never subscribed'
        executor.spin_once(timeout_sec=0.05)


def joint_state(stamp, position, velocity, effort):
    """Build a JointState of both joints."""
    msg = JointState(name=list(JOINTS), position=[float(x) for x in position],
                     velocity=[float(x) for x in velocity], effort=[float(x) for x in effort])
    msg.header.stamp = stamp
    return msg


def publish_rows(publisher, run, rows, rate=1000.0, stop=None):
    """
    Publish ``rows`` of the run on every topic at ``rate`` Hz; return the count a topic.

    ``stop`` (a callable of the row index) ends the loop early when it returns True.
    """
    node, pubs, _ = publisher
    c = run.columns
    start = time.perf_counter()
    sent = 0
    for k in range(rows):
        if stop is not None and stop(k):
            break
        stamp = rclpy.time.Time(nanoseconds=from_seconds(c['t'][k])).to_msg()
        applied = c['torque'][k - 1] if k else 0.0   # as the plant: the torque up to t_k
        pubs['/clock'].publish(Clock(clock=stamp))
        pubs['ground_truth/joint_states'].publish(joint_state(
            stamp, (c['theta1'][k], c['theta2'][k]), (c['theta1_dot'][k], c['theta2_dot'][k]),
            (c['disturbance'][k], applied)))
        pubs['joint_states'].publish(joint_state(
            stamp, (c['theta1_meas'][k], c['theta2'][k]), (np.nan, c['theta2_dot'][k]),
            (np.nan, applied)))
        pubs['estimated_joint_states'].publish(joint_state(
            stamp, (c['theta1_est'][k], c['theta2'][k]),
            (c['theta1_dot_est'][k], c['theta2_dot'][k]), (np.nan, applied)))
        pubs['effort'].publish(Float64(data=float(c['torque'][k])))
        pubs['disturbance'].publish(Float64(data=float(c['disturbance'][k])))
        sent += 1
        delay = start + (k + 1) / rate - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    for pub in pubs.values():
        pub.wait_for_all_acked(Duration(seconds=5))
    return sent


def stop_recorder(proc, sig, timeout=30.0):
    """Send ``sig`` and wait; return (returncode, stderr)."""
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def assert_prefix(data, run, published):
    """Each JointState topic holds the first n published rows, in order, 0 < n <= published."""
    for topic in ('joint_states', 'estimated_joint_states', 'ground_truth/joint_states'):
        n = data.counts[topic]
        assert 0 < n <= published
        np.testing.assert_allclose(data.get(topic).t, run.columns['t'][:n], rtol=0, atol=1e-9)


@pytest.mark.parametrize('storage,sig', [('mcap', signal.SIGINT), ('sqlite3', signal.SIGTERM)])
def test_records_everything_and_metrics_match(tmp_path, publisher, run, storage, sig,
                                              same_metrics):
    """Counts in the bag = counts published at 1 kHz; metrics = in-process to 1e-9."""
    rows = 3000 if storage == 'mcap' else 1000
    proc = start_recorder(tmp_path, 'bag', f'storage:={storage}')
    wait_matched(publisher, proc)
    sent = publish_rows(publisher, run, rows)
    time.sleep(1.0)
    code, err = stop_recorder(proc, sig)
    assert code == 0, err
    data = bag_read.read_bag(tmp_path / 'bag')
    assert data.storage == storage
    assert recorded(data) == expected(sent)
    # The last row read back has no torque sample after it: rows - 1 rows.
    sim = type(run)({k: v[:rows - 1] for k, v in run.columns.items()}, run.fell).metrics()
    same_metrics(recorded_metrics.bag_metrics(data), sim)
    assert sim['samples'] == rows - 1
    # Float64 has no header: stamped with the recorder's clock, which is /clock's sim time.
    dist = data.get('disturbance')
    assert dist.t.min() >= 0.0 and dist.t.max() <= rows * 1e-3 + 0.1
    np.testing.assert_array_equal(dist.value, run.columns['disturbance'][:rows])
    # JointState bag timestamps are the header stamps; QoS offered by the publishers, v9.
    reader = Reader(tmp_path / 'bag')
    reader.open()
    try:
        conn = next(c for c in reader.connections if c.topic == '/ground_truth/joint_states')
        stamps = [stamp for _, stamp, _ in reader.messages(connections=[conn])]
        profile = conn.ext.offered_qos_profiles[0]
    finally:
        reader.close()
    assert stamps == [from_seconds(t) for t in run.columns['t'][:rows]]
    # DDS discovery carries reliability, durability, deadline, not history and depth.
    assert profile.deadline.sec == 100 and profile.reliability.name == 'RELIABLE'
    meta = (tmp_path / 'bag' / 'metadata.yaml').read_text()
    assert 'version: 9' in meta and 'reliability: reliable' in meta


@pytest.mark.parametrize('storage,sig', [('mcap', signal.SIGINT), ('sqlite3', signal.SIGTERM)])
def test_signal_mid_recording_keeps_everything_before_it(tmp_path, publisher, run, storage, sig):
    """A signal while publishing: the bag is readable and holds an unbroken prefix."""
    proc = start_recorder(tmp_path, 'bag', f'storage:={storage}')
    wait_matched(publisher, proc)

    def stop(k):
        if k == 1500:
            proc.send_signal(sig)
        return k > 1500 and proc.poll() is not None

    sent = publish_rows(publisher, run, 3000, stop=stop)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    data = bag_read.read_bag(tmp_path / 'bag')
    assert_prefix(data, run, sent)
    assert data.counts['ground_truth/joint_states'] >= 1000


def test_sigkill_then_recover(tmp_path, publisher, run):
    """After SIGKILL no metadata.yaml exists; recover rebuilds a bag of every flushed message."""
    proc = start_recorder(tmp_path, 'bag', 'flush_period:=0.2')
    wait_matched(publisher, proc)
    sent = publish_rows(publisher, run, 1500)
    time.sleep(1.0)
    proc.kill()
    proc.communicate(timeout=30)
    bag = tmp_path / 'bag'
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(bag_format.BagError):
        bag_read.read_bag(bag)
    result = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'recover', str(bag)],
                            env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert f'recovered {5 * sent} messages' in result.stdout
    data = bag_read.read_bag(bag)
    assert recorded(data) == expected(sent)
    assert_prefix(data, run, sent)


def test_refuses_to_overwrite(tmp_path):
    """An existing bag directory is left alone: exit code 2 and one line on stderr."""
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'bag' / 'keep').write_text('x')
    proc = start_recorder(tmp_path, 'bag')
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert 'exists already' in err and len(err.strip().splitlines()) == 1
    assert [p.name for p in (tmp_path / 'bag').iterdir()] == ['keep']


@pytest.mark.parametrize('namespace', ['', '/composed_test'])
def test_in_process_the_recorder_reads_the_loops_topics_from_the_bus(tmp_path, namespace):
    """``composed --record``: the loop's topics and the acks by the bus, the others by DDS."""
    from iwip_rise_ros.nodes.bag_recorder import BagRecorder, close_and_report
    from iwip_rise_ros.nodes.local_bus import (LOCAL_TOPICS, LocalBus, LocalPublisher,
                                               LocalSubscription, RECORDER_TOPICS)
    from rclpy.parameter import Parameter
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    bus = LocalBus(LOCAL_TOPICS | RECORDER_TOPICS)
    node = BagRecorder(bus=bus, context=context, namespace=namespace, parameter_overrides=[
        Parameter('bag_path', value=str(tmp_path / 'bag'))])
    try:
        on_bus = {topic for topic, sub in node.subscriptions_by_topic.items()
                  if isinstance(sub, LocalSubscription)}
        assert on_bus == {f'{namespace}/{name}' for name in bag_format.DEFAULT_TOPICS
                          if name in bus.topics}
        assert len(on_bus) == 6      # the transition events (not 1 kHz) by DDS
        assert len(node.subscriptions_by_topic) == len(bag_format.DEFAULT_TOPICS)
        assert node.deferred is None and isinstance(node.ack_pub, LocalPublisher)
        assert all(reader.sink for readers in bus.readers.values() for reader in readers)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert close_and_report(node) == 0
