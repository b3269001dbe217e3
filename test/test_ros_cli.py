"""
The ROS command-line verbs on the pip route (issue 10): param, node, topic, bag, replay.

Every verb runs as ``python -m iwip_rise_ros ...`` against node processes on the session's
private ROS_DOMAIN_ID (test/conftest.py), as a user would run it. One recorded
``iwip experiment`` run (lockstep, noisy scenario) feeds the bag and replay tests.
"""
import json
import math
import re
import signal
import subprocess
import sys
import time

from iwip_rise_ros.contract.parameters import RISE_GAINS
from iwip_rise_ros.recording import bag_format, bag_read, bag_write
from iwip_rise_ros.recording.bag_summary import count_messages
from iwip_rise_ros.recording.replay import REPRODUCTION_TOLERANCE
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from test_bags import ros2_style_bag
from test_nodes import Children
import yaml


def iwip(children, *args, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run ``iwip ARGS`` in a child process; return it finished."""
    return subprocess.run([sys.executable, '-m', 'iwip_rise_ros', *map(str, args)],
                          env=children.env, capture_output=True, text=True, timeout=timeout)


def assert_one_line_error(proc, *words):
    """Exit code 2 and a single line on stderr naming ``words``, no traceback."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])


@pytest.fixture
def children(tmp_path):
    """Child node processes, stopped after the test."""
    kids = Children(tmp_path)
    yield kids
    kids.stop_all()


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Run 1 s in lockstep over the nodes, recorded by bag_recorder (mcap)."""
    out = tmp_path_factory.mktemp('experiment') / 'run'
    kids = Children(out.parent)
    proc = iwip(kids, 'experiment', '--duration', 1.0, '--scenario', 'noisy', '--out', out,
                timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


def test_param_verbs_against_running_nodes(children, tmp_path):
    """Every verb; a refused value with its reason; dump -> load and --params-file."""
    children.start('rise', 'rise_controller')
    listed = iwip(children, 'param', 'list', 'rise_controller', '--timeout', 30)
    assert listed.returncode == 0, listed.stderr
    names = listed.stdout.split()
    assert {'alpha1', 'ks', 'model_I0', 'use_sim_time'} <= set(names)
    assert all(line.startswith('  ') for line in listed.stdout.splitlines())

    get = iwip(children, 'param', 'get', '/rise_controller', 'ks')
    assert (get.returncode, get.stdout) == (0, 'Double value is: 125.0\n')

    ok = iwip(children, 'param', 'set', 'rise_controller', 'ks', '100')   # an int for a double
    assert (ok.returncode, ok.stdout) == (0, 'Set parameter successful\n'), ok.stderr
    assert iwip(children, 'param', 'get', 'rise_controller', 'ks').stdout == \
        'Double value is: 100.0\n'

    refused = iwip(children, 'param', 'set', 'rise_controller', 'alpha1', '-1')
    assert refused.returncode == 1
    assert refused.stderr.startswith('Setting parameter failed: ')
    assert 'alpha1' in refused.stderr and 'out of range' in refused.stderr
    read_only = iwip(children, 'param', 'set', 'rise_controller', 'model_I0', '1.0')
    assert read_only.returncode == 1 and 'read-only' in read_only.stderr
    assert iwip(children, 'param', 'get', 'rise_controller', 'alpha1').stdout == \
        'Double value is: 15.3\n'
    assert_one_line_error(iwip(children, 'param', 'set', 'rise_controller', 'ks', 'abc'),
                          'ks is a double parameter')

    described = iwip(children, 'param', 'describe', 'rise_controller', 'ks', 'model_I0')
    assert described.returncode == 0, described.stderr
    text = described.stdout
    for line in ('Parameter name: ks', '  Type: double', '    Read only: false',
                 f"    Min value: {RISE_GAINS['ks'].low}",
                 f"    Max value: {RISE_GAINS['ks'].high}",
                 'Parameter name: model_I0', '    Read only: true'):
        assert line in text.splitlines(), (line, text)
    assert '  Description: ks of u = (ks+1)' in text

    dump_file = tmp_path / 'dump.yaml'
    dumped = iwip(children, 'param', 'dump', 'rise_controller', '--output', dump_file)
    assert dumped.returncode == 0, dumped.stderr
    doc = yaml.safe_load(dump_file.read_text())
    assert doc['/rise_controller']['ros__parameters']['ks'] == 100.0
    assert iwip(children, 'param', 'dump', 'rise_controller').stdout == dump_file.read_text()

    assert iwip(children, 'param', 'set', 'rise_controller', 'ks', '50.0').returncode == 0
    loaded = iwip(children, 'param', 'load', 'rise_controller', dump_file)
    assert loaded.returncode == 0, loaded.stderr
    assert 'Set parameter ks successful' in loaded.stdout.splitlines()
    assert 'Warning: parameter model_I0 is read-only; skipped' in loaded.stderr
    assert iwip(children, 'param', 'get', 'rise_controller', 'ks').stdout == \
        'Double value is: 100.0\n'

    # The dump is a params file the node itself accepts at start-up.
    children.stop('rise')
    children.start('rise2', 'rise_controller', '--params-file', str(dump_file))
    assert iwip(children, 'param', 'get', 'rise_controller', 'ks', '--timeout', 30).stdout == \
        'Double value is: 100.0\n'

    assert_one_line_error(iwip(children, 'param', 'get', 'rise_controller', 'nope'),
                          "'nope' not found")
    assert_one_line_error(iwip(children, 'param', 'set', 'rise_controller', 'nope', '1'),
                          "'nope' not found")
    assert_one_line_error(iwip(children, 'param', 'describe', 'rise_controller', 'nope'),
                          "'nope' not found")
    assert_one_line_error(iwip(children, 'param', 'list', 'no_such_node', '--timeout', 2),
                          'node /no_such_node not found')


def test_node_and_topic_verbs_on_the_realtime_loop(children):
    """
    Node list, topic list/info/echo; topic hz within 10 % of the rate the plant reports.

    hz counts from the sample its reader first matched, as ``ros2 topic hz`` does (here a
    reader announced before the plant started once matched 2.5 s into the run), so it listens
    to ``ground_truth/joint_states``, which the plant holds at sample 0 until one reader
    matched (``ground_truth_subscribers:=1``). Its window is the run's 10000 cycles: its
    average covers the same samples as the plant's own cycles/s (not the repeats of sample 0
    before the loop starts). The other verbs start together meanwhile, loading the CPU.
    """
    children.start('levant_differentiator', 'levant_differentiator', '-p', 'use_sim_time:=true')
    children.start('rise', 'rise_controller', '-p', 'use_sim_time:=true')
    children.wait_log('rise', 'rise:')
    hz = _started(children, 'topic', 'hz', '/ground_truth/joint_states', '--window', 10000,
                  '--timeout', 30)
    try:
        plant = children.start('plant', 'plant', '-p', 'duration:=10.0',
                               '-p', 'exit_when_done:=true', '-p', 'ground_truth_subscribers:=1')
        children.wait_log('plant', 'realtime at')
        verbs = [_started(children, *args) for args in (
            ('topic', 'echo', '/joint_states', '--once', '--field', 'name', '--duration', 30),
            ('node', 'list'), ('topic', 'list', '-t'), ('topic', 'info', '/effort', '-v'),
            ('topic', 'info', '/nothing', '--timeout', 1))]
        echo, nodes, topics, info, nothing = map(_finished, verbs)
        assert echo.stdout == '- pendulum_joint\n- wheel_joint\n---\n', echo.stderr
        nodes = nodes.stdout.split()
        assert {'/plant', '/levant_differentiator', '/rise_controller'} <= set(nodes), nodes
        assert not [n for n in nodes if '_iwip_cli' in n]
        topics = topics.stdout.splitlines()
        for line in ('/joint_states [sensor_msgs/msg/JointState]',
                     '/effort [std_msgs/msg/Float64]', '/clock [rosgraph_msgs/msg/Clock]'):
            assert line in topics, (line, topics)
        assert info.returncode == 0, info.stderr
        lines = info.stdout.splitlines()
        assert lines[:2] == ['Type: std_msgs/msg/Float64', 'Publisher count: 1'], lines
        # Subscribers of effort: the plant (a controller reads it only with failover:=true).
        subs = lines[lines.index(next(x for x in lines if x.startswith('Subscription count'))):]
        assert '  Node name: plant' in subs, lines
        assert int(subs[0].split(': ')[1]) == subs.count('  Endpoint type: SUBSCRIPTION'), lines
        assert any(line.startswith('  QoS profile: Reliability: reliable') for line in lines)
        assert_one_line_error(nothing, 'topic /nothing not found')
        assert plant.wait(120) == 0, children.log('plant')
        time.sleep(2.5)                               # two more reports after the last sample
        hz.send_signal(signal.SIGINT)
        out, err = hz.communicate(timeout=30)
    finally:
        if hz.poll() is None:
            hz.kill()
    assert hz.returncode == 0, err
    reported = float(re.search(r'= ([0-9.]+) cycles/s', children.log('plant')).group(1))
    rates = [float(r) for r in re.findall(r'^average rate: ([0-9.]+)$', out, re.M)]
    windows = [int(n) for n in re.findall(
        r'^\tmin: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: (\d+)$', out, re.M)]
    assert len(rates) >= 10 and len(windows) == len(rates), out + err
    assert windows[-1] == 10000 and rates[-1] == rates[-2]          # the whole run, then quiet
    assert 'done: 10000 cycles' in children.log('plant')
    assert rates[-1] == pytest.approx(reported, rel=0.10), (rates[-3:], reported)


def _finished(proc: subprocess.Popen) -> subprocess.CompletedProcess:
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _started(children, *args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'iwip_rise_ros', *map(str, args)],
                            env=children.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def test_verbs_see_the_whole_graph_at_once_on_a_busy_loop(children):
    """
    The README's loop (realtime, 1 kHz), and every verb started within a second of it.

    The verbs run all at once with their default timeouts, on the 2-core machine the loop
    already keeps busy: each must answer on the graph that is there (all three nodes, all
    three topics echoed), not on the part a young participant has seen, and an error
    (a topic that never appears) exits non-zero.
    """
    children.start('levant_differentiator', 'levant_differentiator', '-p', 'use_sim_time:=true')
    children.start('rise', 'rise_controller', '-p', 'use_sim_time:=true')
    children.start('plant', 'plant', '-p', 'duration:=60.0')
    children.wait_log('plant', 'realtime at')
    started = time.monotonic()
    verbs = {
        'node list': _started(children, 'node', 'list'),
        'topic list': _started(children, 'topic', 'list'),
        'hz': _started(children, 'topic', 'hz', '/joint_states', '--duration', 4),
        'echo measured': _started(children, 'topic', 'echo', '/joint_states', '--once',
                                  '--field', 'name'),
        'echo estimated': _started(children, 'topic', 'echo', '/estimated_joint_states',
                                   '--once', '--field', 'name'),
        'echo truth': _started(children, 'topic', 'echo', '/ground_truth/joint_states',
                               '--once', '--field', 'name'),
        'param set': _started(children, 'param', 'set', '/rise_controller', 'ks', '100'),
        'hz missing': _started(children, 'topic', 'hz', '/nothing', '--timeout', 3),
    }
    assert time.monotonic() - started < 1.0
    results = {}
    try:
        for label, proc in verbs.items():
            out, err = proc.communicate(timeout=60)
            results[label] = (proc.returncode, out, err)
    finally:
        for proc in verbs.values():
            if proc.poll() is None:
                proc.kill()
    for label, (code, out, err) in results.items():
        if label != 'hz missing':
            assert code == 0, (label, code, out, err)
    nodes = results['node list'][1].split()
    assert nodes == ['/levant_differentiator', '/plant', '/rise_controller'], nodes
    topics = results['topic list'][1].split()
    assert {'/joint_states', '/estimated_joint_states', '/ground_truth/joint_states',
            '/effort', '/clock'} <= set(topics), topics
    for label in ('echo measured', 'echo estimated', 'echo truth'):
        assert results[label][1] == '- pendulum_joint\n- wheel_joint\n---\n', results[label]
    assert results['param set'][1] == 'Set parameter successful\n', results['param set']
    rates = [float(r) for r in re.findall(r'^average rate: ([0-9.]+)$', results['hz'][1],
                                          re.M)]
    # a stream, at what the starved loop manages (the plant stepped 140-500 times a second
    # in a clean CI run, 790 here)
    assert rates and 50.0 < rates[-1] < 1500.0, results['hz']
    code, out, err = results['hz missing']
    assert code == 2 and 'topic /nothing not found' in err, results['hz missing']
    assert all(children.procs[n].poll() is None
               for n in ('plant', 'rise', 'levant_differentiator'))


def _topic_counts_by_reading(path) -> dict:
    """Count the messages of every topic by reading them (a recorded topic may hold none)."""
    reader = Reader(path)
    reader.open()
    counts = {conn.topic: 0 for conn in reader.connections}
    for conn, _, _ in reader.messages():
        counts[conn.topic] = counts.get(conn.topic, 0) + 1
    reader.close()
    return counts


def _info_fields(text: str) -> tuple:
    fields = dict(re.findall(r'^(\w[\w ]*?):\s+(.*)$', text, re.M))
    topics = {m[0]: (m[1], int(m[2]), m[3]) for m in re.findall(
        r'Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| Serialization Format: (\w+)', text)}
    return fields, topics


def test_bag_info_on_a_package_bag_and_a_ros2_record_sqlite3_bag(children, recorded, tmp_path):
    """Counts equal those from reading the bag; Jazzy metadata in the package's bag."""
    bag = recorded / 'bag'
    proc = iwip(children, 'bag', 'info', bag)
    assert proc.returncode == 0, proc.stderr
    fields, topics = _info_fields(proc.stdout)
    counts = _topic_counts_by_reading(bag)
    assert {t: c for t, (_, c, _) in topics.items()} == counts
    assert int(fields['Messages']) == sum(counts.values())
    assert fields['Storage id'] == 'mcap' and fields['ROS Distro'] == 'jazzy'
    assert fields['Files'] == 'bag.mcap'
    assert topics['/joint_states'][0] == 'sensor_msgs/msg/JointState'
    assert 'QoS: reliable, volatile' in proc.stdout
    assert fields['Duration'] == '1.000000000s'

    # Jazzy's mcap plugin puts the RIHS01 type hash on each channel: the graph's own hash.
    from mcap.reader import make_reader
    with open(bag / 'bag.mcap', 'rb') as stream:
        reader = make_reader(stream)
        channels = reader.get_summary().channels.values()
        hashes = {c.topic: c.metadata.get('topic_type_hash') for c in channels}
        distro = [m.metadata for m in reader.iter_metadata() if 'ROS_DISTRO' in m.metadata]
    assert hashes['/joint_states'] == \
        'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e'
    assert all(h and h.startswith('RIHS01_') for h in hashes.values())
    assert distro == [{'ROS_DISTRO': 'jazzy'}]
    assert bag_read.read_bag(bag).counts['joint_states'] == counts['/joint_states']

    sqlite = ros2_style_bag(bag, tmp_path / 'rosbag2_2026_12_13-09_00_00', 'sqlite3')
    proc = iwip(children, 'bag', 'info', sqlite)
    assert proc.returncode == 0, proc.stderr
    fields, topics = _info_fields(proc.stdout)
    assert {t: c for t, (_, c, _) in topics.items()} == _topic_counts_by_reading(sqlite)
    assert fields['Storage id'] == 'sqlite3'
    assert fields['Files'] == 'rosbag2_2026_12_13-09_00_00_0.db3'
    assert 'reliable, volatile, keep_last (10)' in proc.stdout
    assert count_messages(sqlite) == {t: n for t, n in _topic_counts_by_reading(sqlite).items()
                                      if n}


