"""The ``iwip`` command line's edges: version, usage, pipes, --json, provenance, params files."""
import json
import math
import os
import subprocess
import sys

from iwip_rise_ros.core import metrics
from iwip_rise_ros.recording import bag_write
from iwip_rise_ros.recording.provenance import provenance
from iwip_rise_ros.tools import cli
import pytest
import yaml


def no_nan(text: str):
    """Parse strict JSON: NaN and Infinity are refused."""
    def refuse(name):
        raise ValueError(f'{name} is not JSON')
    return json.loads(text, parse_constant=refuse)


NICED = {'switch': True, 'param': True, 'node': True, 'topic': True, 'bag': False,
         'sim': False, 'experiment': False, 'report': False, 'recover': False}


@pytest.mark.parametrize('name, niced', sorted(NICED.items()))
def test_the_clients_of_a_running_loop_yield_the_cpu_to_it(monkeypatch, name, niced):
    """switch, param, node and topic run at nice CLIENT_NICE; a loop's source or owner not."""
    import argparse
    calls = []
    monkeypatch.setattr(cli, 'load_command', lambda n: (argparse.ArgumentParser(), lambda a: 0))
    monkeypatch.setattr(cli.os, 'nice', calls.append)
    assert cli.main([name]) == 0
    assert calls == ([cli.CLIENT_NICE] if niced else [])


@pytest.fixture(scope='module')
def bag(tmp_path_factory, run):
    return bag_write.write_run_bag(tmp_path_factory.mktemp('cli') / 'bag', run.columns)


def test_version_names_the_package_and_its_revision(capsys):
    assert cli.main(['--version']) == 0
    out = capsys.readouterr().out.strip()
    p = provenance()
    assert out.startswith(f"iwip iwip_rise_ros {p['version']} (git {p['git_revision'][:12]}")
    assert f"rosbags {p['versions']['rosbags']}" in out


def test_bare_iwip_prints_its_usage_to_stderr_and_exits_two(capsys):
    assert cli.main([]) == 2
    captured = capsys.readouterr()
    assert captured.out == '' and captured.err.startswith('usage: iwip <command>')
    assert all(name in captured.err for name in cli.COMMANDS)
    assert cli.main(['--help']) == 0
    assert capsys.readouterr().out.startswith('usage: iwip')


def test_json_is_a_flag_printing_one_object_in_every_command():
    """One meaning of --json: a flag (no value) wherever a command has it."""
    with_json = []
    for name in cli.COMMANDS:
        parser, _ = cli.load_command(name)
        actions = [a for a in parser._actions if '--json' in a.option_strings]
        if actions:
            with_json.append(name)
            assert actions[0].nargs == 0, f'iwip {name} --json takes a value'
    assert {'sim', 'experiment', 'report', 'reproduce', 'tune'} <= set(with_json)


