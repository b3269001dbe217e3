"""
What ``ros2 bag info`` shows of a rosbag2 directory, and its messages for a player; no ROS.

Works on sqlite3 and mcap bags, from ``ros2 bag record`` or from the package's recorder.
Anything unreadable raises ``bag_format.BagError`` with a one-line message.
"""
from dataclasses import dataclass
from pathlib import Path

from .bag_format import _one_line, BagError
from .bag_read import open_reader


@dataclass
class TopicSummary:
    """One topic of a bag: name, type, count, serialisation format, offered QoS, hash."""

    name: str
    msgtype: str
    count: int
    serialization_format: str
    qos: list
    type_hash: str


@dataclass
class BagSummary:
    """The fields of ``ros2 bag info``."""

    path: Path
    files: list
    size: int
    storage: str
    ros_distro: str
    duration_ns: int
    start_ns: int
    message_count: int
    topics: list

    @property
    def end_ns(self) -> int:
        """Return the end time, start + duration [ns since the epoch]."""
        return self.start_ns + self.duration_ns


def summarize(path) -> BagSummary:
    """Read the metadata of the bag at ``path`` (and check that its storage opens)."""
    import yaml
    path = Path(path)
    reader = open_reader(path)
    try:
        info = yaml.safe_load((path / 'metadata.yaml').read_text())[
            'rosbag2_bagfile_information']
        files = list(info['relative_file_paths'])
        topics = [TopicSummary(c.topic, c.msgtype, c.msgcount, c.ext.serialization_format,
                               list(c.ext.offered_qos_profiles), c.digest or '')
                  for c in reader.connections]
        summary = BagSummary(
            path, files, sum((path / f).stat().st_size for f in files if (path / f).exists()),
            info['storage_identifier'], info.get('ros_distro') or '',
            int(info['duration']['nanoseconds']),
            int(info['starting_time']['nanoseconds_since_epoch']),
            int(info['message_count']), sorted(topics, key=lambda t: t.name))
    except (KeyError, TypeError, ValueError, OSError) as exc:
        raise BagError(f'{path}: invalid metadata.yaml: {_one_line(exc)}') from None
    finally:
        reader.close()
    return summary


def qos_text(qos) -> str:
    """One rosbags ``Qos`` as 'reliable, volatile, keep_last (10)'."""
    def name(value):
        return value.name.lower()
    return f'{name(qos.reliability)}, {name(qos.durability)}, {name(qos.history)} ({qos.depth})'


def count_messages(path) -> dict:
    """Count the messages of each topic by reading them all (not from the metadata)."""
    reader = open_reader(path)
    counts = {}
    try:
        for conn, _, _ in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    except Exception as exc:  # a truncated storage file fails mid-way
        raise BagError(f'{path}: truncated or corrupt bag: {_one_line(exc)}') from None
    finally:
        reader.close()
    return counts


def messages(path, topics=None, start_offset_ns: int = 0):
    """
    Yield (topic, msgtype, offered QoS list, timestamp ns, raw CDR bytes) in time order.

    Only ``topics`` (names with a leading '/') when given; messages before the bag's start
    plus ``start_offset_ns`` are skipped. Raises BagError for an unknown topic or a
    corrupt bag.
    """
    reader = open_reader(path)
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        missing = set(topics or ()) - {c.topic for c in reader.connections}
        if missing:
            raise BagError(f'{path}: no topic {sorted(missing)[0]} in the bag (it has '
                           f'{", ".join(sorted({c.topic for c in reader.connections}))})')
        if not conns or not reader.message_count:
            return
        start = reader.start_time + start_offset_ns
        try:
            for conn, stamp, raw in reader.messages(connections=conns, start=start):
                yield conn.topic, conn.msgtype, list(conn.ext.offered_qos_profiles), stamp, \
                    bytes(raw)
        except Exception as exc:
            raise BagError(f'{path}: truncated or corrupt bag: {_one_line(exc)}') from None
    finally:
        reader.close()
