"""``iwip report``: metrics of both error definitions, comparison, exports, figures, bad bags."""
import csv
import json
import shutil
import struct

from iwip_rise_ros.contract.topics import system_of_joints
from iwip_rise_ros.core import simulation
from iwip_rise_ros.core.run_description import class_one_loop, describe_run
from iwip_rise_ros.core.simulation import simulate_run
from iwip_rise_ros.recording import bag_format, bag_read, bag_write, figures, replay
from iwip_rise_ros.recording.figures import write_figures
from iwip_rise_ros.tools import cli
from iwip_rise_ros.tools.workflows.report import flat
import numpy as np
import pytest


PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
FIGURES = ('states.png', 'theta1.png', 'wheel_speed.png', 'torque.png')


def simulate(controller):
    """Run 2 s of scenario exp1 (noise, Levant, theta1_hat(0) = 0.16)."""
    return simulate_run(describe_run(controller=controller, scenario_name='exp1', duration=2.0))


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """
    RISE in an mcap bag and SMC in a sqlite3 bag, with their in-process results.

    The results as the bags read back: the last row, with no torque sample after it, drops.
    """
    root = tmp_path_factory.mktemp('runs')
    out = {}
    for kind, storage in (('rise', 'mcap'), ('smc', 'sqlite3')):
        result = simulate(kind)
        back = type(result)({k: v[:-1] for k, v in result.columns.items()}, result.fell)
        out[kind] = (bag_write.write_run_bag(root / kind, result.columns, storage), back)
    return out


