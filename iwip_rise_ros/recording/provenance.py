"""
Provenance of a result: the package version, its git revision and the library versions.

No ROS import: versions come from ``package.xml`` files (this package's, and rclpy's in the
ament prefixes, as a sourced ROS install has no Python metadata for it) or
``importlib.metadata``. Recorded in ``metrics.json``, the bags' custom data, ``iwip sim
--json``, ``iwip report --json`` and ``docs/reproduction.md``.
"""
import functools
import importlib.metadata
import os
from pathlib import Path
import platform
import re
import subprocess

PACKAGE = 'iwip_rise_ros'
ROOT = Path(__file__).resolve().parents[2]
LIBRARIES = ('rclpy', 'rosbags', 'numpy', 'scipy', 'cma', 'dask', 'distributed', 'pyarrow')
UNKNOWN = 'unknown'
CUSTOM_DATA_PREFIX = 'iwip_rise_ros.provenance.'


def package_xml_version(path) -> str:
    """Return the ``<version>`` of a package.xml, or None if it cannot be read."""
    try:
        match = re.search(r'<version>\s*([^<\s]+)\s*</version>', Path(path).read_text())
    except OSError:
        return None
    return match.group(1) if match else None


def _ament_version(name: str) -> str:
    for prefix in filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)):
        found = package_xml_version(Path(prefix) / 'share' / name / 'package.xml')
        if found:
            return found
    return None


def library_version(name: str) -> str:
    """Return the version of a library: its ament package.xml, else its Python metadata."""
    found = _ament_version(name)
    if found:
        return found
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return UNKNOWN


def package_version() -> str:
    """Return this package's version: package.xml of the source tree, else of its install."""
    return (package_xml_version(ROOT / 'package.xml') or _ament_version(PACKAGE)
            or library_version(PACKAGE))


def _git(*args) -> str:
    result = subprocess.run(['git', '-C', str(ROOT), *args], capture_output=True, text=True,
                            timeout=10)
    if result.returncode != 0:
        raise OSError(result.stderr.strip())
    return result.stdout.strip()


def git_revision() -> tuple:
    """
    Return (commit, dirty) of the checkout holding this package, or ('unknown', None).

    Only when the package's own folder is a checkout's top level (not when it is installed
    into a venv that happens to lie inside some repository). ``dirty``: tracked files differ
    from the commit.
    """
    try:
        if Path(_git('rev-parse', '--show-toplevel')).resolve() != ROOT:
            return UNKNOWN, None
        return (_git('rev-parse', 'HEAD'),
                bool(_git('status', '--porcelain', '--untracked-files=no')))
    except (OSError, subprocess.SubprocessError):
        return UNKNOWN, None


@functools.lru_cache(maxsize=1)
def provenance() -> dict:
    """Return the provenance of this process's results (computed once)."""
    revision, dirty = git_revision()
    versions = {'python': platform.python_version()}
    versions.update({name: library_version(name) for name in LIBRARIES})
    return {'package': PACKAGE, 'version': package_version(), 'git_revision': revision,
            'git_dirty': dirty, 'versions': versions}


def describe(prov: dict = None) -> str:
    """Return one line: ``iwip_rise_ros 0.1.0 (git 1a2b3c4d5e6f, dirty; rclpy 7.1.6, ...)``."""
    p = prov or provenance()
    rev = p['git_revision'][:12] + (', dirty' if p['git_dirty'] else '')
    libs = ', '.join(f'{k} {v}' for k, v in p['versions'].items())
    return f"{p['package']} {p['version']} (git {rev}; {libs})"


def custom_data(prov: dict = None) -> dict:
    """Return the provenance as rosbag2 custom data: flat string keys and values."""
    p = prov or provenance()
    flat = {'version': p['version'], 'git_revision': p['git_revision'],
            'git_dirty': {True: 'true', False: 'false', None: UNKNOWN}[p['git_dirty']]}
    flat.update({f'versions.{k}': v for k, v in p['versions'].items()})
    return {CUSTOM_DATA_PREFIX + k: str(v) for k, v in flat.items()}


def from_custom_data(data: dict) -> dict:
    """Rebuild a provenance dict from a bag's custom data; None if it holds none."""
    flat = {k[len(CUSTOM_DATA_PREFIX):]: v for k, v in (data or {}).items()
            if k.startswith(CUSTOM_DATA_PREFIX)}
    if not flat:
        return None
    return {'package': PACKAGE, 'version': flat.get('version', UNKNOWN),
            'git_revision': flat.get('git_revision', UNKNOWN),
            'git_dirty': {'true': True, 'false': False}.get(flat.get('git_dirty')),
            'versions': {k[len('versions.'):]: v for k, v in flat.items()
                         if k.startswith('versions.')}}
