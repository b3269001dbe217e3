"""``iwip experiment``: the closed loop over separate node processes, recorded and reported."""
import json
import subprocess
import sys

from iwip_rise_ros.recording.bags import read_bag
import pytest


def experiment(tmp_path, *args, name='run'):
    out = tmp_path / name
    proc = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'experiment', '--out',
                           str(out), *args], capture_output=True, text=True, timeout=600)
    return proc, out


@pytest.mark.parametrize('mode', [[], ['--composed']])
def test_recorded_run_is_upright_and_complete(tmp_path, mode):
    proc, out = experiment(tmp_path, '--duration', '7', '--json', *mode)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary == json.loads((out / 'metrics.json').read_text())
    assert summary['fell'] is False
    assert abs(summary['final']['theta1']) < 1e-2
    counts = summary['messages']
    for topic in ('ground_truth/joint_states', 'disturbance'):
        assert counts[topic] == 7001, counts
    # joint_states also holds the repeats of sample 0 sent until the loop answered it.
    stamps = read_bag(out / 'bag').get('joint_states').t
    assert len(set(stamps.tolist())) == 7001 and stamps[-1] == pytest.approx(7.0)
    for topic in ('estimated_joint_states', 'effort'):
        assert counts[topic] >= 7000, counts
    assert sorted(p.name for p in (out / 'figures').glob('*.png')) == [
        'controller_state.png', 'states.png', 'theta1.png', 'torque.png', 'wheel_speed.png']
    nodes = {name.rsplit('/', 1)[-1] for name in summary['diagnostics']}
    assert {'plant', 'levant_differentiator', 'rise_controller'} <= nodes, nodes
    assert summary['diagnostics']['/rise_controller']['values']['lifecycle state'] == 'active'
    assert (out / 'bag' / 'metadata.yaml').is_file()
    report = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'report', str(out / 'bag'),
                             '--json'], capture_output=True, text=True, timeout=120)
    assert report.returncode == 0, report.stderr
    assert json.loads(report.stdout)['runs'][0]['metrics'] == summary['metrics']


def test_a_fall_exits_nonzero_with_a_message(tmp_path):
    proc, _ = experiment(tmp_path, '--preset', 'table5-theta0', '--estimator', 'true',
                         '--duration', '3')
    assert proc.returncode == 1
    assert 'fell' in proc.stderr


def test_a_node_that_fails_to_start_exits_nonzero(tmp_path):
    proc, _ = experiment(tmp_path, '--duration', '2', '-p', 'plant.theta0:=99.0')
    assert proc.returncode == 1
    assert 'plant' in proc.stderr and 'Traceback' not in proc.stderr


@pytest.mark.parametrize('args', [['--scenario', 'nonsense'], ['-p', 'plant-theta0=1'],
                                  ['--preset', 'nonsense'], ['--duration', '0']])
def test_bad_arguments_exit_two(tmp_path, args):
    proc, _ = experiment(tmp_path, *args)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