def test_a_closed_pipe_ends_quietly(bag):
    """``iwip report --json BAG | head -c 10``: no BrokenPipeError, SIGPIPE's exit code."""
    proc = subprocess.Popen([sys.executable, '-m', 'iwip_rise_ros', 'report', '--json',
                             str(bag)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the report is printed
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert err == ''
    shell = subprocess.run(f'"{sys.executable}" -m iwip_rise_ros report --json "{bag}" '
                           '| head -c 10', shell=True, capture_output=True, text=True,
                           timeout=120)
    assert shell.stdout == '{"window":' and shell.stderr == ''


def test_sim_json_records_the_provenance(capsys):
    assert cli.main(['sim', '--duration', '0.2', '--json']) == 0
    out = no_nan(capsys.readouterr().out)
    assert out['provenance'] == provenance()


def test_report_json_records_who_made_the_report_and_the_bag(capsys, bag):
    assert cli.main(['report', '--json', str(bag)]) == 0
    out = no_nan(capsys.readouterr().out)
    assert out['provenance'] == provenance()
    assert out['runs'][0]['recorded_by'] == provenance()


def test_a_run_that_falls_at_once_is_fallen_not_a_perfect_score(capsys):
    """theta0 beyond the fall limit: the one sample spans no time, so no integral is 0."""
    assert cli.main(['sim', '--theta0', '1.2', '--json']) == 1
    out = no_nan(capsys.readouterr().out)
    assert out['fell'] is True
    for error in ('tracking', 'theta1'):
        assert out['metrics'][error]['ise'] is None and out['metrics'][error]['iae'] is None
    assert cli.main(['sim', '--theta0', '1.2']) == 1
    table = capsys.readouterr().out
    assert 'fell: True' in table and ' 0 ' not in table.splitlines()[2]


def test_integrals_of_short_runs():
    """One sample: no interval, NaN; two samples 0.5 s apart: rectangle rule, both intervals."""
    one = metrics.error_indices([0.0], [2.0])
    assert math.isnan(one['ise']) and math.isnan(one['iae']) and one['rmse'] == 2.0
    two = metrics.error_indices([0.0, 0.5], [1.0, -3.0])
    assert two['ise'] == pytest.approx(0.5 * 1.0 + 0.5 * 9.0)
    assert two['iae'] == pytest.approx(0.5 * 1.0 + 0.5 * 3.0)
    assert two['rmse'] == pytest.approx(math.sqrt(5.0))


TUNE = ['tune', '--controller', 'rise', '--gains', 'ks,beta', '--budget', '3',
        '--scenarios', 'sim1-0', '--search-duration', '1', '--search-period', '5e-3']


def test_tune_prints_a_params_file_the_controller_node_loads(tmp_path, capsys, monkeypatch):
    """``iwip tune > f.yaml``; ``rise_controller --ros-args --params-file f.yaml`` takes it."""
    import rclpy
    from iwip_rise_ros.nodes.controller import ControllerNode
    monkeypatch.setenv('IWIP_PROGRESS', '1')
    assert cli.main(TUNE) == 0
    captured = capsys.readouterr()
    path = tmp_path / 'tuned.yaml'
    path.write_text(captured.out)
    values = yaml.safe_load(captured.out)['rise_controller']['ros__parameters']
    assert {'ks', 'beta', 'torque_limit', 'anti_windup'} <= set(values)
    last = captured.err.rstrip('\n').split('\r')[-1]
    assert last.startswith('tune: 100%') and '<' in last and captured.err.endswith('\n')
    context = rclpy.Context()
    rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context)
    try:
        node = ControllerNode('rise', context=context)
        for name, value in values.items():
            assert node.get_parameter(name).value == value, name
        node.destroy_node()
    finally:
        context.try_shutdown()


def test_tune_json_is_valid_json_when_runs_fall(capsys):
    """A falling run has a NaN settling time: JSON null, never NaN."""
    args = ['tune', '--preset', 'table5-theta0', '--gains', 'ks', '--budget', '2',
            '--scenarios', 'sim1-0', '--search-duration', '0.5', '--json']
    assert cli.main(args) in (0, 1)
    out = no_nan(capsys.readouterr().out)
    assert out['before']['sim1-0/true']['fell'] is True  # table5-theta0 falls in a second
    assert out['before']['sim1-0/true']['metrics']['settling_time'] is None
    assert out['provenance'] == provenance()


def test_reproduce_replaces_nothing_without_force(tmp_path):
    """An earlier run directory stays; the refusal comes before any run starts."""
    from iwip_rise_ros.tools.workflows.reproduce import cases
    earlier = tmp_path / 'runs' / cases(quick=True)[0].name
    earlier.mkdir(parents=True)
    (earlier / 'keep').write_text('earlier result')
    proc = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'reproduce', '--quick',
                           '--runs', str(tmp_path / 'runs'), '--doc',
                           str(tmp_path / 'doc' / 'reproduction.md')],
                          capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, IWIP_PROGRESS='0'))
    assert proc.returncode == 2
    assert '--force' in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert (earlier / 'keep').read_text() == 'earlier result'
