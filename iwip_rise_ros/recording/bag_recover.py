"""
Rebuild a readable bag from the mcap file a killed recorder leaves (``iwip recover``).

Every complete chunk is kept; the rebuilt bag has an mcap file and a metadata.yaml.
"""
from pathlib import Path
import shutil
import time

from .bag_format import BagError, typestore
from .bag_metadata import finish_bag
from .bag_write import open_writer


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
