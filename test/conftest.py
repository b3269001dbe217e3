"""
Session-wide test settings: a private ROS_DOMAIN_ID, UDP on loopback only, the ``ros`` mark.

Set before any test imports rclpy, so every node and child process of this test
session talks only to the others of this session, over UDP. Shared-memory segments of Fast DDS
(``/dev/shm/fastrtps_*``) that the session created and no live process maps any more
(left by SIGKILLed nodes) are removed at its end, whatever its outcome.

Tests that start rclpy or DDS (in this process or as node processes) are marked
``ros`` (pytest.ini): the modules of ``ROS_MODULES``, the tests using a fixture of
``ROS_FIXTURES``, those of ``ROS_TESTS`` and those marked in their module. ``-m "not
ros"`` runs the ROS-free tier; a test outside the mark that initialises an rclpy context
fails, naming the mark. No test is retried: a test that needs a retry is a defect.
"""
import os
from pathlib import Path

from iwip_rise_ros.core.controllers import RiseController
from iwip_rise_ros.core.differentiators import make_estimator
from iwip_rise_ros.core.disturbances import Sawtooth
from iwip_rise_ros.core.plant import Plant
from iwip_rise_ros.core.presets import controller_preset
from iwip_rise_ros.core.simulation import run_closed_loop
import pytest

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
# Fast DDS on UDP over loopback, no shared memory (config/fastdds_udp_loopback.xml says why:
# a SIGKILLed node can hold a port lock that blinds the others for 1 s); the range must not
# be LOCALHOST, with which rmw_fastrtps adds shared memory anyway.
os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE',
                      str(Path(__file__).resolve().parents[1] / 'config'
                          / 'fastdds_udp_loopback.xml'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SYSTEM_DEFAULT')
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')

ROS_MODULES = {'test_nodes', 'test_reliability', 'test_switch', 'test_ros_cli',
               'test_two_hosts', 'test_recorder', 'test_experiment', 'test_errors',
               'test_bag_completeness', 'test_colcon_build', 'test_launch'}
ROS_FIXTURES = {'context', 'monitor', 'children'}
ROS_TESTS = {'test_tune_prints_a_params_file_the_controller_node_loads'}   # test_cli
SHM = Path('/dev/shm')
_running = []          # the test item being set up, run or torn down


def _is_ros(item) -> bool:
    return (item.module.__name__ in ROS_MODULES or bool(ROS_FIXTURES & set(item.fixturenames))
            or item.originalname in ROS_TESTS or item.get_closest_marker('ros') is not None)


def pytest_collection_modifyitems(items):
    """Mark ``ros`` every test that starts rclpy or DDS."""
    for item in items:
        if _is_ros(item):
            item.add_marker(pytest.mark.ros)


def _shm_segments() -> set:
    return set(SHM.glob('fastrtps_*'))


def shm_mapped() -> set:
    """Shared-memory files mapped by any live process."""
    mapped = set()
    for maps in Path('/proc').glob('[0-9]*/maps'):
        try:
            mapped.update(line.split()[-1] for line in maps.read_text().splitlines()
                          if '/dev/shm/fastrtps_' in line)
        except OSError:
            continue
    return mapped


def pytest_sessionstart(session):
    """Note the shm segments that exist already; guard rclpy contexts (the ``ros`` mark)."""
    session.config.shm_before = _shm_segments()
    try:
        from rclpy.context import Context
    except ImportError:
        return
    original = Context.init

    def init(self, *args, **kwargs):
        if _running and _running[-1].get_closest_marker('ros') is None:
            raise AssertionError(f'{_running[-1].nodeid} starts rclpy: mark it ros '
                                 '(pytest.mark.ros, or test/conftest.py ROS_MODULES)')
        return original(self, *args, **kwargs)
    Context.init = init


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Know which test runs (the rclpy guard above)."""
    _running.append(item)
    yield
    _running.pop()


def pytest_sessionfinish(session):
    """Remove the shm segments this session created that no live process maps."""
    mapped = shm_mapped()
    for path in _shm_segments() - getattr(session.config, 'shm_before', set()):
        if str(path) not in mapped:
            path.unlink(missing_ok=True)


def _assert_same_metrics(got: dict, want: dict):
    """Every index of compute_metrics equal to 1e-9 relative (NaN equal to NaN)."""
    for group in ('theta1', 'tracking'):
        for key in ('ise', 'iae', 'rmse'):
            assert got[group][key] == pytest.approx(want[group][key], rel=1e-9, abs=0.0), \
                (group, key)
    for key in ('e_tau', 'peak_torque', 'torque_tv', 'settling_time'):
        assert got[key] == pytest.approx(want[key], rel=1e-9, abs=0.0, nan_ok=True), key
    assert got['samples'] == want['samples']


@pytest.fixture
def context():
    """Yield an initialised rclpy context of its own, shut down after the test (no DDS)."""
    import rclpy        # here, not at the top: the ROS-free tier imports no rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture(scope='session')
def same_metrics():
    """Return the check that two metrics dicts (bag and in-process) agree."""
    return _assert_same_metrics


@pytest.fixture(scope='session')
def run():
    """Run 3 s of RISE + Levant offline with a 0.3 N m sawtooth from 0.5 s (many mcap chunks)."""
    return run_closed_loop(Plant(disturbance=Sawtooth(0.3, 0.5, 2.5, 1.0)),
                           make_estimator('levant'),
                           RiseController(controller_preset('table2-theta0').gains), 3.0, 1e-3)
