"""
rosbags' mcap storage writing what Jazzy's rosbag2 mcap plugin writes (``JazzyMcapWriter``).

It relies on the internals of rosbags' ``McapWriter``: ``bag_write.open_writer`` uses it
only when ``bag_write.jazzy_mcap_support`` accepts the installed rosbags. Its file is a
``BackgroundFile``: the disk's stalls stall a thread of its own, not the recorder's (nor,
in ``composed --record``, the loop's).
"""
from collections import defaultdict
from io import BytesIO
import queue
import struct
import threading
import time

from rosbags.rosbag2.storage_mcap import (Channel, McapWriter, PendingChunk, write_channel,
                                          write_record, write_schema, write_string,
                                          write_uint16, write_uint32, write_uint64)

from .bag_metadata import jazzy_metadata, ROS_DISTRO


SCHEMA, CHANNEL, FOOTER, CHUNK_INDEX, STATISTICS = 0x03, 0x04, 0x02, 0x08, 0x0B
CHUNK, MESSAGE_INDEX = 0x06, 0x07
METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END = 0x0C, 0x0D, 0x0E, 0x0F
MAGIC = b'\x89MCAP0\r\n'
INDEX_ENTRY = struct.Struct('<QQ')     # a message index entry: log time, offset in the chunk
CHUNK_BYTES = 128 * 1024
"""A chunk is closed once it holds more (rosbags: 1 MiB). Closing one costs ~0.75 ms a MiB in
the writing thread: up to 2.5 ms for a 1 MiB chunk in ``composed --record``'s loop, 0.1-0.4 ms
for 128 KiB (docs/benchmarks.md)."""


def _string_map(pairs: dict) -> bytes:
    """Serialize ``pairs`` as an mcap map of strings (without its length)."""
    data = BytesIO()
    for key, value in pairs.items():
        write_string(data, key)
        write_string(data, value)
    return data.getvalue()


class BackgroundFile:
    """
    A binary file written by a thread of its own: ``write`` hands a copy over and returns.

    The page cache's writeback every 5 s held a writer for 30-370 ms here (a bag on the
    VM's disk; none on tmpfs); in ``composed --record`` that was the loop's thread. Order
    is kept; ``flush`` asks the thread to flush (and waits with ``wait``); ``close`` waits
    for it. An OSError of the thread (ENOSPC) is raised by the next call; what comes after
    it is not written.
    """

    def __init__(self, file):
        """Take over ``file`` (open for writing) and start the thread."""
        self.file = file
        self.position = file.tell()
        self.error = None
        self.pending = queue.SimpleQueue()
        self.thread = threading.Thread(target=self._write_out, name='bag file', daemon=True)
        self.thread.start()

    def write(self, data) -> int:
        """Queue a copy of ``data`` (bytes, or a buffer about to change); return its size."""
        self._raise()
        data = bytes(data)
        self.pending.put(data)
        self.position += len(data)
        return len(data)

    def tell(self) -> int:
        """Return the position after everything written so far, as the file will have it."""
        return self.position

    def flush(self, wait: bool = False) -> None:
        """Have the thread flush the file once what came before is written; ``wait`` for it."""
        self._raise()
        done = threading.Event()
        self.pending.put(done)
        if wait:
            done.wait()
            self._raise()

    def close(self) -> None:
        """Write out what is queued, stop the thread, close the file."""
        self.pending.put(None)
        self.thread.join()
        self.file.close()
        self._raise()

    def _raise(self):
        if self.error is not None:
            raise self.error

    def _write_out(self):
        while (item := self.pending.get()) is not None:
            flush = isinstance(item, threading.Event)
            if self.error is None:
                try:
                    self.file.flush() if flush else self.file.write(item)
                except OSError as exc:
                    self.error = exc
            if flush:
                item.set()


class PackedIndex:
    """A channel's message index in the pending chunk, packed as each message is written."""

    __slots__ = ('data',)

    def __init__(self):
        """Start empty."""
        self.data = bytearray()

    def append(self, entry):
        """Add ``(log time, offset)``, as rosbags' ``write`` appends it to a list."""
        self.data += INDEX_ENTRY.pack(*entry)


class JazzyMcapWriter(McapWriter):
    """
    rosbags' ``McapWriter`` with Jazzy's channel metadata and ``rosbag2`` metadata records.

    Each channel's metadata has the ``topic_type_hash`` (RIHS01) after its
    ``offered_qos_profiles``; a ``rosbag2`` record ``{'ROS_DISTRO': 'jazzy'}`` follows the
    header, and the close writes a ``rosbag2`` record whose ``serialized_metadata`` is the
    metadata.yaml text ``bag_metadata.finish_bag`` writes for a bag with messages. Its
    chunks are the bytes rosbags writes, their message indexes packed message by message
    (``PackedIndex``), closed at :data:`CHUNK_BYTES`.
    """

    message_index = PackedIndex     # of each channel of the pending chunk

    def __init__(self, path, compression) -> None:
        """Open the file as rosbags does and write the ``ROS_DISTRO`` record."""
        super().__init__(path, compression)
        self.bio = BackgroundFile(self.bio)
        self.chunk.msgs = defaultdict(self.message_index)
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

    def write(self, connection, timestamp: int, data) -> None:
        """Write one message as rosbags does, closing the chunk past :data:`CHUNK_BYTES`."""
        super().write(connection, timestamp, data)
        if self.chunk.bio.tell() > CHUNK_BYTES:
            self.close_chunk()

    def close_chunk(self) -> None:
        """
        Write the pending chunk, its message indexes and keep its chunk index, as rosbags.

        rosbags packs the indexes here, 8 bytes a call: 4 ms for a 1 MiB chunk (6,400 joint
        states), a pause of the loop when it records in process (``composed --record``).
        """
        chunk = self.chunk
        rec = BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, chunk.bio.tell())
        write_uint32(rec, 0)
        compressed = self.compressor(chunk.bio.getvalue())
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        rec.write(compressed)
        chunk_start = self.bio.tell()
        write_record(self.bio, CHUNK, rec)
        chunk_end = self.bio.tell()
        offsets = []
        for cid, index in chunk.msgs.items():
            offsets.append((cid, self.bio.tell()))
            rec = BytesIO()
            write_uint16(rec, cid)
            write_uint32(rec, len(index.data))
            rec.write(index.data)       # the one change: packed already, not entry by entry
            write_record(self.bio, MESSAGE_INDEX, rec)
        rec = BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, chunk_start)
        write_uint64(rec, chunk_end - chunk_start)
        write_uint32(rec, len(offsets) * 10)
        for cid, offset in offsets:
            write_uint16(rec, cid)
            write_uint64(rec, offset)
        write_uint64(rec, self.bio.tell() - chunk_end)
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        write_uint64(rec, chunk.bio.tell())
        self.chunks.append(rec)
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(self.message_index))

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
