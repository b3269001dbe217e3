"""
launch/*.launch.py without ``launch`` installed: parsed, and checked against the package.

``launch`` and ``launch_ros`` are not on PyPI, so ``ros2 launch`` never runs the file here.
The test parses it (ast) and checks that its arguments are the documented ones, that every
executable it starts is a console script of setup.py, that every params file it can name
exists in config/ for every allowed argument value, and that setup.py installs it. It also
runs the file's node list with stand-ins for ``launch``'s classes (``_launched``): what each
argument value gives the plant, and a bad value refused. ``hardware.launch.py`` (issue 21)
the same way: the joint names and the command path it wires.
"""
import ast
import importlib.util
from pathlib import Path
import re
import sys
import types

from iwip_rise_ros.contract.parameters import LEVANT
from iwip_rise_ros.core.presets import CONTROLLER_PRESETS, KINDS
from iwip_rise_ros.core.scenarios import SCENARIOS
from iwip_rise_ros.core.systems import SYSTEMS
import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
LAUNCH = REPO / 'launch' / 'loop.launch.py'
HARDWARE = REPO / 'launch' / 'hardware.launch.py'


def _tree(launch=LAUNCH):
    return ast.parse(launch.read_text(), str(launch))


def _literal(tree, name: str):
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == name for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f'{name} not found')


def _console_scripts() -> set:
    text = (REPO / 'setup.py').read_text()
    return set(re.findall(r"'(\w+) = iwip_rise_ros\.", text))


def _pattern(node) -> str:
    """Return a str constant as is, an f-string with each placeholder as {}."""
    if isinstance(node, ast.Constant):
        return node.value
    assert isinstance(node, ast.JoinedStr), ast.dump(node)
    return ''.join(v.value if isinstance(v, ast.Constant) else '{}' for v in node.values)


def _calls(tree, func: str) -> list:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and isinstance(n.func, ast.Name) and n.func.id == func]


def test_arguments_are_the_documented_ones():
    tree = _tree()
    arguments = _literal(tree, 'ARGUMENTS')
    assert set(arguments) == {'controller', 'preset', 'scenario', 'mode', 'record', 'standby',
                              'duration', 'system'}
    choices = _literal(tree, 'CHOICES')
    assert choices['controller'] == tuple(KINDS)
    assert choices['system'] == tuple(SYSTEMS)
    standby = _literal(tree, 'STANDBY')
    assert set(standby) == set(KINDS) and all(standby[k] in KINDS and standby[k] != k
                                              for k in KINDS), standby
    assert choices['mode'] == ('realtime', 'lockstep')
    for name, allowed in choices.items():
        assert arguments[name][0] in allowed, name
    assert arguments['scenario'][0] in SCENARIOS
    assert 'DeclareLaunchArgument' in LAUNCH.read_text()
    assert 'def generate_launch_description' in LAUNCH.read_text()


@pytest.mark.parametrize('launch, count', [(LAUNCH, 5), (HARDWARE, 3)])
def test_every_executable_is_a_console_script(launch, count):
    tree = _tree(launch)
    scripts = _console_scripts()
    kinds = _literal(tree, 'CHOICES')['controller']
    executables = [kw.value for call in _calls(tree, 'Node') for kw in call.keywords
                   if kw.arg == 'executable']
    assert len(executables) == count
    for value in executables:
        pattern = _pattern(value)
        names = [pattern.format(kind) for kind in kinds] if '{}' in pattern else [pattern]
        for name in names:
            assert name in scripts, (name, sorted(scripts))


@pytest.mark.parametrize('launch, files', [
    (LAUNCH, {'{}.yaml', 'scenario-{}.yaml', 'system-{}.yaml', 'preset-{}.yaml'}),
    (HARDWARE, {'levant_differentiator.yaml', 'hardware.yaml', 'command_watchdog.yaml',
                '{}_controller.yaml', 'preset-{}.yaml'})])
