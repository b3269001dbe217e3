"""Bag reading, writing and recovery without ROS: round trips, ros2-bag-record layouts."""
from collections import Counter
from io import BytesIO
from pathlib import Path
import shutil

from iwip_rise_ros.recording import (bag_format, bag_metadata, bag_read, bag_recover, bag_write,
                                     recorded_metrics)
from mcap.reader import make_reader
import numpy as np
import pytest
from rosbags.rosbag2 import Reader
import yaml


INF = {'sec': 9223372036, 'nsec': 854775807}


def read_back(run):
    """Return the run as its bag reads back: the last row (no torque sample after it) drops."""
    return type(run)({name: column[:-1] for name, column in run.columns.items()}, run.fell)


@pytest.fixture(scope='module')
def source(tmp_path_factory, run):
    """Write the run as an mcap bag with write_run_bag."""
    return bag_write.write_run_bag(tmp_path_factory.mktemp('src') / 'run', run.columns)


@pytest.mark.parametrize('storage', bag_format.STORAGES)
def test_round_trip(tmp_path, run, storage, same_metrics):
    """write_run_bag then read_bag: all rows on all topics, columns and metrics unchanged."""
    data = bag_read.read_bag(bag_write.write_run_bag(tmp_path / 'bag', run.columns, storage))
    n = len(run.columns['t'])
    assert data.storage == storage
    assert data.counts == {topic: n for topic in bag_format.RUN_TOPICS}
    cols, back = recorded_metrics.ground_truth_columns(data), read_back(run)
    assert len(cols['t']) == n - 1
    for name in ('theta1', 'theta1_dot', 'theta2', 'theta2_dot', 'torque'):
        np.testing.assert_array_equal(cols[name], back.columns[name])
    np.testing.assert_allclose(cols['t'], back.columns['t'], rtol=0, atol=1e-12)
    # As the plant's: sample k carries the torque applied up to t_k, none at sample 0.
    effort = data.get('ground_truth/joint_states').joint('effort', 'wheel_joint')
    assert effort[0] == 0.0
    np.testing.assert_array_equal(effort[1:], run.columns['torque'][:-1])
    est = data.get('estimated_joint_states')
    np.testing.assert_array_equal(est.joint('velocity', 'pendulum_joint'),
                                  run.columns['theta1_dot_est'])
    assert np.isnan(data.get('joint_states').joint('velocity', 'pendulum_joint')).all()
    np.testing.assert_array_equal(data.get('disturbance').value, run.columns['disturbance'])
    # Only the series asked for are read; every topic is still counted.
    only = bag_read.read_bag(data.path, topics={'disturbance'})
    assert set(only.series) == {'disturbance'} and only.counts == data.counts
    np.testing.assert_array_equal(only.get('disturbance').value, data.get('disturbance').value)
    same_metrics(recorded_metrics.bag_metrics(data), back.metrics())
    same_metrics(recorded_metrics.bag_metrics(data, (0.5, 1.5)), run.metrics((0.5, 1.5)))


def test_joint_lookup_by_name():
    """Joints are found by name whatever their order; a missing one reads NaN."""
    js = bag_read.JointStates(np.array([0.0]), ('wheel_joint', 'pendulum_joint'),
                              np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]]),
                              np.array([[5.0, 6.0]]))
    assert js.joint('position', 'pendulum_joint')[0] == 2.0
    assert js.joint('effort', 'wheel_joint')[0] == 5.0
    assert np.isnan(js.joint('position', 'other_joint')).all()


