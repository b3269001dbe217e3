"""
Files generated from the code: the params files of config/ and docs/parameters.md.

Each params file is one ``<node>: ros__parameters:`` section, loadable with ``--ros-args
--params-file``: the node defaults of contract.parameters, and the controller, Levant and
scenario presets of the core; ``hardware.yaml``, the hardware profile of
``launch/hardware.launch.py``, has a section for each node it starts. ``docs/parameters.md``
lists every parameter of every node (type, default, range, read-only, description).
Regenerate them after changing a table, presets.py or scenarios.py with ``python -m
iwip_rise_ros.tools.helpers.config_files``; a test checks they are current.
"""
from dataclasses import asdict
import textwrap

import yaml

from ...contract.parameters import NODE_TABLES, plausibility_for
from ...core.presets import CONTROLLER_PRESETS, KINDS, LEVANT_PRESETS
from ...core.scenarios import scenario_parameters, SCENARIOS
from ...core.systems import node_table, SYSTEMS
from ...recording.provenance import ROOT

CONFIG_DIR = ROOT / 'config'
CLASS_ONE_NODES = ('plant', 'levant_differentiator', 'rise_controller', 'smc_controller',
                   'visualizer')
"""The nodes that take another system than the IWIP (the adaptive RISE does not)."""
PARAMETERS_DOC = ROOT / 'docs' / 'parameters.md'


def ros_parameters(values: dict) -> dict:
    """Return ``{'ros__parameters': values}`` with tuples as lists, as a params file holds it."""
    return {'ros__parameters': {k: list(v) if isinstance(v, tuple) else v
                                for k, v in values.items()}}


def gain_parameters(gains) -> dict:
    """Return the controller parameters of a RiseGains or SmcGains."""
    return asdict(gains)


def levant_parameters(preset) -> dict:
    """Return the differentiator parameters of a Levant preset: L and the lambdas."""
    values = {'lipschitz': float(preset.lipschitz)}
    values.update({f'lambda{i}': float(v) for i, v in enumerate(preset.lambdas)})
    return values


def _file(node: str, values: dict, comment: str) -> str:
    return _sections({node: values}, comment)


def _sections(values: dict, comment: str) -> str:
    lines = ''.join(f'# {line}\n' for line in textwrap.wrap(comment, 88))
    return lines + yaml.safe_dump({node: ros_parameters(v) for node, v in values.items()},
                                  sort_keys=False, default_flow_style=False, width=88)


NODE_FILES = {
    'plant': ('Defaults of the plant node: Table 1 plant, nominal scenario, realtime at '
              '1 kHz. Load with --ros-args --params-file.', False),
    'levant_differentiator': ('Defaults of the levant_differentiator node: Levant preset '
                              "'standard', implicit scheme, sim time from the plant.", True),
    **{kind.node: (f'Defaults of the {kind.node} node (preset {kind.default_preset}), sim '
                   'time from the plant.', True) for kind in KINDS.values()},
    'command_watchdog': ('Defaults of the command_watchdog node: between a controller and '
                         'the wheel, steady time.', False),
    'visualizer': ('Defaults of the visualizer node: the system drawn on markers, '
                   'wall time.', False),
}


# Loaded after each node's defaults by launch/hardware.launch.py (its arguments add the names).
HARDWARE_PROFILE = {
    'levant_differentiator': {'use_sim_time': False},
    **{kind.node: {'use_sim_time': False} for kind in KINDS.values()},
    'command_watchdog': {'use_sim_time': False, 'output': 'float64_multi_array'},
}


