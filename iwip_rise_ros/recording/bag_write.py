"""
Write rosbag2 bags with ``rosbags`` (metadata version 9), no ROS needed.

``open_writer`` opens one with this process's provenance in its custom data (an mcap one
as Jazzy writes it, ``jazzy_mcap_support``), ``add_topic`` registers a topic with its
offered QoS (``qos``), ``flush_mcap`` writes the pending chunk of an open mcap bag;
``run_data`` is the bag of an offline run's columns, in memory, and ``write_run_bag``
writes it.
"""
import math
from pathlib import Path
import time

import numpy as np

from . import provenance as provenance_
from .bag_format import _one_line, BagError, FLOAT64, JOINT_STATE, RUN_TOPICS, STORAGES, typestore
from .bag_metadata import finish_bag
from .bag_read import BagData, JointStates, Scalars
from ..contract.stamps import from_seconds, split_ns
from ..contract.topics import SYSTEM_JOINTS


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
    of this process goes into the custom data. An mcap bag is written by
    ``bag_mcap.JazzyMcapWriter`` when ``jazzy_mcap_support`` accepts the installed rosbags,
    else by rosbags' own ``McapWriter``.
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
    if storage == 'mcap' and jazzy_mcap_support() is None:
        from .bag_mcap import JazzyMcapWriter
        writer.STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, plugin: JazzyMcapWriter}
    for key, value in provenance_.custom_data().items():
        writer.set_custom_data(key, value)
    try:
        writer.open()
    except WriterError as exc:
        raise BagError(_one_line(exc)) from None
    return writer


# rosbags has no public flush nor storage hook: flush_mcap and bag_mcap.JazzyMcapWriter use
# its mcap writer's internals, as in these versions (setup.py pins the range; test_bags and
# test_provenance check the version and the behaviour).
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


def jazzy_mcap_support() -> str:
    """
    Return None if ``open_writer`` writes mcap bags as Jazzy does, else the reason.

    Then ``bag_mcap.JazzyMcapWriter`` replaces rosbags' ``McapWriter``: channel metadata
    with ``topic_type_hash`` and the ``rosbag2`` metadata records as they are written, and
    ``finish_bag`` does not rewrite the file. Otherwise rosbags' own mcap bag is written,
    and ``finish_bag`` rewrites it, a copy of every message (minutes for an hour's bag).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.storage_mcap import McapWriter
    reason = flush_support()
    if reason is None and Writer.STORAGE_PLUGINS.get(StoragePlugin.MCAP) is not McapWriter:
        reason = 'rosbags Writer.STORAGE_PLUGINS has no McapWriter'
    return reason


def flush_mcap(writer, wait: bool = False) -> None:
    """
    Write the pending chunk of an open mcap ``writer`` to disk (see ``flush_support``).

    A ``bag_mcap.JazzyMcapWriter`` writes it from its file's thread, at once; ``wait``
    returns once it is in the file.
    """
    from .bag_mcap import BackgroundFile
    storage = writer.storage
    if storage is not None and storage.chunk.bio.tell():
        storage.close_chunk()
        if isinstance(storage.bio, BackgroundFile):
            storage.bio.flush(wait)
        else:
            storage.bio.flush()


def add_topic(writer, topic: str, msgtype: str, offered_qos_profiles=(), store=None):
    """Register ``topic`` of ``msgtype`` (in the Jazzy type store) on an open ``writer``."""
    return writer.add_connection(topic, msgtype, typestore=store or typestore(),
                                 offered_qos_profiles=list(offered_qos_profiles))


def run_data(columns: dict, path=None, system: str = 'iwip') -> BagData:
    """
    Return the bag of the columns of a ``simulation.RunResult`` in memory, as ``read_bag``.

    One sample a row on each topic of ``RUN_TOPICS``, at ``t``. The joint states carry, as
    the plant's, the torque applied up to their stamp (row k - 1's, 0 at row 0); the ground
    truth has effort [disturbance, that torque], ``joint_states`` velocity [NaN, wheel speed]
    and ``effort`` the row's torque. Its ``recorded_metrics`` rows are the run's but the last.
    The joints are ``system``'s (contract.topics.SYSTEM_JOINTS), as its plant names them.
    """
    c = {name: np.asarray(values, dtype=float) for name, values in columns.items()}
    t = c['t']
    applied = np.concatenate(([0.0], c['torque'][:-1]))[:len(t)]
    nan = np.full(t.shape, math.nan)

    def joints(position, velocity, effort):
        return JointStates(t, SYSTEM_JOINTS[system], np.column_stack(position),
                           np.column_stack(velocity), np.column_stack(effort))

    series = {
        'joint_states': joints((c['theta1_meas'], c['theta2']), (nan, c['theta2_dot']),
                               (nan, applied)),
        'estimated_joint_states': joints((c['theta1_est'], c['theta2']),
                                         (c['theta1_dot_est'], c['theta2_dot']),
                                         (nan, applied)),
        'effort': Scalars(t, c['torque']),
        'ground_truth/joint_states': joints((c['theta1'], c['theta2']),
                                            (c['theta1_dot'], c['theta2_dot']),
                                            (c['disturbance'], applied)),
        'disturbance': Scalars(t, c['disturbance']),
    }
    return BagData(Path(path) if path else None, 'memory', {k: len(t) for k in series}, series,
                   provenance_.provenance())


def write_run_bag(path, columns: dict, storage: str = 'mcap', depth: int = 1000,
                  system: str = 'iwip') -> Path:
    """
    Write ``run_data(columns, system=system)`` as a bag of its topics; return its path.

    Stamped with ``t``; topic names fully qualified ('/joint_states') as ``ros2 bag record``
    writes them.
    """
    store = typestore()
    types = store.types
    joint_state, header, time_ = (types[JOINT_STATE], types['std_msgs/msg/Header'],
                                  types['builtin_interfaces/msg/Time'])
    float64 = types[FLOAT64]

    def message(series, stamp, k):
        if isinstance(series, Scalars):
            return store.serialize_cdr(float64(data=float(series.value[k])), FLOAT64)
        return store.serialize_cdr(joint_state(
            header=stamp, name=list(series.names), position=series.position[k],
            velocity=series.velocity[k], effort=series.effort[k]), JOINT_STATE)

    data = run_data(columns, system=system)
    writer = open_writer(path, storage)
    try:
        conns = {topic: add_topic(writer, '/' + topic, msgtype, [qos(depth)], store)
                 for topic, msgtype in RUN_TOPICS.items()}
        for k, t in enumerate(np.asarray(columns['t'], dtype=float).tolist()):
            ns = from_seconds(t)
            sec, nanosec = split_ns(ns)
            stamp = header(stamp=time_(sec=sec, nanosec=nanosec), frame_id='')
            for topic in RUN_TOPICS:
                writer.write(conns[topic], ns, message(data.series[topic], stamp, k))
    finally:
        writer.close()
    finish_bag(path, time.time_ns())
    return Path(path)
