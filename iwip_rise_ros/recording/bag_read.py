"""
Read a rosbag2 bag (ours or ``ros2 bag record``'s, sqlite3 or mcap) into numpy series.

``read_bag`` turns the topics of ``DEFAULT_TOPICS`` into one ``JointStates``,
``Scalars``, ``ControllerStates`` or ``Transitions`` a topic, and reads back the provenance
of the code that wrote the bag (``BagData.provenance``, from its custom data).

Times: JointState series use their header stamps (sim time); std_msgs/Float64 has no header,
so its series use the bag timestamp, which the recorder takes from its ROS clock (sim time
from /clock when ``use_sim_time`` is true).
"""
from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from . import provenance as provenance_
from .bag_format import (_one_line, BagError, DEFAULT_TOPICS, JOINT_STATE, TRANSITION_EVENT,
                         typestore)
from ..contract.stamps import stamp_ns, to_seconds
from ..contract.topics import (CONTROLLER_STATE, GROUND_TRUTH, JOINTS, SYSTEM_JOINTS,
                               system_of_joints)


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

    @property
    def system(self) -> str:
        """Return the class-I system recorded: by the ground truth's joint names, else any's."""
        truth = self.get(GROUND_TRUTH.name)
        if truth is not None:
            return system_of_joints(truth.names)
        return system_of_joints([name for series in self.series.values()
                                 if isinstance(series, JointStates) for name in series.names])

    @property
    def joints(self) -> tuple:
        """Return the (unactuated, actuated) names of :attr:`system` (contract.topics)."""
        return SYSTEM_JOINTS[self.system]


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


def read_bag(path, topics=None) -> BagData:
    """
    Read a rosbag2 directory (ours or ``ros2 bag record``'s, sqlite3 or mcap).

    Topics of ``DEFAULT_TOPICS`` (or of those, only ``topics``) become series; other topics
    are only counted. Raises ``BagError`` with a one-line message for anything that is not a
    readable bag of them.
    """
    path = Path(path)
    reader = open_reader(path)
    store = typestore()
    try:
        wanted, counts = {}, {}
        for conn in reader.connections:
            topic = conn.topic.lstrip('/')
            counts[topic] = counts.get(topic, 0) + conn.msgcount
            if topic in DEFAULT_TOPICS and (topics is None or topic in topics):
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
