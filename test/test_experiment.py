"""``iwip experiment``: the closed loop over separate node processes, recorded and reported."""
import json
import subprocess
import sys

import pytest


def experiment(tmp_path, *args, name='run'):
    out = tmp_path / name
    proc = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'experiment', '--out',
                           str(out), *args], capture_output=True, text=True, timeout=600)
    return proc, out


def test_recorded_run_is_upright_and_complete(tmp_path):
    proc, out = experiment(tmp_path, '--duration', '7', '--json')
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary == json.loads((out / 'metrics.json').read_text())
    assert summary['fell'] is False
    assert abs(summary['final']['theta1']) < 1e-2
    assert summary['messages']['ground_truth/joint_states'] >= 7000
    for png in ('theta1', 'wheel', 'torque'):
        assert any(png in p.name for p in (out / 'figures').glob('*.png'))
    assert (out / 'bag' / 'metadata.yaml').is_file()
    report = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'report', str(out / 'bag'),
                             '--json'], capture_output=True, text=True, timeout=120)
    assert report.returncode == 0, report.stderr
    assert json.dumps(summary['metrics']['tracking']['iae'])[:8] in report.stdout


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
                                  ['--preset', 'nonsense']])
def test_bad_arguments_exit_two(tmp_path, args):
    proc, _ = experiment(tmp_path, *args)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