def report(capsys, *args):
    """Run ``iwip report`` in-process; return (exit code, stdout, stderr)."""
    code = cli.main(['report', *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def close(a, b):
    """Equal to 1e-9 relative, NaN equal to NaN."""
    return a == pytest.approx(b, rel=1e-9, abs=0.0, nan_ok=True)


def test_json_metrics_and_improvements(capsys, runs):
    """Both bags (mcap, sqlite3): metrics equal the runs', improvements metrics.improvement."""
    (rise, rise_run), (smc, smc_run) = runs['rise'], runs['smc']
    code, out, err = report(capsys, rise, '--baseline', smc, '--json')
    assert code == 0, err
    result = json.loads(out)
    assert result['baseline'] == 'smc' and result['window'] is None
    by_label = {r['label']: r for r in result['runs']}
    assert [r['label'] for r in result['runs']] == ['smc', 'rise']
    assert by_label['rise']['storage'] == 'mcap' and by_label['smc']['storage'] == 'sqlite3'
    for label, run_ in (('rise', rise_run), ('smc', smc_run)):
        want = flat(run_.metrics())
        got = flat(by_label[label]['metrics'])
        assert set(got) == set(want)
        for key, value in want.items():
            assert close(got[key] if got[key] is not None else float('nan'), value), key
    assert 'improvement' not in by_label['smc']
    base, this = flat(smc_run.metrics()), flat(rise_run.metrics())
    impr = by_label['rise']['improvement']
    for key in ('tracking.ise', 'tracking.iae', 'tracking.rmse', 'theta1.ise', 'theta1.iae',
                'theta1.rmse', 'e_tau', 'peak_torque', 'torque_tv'):
        assert close(impr[key], 100.0 * (base[key] - this[key]) / base[key]), key


def test_window_and_text_table(capsys, runs):
    """--window restricts the samples; the table names both error definitions."""
    (rise, rise_run), (smc, _) = runs['rise'], runs['smc']
    code, out, err = report(capsys, rise, '--window', 0.5, 1.5, '--json')
    assert code == 0, err
    got = flat(json.loads(out)['runs'][0]['metrics'])
    want = flat(rise_run.metrics((0.5, 1.5)))
    assert got['samples'] == want['samples'] == 1001
    assert close(got['tracking.ise'], want['tracking.ise'])
    assert close(got['theta1.iae'], want['theta1.iae'])
    code, out, err = report(capsys, smc, rise, '--baseline', smc)
    assert code == 0, err
    assert 'e = theta1 - theta1d' in out and '\ne = theta1\n' in out
    assert 'improvement % vs smc' in out
    ise = flat(rise_run.metrics())['tracking.ise']
    assert f'{ise:.4g} (' in out


def test_csv_export(tmp_path, capsys, runs):
    """--csv: one row a (bag, quantity), the same numbers as --json."""
    (rise, _), (smc, _) = runs['rise'], runs['smc']
    path = tmp_path / 'metrics.csv'
    code, out, err = report(capsys, rise, smc, '--baseline', smc, '--csv', path, '--json')
    assert code == 0, err
    result = json.loads(out)
    with open(path, newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * len(flat(result['runs'][0]['metrics']))
    for row in rows:
        r = next(r for r in result['runs'] if r['label'] == row['label'])
        value = flat(r['metrics'])[row['quantity']]
        assert close(float(row['value']), float('nan') if value is None else value)
        if row['improvement_pct']:
            assert close(float(row['improvement_pct']), r['improvement'][row['quantity']])
    assert {row['label'] for row in rows if row['improvement_pct']} == {'rise'}


def png_size(path):
    """(width, height) from a PNG's IHDR chunk, after checking the signature."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b'IHDR'
    return struct.unpack('>II', data[16:24])


def test_figures(tmp_path, capsys, runs):
    """--figures with --zoom writes the four PNGs; valid, non-empty, the expected sizes."""
    (rise, _), (smc, _) = runs['rise'], runs['smc']
    code, out, err = report(capsys, rise, smc, '--figures', tmp_path / 'fig', '--zoom', 0.2, 0.6)
    assert code == 0, err
    for name in FIGURES:
        path = tmp_path / 'fig' / name
        assert f'written: {path}' in out
        width, height = png_size(path)
        assert width >= 600 and height >= 300
        assert path.stat().st_size > 20_000
    written = write_figures(bag_read.read_bag(rise), tmp_path / 'one')
    assert [p.name for p in written] == list(FIGURES)
    assert all(png_size(p)[0] > 0 for p in written)


def bad_bags(root, good):
    """Bags that are missing, foreign, truncated, empty or of the wrong message types."""
    cases = {'missing': root / 'nothing-here'}
    cases['foreign dir'] = root / 'foreign'
    cases['foreign dir'].mkdir()
    (cases['foreign dir'] / 'notes.txt').write_text('not a bag')
    cases['foreign metadata'] = root / 'foreign_meta'
    cases['foreign metadata'].mkdir()
    (cases['foreign metadata'] / 'metadata.yaml').write_text('hello: [unclosed')
    cases['a file'] = root / 'file.bag'
    cases['a file'].write_text('x')
    for kind, bag in (('truncated mcap', good['rise']), ('truncated sqlite3', good['smc'])):
        cases[kind] = shutil.copytree(bag, root / kind.replace(' ', '_'))
        data = next(p for p in cases[kind].iterdir() if p.name != 'metadata.yaml')
        data.write_bytes(data.read_bytes()[:data.stat().st_size // 3])
    writer = bag_write.open_writer(root / 'empty')
    bag_write.add_topic(writer, '/ground_truth/joint_states', bag_format.JOINT_STATE)
    writer.close()
    cases['empty'] = root / 'empty'
    store = bag_format.typestore()
    writer = bag_write.open_writer(root / 'wrong_types')
    conn = bag_write.add_topic(writer, '/effort', 'std_msgs/msg/String', store=store)
    writer.write(conn, 1, store.serialize_cdr(store.types['std_msgs/msg/String'](data='x'),
                                              'std_msgs/msg/String'))
    writer.close()
    cases['wrong types'] = root / 'wrong_types'
    writer = bag_write.open_writer(root / 'no_truth')
    conn = bag_write.add_topic(writer, '/effort', bag_format.FLOAT64, store=store)
    writer.write(conn, 1, store.serialize_cdr(store.types[bag_format.FLOAT64](data=1.0),
                                              bag_format.FLOAT64))
    writer.close()
    cases['no ground truth'] = root / 'no_truth'
    return cases


EXPECTED = {'missing': 'no such bag', 'foreign dir': 'not a rosbag2 directory',
            'foreign metadata': 'unreadable bag', 'a file': 'not a rosbag2 directory',
            'truncated mcap': 'truncated', 'truncated sqlite3': 'truncated',
            'empty': 'holds no message', 'wrong types': 'has type std_msgs/msg/String',
            'no ground truth': 'no ground_truth/joint_states'}


def test_bad_bags_exit_2_with_one_line(tmp_path, capsys, runs):
    """Every bad bag: exit code 2, one line on stderr naming the problem, no traceback."""
    cases = bad_bags(tmp_path, {k: v[0] for k, v in runs.items()})
    for kind, path in cases.items():
        code, out, err = report(capsys, path)
        assert code == 2, (kind, out, err)
        assert len(err.strip().splitlines()) == 1, (kind, err)
        assert err.startswith('iwip report: ') and EXPECTED[kind] in err, (kind, err)
        assert 'Traceback' not in err


def test_bad_arguments_exit_2(tmp_path, capsys, runs):
    """Empty or reversed windows, --zoom without --figures, a window with no sample."""
    rise = runs['rise'][0]
    for args in (('--window', 1.0, 1.0), ('--window', 2.0, 1.0), ('--zoom', 0.0, 1.0),
                 ('--window', 50.0, 60.0)):
        code, _, err = report(capsys, rise, *args)
        assert code == 2 and len(err.strip().splitlines()) == 1, (args, err)


@pytest.fixture(scope='module')
def class_one_bags(tmp_path_factory):
    """Write a TORA RISE and an acrobot SMC run (2 s, Levant, noise) as bags; with results."""
    root = tmp_path_factory.mktemp('class_one')
    out = {}
    for name, kind in (('tora', 'rise'), ('acrobot', 'smc')):
        result = simulation.run_closed_loop(*class_one_loop(name, kind, seed=2),
                                            2.0, 1e-3)
        back = type(result)({k: v[:-1] for k, v in result.columns.items()}, result.fell,
                            result.regulated, result.band)
        path = bag_write.write_run_bag(root / name, result.columns, system=name)
        out[name] = (path, back)
    return out


@pytest.mark.parametrize('name, joints', [('tora', ('cart_joint', 'rotor_joint')),
                                          ('acrobot', ('shoulder_joint', 'elbow_joint'))])
def test_class_one_bag_reports_its_route_a_metrics(capsys, class_one_bags, name, joints):
    """A TORA's or an acrobot's bag is told by its joint names; its error is q1 (route A)."""
    path, result = class_one_bags[name]
    bag = bag_read.read_bag(path)
    assert bag.system == name and bag.joints == joints
    assert bag.get('ground_truth/joint_states').names == joints
    code, out, err = report(capsys, path, '--json')
    assert code == 0, err
    (run,) = json.loads(out)['runs']
    assert run['system'] == name
    want, got = flat(result.metrics()), flat(run['metrics'])
    assert set(got) == set(want)
    for key, value in want.items():
        assert close(got[key] if got[key] is not None else float('nan'), value), key
    assert close(got['tracking.iae'], got['theta1.iae'])           # e = q1 in both
    assert got['tracking.iae'] == pytest.approx(
        1e-3 * sum(abs(q) for q in result.columns['theta1']), rel=1e-9)
    code, out, err = report(capsys, path)
    assert code == 0 and 'e = q1 (route A)' in out and 'theta1d' not in out, out


def test_class_one_bag_figures_draw_q1(tmp_path, class_one_bags):
    """The figures of a TORA bag plot its cart (q1 [m]) and rotor, not NaN IWIP joints."""
    path, result = class_one_bags['tora']
    bag = bag_read.read_bag(path)
    t, q1, q1_dot, q2_dot, _ = figures._truth(bag)
    assert np.array_equal(q1[:-1], result.columns['theta1'])
    assert np.isfinite(q1_dot).all() and np.isfinite(q2_dot).all()
    assert figures.axis_labels('tora')[0] == '$q_1$ [m]'
    assert figures.axis_labels('acrobot')[2] == r'$\dot q_2$ [rad/s]'
    written = write_figures(bag, tmp_path / 'fig')
    assert [p.name for p in written] == list(FIGURES)


def test_baseline_of_another_system_and_replay_are_refused(tmp_path, capsys, runs,
                                                           class_one_bags):
    """Improvements or figures across systems, iwip replay of a TORA bag: a clear error."""
    code, _, err = report(capsys, class_one_bags['tora'][0], '--baseline', runs['rise'][0])
    assert code == 2 and 'compare runs of one system, not the tora' in err, err
    with pytest.raises(bag_format.BagError, match="a tora run .*IWIP's loop only"):
        replay.load_measurements(class_one_bags['tora'][0])
    code, out, err = report(capsys, class_one_bags['tora'][0], runs['rise'][0])
    assert code == 0 and 'e = theta1 - theta1d or q1' in out, err
    code, _, err = report(capsys, class_one_bags['tora'][0], class_one_bags['acrobot'][0],
                          '--figures', tmp_path / 'fig')
    assert code == 2 and 'these are of the acrobot and the tora' in err, err


@pytest.mark.parametrize('names, system', [
    (('pendulum_joint', 'wheel_joint'), 'iwip'), (('cart_joint', 'rotor_joint'), 'tora'),
    (('elbow_joint', 'shoulder_joint', 'x'), 'acrobot'), (('cart_joint',), 'iwip'),
    ((), 'iwip')])
def test_system_of_joints(names, system):
    """The system whose two joint names are both present; the IWIP otherwise."""
    assert system_of_joints(names) == system
