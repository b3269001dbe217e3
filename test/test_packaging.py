"""package.xml and setup.py declare every package the code imports."""
import ast
import importlib.metadata
from pathlib import Path
import re
import runpy
import sys
import xml.etree.ElementTree as ElementTree

import setuptools

REPO = Path(__file__).resolve().parent.parent
# Keys of ros/rosdistro rosdep/python.yaml for the Python libraries the package.xml names.
ROSDEP_PYTHON = {'python3-matplotlib': 'matplotlib', 'python3-numpy': 'numpy',
                 'python3-numba': 'numba',
                 'python3-rosbags-pip': 'rosbags', 'python3-scipy': 'scipy',
                 'python3-tqdm': 'tqdm', 'python3-yaml': 'pyyaml'}
NO_ROSDEP_KEY = {'mcap', 'cma'}  # README's pip line
# Needed by `iwip sweep` only (extras_require 'sweep'); imported inside functions.
SWEEP_ONLY = {'dask', 'distributed', 'pyarrow'}


def imported_top_levels() -> set:
    """Return the top-level module names imported anywhere in the package (lazy ones too)."""
    names = set()
    for path in (REPO / 'iwip_rise_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split('.')[0])
    return names - {'iwip_rise_ros'} - set(sys.stdlib_module_names)


def exec_depends() -> set:
    root = ElementTree.parse(REPO / 'package.xml').getroot()
    return {e.text.strip() for e in root.iter('exec_depend')}


def _setup_list(pattern: str) -> set:
    block = re.search(pattern, (REPO / 'setup.py').read_text()).group(1)
    return {re.split('[<>=]', item)[0].lower() for item in re.findall(r"'([^']+)'", block)}


def install_requires() -> set:
    return _setup_list(r'install_requires=\[([^\]]*)\]')


def lazy_top_levels() -> set:
    """Return the top-level modules imported only inside functions, never at module level."""
    top, inner = set(), set()
    for path in (REPO / 'iwip_rise_ros').rglob('*.py'):
        tree = ast.parse(path.read_text())
        for node in tree.body:
            if isinstance(node, ast.Import):
                top.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                top.add(node.module.split('.')[0])
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                inner.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                inner.add(node.module.split('.')[0])
    return inner - top


def test_setup_installs_every_file_of_config(monkeypatch):
    """Params files, the DDS profile, the RViz2 config and the Foxglove layout: all in share."""
    captured = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(REPO)
    runpy.run_path('setup.py')
    installed = {str(Path(directory) / Path(source).name)
                 for directory, sources in captured['data_files'] for source in sources}
    config = {f'share/iwip_rise_ros/{path.relative_to(REPO)}'
              for path in (REPO / 'config').rglob('*') if path.is_file()}
    assert {'share/iwip_rise_ros/config/iwip.rviz',
            'share/iwip_rise_ros/config/foxglove/iwip.json'} <= config
    assert config <= installed, config - installed


def test_every_ros_package_imported_is_an_exec_depend():
    ros = {name for name in imported_top_levels()
           if name == 'rclpy' or name.endswith(('_msgs', '_interfaces'))}
    assert {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'rosgraph_msgs'} <= ros
    assert ros <= exec_depends(), ros - exec_depends()
    assert {'lifecycle_msgs', 'diagnostic_msgs'} <= exec_depends()


def test_every_other_import_is_in_install_requires_and_rosdep():
    """Non-ROS imports map to install_requires; each has a rosdep key, or mcap none."""
    ros = exec_depends()
    others = {name for name in imported_top_levels() if name not in ros}
    dists = importlib.metadata.packages_distributions()
    needed = {dists[name][0].lower() for name in others}
    sweep = _setup_list(r"'sweep': \[([^\]]*)\]")
    assert sweep == SWEEP_ONLY and SWEEP_ONLY <= lazy_top_levels() | {'dask'}
    assert needed - SWEEP_ONLY == install_requires(), (needed, install_requires())
    keys = {key for key in ros if key.startswith('python3-')}
    assert set(ROSDEP_PYTHON) == keys
    assert install_requires() - set(ROSDEP_PYTHON.values()) == NO_ROSDEP_KEY
    assert 'ament_copyright' not in (REPO / 'package.xml').read_text()
