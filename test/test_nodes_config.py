"""config/*.yaml hold the nodes' declared defaults and the presets, in ros__parameters form."""
from pathlib import Path

from iwip_rise_ros.contract.parameters import NODE_TABLES
from iwip_rise_ros.tools.helpers.config_files import expected_config_files
from iwip_rise_ros.tools.workflows.experiment import check_params_file
import yaml

REPO = Path(__file__).resolve().parent.parent
REGENERATE = 'regenerate: python -m iwip_rise_ros.tools.helpers.config_files'


def test_config_files_match_declared_defaults_and_presets():
    """Every expected file exists with the current defaults; no stray yaml is left."""
    expected = expected_config_files()
    present = {p.name for p in (REPO / 'config').glob('*.yaml')}
    assert present == set(expected), REGENERATE
    for name, text in expected.items():
        assert (REPO / 'config' / name).read_text() == text, \
            f'config/{name} is stale; {REGENERATE}'


def test_config_files_are_ros_params_files():
    """
    Each file is one node section (the hardware and system profiles one a node) of values.

    ``check_params_file`` is what ``iwip experiment --params-file`` checks a file with.
    """
    for path in (REPO / 'config').glob('*.yaml'):
        doc = yaml.safe_load(path.read_text())
        assert len(doc) == 1 or path.name in ('hardware.yaml', 'system-tora.yaml',
                                              'system-acrobot.yaml'), path
        for node, section in doc.items():
            assert node in NODE_TABLES, path
            assert set(section) == {'ros__parameters'}, path
            assert all(isinstance(v, (bool, int, float, str, list))
                       for v in section['ros__parameters'].values()), path
        systems = {section['ros__parameters'].get('system', 'iwip') for section in doc.values()}
        assert len(systems) == 1, path
        check_params_file(path, systems.pop())
