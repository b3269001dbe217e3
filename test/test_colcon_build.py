"""
``colcon build`` of the package in a temporary workspace (issue 3, part 6: build layout).

Needs colcon-common-extensions (``pip install 'setuptools<80' colcon-common-extensions``);
skipped, with the reason, only when colcon cannot be imported.
"""
import importlib.util
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import time

import pytest

REPO = Path(__file__).resolve().parent.parent
COPY_IGNORE = shutil.ignore_patterns('.git', '.venv', 'build', 'install', 'log', 'runs',
                                     '__pycache__', '*.egg-info', '.pytest_cache')
COLCON = 'import sys; from colcon_core.command import main; sys.exit(main())'


def _console_scripts() -> list:
    """Names of the console_scripts setup.py registers."""
    text = (REPO / 'setup.py').read_text()
    return re.findall(r"'([a-z0-9_]+) = iwip_rise_ros[.\w]*:\w+'", text)


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    """Build a copy of the package with colcon; return install/iwip_rise_ros."""
    if importlib.util.find_spec('colcon_core') is None:
        pytest.skip("colcon is not importable: pip install 'setuptools<80' "
                    'colcon-common-extensions')
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(REPO, ws / 'src' / 'iwip_rise_ros', ignore=COPY_IGNORE)
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    result = subprocess.run([sys.executable, '-c', COLCON, 'build', '--event-handlers',
                             'console_direct-'], cwd=ws, env=env, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return ws / 'install' / 'iwip_rise_ros'


def test_every_executable_and_the_ament_index_marker_are_installed(install):
    """install/iwip_rise_ros/lib/iwip_rise_ros/<exe> for each script, and the marker."""
    scripts = _console_scripts()
    assert len(scripts) == 11 and {'plant', 'composed', 'visualizer'} <= set(scripts)
    for name in scripts:
        exe = install / 'lib' / 'iwip_rise_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'iwip_rise_ros').is_file()
    assert (install / 'share' / 'iwip_rise_ros' / 'package.xml').is_file()
    for name in ('plant.yaml', 'hardware.yaml', 'iwip.rviz', 'foxglove/iwip.json'):
        assert (install / 'share' / 'iwip_rise_ros' / 'config' / name).is_file(), name


def _installed_env(install: Path) -> dict:
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = str(install)
    site = next((install / 'lib').glob('python3*/site-packages'))
    env['PYTHONPATH'] = str(site)       # the installed package, not the source tree
    return env


def test_ament_index_finds_the_package_and_an_executable_runs_with_a_params_file(install):
    """ament_index_python finds prefix and share; levant_differentiator runs from there."""
    env = _installed_env(install)
    query = ('from ament_index_python.packages import get_package_prefix, '
             'get_package_share_directory as share; import iwip_rise_ros; '
             "print(get_package_prefix('iwip_rise_ros')); print(share('iwip_rise_ros')); "
             'print(iwip_rise_ros.__file__)')
    out = subprocess.run([sys.executable, '-c', query], env=env, capture_output=True,
                         text=True, timeout=60, cwd=install)
    prefix, share, module = out.stdout.split()
    assert Path(prefix) == install and Path(share) == install / 'share' / 'iwip_rise_ros'
    assert Path(module).is_relative_to(install)

    params = Path(share) / 'config' / 'levant-table5.yaml'
    exe = Path(prefix) / 'lib' / 'iwip_rise_ros' / 'levant_differentiator'
    log_path = install.parent.parent / 'differentiator.log'
    with open(log_path, 'w') as log:
        proc = subprocess.Popen([str(exe), '--ros-args', '--params-file', str(params)],
                                env=env, stdout=log, stderr=subprocess.STDOUT, cwd=install,
                                preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                 signal.SIG_DFL))
        try:
            end = time.monotonic() + 60
            while 'levant with L = 1,' not in log_path.read_text():
                assert proc.poll() is None, log_path.read_text()
                assert time.monotonic() < end, log_path.read_text()
                time.sleep(0.1)
        finally:
            proc.send_signal(signal.SIGINT)
            code = proc.wait(20)
    assert code == 0, log_path.read_text()