def test_joints_by_name_in_a_bag(tmp_path):
    """Joints line up by name whatever the order; nameless messages read in JOINTS order."""
    store = bag_format.typestore()
    types = store.types
    writer = bag_write.open_writer(tmp_path / 'bag', 'sqlite3')
    try:
        conn = bag_write.add_topic(writer, '/ground_truth/joint_states', bag_format.JOINT_STATE,
                                   store=store)
        for ns, names, pos in ((1_000_000, ['wheel_joint', 'pendulum_joint'], [10.0, 1.0]),
                               (3_000_000, ['pendulum_joint', 'wheel_joint'], [3.0, 30.0]),
                               (2_000_000, [], [2.0, 20.0])):
            msg = types[bag_format.JOINT_STATE](
                header=types['std_msgs/msg/Header'](
                    stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=ns), frame_id=''),
                name=names, position=np.array(pos), velocity=np.array([]),
                effort=np.array([]))
            writer.write(conn, ns, store.serialize_cdr(msg, bag_format.JOINT_STATE))
    finally:
        writer.close()
    truth = bag_read.read_bag(tmp_path / 'bag').get('ground_truth/joint_states')
    np.testing.assert_array_equal(truth.t, [1e-3, 2e-3, 3e-3])
    np.testing.assert_array_equal(truth.joint('position', 'pendulum_joint'), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(truth.joint('position', 'wheel_joint'), [10.0, 20.0, 30.0])
    assert np.isnan(truth.joint('velocity', 'wheel_joint')).all()


def test_writer_refuses_existing_directory(tmp_path):
    """open_writer never writes into an existing directory."""
    (tmp_path / 'bag').mkdir()
    with pytest.raises(bag_format.BagError, match='exists already'):
        bag_write.open_writer(tmp_path / 'bag')


def serialized_sample(store, msgtype: str) -> bytes:
    """Return a serialized message of ``msgtype``: a JointState, a Float64 or a String."""
    types = store.types
    if msgtype == bag_format.JOINT_STATE:
        msg = types[msgtype](
            header=types['std_msgs/msg/Header'](
                stamp=types['builtin_interfaces/msg/Time'](sec=1, nanosec=0), frame_id=''),
            name=['pendulum_joint', 'wheel_joint'], position=np.array([0.1, 2.0]),
            velocity=np.array([0.3, 4.0]), effort=np.array([]))
    else:
        msg = types[msgtype](data=1.5 if msgtype == bag_format.FLOAT64 else 'hello')
    return store.serialize_cdr(msg, msgtype)


def offered_qos(depth: int) -> list:
    """Return the offered QoS profiles of ``bag_write.qos(depth)``, as rosbag2 writes them."""
    return [{'history': 'keep_last', 'depth': depth, 'reliability': 'reliable',
             'durability': 'volatile', 'deadline': INF, 'lifespan': INF,
             'liveliness': 'automatic', 'liveliness_lease_duration': INF,
             'avoid_ros_namespace_conventions': False}]


JOINTS_AND_EFFORT = {'/joint_states': (bag_format.JOINT_STATE, 1000),
                     '/effort': (bag_format.FLOAT64, 10)}
# name, {topic: (type, QoS depth)}, messages a topic, flush_mcap every n messages (0: never),
# whether rosbags' own McapWriter writes the bag (an untested rosbags), and whether
# finish_bag then rewrites the mcap file.
JAZZY_MCAP_CASES = [
    ('joint states and effort, many chunks', JOINTS_AND_EFFORT, 8000, 0, False, False),
    ('flushed as the recorder does', JOINTS_AND_EFFORT, 3000, 700, False, False),
    ('a type outside the contract', {'/chatter': ('std_msgs/msg/String', 7)}, 3, 0, False,
     False),
    ('no message: rewritten with the opened time', {'/effort': (bag_format.FLOAT64, 10)}, 0,
     0, False, True),
    ('untested rosbags: rewritten', JOINTS_AND_EFFORT, 3000, 0, True, True),
]


@pytest.mark.parametrize('topics, count, flush_every, untested, rewritten',
                         [case[1:] for case in JAZZY_MCAP_CASES],
                         ids=[case[0] for case in JAZZY_MCAP_CASES])
def test_mcap_bags_have_jazzy_metadata_without_a_rewrite(tmp_path, monkeypatch, topics, count,
                                                         flush_every, untested, rewritten):
    """Channels with QoS and RIHS01 hash, Jazzy's rosbag2 records; finish_bag copies if it must."""
    if untested:
        monkeypatch.setattr(bag_write, 'jazzy_mcap_support',
                            lambda: 'rosbags 0.12.0 is not one of the tested 0.11.x')
    else:
        assert bag_write.jazzy_mcap_support() is None, bag_write.jazzy_mcap_support()
    store = bag_format.typestore()
    path = tmp_path / 'bag'
    _write_mcap(path, topics, count, flush_every, store)
    file = path / 'bag.mcap'
    closed, opened_ns = file.stat(), 1_700_000_000_000_000_000
    bag_metadata.finish_bag(path, opened_ns)
    finished = file.stat()
    assert ((finished.st_ino, finished.st_mtime_ns)
            != (closed.st_ino, closed.st_mtime_ns)) == rewritten
    text = (path / 'metadata.yaml').read_text()
    info = yaml.safe_load(text)['rosbag2_bagfile_information']
    assert info['ros_distro'] == 'jazzy' and info['message_count'] == count * len(topics)
    assert (info['starting_time']['nanoseconds_since_epoch'] == opened_ns) == (not count)
    with open(file, 'rb') as stream:
        reader = make_reader(stream)
        channels = {c.topic: c.metadata for c in reader.get_summary().channels.values()}
        records = [(m.name, m.metadata) for m in reader.iter_metadata()]
        counts = Counter(channel.topic for _, channel, _ in reader.iter_messages())
    assert {topic: metadata.get('topic_type_hash') for topic, metadata in channels.items()} == \
        {topic: store.hash_rihs01(msgtype) for topic, (msgtype, _) in topics.items()}
    assert {topic: yaml.safe_load(metadata['offered_qos_profiles'])
            for topic, metadata in channels.items()} == \
        {topic: offered_qos(depth) for topic, (_, depth) in topics.items()}
    assert records == [('rosbag2', {'ROS_DISTRO': 'jazzy'}),
                       ('rosbag2', {'serialized_metadata': text})]
    assert counts == {topic: count for topic in topics if count}
    with Reader(path) as bag:
        assert {c.topic: (c.msgtype, c.digest, c.msgcount) for c in bag.connections} == \
            {topic: (msgtype, store.hash_rihs01(msgtype), count)
             for topic, (msgtype, _) in topics.items()}
        assert sum(1 for _ in bag.messages()) == count * len(topics)


def _write_mcap(path, topics: dict, count: int, flush_every: int, store) -> bytes:
    """Write ``count`` messages a topic as the recorder does; return the mcap file."""
    payloads = {msgtype: serialized_sample(store, msgtype) for msgtype, _ in topics.values()}
    writer = bag_write.open_writer(path)
    try:
        conns = {topic: bag_write.add_topic(writer, topic, msgtype, [bag_write.qos(depth)], store)
                 for topic, (msgtype, depth) in topics.items()}
        for k in range(count):
            for topic, (msgtype, _) in topics.items():
                writer.write(conns[topic], 1_000_000_000 + k * 1_000_000, payloads[msgtype])
            if flush_every and k % flush_every == 0:
                bag_write.flush_mcap(writer)
    finally:
        writer.close()
    return (path / f'{path.name}.mcap').read_bytes()


@pytest.mark.parametrize('topics, count, flush_every',
                         [case[1:4] for case in JAZZY_MCAP_CASES if not case[4]],
                         ids=[case[0] for case in JAZZY_MCAP_CASES if not case[4]])
def test_mcap_chunks_are_closed_byte_for_byte_as_rosbags_closes_them(tmp_path, monkeypatch,
                                                                     topics, count,
                                                                     flush_every):
    """Chunks of JazzyMcapWriter (indexes packed as written) are the bytes rosbags writes."""
    from iwip_rise_ros.recording import bag_mcap
    monkeypatch.setattr(bag_mcap.time, 'time_ns', lambda: 1_700_000_000_000_000_000)
    store = bag_format.typestore()
    ours = _write_mcap(tmp_path / 'ours' / 'bag', topics, count, flush_every, store)
    monkeypatch.setattr(bag_mcap.JazzyMcapWriter, 'close_chunk',
                        bag_mcap.McapWriter.close_chunk)
    monkeypatch.setattr(bag_mcap.JazzyMcapWriter, 'message_index', list)
    theirs = _write_mcap(tmp_path / 'theirs' / 'bag', topics, count, flush_every, store)
    assert len(ours) > 100 * count and ours == theirs


def test_mcap_chunks_are_closed_at_chunk_bytes(tmp_path):
    """Chunks end past CHUNK_BYTES (rosbags: 1 MiB), each a short close in the loop's thread."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader
    from iwip_rise_ros.recording.bag_mcap import CHUNK_BYTES
    store = bag_format.typestore()
    data = _write_mcap(tmp_path / 'bag', JOINTS_AND_EFFORT, 8000, 0, store)
    records = StreamReader(BytesIO(data), emit_chunks=True).records
    sizes = [record.uncompressed_size for record in records if isinstance(record, Chunk)]
    record = len(serialized_sample(store, bag_format.JOINT_STATE)) + 31    # its mcap Message
    assert len(sizes) >= sum(sizes) // CHUNK_BYTES >= 8     # rosbags alone: 2 chunks
    assert all(CHUNK_BYTES - record < size <= CHUNK_BYTES + record for size in sizes[:-1])
    assert sizes[-1] <= CHUNK_BYTES + record


def ros2_metadata(storage, file_name, topics, start, duration):
    """metadata.yaml text laid out as rosbag2 (Jazzy, version 9) writes it."""
    total = sum(n for _, _, _, n in topics)
    qos = '\n'.join([
        '          - history: keep_last', '            depth: 10',
        '            reliability: reliable', '            durability: volatile',
        *(f'            {key}:\n              sec: {INF["sec"]}\n              nsec: {INF["nsec"]}'
          for key in ('deadline', 'lifespan')),
        '            liveliness: automatic', '            liveliness_lease_duration:',
        f'              sec: {INF["sec"]}', f'              nsec: {INF["nsec"]}',
        '            avoid_ros_namespace_conventions: false'])
    lines = ['rosbag2_bagfile_information:', '  version: 9',
             f'  storage_identifier: {storage}', '  duration:', f'    nanoseconds: {duration}',
             '  starting_time:', f'    nanoseconds_since_epoch: {start}',
             f'  message_count: {total}', '  topics_with_message_count:']
    for name, msgtype, digest, count in topics:
        lines += ['    - topic_metadata:', f'        name: {name}', f'        type: {msgtype}',
                  '        serialization_format: cdr', '        offered_qos_profiles:', qos,
                  f'        type_description_hash: {digest}', f'      message_count: {count}']
    lines += ['  compression_format: ""', '  compression_mode: ""', '  relative_file_paths:',
              f'    - {file_name}', '  files:', f'    - path: {file_name}',
              '      starting_time:', f'        nanoseconds_since_epoch: {start}',
              '      duration:', f'        nanoseconds: {duration}',
              f'      message_count: {total}', '  custom_data: ~', '  ros_distro: jazzy', '']
    return '\n'.join(lines)


def ros2_style_bag(source: Path, target: Path, storage: str) -> Path:
    """
    Rewrite ``source`` as ``ros2 bag record`` lays a bag out: rosbag2_<date>/<name>_0.<ext>.

    mcap: written by the ``mcap`` library (lz4 chunks, channel metadata with QoS text and
    type hash, as rosbag2's plugin); sqlite3: the rosbag2 schema via rosbags. Both get a
    metadata.yaml in rosbag2's own layout (ros_distro jazzy, custom_data ~).
    """
    from mcap.writer import CompressionType, Writer
    store = bag_format.typestore()
    reader = Reader(source)
    reader.open()
    messages = list(reader.messages())
    conns = list(reader.connections)
    reader.close()
    target.mkdir()
    name = f'{target.name}_0.{"mcap" if storage == "mcap" else "db3"}'
    qos_text = ('- history: keep_last\n  depth: 10\n  reliability: reliable\n'
                '  durability: volatile\n'
                '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
                '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n'
                '  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n'
                '  avoid_ros_namespace_conventions: false')
    if storage == 'mcap':
        with open(target / name, 'wb') as stream:
            writer = Writer(stream, compression=CompressionType.LZ4, chunk_size=256 * 1024)
            writer.start(profile='ros2', library='libmcap 1.4.0')
            schemas, channels = {}, {}
            for conn in conns:
                if conn.msgtype not in schemas:
                    msgdef, _ = store.generate_msgdef(conn.msgtype, ros_version=2)
                    schemas[conn.msgtype] = writer.register_schema(
                        conn.msgtype, 'ros2msg', msgdef.encode())
                channels[conn.id] = writer.register_channel(
                    conn.topic, 'cdr', schemas[conn.msgtype],
                    {'offered_qos_profiles': qos_text, 'topic_type_hash': conn.digest})
            for seq, (conn, stamp, raw) in enumerate(messages):
                writer.add_message(channels[conn.id], stamp, raw, stamp, sequence=seq)
            writer.finish()
    else:
        writer = bag_write.open_writer(target / '.tmp', 'sqlite3')
        try:
            out = {c.id: bag_write.add_topic(writer, c.topic, c.msgtype, [bag_write.qos(10)],
                                             store)
                   for c in conns}
            for conn, stamp, raw in messages:
                writer.write(out[conn.id], stamp, raw)
        finally:
            writer.close()
        (target / '.tmp' / '.tmp.db3').rename(target / name)
        shutil.rmtree(target / '.tmp')
    counts = {}
    for conn, _, _ in messages:
        counts[conn.id] = counts.get(conn.id, 0) + 1
    stamps = [stamp for _, stamp, _ in messages]
    topics = [(c.topic, c.msgtype, c.digest, counts.get(c.id, 0)) for c in conns]
    (target / 'metadata.yaml').write_text(ros2_metadata(
        storage, name, topics, min(stamps), max(stamps) - min(stamps)))
    return target


@pytest.mark.parametrize('storage', bag_format.STORAGES)
def test_reads_ros2_bag_record_layout(tmp_path, source, run, storage, same_metrics):
    """A bag as ``ros2 bag record`` writes it (v9 metadata, <dir>_0 file) reads the same."""
    bag = ros2_style_bag(source, tmp_path / 'rosbag2_2026_12_13-09_00_00', storage)
    data = bag_read.read_bag(bag)
    assert data.storage == storage
    assert data.counts == {topic: len(run.columns['t']) for topic in bag_format.RUN_TOPICS}
    same_metrics(recorded_metrics.bag_metrics(data), read_back(run).metrics())
    reader = Reader(bag)
    reader.open()
    qos = reader.connections[0].ext.offered_qos_profiles
    reader.close()
    assert qos[0].depth == 10 and qos[0].deadline.sec == INF['sec']


def killed_copy(source: Path, target: Path, keep: float) -> Path:
    """Make a bag directory holding only the first ``keep`` fraction of the source's mcap."""
    target.mkdir()
    data = next(source.glob('*.mcap')).read_bytes()
    (target / f'{target.name}.mcap').write_bytes(data[:int(keep * len(data))])
    return target


def test_recover_keeps_every_complete_chunk(tmp_path, source, run):
    """recover: a readable bag of an unbroken prefix of every topic; the original kept."""
    bag = killed_copy(source, tmp_path / 'killed', 0.75)
    with pytest.raises(bag_format.BagError, match='iwip recover'):
        bag_read.read_bag(bag)
    counts = bag_recover.recover(bag)
    data = bag_read.read_bag(bag)
    assert data.counts == {topic.lstrip('/'): n for topic, n in counts.items()}
    total = len(run.columns['t'])
    truth = data.get('ground_truth/joint_states')
    assert 1000 <= len(truth.t) < total
    np.testing.assert_allclose(truth.t, run.columns['t'][:len(truth.t)], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(truth.joint('position', 'pendulum_joint'),
                                  run.columns['theta1'][:len(truth.t)])
    assert (bag / 'killed.mcap.truncated').is_file()
    assert not (bag / '.recover').exists()
    with pytest.raises(bag_format.BagError, match='nothing to recover'):
        bag_recover.recover(bag)


def test_recover_refusals(tmp_path, source, run):
    """Nothing to recover: no directory, no complete chunk, a killed sqlite3 recording."""
    with pytest.raises(bag_format.BagError, match='no such bag directory'):
        bag_recover.recover(tmp_path / 'missing')
    bag = killed_copy(source, tmp_path / 'early', 0.05)
    with pytest.raises(bag_format.BagError, match='no complete chunk'):
        bag_recover.recover(bag)
    assert sorted(p.name for p in bag.iterdir()) == ['early.mcap']
    (tmp_path / 'sql').mkdir()
    (tmp_path / 'sql' / 'sql.db3').write_bytes(b'')
    with pytest.raises(bag_format.BagError, match='sqlite3'):
        bag_recover.recover(tmp_path / 'sql')


class StallingFile:
    """A file whose writes wait for ``release`` (a disk in writeback), or fail with ``errno``."""

    def __init__(self, errno_=None):
        """Start empty, held."""
        import threading
        self.data, self.flushes, self.closed = bytearray(), 0, False
        self.release, self.errno = threading.Event(), errno_

    def tell(self) -> int:
        """Return the size written."""
        return len(self.data)

    def write(self, data) -> int:
        """Wait for the release, then keep ``data`` or fail."""
        self.release.wait()
        if self.errno:
            raise OSError(self.errno, 'No space left on device')
        self.data += data
        return len(data)

    def flush(self):
        """Count a flush."""
        self.flushes += 1

    def close(self):
        """Mark it closed."""
        self.closed = True


def test_a_background_file_returns_at_once_keeps_order_and_copies_what_it_was_given():
    """A stalled disk stalls only the file's thread; tell and the content are the file's."""
    import time
    from iwip_rise_ros.recording.bag_mcap import BackgroundFile
    file = StallingFile()
    background = BackgroundFile(file)
    record = BytesIO(b'chunk')
    started = time.monotonic()
    background.write(b'head')
    background.write(record.getbuffer())
    record.seek(0)
    record.write(b'XXXXX')          # the buffer changes after the write: the copy does not
    background.flush()
    assert time.monotonic() - started < 0.5 and background.tell() == 9 and file.data == b''
    file.release.set()
    background.flush(wait=True)
    assert file.data == b'headchunk' and file.flushes == 2
    background.close()
    assert file.closed and not background.thread.is_alive()


@pytest.mark.parametrize('next_call', ['write', 'flush', 'close'])
def test_a_background_files_error_is_raised_by_the_next_call_and_nothing_more_is_written(
        next_call):
    """ENOSPC in the thread reaches the recorder (bag_recorder stops on it) at its next call."""
    import errno
    import time
    from iwip_rise_ros.recording.bag_mcap import BackgroundFile
    file = StallingFile(errno.ENOSPC)
    file.release.set()
    background = BackgroundFile(file)
    background.write(b'lost')
    deadline = time.monotonic() + 10.0
    while background.error is None and time.monotonic() < deadline:
        time.sleep(0.001)
    with pytest.raises(OSError) as raised:
        getattr(background, next_call)(*([b'more'] if next_call == 'write' else []))
    assert raised.value.errno == errno.ENOSPC and file.data == b''
    if next_call != 'close':
        with pytest.raises(OSError):
            background.close()
    assert file.closed
