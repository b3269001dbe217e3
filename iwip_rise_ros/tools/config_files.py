"""
The params files of config/: node defaults, controller, Levant and scenario presets.

Each is one ``<node>: ros__parameters:`` section, loadable with ``--ros-args --params-file``.
Regenerate them after changing a node's parameters, presets.py or scenarios.py with
``python -m iwip_rise_ros.tools.config_files``; a test checks they are current.
"""
from dataclasses import asdict
from pathlib import Path
import textwrap

import yaml

from ..core.presets import CONTROLLER_PRESETS, LEVANT_PRESETS
from ..core.scenarios import scenario_parameters, SCENARIOS
from ..nodes import controller, differentiator, plant

CONFIG_DIR = Path(__file__).resolve().parents[2] / 'config'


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


def _defaults(specs, **extra) -> dict:
    values = dict(extra)
    values.update({s.name: s.default for s in specs})
    return values


def _file(node: str, values: dict, comment: str) -> str:
    lines = ''.join(f'# {line}\n' for line in textwrap.wrap(comment, 88))
    return lines + yaml.safe_dump({node: ros_parameters(values)}, sort_keys=False,
                                  default_flow_style=False, width=88)


def expected_config_files() -> dict:
    """File name -> text of every config file: node defaults, then one per preset."""
    files = {
        'plant.yaml': _file('plant', _defaults(plant.SPECS),
                            'Defaults of the plant node: Table 1 plant, nominal scenario, '
                            'realtime at 1 kHz. Load with --ros-args --params-file.'),
        'levant_differentiator.yaml': _file(
            'levant_differentiator', _defaults(differentiator.SPECS, use_sim_time=True),
            "Defaults of the levant_differentiator node: Levant preset 'standard', "
            'implicit scheme, sim time from the plant.'),
    }
    for kind in ('rise', 'smc'):
        files[f'{kind}_controller.yaml'] = _file(
            f'{kind}_controller',
            _defaults(controller.controller_specs(kind), use_sim_time=True),
            f'Defaults of the {kind}_controller node (preset '
            f'{controller.DEFAULT_PRESET[kind]}), sim time from the plant.')
    for name, preset in CONTROLLER_PRESETS.items():
        files[f'preset-{name}.yaml'] = _file(
            f'{preset.kind}_controller', gain_parameters(preset.gains),
            f'Controller preset {name} (presets.py), for a {preset.period * 1e3:g} ms '
            f'period (plant and controller rate {1.0 / preset.period:g} Hz): {preset.doc}')
    for name, scen in SCENARIOS.items():
        files[f'scenario-{name}.yaml'] = _file('plant', scenario_parameters(scen),
                                               f'Scenario {name} (scenarios.py): {scen.doc}')
    for name, preset in LEVANT_PRESETS.items():
        files[f'levant-{name}.yaml'] = _file('levant_differentiator', levant_parameters(preset),
                                             f'Levant preset {name} (presets.py): {preset.doc}')
    return files


if __name__ == '__main__':
    for file_name, content in expected_config_files().items():
        (CONFIG_DIR / file_name).write_text(content)
        print('wrote config/' + file_name)
