"""
Read, write and recover the package's rosbag2 bags with ``rosbags``; no ROS needed.

A bag of a run holds the topics of ``DEFAULT_TOPICS``. ``read_bag`` turns one into numpy
arrays, one ``JointStates`` or ``Scalars`` a topic; ``bag_metrics`` computes the indices of
``metrics.compute_metrics`` from ``ground_truth/joint_states`` exactly as
``simulation.RunResult.metrics`` does from its columns.

Times: JointState series use their header stamps (sim time); std_msgs/Float64 has no header,
so its series use the bag timestamp, which the recorder takes from its ROS clock (sim time
from /clock when ``use_sim_time`` is true).

``recover`` rebuilds a readable bag (mcap file and metadata.yaml) from the mcap file a
killed recorder leaves behind (the ``iwip recover`` command).

Every bag written here records ``provenance.provenance()`` in its custom data (metadata
version 9); ``BagData.provenance`` reads it back.
"""
from dataclasses import dataclass
import math
from pathlib import Path
import shutil
import time

import numpy as np

from . import provenance as provenance_
from ..contract.stamps import from_seconds, split_ns, stamp_ns, to_seconds
from ..contract.topics import CONTROLLER_STATE, EFFORT, JOINT_STATES, JOINTS, RECORDED
from ..core.metrics import compute_metrics, tracking_reference
from ..core.model import NOMINAL

JOINT_STATE = JOINT_STATES.msg_type
FLOAT64 = EFFORT.msg_type
TRANSITION_EVENT = 'lifecycle_msgs/msg/TransitionEvent'
DEFAULT_TOPICS = {topic.name: topic.msg_type for topic in RECORDED}
# What an offline run has (write_run_bag): the data topics, no controller state or events.
RUN_TOPICS = {name: msgtype for name, msgtype in DEFAULT_TOPICS.items()
              if msgtype in (JOINT_STATE, FLOAT64) and name != CONTROLLER_STATE.name}
STORAGES = ('mcap', 'sqlite3')


class BagError(ValueError):
    """A bag that cannot be used: missing, foreign, truncated, empty or of the wrong types."""


@dataclass
class JointStates:
    """A sensor_msgs/JointState topic: header stamps [s] and (n, joints) arrays."""

    t: np.ndarray
    names: tuple
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def joint(self, field: str, name: str) -> np.ndarray:
        """
        Return the ``field`` ('position', 'velocity', 'effort') column of joint ``name``.

        Joints are looked up by name; a message without names is read in ``JOINTS`` order.
        A missing joint or field gives NaN.
        """
        values = getattr(self, field)
        names = self.names or JOINTS
        if name not in names or names.index(name) >= values.shape[1]:
            return np.full(self.t.shape, math.nan)
        return values[:, names.index(name)]


@dataclass
class Scalars:
    """A std_msgs/Float64 topic: bag timestamps [s] and values."""

    t: np.ndarray
    value: np.ndarray


@dataclass
class ControllerStates:
    """One controller's ``controller_state`` (contract.topics): stamps [s], labels, values."""

    t: np.ndarray
    labels: tuple
    values: np.ndarray

    def signal(self, label: str) -> np.ndarray:
        """Return the column of ``label`` (NaN when this controller has no such signal)."""
        if label not in self.labels:
            return np.full(self.t.shape, math.nan)
        return self.values[:, self.labels.index(label)]


@dataclass
class Transitions:
    """A lifecycle ``transition_event`` topic: bag timestamps [s] and goal state labels."""

    t: np.ndarray
    goal: tuple


def _controller_states(messages) -> dict:
    """Split ``controller_state`` messages by controller (header.frame_id), stamp order."""
    by_node = {}
    for m in messages:
        by_node.setdefault(m.header.frame_id, []).append(m)
    out = {}
    for node, msgs in by_node.items():
        msgs.sort(key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
        labels = tuple(msgs[0].name)
        values = np.full((len(msgs), len(labels)), math.nan)
        for row, m in enumerate(msgs):
            if tuple(m.name) == labels:
                values[row] = m.position
        t = np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                      for m in msgs], dtype=np.int64) / 1e9
        out[node] = ControllerStates(t, labels, values)
    return out