def test_every_params_file_exists_for_every_argument_value(launch, files):
    tree = _tree(launch)
    kinds = _literal(tree, 'CHOICES')['controller']
    presets = tuple(n for n, p in CONTROLLER_PRESETS.items()
                    if launch == LAUNCH or p.system == 'iwip')
    values = {'{}_controller.yaml': kinds, 'preset-{}.yaml': presets,
              '{}.yaml': ('plant', 'levant_differentiator', *(f'{k}_controller' for k in kinds)),
              'system-{}.yaml': ('tora', 'acrobot'), 'scenario-{}.yaml': tuple(SCENARIOS)}
    patterns = {_pattern(call.args[0]) for call in _calls(tree, 'config')}
    assert patterns == files, patterns
    for pattern in patterns:
        for value in values.get(pattern, (None,)):
            name = pattern.format(value) if value else pattern
            assert (REPO / 'config' / name).is_file(), name


def test_installed_and_declared():
    setup = (REPO / 'setup.py').read_text()
    assert "('share/' + package_name + '/launch', glob('launch/*.launch.py'))" in setup
    package = (REPO / 'package.xml').read_text()
    for dep in ('launch', 'launch_ros', 'ament_index_python'):
        assert f'<exec_depend>{dep}</exec_depend>' in package
    for launch in (LAUNCH, HARDWARE):
        compile(launch.read_text(), str(launch), 'exec')


def _launched(monkeypatch, launch=LAUNCH, **values) -> list:
    """
    Run the launch file's node list for argument ``values`` (else the defaults).

    ``launch``, ``launch_ros`` and the ament index are stand-ins: ``Node`` keeps its keyword
    arguments, ``LaunchConfiguration(name).perform(context)`` reads ``context[name]``.
    """
    class Node(dict):
        def __init__(self, **kwargs):
            super().__init__(kwargs)

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context[self.name]

    stand_ins = {'launch': {'LaunchDescription': list}, 'launch.actions': {
        'DeclareLaunchArgument': dict, 'OpaqueFunction': dict},
        'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
        'launch_ros.actions': {'Node': Node}}
    for name, attributes in stand_ins.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attributes))
    spec = importlib.util.spec_from_file_location(launch.stem.replace('.', '_'), launch)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, 'get_package_share_directory', lambda package: str(REPO))
    context = {name: default for name, (default, _) in module.ARGUMENTS.items()}
    return module._nodes({**context, **values})


def _parameters(node) -> dict:
    """Return a node's parameters: its files' sections of it, then the launch's own."""
    merged = {}
    for entry in node['parameters']:
        if isinstance(entry, dict):
            merged.update(entry)
        else:
            doc = yaml.safe_load(Path(entry).read_text())
            merged.update(doc.get(node['name'], {}).get('ros__parameters', {}))
    return merged


def _plant_parameters(nodes) -> dict:
    """Return the plant's parameters: its files' values, then the launch's own."""
    (plant,) = [node for node in nodes if node['name'] == 'plant']
    return _parameters(plant)


def test_the_loop_runs_until_ctrl_c_unless_given_a_duration(monkeypatch):
    """duration:= 0 by default (the scenario file's 10 s no longer ends the loop)."""
    nodes = _launched(monkeypatch)
    assert [node['name'] for node in nodes] == ['plant', 'levant_differentiator',
                                                'rise_controller']
    assert _plant_parameters(nodes)['duration'] == 0.0
    assert _plant_parameters(_launched(monkeypatch, duration='2.5'))['duration'] == 2.5
    assert _plant_parameters(_launched(monkeypatch, scenario='exp2'))['duration'] == 0.0
    nodes = _launched(monkeypatch, mode='lockstep', standby='true', record='true')
    assert _plant_parameters(nodes)['mode'] == 'lockstep'
    assert [node['name'] for node in nodes][3:] == ['smc_controller', 'bag_recorder']
    assert nodes[3]['remappings'] == [('effort', 'standby/effort')]


