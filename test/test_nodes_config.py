"""
config/*.yaml hold the nodes' declared defaults and the presets, in ros__parameters form.

Regenerate them after changing a node's parameters or presets.py with
``PYTHONPATH=. python test/test_nodes_config.py``.
"""
from dataclasses import fields
from pathlib import Path
import textwrap

from iwip_rise_ros.nodes import controller, differentiator, plant
from iwip_rise_ros.presets import CONTROLLER_PRESETS, LEVANT_PRESETS
import yaml

REPO = Path(__file__).resolve().parent.parent


def _defaults(specs, **extra) -> dict:
    values = dict(extra)
    values.update({s.name: list(s.default) if isinstance(s.default, tuple) else s.default
                   for s in specs})
    return values


def _file(node: str, values: dict, comment: str) -> str:
    lines = ''.join(f'# {line}\n' for line in textwrap.wrap(comment, 88))
    return lines + yaml.safe_dump({node: {'ros__parameters': values}}, sort_keys=False,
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
        gains = {f.name: getattr(preset.gains, f.name) for f in fields(preset.gains)}
        files[f'preset-{name}.yaml'] = _file(
            f'{preset.kind}_controller', gains,
            f'Controller preset {name} (presets.py), for a {preset.period * 1e3:g} ms '
            f'period (plant and controller rate {1.0 / preset.period:g} Hz): {preset.doc}')
    for name, preset in LEVANT_PRESETS.items():
        values = {'lipschitz': float(preset.lipschitz)}
        values.update({f'lambda{i}': float(v) for i, v in enumerate(preset.lambdas)})
        files[f'levant-{name}.yaml'] = _file('levant_differentiator', values,
                                             f'Levant preset {name} (presets.py): {preset.doc}')
    return files


def test_config_files_match_declared_defaults_and_presets():
    """Every expected file exists with the current defaults; no stray yaml is left."""
    expected = expected_config_files()
    present = {p.name for p in (REPO / 'config').glob('*.yaml')}
    assert present == set(expected), 'regenerate: python test/test_nodes_config.py'
    for name, text in expected.items():
        assert (REPO / 'config' / name).read_text() == text, \
            f'config/{name} is stale; regenerate: python test/test_nodes_config.py'


def test_config_files_are_ros_params_files():
    """Each file is one node section with a ros__parameters mapping of plain values."""
    for path in (REPO / 'config').glob('*.yaml'):
        doc = yaml.safe_load(path.read_text())
        assert len(doc) == 1, path
        (node, section), = doc.items()
        assert node in ('plant', 'levant_differentiator', 'rise_controller',
                        'smc_controller'), path
        assert set(section) == {'ros__parameters'}, path
        assert all(isinstance(v, (bool, int, float, str, list))
                   for v in section['ros__parameters'].values()), path


if __name__ == '__main__':
    for file_name, content in expected_config_files().items():
        (REPO / 'config' / file_name).write_text(content)
        print('wrote config/' + file_name)