@dataclass
class BagData:
    """What ``read_bag`` found: storage, message counts and series, by topic without '/'."""

    path: Path
    storage: str
    counts: dict
    series: dict
    provenance: dict = None  # of the code that wrote the bag, None for a foreign bag

    def get(self, topic: str):
        """Return the series of ``topic``, or None when the bag has no message on it."""
        return self.series.get(topic.lstrip('/'))


def typestore():
    """Return the rosbags type store of ROS 2 Jazzy (std_msgs, sensor_msgs, ...)."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _joint_states(messages) -> JointStates:
    """
    Collect JointState messages into arrays in stamp order, columns by joint name.

    Joints are placed by each message's own names (in first-seen order); a message
    without names is read positionally in ``JOINTS`` order. Missing values are NaN.
    """
    t = to_seconds(np.array([stamp_ns(m.header.stamp) for m in messages], dtype=np.int64))
    order = np.argsort(t, kind='stable')

    def joint_names(m):
        return m.name or JOINTS[:max(len(m.position), len(m.velocity), len(m.effort))]

    names = []
    for m in messages:
        names += [n for n in joint_names(m) if n not in names]
    index = {name: i for i, name in enumerate(names)}
    arrays = {field: np.full((len(messages), len(names)), math.nan)
              for field in ('position', 'velocity', 'effort')}
    for row, k in enumerate(order):
        m = messages[k]
        columns = [index[n] for n in joint_names(m)]
        for field, out in arrays.items():
            values = getattr(m, field)
            out[row, columns[:len(values)]] = values[:len(columns)]
    return JointStates(t[order], tuple(names), arrays['position'], arrays['velocity'],
                       arrays['effort'])


def open_reader(path):
    """Open and return a rosbags ``Reader`` on bag directory ``path``; BagError if not one."""
    from rosbags.rosbag2 import Reader
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not path.is_dir() or not (path / 'metadata.yaml').is_file():
        hint = ('; a killed mcap recording can be rebuilt with `iwip recover`'
                if path.is_dir() and any(path.glob('*.mcap')) else '')
        raise BagError(f'{path}: not a rosbag2 directory (no metadata.yaml){hint}')
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types for foreign or broken files
        raise BagError(f'{path}: unreadable bag (truncated, corrupt or foreign): '
                       f'{_one_line(exc)}') from None
    return reader


def read_bag(path) -> BagData:
    """
    Read a rosbag2 directory (ours or ``ros2 bag record``'s, sqlite3 or mcap).

    Topics of ``DEFAULT_TOPICS`` become series; other topics are only counted. Raises
    ``BagError`` with a one-line message for anything that is not a readable bag of them.
    """
    path = Path(path)
    reader = open_reader(path)
    store = typestore()
    try:
        wanted, counts = {}, {}
        for conn in reader.connections:
            topic = conn.topic.lstrip('/')
            counts[topic] = counts.get(topic, 0) + conn.msgcount
            if topic in DEFAULT_TOPICS:
                if conn.msgtype != DEFAULT_TOPICS[topic]:
                    raise BagError(f'{path}: topic {topic} has type {conn.msgtype}, '
                                   f'expected {DEFAULT_TOPICS[topic]}')
                wanted[conn.id] = topic
        messages = {topic: [] for topic in set(wanted.values())}
        stamps = {topic: [] for topic in messages}
        conns = [c for c in reader.connections if c.id in wanted]
        for conn, stamp, raw in reader.messages(connections=conns) if conns else ():
            topic = wanted[conn.id]
            messages[topic].append(store.deserialize_cdr(raw, conn.msgtype))
            stamps[topic].append(stamp)
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f'{path}: truncated or corrupt bag: {_one_line(exc)}') from None
    finally:
        reader.close()
    if not any(messages.values()):
        raise BagError(f'{path}: the bag holds no message on any of '
                       f'{", ".join(DEFAULT_TOPICS)}')
    series = {}
    for topic, msgs in messages.items():
        if not msgs:
            continue
        if topic == CONTROLLER_STATE.name:
            series[topic] = _controller_states(msgs)
        elif DEFAULT_TOPICS[topic] == TRANSITION_EVENT:
            series[topic] = Transitions(np.array(stamps[topic], dtype=np.int64) / 1e9,
                                        tuple(m.goal_state.label for m in msgs))
        elif DEFAULT_TOPICS[topic] == JOINT_STATE:
            series[topic] = _joint_states(msgs)
        else:
            series[topic] = Scalars(to_seconds(np.array(stamps[topic], dtype=np.int64)),
                                    np.array([m.data for m in msgs], dtype=float))
    counts.update({topic: len(msgs) for topic, msgs in messages.items()})
    storage = 'mcap' if any(path.glob('*.mcap*')) else 'sqlite3'
    return BagData(path, storage, counts, series, _bag_provenance(path))


def _bag_provenance(path: Path) -> dict:
    """Return the provenance in a bag's metadata.yaml custom data, None if absent."""
    import yaml
    try:
        info = yaml.safe_load((path / 'metadata.yaml').read_text())
        custom = info['rosbag2_bagfile_information'].get('custom_data')
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return None
    return provenance_.from_custom_data(custom if isinstance(custom, dict) else None)


def _one_line(exc: BaseException) -> str:
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text[:200]


def ground_truth_columns(data: BagData) -> dict:
    """
    Columns t, theta1, theta1_dot, theta2, theta2_dot, torque of ``ground_truth/joint_states``.

    Named as in ``simulation.CSV_COLUMNS``; the torque is the wheel joint's effort (the
    applied torque). Raises ``BagError`` when the bag has no ground truth.
    """
    truth = data.get('ground_truth/joint_states')
    if truth is None:
        raise BagError(f'{data.path}: no ground_truth/joint_states messages; '
                       'the metrics need the true state')
    return {'t': truth.t,
            'theta1': truth.joint('position', JOINTS[0]),
            'theta1_dot': truth.joint('velocity', JOINTS[0]),
            'theta2': truth.joint('position', JOINTS[1]),
            'theta2_dot': truth.joint('velocity', JOINTS[1]),
            'torque': truth.joint('effort', JOINTS[1])}


def bag_metrics(data: BagData, window=None) -> dict:
    """``metrics.compute_metrics`` of the run in ``data``, as ``RunResult.metrics`` computes it."""
    c = ground_truth_columns(data)
    ref = tracking_reference(c['theta1'], c['theta1_dot'], c['theta2_dot'], NOMINAL)
    return compute_metrics(c['t'], c['theta1'], ref, c['torque'], window)


INFINITE_NS = 9223372036854775807


def qos(depth: int, history: int = 1, reliability: int = 1, durability: int = 2,
        deadline_ns: int = INFINITE_NS, lifespan_ns: int = INFINITE_NS, liveliness: int = 1,
        lease_ns: int = INFINITE_NS, avoid_ros_namespace_conventions: bool = False):
    """
    Build a rosbags ``Qos`` from rmw enum values and durations in ns (reliable, volatile).

    Metadata v9 writes it as rosbag2 does (``history: keep_last``, ``deadline: {sec, nsec}``).
    """
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def time(ns):
        return QosTime(*split_ns(ns))

    return Qos(QosHistory(history), int(depth), QosReliability(reliability),
               QosDurability(durability), time(deadline_ns), time(lifespan_ns),
               QosLiveliness(liveliness), time(lease_ns), bool(avoid_ros_namespace_conventions))


def open_writer(path, storage: str = 'mcap'):
    """
    Open a rosbags ``Writer`` (metadata version 9) at new directory ``path``.

    Close it with ``writer.close()`` in a ``finally``: ``with Writer(...)`` aborts on an
    exception and loses the bag. Raises ``BagError`` if ``path`` exists. The provenance
    of this process goes into the custom data.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.errors import WriterError
    if storage not in STORAGES:
        raise BagError(f'storage must be one of {", ".join(STORAGES)}, got {storage!r}')
    path = Path(path)
    if path.exists():
        raise BagError(f'{path} exists already; not overwriting it')
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    writer = Writer(path, version=9, storage_plugin=plugin)
    for key, value in provenance_.custom_data().items():
        writer.set_custom_data(key, value)
    try:
        writer.open()
    except WriterError as exc:
        raise BagError(_one_line(exc)) from None
    return writer


# rosbags has no public flush: flush_mcap uses its mcap writer's internals, as in these
# versions (setup.py pins the range; test_bags checks the version and the behaviour).
ROSBAGS_FLUSH_VERSIONS = ('0.11.',)


def flush_support() -> str:
    """Return None if ``flush_mcap`` works with the installed rosbags, else the reason."""
    from importlib.metadata import version
    from rosbags.rosbag2.storage_mcap import McapWriter
    installed = version('rosbags')
    if not installed.startswith(ROSBAGS_FLUSH_VERSIONS):
        return (f'rosbags {installed} is not one of the tested '
                f'{", ".join(v + "x" for v in ROSBAGS_FLUSH_VERSIONS)}')
    if not callable(getattr(McapWriter, 'close_chunk', None)):
        return f'rosbags {installed} has no McapWriter.close_chunk'
    return None


def flush_mcap(writer) -> None:
    """Write the pending chunk of an open mcap ``writer`` to disk (see ``flush_support``)."""
    storage = writer.storage
    if storage is not None and storage.chunk.bio.tell():
        storage.close_chunk()
        storage.bio.flush()


ROS_DISTRO = 'jazzy'


def finish_bag(path, opened_ns: int) -> None:
    """
    Give a bag closed by rosbags the metadata rosbag2 (Jazzy) writes.

    rosbags writes ``ros_distro: rosbags``, a start of 2**63 - 1 ns for an empty bag, and
    mcap channels without the ``topic_type_hash`` (RIHS01) that Jazzy's mcap plugin puts
    in each channel's metadata. This sets ``ros_distro`` to ``jazzy`` (metadata.yaml, the
    sqlite3 ``schema`` and ``metadata`` tables, the mcap ``rosbag2`` metadata record), an
    empty bag's start to ``opened_ns`` (wall clock when it was opened), and the hash of
    each topic's ``type_description_hash`` on its mcap channel. A bag with messages keeps
    the start of its first message, as rosbag2 computes it.
    """
    import yaml
    path = Path(path)
    meta_file = path / 'metadata.yaml'
    doc = yaml.safe_load(meta_file.read_text())
    info = doc['rosbag2_bagfile_information']
    info['ros_distro'] = ROS_DISTRO
    if not info['message_count']:
        for part in [info] + list(info.get('files') or []):
            part['starting_time'] = {'nanoseconds_since_epoch': int(opened_ns)}
            part['duration'] = {'nanoseconds': 0}
    text = yaml.safe_dump(doc, sort_keys=True, default_flow_style=False)
    hashes = {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
              for t in info['topics_with_message_count']}
    for name in info['relative_file_paths']:
        file = path / name
        if info['storage_identifier'] == 'mcap':
            _rewrite_mcap(file, hashes, text)
        else:
            _update_sqlite3(file, text)
    tmp = meta_file.with_name('metadata.yaml.tmp')
    tmp.write_text(text)
    tmp.replace(meta_file)


def _update_sqlite3(file: Path, metadata_text: str) -> None:
    import sqlite3
    db = sqlite3.connect(file)
    try:
        with db:
            db.execute('UPDATE schema SET ros_distro = ?', (ROS_DISTRO,))
            db.execute('UPDATE metadata SET metadata = ?', (metadata_text,))
    finally:
        db.close()


def _rewrite_mcap(file: Path, hashes: dict, metadata_text: str) -> None:
    """Copy ``file`` record by record, adding topic_type_hash and the Jazzy metadata."""
    from mcap.records import Channel, Header, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import CompressionType, Writer
    tmp = file.with_name(file.name + '.tmp')
    schemas, channels = {}, {}
    with open(file, 'rb') as src, open(tmp, 'wb') as dst:
        writer = None
        for record in StreamReader(src, record_size_limit=2**31).records:
            if isinstance(record, Header):
                writer = Writer(dst, compression=CompressionType.NONE)
                writer.start(profile=record.profile, library=record.library)
                writer.add_metadata('rosbag2', {'ROS_DISTRO': ROS_DISTRO})
            elif isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(record.name, record.encoding,
                                                            record.data)
            elif isinstance(record, Channel) and record.id not in channels:
                metadata = dict(record.metadata)
                metadata.setdefault('topic_type_hash', hashes.get(record.topic, ''))
                channels[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schemas[record.schema_id], metadata)
            elif isinstance(record, Message):
                writer.add_message(channels[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
        writer.add_metadata('rosbag2', {'serialized_metadata': metadata_text})
        writer.finish()
    tmp.replace(file)


def add_topic(writer, topic: str, msgtype: str, offered_qos_profiles=(), store=None):
    """Register ``topic`` of ``msgtype`` (in the Jazzy type store) on an open ``writer``."""
    return writer.add_connection(topic, msgtype, typestore=store or typestore(),
                                 offered_qos_profiles=list(offered_qos_profiles))


def write_run_bag(path, columns: dict, storage: str = 'mcap', depth: int = 1000) -> Path:
    """
    Write the columns of a ``simulation.RunResult`` as a bag of the default topics.

    One message a row on each topic, stamped with ``t``; topic names fully qualified
    ('/joint_states') as ``ros2 bag record`` writes them. The ground truth carries
    effort [disturbance, applied torque]; ``joint_states`` velocity is [NaN, wheel speed].
    """
    store = typestore()
    types = store.types
    joint_state, header, time_ = (types[JOINT_STATE], types['std_msgs/msg/Header'],
                                  types['builtin_interfaces/msg/Time'])
    float64 = types[FLOAT64]

    def js(stamp, position, velocity, effort):
        return store.serialize_cdr(joint_state(
            header=stamp, name=list(JOINTS), position=np.array(position, float),
            velocity=np.array(velocity, float), effort=np.array(effort, float)), JOINT_STATE)

    def scalar(value):
        return store.serialize_cdr(float64(data=float(value)), FLOAT64)

    c = columns
    writer = open_writer(path, storage)
    try:
        conns = {topic: add_topic(writer, '/' + topic, msgtype, [qos(depth)], store)
                 for topic, msgtype in RUN_TOPICS.items()}
        for k, t in enumerate(c['t']):
            ns = from_seconds(t)
            sec, nanosec = split_ns(ns)
            stamp = header(stamp=time_(sec=sec, nanosec=nanosec), frame_id='')
            theta2, wheel, torque = c['theta2'][k], c['theta2_dot'][k], c['torque'][k]
            rows = {
                'joint_states': js(stamp, [c['theta1_meas'][k], theta2], [math.nan, wheel],
                                   [math.nan, torque]),
                'estimated_joint_states': js(stamp, [c['theta1_est'][k], theta2],
                                             [c['theta1_dot_est'][k], wheel],
                                             [math.nan, torque]),
                'effort': scalar(torque),
                'ground_truth/joint_states': js(stamp, [c['theta1'][k], theta2],
                                                [c['theta1_dot'][k], wheel],
                                                [c['disturbance'][k], torque]),
                'disturbance': scalar(c['disturbance'][k]),
            }
            for topic, raw in rows.items():
                writer.write(conns[topic], ns, raw)
    finally:
        writer.close()
    finish_bag(path, time.time_ns())
    return Path(path)


def _mcap_records(files):
    """Yield the records of the mcap ``files`` in order, stopping where one is truncated."""
    from mcap.stream_reader import StreamReader
    for file in files:
        with open(file, 'rb') as stream:
            try:
                yield from StreamReader(stream, record_size_limit=2**31).records
            except Exception:  # noqa: B902 (a truncated tail ends the file)
                continue


def recover(bagdir) -> dict:
    """
    Rebuild a readable bag in ``bagdir`` from the mcap file(s) a killed recorder left.

    Every complete chunk is kept. The rebuilt ``<dir>.mcap`` and ``metadata.yaml`` go in
    ``bagdir``; the original files are kept with a ``.truncated`` suffix. Returns the
    message count of each topic. Raises ``BagError`` when there is nothing to recover.
    The provenance in the rebuilt bag is that of the recovering code: the recording's was
    lost with its metadata.
    """
    from mcap.records import Channel, Message, Schema
    from rosbags.rosbag2.metadata import parse_qos
    bagdir = Path(bagdir)
    if not bagdir.is_dir():
        raise BagError(f'{bagdir}: no such bag directory')
    if (bagdir / 'metadata.yaml').exists():
        raise BagError(f'{bagdir} has a metadata.yaml already; nothing to recover')
    files = sorted(bagdir.glob('*.mcap'))
    if not files:
        if any(bagdir.glob('*.db3')):
            raise BagError(f'{bagdir}: a killed sqlite3 recording holds no message (the '
                           'writer commits once, at close); nothing to recover')
        raise BagError(f'{bagdir}: no mcap file to recover from')
    store = typestore()
    work = bagdir / '.recover'
    if work.exists():
        shutil.rmtree(work)
    writer = open_writer(work / bagdir.name, 'mcap')
    schemas, channels, conns, counts = {}, {}, {}, {}
    try:
        for record in _mcap_records(files):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message) and record.channel_id in channels:
                channel = channels[record.channel_id]
                key = (channel.topic, channel.id)
                if key not in conns:
                    conns[key] = _recovered_connection(writer, channel, schemas, store,
                                                       parse_qos)
                    counts.setdefault(channel.topic, 0)
                writer.write(conns[key], record.log_time, record.data)
                counts[channel.topic] += 1
    finally:
        writer.close()
    if not counts:
        shutil.rmtree(work)
        raise BagError(f'{bagdir}: no complete chunk of messages in {files[0].name}; '
                       'nothing to recover')
    finish_bag(work / bagdir.name, time.time_ns())
    for file in files:
        file.rename(file.with_name(file.name + '.truncated'))
    for name in (f'{bagdir.name}.mcap', 'metadata.yaml'):
        (work / bagdir.name / name).rename(bagdir / name)
    shutil.rmtree(work)
    return counts


def _recovered_connection(writer, channel, schemas, store, parse_qos):
    schema = schemas.get(channel.schema_id)
    if schema is None:
        raise BagError(f'topic {channel.topic}: its schema record is missing')
    msgtype = schema.name
    rihs01 = channel.metadata.get('topic_type_hash')
    if not rihs01:
        if msgtype not in store.types:
            raise BagError(f'topic {channel.topic}: unknown type {msgtype} without a hash')
        rihs01 = store.hash_rihs01(msgtype)
    return writer.add_connection(
        channel.topic, msgtype, msgdef=schema.data.decode(), rihs01=rihs01,
        serialization_format=channel.message_encoding,
        offered_qos_profiles=parse_qos(channel.metadata.get('offered_qos_profiles', '')))