def test_system_tora_loads_its_file_on_every_node_and_refuses_the_iwips_options(monkeypatch):
    """system:=tora: config/system-tora.yaml (no IWIP rows), a TORA preset, no scenario."""
    nodes = _launched(monkeypatch, system='tora', controller='smc', preset='tora-smc',
                      standby='true')
    params = {node['name']: _parameters(node) for node in nodes}
    assert list(params) == ['plant', 'levant_differentiator', 'smc_controller',
                            'rise_controller']
    assert all(p['system'] == 'tora' for p in params.values()), params
    assert all(params[name]['use_sim_time'] for name in list(params)[1:]), params
    assert params['plant']['k'] == 186.3 and 'i1' not in params['plant']
    assert params['smc_controller']['surface_slope'] == \
        CONTROLLER_PRESETS['tora-smc'].gains.surface_slope
    assert params['rise_controller']['ks'] == CONTROLLER_PRESETS['tora-rise'].gains.ks
    for values, message in (({'scenario': 'exp2'}, "scenario:=exp2: the IWIP's"),
                            ({'controller': 'adaptive_rise'}, 'controller rise or smc'),
                            ({'preset': 'rise-tuned'}, 'rise-tuned: for the iwip rise'),
                            ({'preset': 'tora-smc'}, 'tora-smc: for the tora smc; system:=tora '
                             'controller:=rise takes one of tora-rise'),
                            ({'system': 'iwip', 'preset': 'tora-rise'}, 'for the tora rise')):
        with pytest.raises(RuntimeError, match=message):
            _launched(monkeypatch, **{'system': 'tora', **values})


@pytest.mark.parametrize('value', ['-1', 'abc', 'nan', 'inf'])
def test_a_bad_duration_is_refused_naming_it(monkeypatch, value):
    with pytest.raises(RuntimeError, match=f'duration:={value}: give a number of seconds'):
        _launched(monkeypatch, duration=value)


def test_the_hardware_launch_wires_the_urdf_names_and_the_watchdog_to_the_effort_controller(
        monkeypatch):
    """Differentiator and controller read the URDF's names; the watchdog sends the commands."""
    nodes = {node['name']: node for node in _launched(
        monkeypatch, HARDWARE, controller='smc', unactuated_joint='iwip/pendulum',
        actuated_joint='iwip/wheel', pendulum_velocity='measured')}
    assert list(nodes) == ['levant_differentiator', 'smc_controller', 'command_watchdog']
    params = {name: _parameters(node) for name, node in nodes.items()}
    for name in ('levant_differentiator', 'smc_controller'):
        assert (params[name]['unactuated_joint'], params[name]['actuated_joint']) == (
            'iwip/pendulum', 'iwip/wheel'), name
    assert params['levant_differentiator']['pendulum_velocity'] == 'measured'
    assert all(p['use_sim_time'] is False for p in params.values()), params
    assert params['command_watchdog']['output'] == 'float64_multi_array'
    assert nodes['smc_controller']['remappings'] == [('effort', 'controller/effort')]
    assert nodes['command_watchdog']['remappings'] == [
        ('effort', 'controller/effort'), ('command', '/effort_controller/commands')]
    defaults = _launched(monkeypatch, HARDWARE)
    assert _parameters(defaults[0])['pendulum_velocity'] == \
        LEVANT['pendulum_velocity'].default == 'estimate'
    assert (_parameters(defaults[1])['unactuated_joint'],
            _parameters(defaults[1])['actuated_joint']) == ('pendulum_joint', 'wheel_joint')


@pytest.mark.parametrize('values, refusal', [
    ({'unactuated_joint': 'joint', 'actuated_joint': 'joint'}, 'two different names'),
    ({'unactuated_joint': ''}, 'two different names'),
    ({'pendulum_velocity': 'guessed'}, 'pendulum_velocity:=guessed: choose one of'),
    ({'controller': 'pid'}, 'controller:=pid: choose one of')])
def test_the_hardware_launch_refuses_bad_arguments_naming_them(monkeypatch, values, refusal):
    with pytest.raises(RuntimeError, match=refusal):
        _launched(monkeypatch, HARDWARE, **values)
