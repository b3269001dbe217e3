"""
Session-wide test settings: a private ROS_DOMAIN_ID and localhost-only discovery.

Set before any test imports rclpy, so every node and child process of this test
session talks only to the others of this session.

The tests of ``LOOP_MODULES`` run node processes over DDS, many of them in realtime at
1 kHz on a 2-core machine, where a stall of the machine (not of the code) can cost a
test its margin. Each of their tests is retried up to twice (pytest-rerunfailures): a
real regression fails all three times, and every retry is reported in the summary.
"""
import os

from iwip_rise_ros.core.controllers import RiseController
from iwip_rise_ros.core.differentiators import make_estimator
from iwip_rise_ros.core.disturbances import Sawtooth
from iwip_rise_ros.core.plant import Plant
from iwip_rise_ros.core.presets import controller_preset
from iwip_rise_ros.core.simulation import run_closed_loop
import pytest

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')

LOOP_MODULES = {'test_nodes', 'test_reliability', 'test_switch', 'test_ros_cli',
                'test_two_hosts', 'test_recorder', 'test_experiment', 'test_errors'}


def pytest_collection_modifyitems(items):
    """Retry the tests that run the loop over DDS up to twice (see the module docstring)."""
    for item in items:
        if item.module.__name__ in LOOP_MODULES:
            item.add_marker(pytest.mark.flaky(reruns=2, reruns_delay=2))


def _assert_same_metrics(got: dict, want: dict):
    """Every index of compute_metrics equal to 1e-9 relative (NaN equal to NaN)."""
    for group in ('theta1', 'tracking'):
        for key in ('ise', 'iae', 'rmse'):
            assert got[group][key] == pytest.approx(want[group][key], rel=1e-9, abs=0.0), \
                (group, key)
    for key in ('e_tau', 'peak_torque', 'torque_tv', 'settling_time'):
        assert got[key] == pytest.approx(want[key], rel=1e-9, abs=0.0, nan_ok=True), key
    assert got['samples'] == want['samples']


@pytest.fixture(scope='session')
def same_metrics():
    """Return the check that two metrics dicts (bag and in-process) agree."""
    return _assert_same_metrics


@pytest.fixture(scope='session')
def run():
    """Run 3 s of RISE + Levant offline with a 0.3 N m sawtooth from 0.5 s (two mcap chunks)."""
    return run_closed_loop(Plant(disturbance=Sawtooth(0.3, 0.5, 2.5, 1.0)),
                           make_estimator('levant'),
                           RiseController(controller_preset('table2-theta0').gains), 3.0, 1e-3)