def expected_config_files() -> dict:
    """File name -> text of every config file: node defaults, then one per preset."""
    files = {}
    for node, (comment, sim_time) in NODE_FILES.items():
        values = {'use_sim_time': True} if sim_time else {}
        values.update(NODE_TABLES[node].defaults())
        files[f'{node}.yaml'] = _file(node, values, comment)
    for name, system in SYSTEMS.items():
        if system.regulation is not None:
            files[f'system-{name}.yaml'] = _sections(
                {node: {**({'use_sim_time': True} if NODE_FILES[node][1] else {}),
                        **node_table(node, name).defaults()} for node in CLASS_ONE_NODES},
                f'The {name} (docs/class-one.md) on every node of its loop: the defaults '
                f'each node takes with system:={name} (core.systems.node_table).')
    for name, preset in CONTROLLER_PRESETS.items():
        bounds = plausibility_for(preset.gains.torque_limit) if preset.system == 'iwip' \
            else {'system': preset.system}      # its node_table's bounds
        files[f'preset-{name}.yaml'] = _file(
            f'{preset.kind}_controller', {**bounds, **gain_parameters(preset.gains)},
            f'Controller preset {name} (presets.py), for a {preset.period * 1e3:g} ms '
            f'period (plant and controller rate {1.0 / preset.period:g} Hz): {preset.doc}')
    for name, scen in SCENARIOS.items():
        files[f'scenario-{name}.yaml'] = _file('plant', scenario_parameters(scen),
                                               f'Scenario {name} (scenarios.py): {scen.doc}')
    for name, preset in LEVANT_PRESETS.items():
        files[f'levant-{name}.yaml'] = _file('levant_differentiator', levant_parameters(preset),
                                             f'Levant preset {name} (presets.py): {preset.doc}')
    files['hardware.yaml'] = _sections(
        HARDWARE_PROFILE, 'The hardware profile of launch/hardware.launch.py, loaded after '
        'config/<node>.yaml: wall time against the stamps of joint_state_broadcaster (no '
        '/clock), and the command as a JointGroupEffortController takes it. The joint names '
        'are arguments of the launch file.')
    return files


def _cell(value) -> str:
    if isinstance(value, tuple):
        value = list(value)
    return '`' + (str(value).lower() if isinstance(value, bool) else repr(value)) + '`'


def _row(spec) -> str:
    """Return the table row of ``spec`` (a | in its description escaped)."""
    return (f'| `{spec.name}` | {spec.kind_name.split(" ", 1)[1]} | {_cell(spec.default)} | '
            f'{spec.range_text()} | {"yes" if spec.read_only else ""} | '
            f'{spec.description.replace("|", chr(92) + "|")} |')


def parameters_doc() -> str:
    """Return docs/parameters.md: one table per node, from contract.parameters."""
    lines = ['# Node parameters', '',
             'Generated from `iwip_rise_ros/contract/parameters.py` by `python -m '
             'iwip_rise_ros.tools.helpers.config_files`; do not edit. Every parameter is '
             'declared with this description and range (`ros2 param describe`); a value '
             'outside the range is refused with the reason. Read-only parameters are set at '
             'start-up only (`-p`, `--params-file`).', '']
    for node, table in NODE_TABLES.items():
        lines += [f'## {node}', '', '| name | type | default | range | read-only | description |',
                  '|---|---|---|---|---|---|']
        lines += [_row(spec) for spec in table]
        lines.append('')
    for name, system in SYSTEMS.items():
        if system.regulation is None:
            continue
        lines += [f'## The {name}: what differs with `system:={name}`', '',
                  f'Each node of the loop with `system:={name}` (core.systems.node_table; all '
                  f'its defaults: `config/system-{name}.yaml`): the rows added or with another '
                  'default than above; the IWIP rows it has not are listed last.', '']
        for node in CLASS_ONE_NODES:
            base, table = NODE_TABLES[node], node_table(node, name)
            lines += [f'### {node} ({name})', '',
                      '| name | type | default | range | read-only | description |',
                      '|---|---|---|---|---|---|']
            lines += [_row(spec) for spec in table
                      if spec.name not in base or base[spec.name] != spec]
            gone = [f'`{spec.name}`' for spec in base if spec.name not in table]
            lines += ['', f'Not declared: {", ".join(gone)}.' if gone else '', '']
    return '\n'.join(lines)


def write_all():
    """Write every config file and docs/parameters.md."""
    for file_name, content in expected_config_files().items():
        (CONFIG_DIR / file_name).write_text(content)
        print('wrote config/' + file_name)
    PARAMETERS_DOC.write_text(parameters_doc())
    print('wrote docs/parameters.md')


if __name__ == '__main__':
    write_all()
