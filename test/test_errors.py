"""Clear one-line errors and non-zero exits for bad files and unwritable outputs (issue 13)."""
import contextlib
import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

REPO = Path(__file__).resolve().parent.parent
MALFORMED = 'plant:\n  ros__parameters: [unclosed\n'
IWIP = ['-c', 'import sys; from iwip_rise_ros.tools.cli import main; sys.exit(main())']
UNSAFE = 'plant:\n  ros__parameters:\n    theta0: !!python/object/apply:os.system ["true"]\n'


def _run(*args, timeout=60.0):
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(REPO), env.get('PYTHONPATH', '')])
    return subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def _one_line(proc) -> str:
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert 'Traceback' not in proc.stderr, proc.stderr
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.mark.parametrize('text, says', [(MALFORMED, 'not valid safe YAML'),
                                        (UNSAFE, 'not valid safe YAML')])
def test_experiment_refuses_a_bad_params_file_at_once(tmp_path, text, says):
    params = tmp_path / 'params.yaml'
    params.write_text(text)
    proc = _run(*IWIP, 'experiment', '--params-file', str(params),
                '--out', str(tmp_path / 'run'), timeout=30.0)
    assert proc.returncode == 2 and says in _one_line(proc)
    assert not (tmp_path / 'run').exists()


@pytest.mark.parametrize('text', [MALFORMED, UNSAFE])
def test_a_node_refuses_a_bad_params_file_in_one_line(tmp_path, text):
    params = tmp_path / 'params.yaml'
    params.write_text(text)
    proc = _run('-m', 'iwip_rise_ros.nodes.plant', '--ros-args', '--params-file', str(params))
    assert proc.returncode == 2
    assert 'error:' in proc.stderr and 'Traceback' not in proc.stderr, proc.stderr


@contextlib.contextmanager
def _tmpfs(path: Path, options: str):
    """Mount a tmpfs with ``options`` on ``path``; always unmounted after (root only)."""
    path.mkdir()
    if subprocess.run(['mount', '-t', 'tmpfs', '-o', options, 'tmpfs', str(path)],
                      capture_output=True).returncode != 0:
        pytest.skip('cannot mount a tmpfs here (needs root)')
    try:
        yield path
    finally:
        subprocess.run(['umount', '-l', str(path)], check=False)


def test_read_only_output_directory_is_one_line_everywhere(tmp_path):
    with _tmpfs(tmp_path / 'ro', 'ro,size=1m') as ro:
        proc = _run(*IWIP, 'experiment', '--out', str(ro / 'run'))
        assert proc.returncode == 2 and 'cannot write' in _one_line(proc)
        proc = _run('-m', 'iwip_rise_ros.nodes.bag_recorder', '--ros-args', '-p',
                    f'bag_path:={ro / "bag"}')
        assert proc.returncode == 2 and 'bag_recorder:' in _one_line(proc)
        proc = _run(*IWIP, 'report', str(REPO / 'no-such-bag'),
                    '--figures', str(ro / 'figures'))
        assert proc.returncode == 2 and 'iwip report' in _one_line(proc)


def test_a_full_disk_closes_the_bag_with_metadata_for_what_was_written(tmp_path):
    """The recorder on a 6 MiB tmpfs, fed large JointStates until the disk is full."""
    import rclpy
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import JointState
    with _tmpfs(tmp_path / 'small', 'size=6m') as small:
        env = dict(os.environ)
        env['PYTHONPATH'] = os.pathsep.join([str(REPO), env.get('PYTHONPATH', '')])
        rec = subprocess.Popen(
            [sys.executable, '-m', 'iwip_rise_ros.nodes.bag_recorder', '--ros-args', '-p',
             f'bag_path:={small / "bag"}', '-p', 'topics:=["joint_states"]'],
            env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
            stdin=subprocess.DEVNULL)
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node('test_filler', context=context)
        try:
            pub = node.create_publisher(JointState, 'joint_states', 100)
            big = JointState(name=[f'j{i}' for i in range(2000)], position=[0.0] * 2000)
            end = time.monotonic() + 60.0
            while rec.poll() is None and time.monotonic() < end:
                pub.publish(big)
                time.sleep(0.002)
            assert rec.poll() is not None, 'the recorder never stopped on the full disk'
        finally:
            if rec.poll() is None:
                rec.kill()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        stderr = rec.stderr.read()
        assert rec.returncode == 1 and 'Traceback' not in stderr, stderr
        assert 'disk nearly full' in stderr or 'no space left' in stderr, stderr
        with Reader(small / 'bag') as reader:
            assert reader.message_count > 0
            assert sum(1 for _ in reader.messages()) == reader.message_count
