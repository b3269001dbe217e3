"""The ``iwip sim`` command line: JSON, CSV and exit codes."""
import csv
import json
import subprocess
import sys

from iwip_rise_ros.core.simulation import CSV_COLUMNS
from iwip_rise_ros.tools.cli import main
import pytest


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'iwip_rise_ros', *args],
                          capture_output=True, text=True, timeout=120)


def test_rise_levant_under_fifty_percent_uncertainty_stays_up():
    proc = run_cli('sim', '--controller', 'rise', '--estimator', 'levant',
                   '--uncertainty', '0.5', '--json')
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out['fell'] is False
    assert abs(out['final']['theta1']) < 1e-3
    assert set(out) >= {'controller', 'estimator', 'duration', 'period', 'fell', 'final',
                        'metrics'}
    assert set(out['metrics']) >= {'theta1', 'tracking', 'e_tau', 'peak_torque', 'torque_tv'}
    assert set(out['metrics']['tracking']) == {'ise', 'iae', 'rmse'}


def test_csv_has_one_row_per_period(tmp_path):
    path = tmp_path / 'run.csv'
    assert main(['sim', '--controller', 'smc', '--duration', '0.5', '--csv', str(path)]) == 0
    with open(path) as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 1 + 500
    assert float(rows[1][1]) == pytest.approx(0.2)


def test_a_fall_exits_one():
    out = run_cli('sim', '--preset', 'table5-theta0', '--estimator', 'true', '--json')
    assert out.returncode == 1 and json.loads(out.stdout)['fell'] is True


@pytest.mark.parametrize('args,names', [
    (['sim', '--preset', 'nonsense'], "unknown preset 'nonsense'"),
    (['sim', '--scenario', 'nonsense'], "unknown scenario 'nonsense'"),
    (['sim', '--estimator', 'nonsense'], "'nonsense'"),
    (['sim', '--period', '-1'], '--period must be finite and > 0'),
    (['sim', '--duration', 'nan'], 'duration must be finite'),
    (['sim', '--noise-std', '-1'], 'noise_std must be in [0, 1]; got -1.0'),
    (['sim', '-p', 'rise_controller.nonsense:=1'], 'rise_controller has no parameter'),
    (['sim', '-p', 'plant.mode:=lockstep'], 'not used by this command'),
    (['sim', '--controller', 'smc', '--preset', 'table2-theta0'], 'is for the rise controller'),
    (['nonsense'], "unknown command 'nonsense'"),
    (['sim', '--uncertainty', 'nan'], 'uncertainty must be finite'),
    (['sim', '--csv', '/nonexistent/dir/run.csv'], '/nonexistent/dir/run.csv')])
def test_bad_names_and_values_exit_two_naming_the_fault(args, names):
    proc = run_cli(*args)
    assert proc.returncode == 2 and proc.stdout == ''
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith('iwip') and names in last, proc.stderr
    assert 'Traceback' not in proc.stderr
