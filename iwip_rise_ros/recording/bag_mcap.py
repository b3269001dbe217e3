"""
rosbags' mcap storage writing what Jazzy's rosbag2 mcap plugin writes (``JazzyMcapWriter``).

It relies on the internals of rosbags' ``McapWriter``: ``bag_write.open_writer`` uses it
only when ``bag_write.jazzy_mcap_support`` accepts the installed rosbags.
"""
from io import BytesIO
import time

from rosbags.rosbag2.storage_mcap import (Channel, McapWriter, write_channel, write_record,
                                          write_schema, write_string, write_uint16,
                                          write_uint32, write_uint64)

from .bag_metadata import jazzy_metadata, ROS_DISTRO


SCHEMA, CHANNEL, FOOTER, CHUNK_INDEX, STATISTICS = 0x03, 0x04, 0x02, 0x08, 0x0B
METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END = 0x0C, 0x0D, 0x0E, 0x0F
MAGIC = b'\x89MCAP0\r\n'


def _string_map(pairs: dict) -> bytes:
    """Serialize ``pairs`` as an mcap map of strings (without its length)."""
    data = BytesIO()
    for key, value in pairs.items():
        write_string(data, key)
        write_string(data, value)
    return data.getvalue()


class JazzyMcapWriter(McapWriter):
    """
    rosbags' ``McapWriter`` with Jazzy's channel metadata and ``rosbag2`` metadata records.

    Each channel's metadata has the ``topic_type_hash`` (RIHS01) after its
    ``offered_qos_profiles``; a ``rosbag2`` record ``{'ROS_DISTRO': 'jazzy'}`` follows the
    header, and the close writes a ``rosbag2`` record whose ``serialized_metadata`` is the
    metadata.yaml text ``bag_metadata.finish_bag`` writes for a bag with messages.
    """

    def __init__(self, path, compression) -> None:
        """Open the file as rosbags does and write the ``ROS_DISTRO`` record."""
        super().__init__(path, compression)
        self.opened_ns = time.time_ns()
        self.metadata_indexes: list = []
        self._write_metadata({'ROS_DISTRO': ROS_DISTRO})

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        """Add the channel of ``connection``, with its QoS profiles and its type hash."""
        metadata = _string_map({'offered_qos_profiles': offered_qos_profiles,
                                'topic_type_hash': connection.digest})
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     connection.ext.serialization_format, metadata))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def close(self, version: int, metadata: str) -> None:
        """Write the pending chunk, the ``serialized_metadata`` record, the summary, close."""
        import yaml
        if self.chunk.bio.tell():
            self.close_chunk()
        doc = {'rosbag2_bagfile_information': yaml.safe_load(metadata)}
        self._write_metadata({'serialized_metadata': jazzy_metadata(doc, self.opened_ns)})
        data_end = BytesIO()
        write_uint32(data_end, 0)
        write_record(self.bio, DATA_END, data_end)
        summary_start = self.bio.tell()
        offsets = BytesIO()
        for opcode, group in self._summary_groups():
            if group.tell():
                offset = BytesIO()
                offset.write(bytes([opcode]))
                write_uint64(offset, self.bio.tell())
                write_uint64(offset, group.tell())
                write_record(offsets, SUMMARY_OFFSET, offset)
                self.bio.write(group.getbuffer())
        offsets_start = self.bio.tell()
        self.bio.write(offsets.getbuffer())
        footer = BytesIO()
        write_uint64(footer, summary_start)
        write_uint64(footer, offsets_start)
        write_uint32(footer, 0)
        write_record(self.bio, FOOTER, footer)
        self.bio.write(MAGIC)
        self.bio.close()

    def _write_metadata(self, pairs: dict) -> None:
        """Write a ``rosbag2`` metadata record of ``pairs`` and keep its index."""
        start = self.bio.tell()
        record = BytesIO()
        write_string(record, 'rosbag2')
        data = _string_map(pairs)
        write_uint32(record, len(data))
        record.write(data)
        write_record(self.bio, METADATA, record)
        index = BytesIO()
        write_uint64(index, start)
        write_uint64(index, self.bio.tell() - start)
        write_string(index, 'rosbag2')
        self.metadata_indexes.append(index)

    def _summary_groups(self):
        """Return the summary's groups of records, each ``(opcode, records as bytes)``."""
        schemas, channels, chunks, metadata, statistics = (BytesIO() for _ in range(5))
        for schema in self.schemas:
            write_schema(schemas, schema)
        for channel in self.channels:
            write_channel(channels, channel, self.schemas)
        for chunk in self.chunks:
            write_record(chunks, CHUNK_INDEX, chunk)
        for index in self.metadata_indexes:
            write_record(metadata, METADATA_INDEX, index)
        stats = BytesIO()
        write_uint64(stats, sum(self.channel_stats.values()))
        write_uint16(stats, len(self.schemas))
        write_uint32(stats, len(self.channels))
        write_uint32(stats, 0)  # attachments
        write_uint32(stats, len(self.metadata_indexes))
        write_uint32(stats, len(self.chunks))
        write_uint64(stats, self.message_start_time)
        write_uint64(stats, self.message_end_time)
        write_uint32(stats, len(self.channel_stats) * 10)
        for cid, count in sorted(self.channel_stats.items()):
            write_uint16(stats, cid)
            write_uint64(stats, count)
        write_record(statistics, STATISTICS, stats)
        return ((SCHEMA, schemas), (CHANNEL, channels), (CHUNK_INDEX, chunks),
                (METADATA_INDEX, metadata), (STATISTICS, statistics))
