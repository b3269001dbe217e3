"""Where results come from: git revision, package and library versions."""
from importlib import metadata
from pathlib import Path
import platform
import subprocess

ROOT = Path(__file__).resolve().parents[2]


def _git(*args) -> str:
    try:
        return subprocess.run(['git', '-C', str(ROOT), *args], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return 'unknown'


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return 'not installed'


def provenance() -> dict:
    """Git revision (with a -dirty mark), package, Python and library versions."""
    import re
    xml = (ROOT / 'package.xml').read_text() if (ROOT / 'package.xml').exists() else ''
    match = re.search(r'<version>([^<]+)</version>', xml)
    dirty = _git('status', '--porcelain', '--untracked-files=no')
    return {'git_revision': _git('rev-parse', 'HEAD') + ('-dirty' if dirty else ''),
            'iwip_rise_ros': match[1] if match else 'unknown',
            'python': platform.python_version(),
            **{name: _version(name) for name in
               ('numpy', 'scipy', 'dask', 'distributed', 'pyarrow', 'cma', 'matplotlib')}}
