"""
Write rosbag2 bags with ``rosbags`` (metadata version 9), no ROS needed.

``open_writer`` opens one with this process's provenance in its custom data, ``add_topic``
registers a topic with its offered QoS (``qos``), ``flush_mcap`` writes the pending chunk
of an open mcap bag, and ``write_run_bag`` writes the columns of an offline run.
"""
import math
from pathlib import Path
import time

import numpy as np

from . import provenance as provenance_
from .bag_format import _one_line, BagError, FLOAT64, JOINT_STATE, RUN_TOPICS, STORAGES, typestore
from .bag_metadata import finish_bag
from ..contract.stamps import from_seconds, split_ns
from ..contract.topics import JOINTS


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
