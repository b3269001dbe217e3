"""
The package's layers (.importlinter): tools > nodes > recording > core > contract.

Each layer imports only from the layers below it, and the contract, the core and the
recording layer import no ROS. import-linter checks the real tree, and a copy with one
upward import injected shows that the check does catch a violation.
"""
import os
from pathlib import Path
import shutil
import subprocess
import sys

REPO = Path(__file__).resolve().parent.parent


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.run([str(Path(sys.executable).parent / 'lint-imports'), '--no-cache'],
                          cwd=root, env=env, capture_output=True, text=True, timeout=120)


def test_every_layer_imports_only_from_the_layers_below_it():
    result = _lint(REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    assert '0 broken' in result.stdout


def test_an_upward_import_breaks_the_layers_contract(tmp_path):
    shutil.copytree(REPO / 'iwip_rise_ros', tmp_path / 'iwip_rise_ros',
                    ignore=shutil.ignore_patterns('__pycache__'))
    shutil.copy(REPO / '.importlinter', tmp_path / '.importlinter')
    model = tmp_path / 'iwip_rise_ros' / 'core' / 'model.py'
    model.write_text(model.read_text() + '\nfrom ..nodes import runtime  # noqa\n')
    result = _lint(tmp_path)
    assert result.returncode != 0
    assert 'BROKEN' in result.stdout and 'iwip_rise_ros.core.model' in result.stdout
