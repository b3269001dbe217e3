"""The metadata rosbag2 (Jazzy) writes, given to a bag that rosbags closed (``finish_bag``)."""
from pathlib import Path


ROS_DISTRO = 'jazzy'


def jazzy_metadata(doc: dict, opened_ns: int) -> str:
    """
    Return the metadata.yaml text of ``doc`` as rosbag2 (Jazzy) writes it.

    ``ros_distro`` is ``jazzy``; an empty bag starts at ``opened_ns`` (wall clock when it
    was opened), with a duration of 0. A bag with messages keeps the start of its first
    message, as rosbag2 computes it.
    """
    import yaml
    info = doc['rosbag2_bagfile_information']
    info['ros_distro'] = ROS_DISTRO
    if not info['message_count']:
        for part in [info] + list(info.get('files') or []):
            part['starting_time'] = {'nanoseconds_since_epoch': int(opened_ns)}
            part['duration'] = {'nanoseconds': 0}
    return yaml.safe_dump(doc, sort_keys=True, default_flow_style=False)


def finish_bag(path, opened_ns: int) -> None:
    """
    Give a bag closed by rosbags the metadata rosbag2 (Jazzy) writes.

    rosbags writes ``ros_distro: rosbags`` and a start of 2**63 - 1 ns for an empty bag;
    metadata.yaml and the sqlite3 ``schema`` and ``metadata`` tables get ``jazzy_metadata``.
    Jazzy's mcap plugin also puts ``topic_type_hash`` (RIHS01) in each channel's metadata
    and writes the ``rosbag2`` records ``ROS_DISTRO`` and ``serialized_metadata`` (that
    text). ``bag_write.open_writer`` writes them with the bag when the installed rosbags is
    a tested one (``bag_write.jazzy_mcap_support``): the mcap file is then only checked.
    Otherwise, and for an empty bag (whose start only ``opened_ns`` gives), the file is
    rewritten with them, a copy of every message.
    """
    import yaml
    path = Path(path)
    meta_file = path / 'metadata.yaml'
    doc = yaml.safe_load(meta_file.read_text())
    text = jazzy_metadata(doc, opened_ns)
    info = doc['rosbag2_bagfile_information']
    hashes = {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
              for t in info['topics_with_message_count']}
    for name in info['relative_file_paths']:
        file = path / name
        if info['storage_identifier'] != 'mcap':
            _update_sqlite3(file, text)
        elif not _has_jazzy_metadata(file, text):
            _rewrite_mcap(file, hashes, text)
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


def _has_jazzy_metadata(file: Path, metadata_text: str) -> bool:
    """Return True if every channel of the mcap ``file`` has its type hash and the records."""
    from mcap.reader import make_reader
    with open(file, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None:
            return False
        records = [m.metadata for m in reader.iter_metadata() if m.name == 'rosbag2']
    return (all('topic_type_hash' in c.metadata for c in summary.channels.values())
            and records == [{'ROS_DISTRO': ROS_DISTRO}, {'serialized_metadata': metadata_text}])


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
