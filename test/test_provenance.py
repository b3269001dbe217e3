"""Provenance (versions, git revision) and the rosbags version the recorder's flush needs."""
import importlib.metadata
from pathlib import Path
import re
import subprocess
import sys

from iwip_rise_ros.recording import bag_format, bag_read, bag_write, provenance
import pytest

REPO = Path(__file__).resolve().parent.parent


def test_provenance_names_this_checkout_and_the_installed_libraries():
    """Version from package.xml, HEAD of the checkout, library versions as installed."""
    p = provenance.provenance()
    xml = re.search(r'<version>(.+)</version>', (REPO / 'package.xml').read_text()).group(1)
    assert p['version'] == xml
    head = subprocess.run(['git', '-C', str(REPO), 'rev-parse', 'HEAD'], capture_output=True,
                          text=True, check=True).stdout.strip()
    assert p['git_revision'] == head
    dirty = subprocess.run(['git', '-C', str(REPO), 'status', '--porcelain',
                            '--untracked-files=no'], capture_output=True, text=True,
                           check=True).stdout.strip()
    assert p['git_dirty'] is bool(dirty)
    assert p['versions']['numpy'] == importlib.metadata.version('numpy')
    assert p['versions']['rosbags'] == importlib.metadata.version('rosbags')
    assert re.fullmatch(r'\d+\.\d+\.\d+', p['versions']['rclpy'])
    code = ('import sys; from iwip_rise_ros.recording import provenance; '
            'provenance.provenance(); print("rclpy" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == 'False'


def test_outside_a_checkout_the_revision_is_unknown(tmp_path, monkeypatch):
    """A copy of the package outside any git checkout reports 'unknown' and no dirty flag."""
    monkeypatch.setattr(provenance, 'ROOT', tmp_path)
    assert provenance.git_revision() == ('unknown', None)


def test_setup_py_takes_its_version_from_package_xml():
    """setup.py reads package.xml: one place for the version."""
    out = subprocess.run([sys.executable, 'setup.py', '--version'], cwd=REPO,
                         capture_output=True, text=True, check=True).stdout.split()
    assert out[-1] == provenance.package_version()


def test_custom_data_round_trip():
    """Flat string keys for the bag's custom data, read back to the same dict."""
    data = provenance.custom_data()
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in data.items())
    assert provenance.from_custom_data(data) == provenance.provenance()
    assert provenance.from_custom_data({'other': 'x'}) is None


@pytest.mark.parametrize('storage', bag_format.STORAGES)
def test_bags_record_the_provenance(tmp_path, run, storage):
    """write_run_bag's metadata.yaml holds the provenance; read_bag returns it."""
    path = bag_write.write_run_bag(tmp_path / 'bag', run.columns, storage)
    text = (path / 'metadata.yaml').read_text()
    assert provenance.provenance()['git_revision'] in text
    assert bag_read.read_bag(path).provenance == provenance.provenance()


def test_the_installed_rosbags_is_the_one_flush_mcap_was_tested_with():
    """setup.py's rosbags range, the flush's tested versions and the install agree."""
    installed = importlib.metadata.version('rosbags')
    assert bag_write.flush_support() is None, bag_write.flush_support()
    assert installed.startswith(bag_write.ROSBAGS_FLUSH_VERSIONS)
    setup = (REPO / 'setup.py').read_text()
    low, high = re.search(r"'rosbags>=([\d.]+),<([\d.]+)'", setup).groups()
    assert all(v.startswith(low + '.') and not v.startswith(high)
               for v in bag_write.ROSBAGS_FLUSH_VERSIONS)


def test_flush_mcap_puts_every_message_on_disk_before_close(tmp_path, run):
    """After flush_mcap, the mcap file alone (as a SIGKILL leaves it) holds each message."""
    from mcap.exceptions import EndOfFile
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    writer = bag_write.open_writer(tmp_path / 'bag', 'mcap')
    try:
        conn = bag_write.add_topic(writer, '/effort', bag_format.FLOAT64, [bag_write.qos(10)])
        store = bag_format.typestore()
        float64 = store.types[bag_format.FLOAT64]
        for k in range(50):  # far below bag_mcap.CHUNK_BYTES: nothing written unflushed
            writer.write(conn, k, store.serialize_cdr(float64(data=float(k)), bag_format.FLOAT64))
        mcap = tmp_path / 'bag' / 'bag.mcap'
        before = mcap.read_bytes()
        bag_write.flush_mcap(writer, wait=True)
        after = mcap.read_bytes()
        stamps = []
        with open(mcap, 'rb') as stream:
            with pytest.raises(EndOfFile):  # no footer yet, as a killed recorder leaves it
                for record in StreamReader(stream).records:
                    if isinstance(record, Message):
                        stamps.append(record.log_time)
        assert len(after) > len(before)
        assert stamps == list(range(50))
        bag_write.flush_mcap(writer, wait=True)  # nothing pending: no empty chunk
        assert mcap.read_bytes() == after
    finally:
        writer.close()
    assert bag_read.read_bag(tmp_path / 'bag').counts['effort'] == 50