def test_recorder_bag_without_messages_starts_when_recorded(children, tmp_path):
    """An empty recording shows the wall-clock time it was opened, not 2**63 - 1 ns."""
    before = time.time_ns()
    log = tmp_path / 'rec.log'
    with open(log, 'w') as stream:
        rec = subprocess.Popen([sys.executable, '-m', 'iwip_rise_ros.nodes.bag_recorder',
                                '--ros-args', '-p', f'bag_path:={tmp_path / "empty"}'],
                               env=children.env, stdout=stream, stderr=subprocess.STDOUT)
    end = time.monotonic() + 30
    while 'recording' not in log.read_text() and time.monotonic() < end:
        time.sleep(0.05)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(20) == 0, log.read_text()
    meta = yaml.safe_load((tmp_path / 'empty' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['ros_distro'] == 'jazzy' and info['message_count'] == 0
    assert before <= info['starting_time']['nanoseconds_since_epoch'] <= time.time_ns()


class EffortListener:
    """A node in this process collecting the efforts the controller publishes."""

    def __init__(self):
        """Subscribe reliably, deep enough for a whole run."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('effort_listener', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.values = []
        self.estimate_stamps = set()
        self.node.create_subscription(Float64, 'effort', lambda m: self.values.append(m.data),
                                      QoSProfile(depth=10000))
        self.node.create_subscription(
            JointState, 'estimated_joint_states',
            lambda m: self.estimate_stamps.add((m.header.stamp.sec, m.header.stamp.nanosec)),
            QoSProfile(depth=10000))

    def spin_while(self, predicate, timeout: float):
        """Spin while ``predicate()``, at most ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while predicate() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self):
        """Destroy the node and its context."""
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _merged(values) -> list:
    return [v for i, v in enumerate(values) if i == 0 or v != values[i - 1]]


def test_bag_play_with_clock_drives_the_nodes_as_the_plant_did(children, recorded):
    """
    joint_states and /clock played into differentiator + controller: the recorded efforts.

    Tolerance: 1e-12 N m (the nodes compute the same float64 operations on the same
    samples, so in practice the values are equal); consecutive repeats are merged on both
    sides (the plant repeats sample 0 until it is answered). Played at 1/10 of the
    recorded pace: the nodes' subscriptions keep the last 10 samples, so a node stalled for
    more than 10 periods (100 ms at this pace, 7x the longest stall seen on this machine)
    would silently lose samples.
    """
    params = recorded / 'params.yaml'
    children.start('levant_differentiator', 'levant_differentiator', '--params-file',
                   str(params))
    children.start('rise', 'rise_controller', '--params-file', str(params))
    children.wait_log('rise', 'rise:')
    listener = EffortListener()
    try:
        listener.spin_while(lambda: listener.node.count_publishers('effort') < 1, 30)
        play = subprocess.Popen(
            [sys.executable, '-m', 'iwip_rise_ros', 'bag', 'play', str(recorded / 'bag'),
             '--clock', '--topics', '/joint_states', '--rate', '0.1',
             '--wait-for-subscribers', '30', '--delay', '0.5'],
            env=children.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        listener.spin_while(lambda: play.poll() is None, 180)
        listener.spin_while(lambda: True, 1.0)
        out, err = play.communicate(timeout=10)
    finally:
        listener.close()
    assert play.returncode == 0, err
    data = bag_read.read_bag(recorded / 'bag')
    assert out.strip() == f'played {data.counts["joint_states"]} messages'
    recorded_efforts = _merged(list(data.get('effort').value))
    replayed = _merged(listener.values)
    first_difference = next((k for k, (a, b) in enumerate(zip(replayed, recorded_efforts))
                             if abs(a - b) > 1e-12), None)
    assert first_difference is None and len(replayed) == len(recorded_efforts) > 900, \
        (first_difference, len(replayed), len(recorded_efforts),
         f'{len(listener.estimate_stamps)} samples answered by the differentiator')


def test_bag_play_delivers_every_message_to_a_subscriber_already_running(children, recorded):
    """
    Played at full pace with no waiting flag, every recorded message reaches a subscriber.

    The subscriber (deep enough to hold the whole run, so that its own queue loses
    nothing) is in the graph before ``bag play`` starts: the player must match it before its
    first message and keep its publishers until the last one is acknowledged.
    """
    data = bag_read.read_bag(recorded / 'bag')
    stamps = []
    listener = EffortListener()
    try:
        listener.node.create_subscription(
            JointState, 'ground_truth/joint_states',
            lambda m: stamps.append((m.header.stamp.sec, m.header.stamp.nanosec)),
            QoSProfile(depth=10000))
        listener.spin_while(lambda: True, 0.5)
        play = _started(children, 'bag', 'play', recorded / 'bag', '--clock')
        listener.spin_while(lambda: play.poll() is None, 120)
        listener.spin_while(lambda: len(stamps) < data.counts['ground_truth/joint_states'],
                            5.0)
        out, err = play.communicate(timeout=10)
    finally:
        listener.close()
    assert play.returncode == 0, err
    played = sum(n for topic, n in data.counts.items() if topic != 'clock')
    assert out.strip() == f'played {played} messages', (out, data.counts)
    recorded_stamps = [divmod(int(round(t * 1e9)), 1_000_000_000)
                       for t in data.get('ground_truth/joint_states').t]
    assert len(stamps) == data.counts['ground_truth/joint_states'] > 1000
    assert sorted(stamps) == recorded_stamps


def test_bag_play_refuses_bad_input(children, tmp_path):
    """Unknown topics and missing bags: one line, exit 2, before anything is published."""
    assert_one_line_error(iwip(children, 'bag', 'play', tmp_path / 'missing'), 'no such bag')
    bag = bag_write.write_run_bag(tmp_path / 'tiny', {
        k: [0.0, 0.001] if k == 't' else [0.0, 0.0] for k in _RUN_COLUMNS})
    assert_one_line_error(iwip(children, 'bag', 'play', bag, '--topics', '/nope'),
                          'no topic /nope')
    assert_one_line_error(iwip(children, 'bag', 'play', bag, '--rate', '0'), '--rate')


def test_player_messages_honour_topics_and_start_offset(tmp_path):
    """What play publishes: in time order, only --topics, from start + --start-offset."""
    columns = {k: [0.001 * i for i in range(10)] for k in _RUN_COLUMNS}
    bag = bag_write.write_run_bag(tmp_path / 'ten', columns)
    from iwip_rise_ros.recording.bag_summary import messages
    every = list(messages(bag))
    assert len(every) == 50 and [m[3] for m in every] == sorted(m[3] for m in every)
    later = list(messages(bag, {'/joint_states'}, start_offset_ns=4_000_000))
    assert [m[3] for m in later] == [k * 1_000_000 for k in range(4, 10)]
    assert {m[0] for m in later} == {'/joint_states'}
    assert later[0][1] == 'sensor_msgs/msg/JointState' and later[0][2][0].depth == 1000
    with pytest.raises(bag_format.BagError, match='no topic /nope'):
        list(messages(bag, {'/nope'}))


_RUN_COLUMNS = ('t', 'theta1', 'theta1_dot', 'theta2', 'theta2_dot', 'theta1_meas',
                'theta1_est', 'theta1_dot_est', 'torque', 'disturbance')


def _replay(children, bag, out, *extra):
    return iwip(children, 'replay', bag, '--out', out, *extra)


def test_replay_reproduces_the_recording_and_changes_with_other_gains(children, recorded,
                                                                      tmp_path):
    """Same parameters: estimates and torques within REPRODUCTION_TOLERANCE; other L: not."""
    params = ('--params-file', recorded / 'params.yaml')
    same = _replay(children, recorded / 'bag', tmp_path / 'same', *params, '--json')
    assert same.returncode == 0, same.stderr
    report = json.loads(same.stdout)
    n = report['distinct_samples']
    assert n == 1001 and report['estimates_compared'] == n and report['efforts_compared'] == n
    for key in ('max_abs_theta1_hat_difference', 'max_abs_theta1_dot_hat_difference',
                'max_abs_effort_difference'):
        assert report[key] <= REPRODUCTION_TOLERANCE == 1e-12, (key, report[key])
    assert report['rms_theta1_dot_error_vs_truth'] == pytest.approx(
        report['recorded_rms_theta1_dot_error_vs_truth'], rel=1e-12)
    assert json.loads((tmp_path / 'same' / 'report.json').read_text()) == report
    replayed = bag_read.read_bag(tmp_path / 'same' / 'bag')
    assert replayed.counts == {'estimated_joint_states': report['samples'],
                               'effort': report['samples']}
    again = _replay(children, recorded / 'bag', tmp_path / 'again', *params, '--json')
    assert json.loads(again.stdout) == report                                # deterministic

    other = _replay(children, recorded / 'bag', tmp_path / 'other', *params, '--json',
                    '-p', 'levant_differentiator.lipschitz:=1000.0', '-p', 'lambda2:=3.0')
    assert other.returncode == 0, other.stderr
    changed = json.loads(other.stdout)
    assert changed['differentiator']['lipschitz'] == 1000.0
    assert changed['max_abs_theta1_dot_hat_difference'] > 0.01
    assert changed['max_abs_effort_difference'] > 0.01
    assert not math.isclose(changed['rms_theta1_dot_error_vs_truth'],
                            report['rms_theta1_dot_error_vs_truth'], rel_tol=1e-3)


def test_replay_and_bag_info_refuse_bad_input(children, recorded, tmp_path):
    """Broken bag, no joint_states, unknown joints, NaN sample: one line, exit 2, no output."""
    broken = tmp_path / 'broken'
    broken.mkdir()
    (broken / 'metadata.yaml').write_text((recorded / 'bag' / 'metadata.yaml').read_text())
    (broken / 'bag.mcap').write_bytes((recorded / 'bag' / 'bag.mcap').read_bytes()[:5000])

    no_js = tmp_path / 'no_js'
    writer = bag_write.open_writer(no_js, 'sqlite3')
    try:
        conn = bag_write.add_topic(writer, '/effort', 'std_msgs/msg/Float64', [bag_write.qos(10)])
        store = bag_format.typestore()
        writer.write(conn, 0, store.serialize_cdr(store.types['std_msgs/msg/Float64'](data=1.0),
                                                  'std_msgs/msg/Float64'))
    finally:
        writer.close()

    columns = {k: [0.001 * i for i in range(5)] for k in _RUN_COLUMNS}
    columns['theta1_meas'][3] = math.nan
    nan_bag = bag_write.write_run_bag(tmp_path / 'nan', columns)

    cases = [
        ((broken,), ('corrupt',)),
        ((no_js,), ('no joint_states messages',)),
        ((recorded / 'bag', '--pendulum-joint', 'base_joint'), ("no joint 'base_joint'",)),
        ((nan_bag,), ('sample 3', 'non-finite pendulum position')),
        ((recorded / 'bag', '-p', 'gain:=1'), ("has 'gain'", 'give the node')),
        ((recorded / 'bag', '-p', 'rise_controller.failover:=true'),
         ('not used by this command',)),
    ]
    for k, (args, words) in enumerate(cases):
        out = tmp_path / f'out{k}'
        assert_one_line_error(_replay(children, args[0], out, *args[1:]), *words)
        assert not out.exists()
    assert not list(tmp_path.glob('.out*')), 'a half-written output was left behind'
    assert_one_line_error(iwip(children, 'bag', 'info', broken), 'corrupt')
    (tmp_path / 'taken').mkdir()
    assert_one_line_error(_replay(children, recorded / 'bag', tmp_path / 'taken'),
                          'exists already')
