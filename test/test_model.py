"""Physics of the IWIP model (eqs. 27-36) and plant."""
import math

from iwip_rise_ros.core.disturbances import AddedMass, BiasedSine, NoDisturbance, Sawtooth, Sum
from iwip_rise_ros.core.model import (
    angular_momentum, derivatives, energy, from_strict_feedback, IwipParams, LumpedParams,
    NOMINAL, rk4_step, to_strict_feedback)
from iwip_rise_ros.core.plant import Plant
import numpy as np
import pytest


def test_lumped_parameters_follow_table1():
    assert NOMINAL.I0 == pytest.approx(0.044762, rel=1e-4)
    assert NOMINAL.m0 == pytest.approx(0.23171, rel=1e-4)
    assert NOMINAL.m0 * NOMINAL.g == pytest.approx(2.2708, rel=1e-4)


def test_energy_is_conserved_without_torque():
    x = np.array([0.2, 0.0, 0.0, 0.0])
    e0 = energy(x, NOMINAL)
    swing = 0.0
    for k in range(2000):
        x = rk4_step(x, 0.0, NoDisturbance(), k * 1e-3, 1e-3, NOMINAL)
        swing = max(swing, abs(x[0]))
    assert swing > 3.0, 'the pendulum falls through the bottom'
    assert abs(energy(x, NOMINAL) - e0) / abs(e0) < 1e-6


def test_momentum_derivative_is_gravity_plus_disturbance():
    """z1' = m0 g sin(theta1) + d (eq. 34 with a disturbance), whatever the torque."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.normal(0.0, 0.5, 4)
        tau, d = rng.normal(0.0, 1.0, 2)
        xd = derivatives(x, tau, d, NOMINAL)
        z1_dot = angular_momentum(xd[1], xd[3], NOMINAL)    # z1 is linear in the rates
        assert z1_dot == pytest.approx(NOMINAL.m0 * NOMINAL.g * math.sin(x[0]) + d, abs=1e-12)


def test_momentum_along_a_trajectory():
    x = np.array([0.1, 0.0, 0.0, 0.0])
    h = 1e-3
    z_prev = to_strict_feedback(x[0], x[1], x[3], NOMINAL)[0]
    for k in range(500):
        tau = 0.3 * math.sin(20 * k * h)
        x_new = rk4_step(x, tau, NoDisturbance(), k * h, h, NOMINAL)
        z_new = to_strict_feedback(x_new[0], x_new[1], x_new[3], NOMINAL)[0]
        mid = 0.5 * (x[0] + x_new[0])
        assert (z_new - z_prev) / h == pytest.approx(
            NOMINAL.m0 * NOMINAL.g * math.sin(mid), rel=1e-3, abs=1e-6)
        x, z_prev = x_new, z_new


def test_strict_feedback_round_trip():
    state = (0.13, -0.7, 42.0)
    z = to_strict_feedback(*state, NOMINAL)
    assert from_strict_feedback(*z, NOMINAL) == pytest.approx(state, rel=1e-12)


def test_uncertainty_and_added_mass_change_the_plant():
    p = NOMINAL.scaled(0.2, 0.5)
    assert p.I0 == pytest.approx(1.2 * NOMINAL.I0) and p.m0 == pytest.approx(1.5 * NOMINAL.m0)
    heavy = NOMINAL.with_added_mass(0.5, 0.1)
    assert heavy.I0 == pytest.approx(NOMINAL.I0 + 0.005) and heavy.m0 == pytest.approx(
        NOMINAL.m0 + 0.05)
    plant = Plant(added_mass=AddedMass(0.5, 0.1, ((1.0, 2.0),)))
    assert plant.params_at(0.5) == plant.params.system_params
    assert plant.params_at(1.5)[1] > plant.params.m0


def test_disturbances_compose():
    d = Sum((Sawtooth(0.3, 4.0, 3.0, 1.0), BiasedSine(0.15, 0.1, 15.0, 10.0, 13.0)))
    assert d(3.9) == 0.0 and d(4.5) == pytest.approx(0.15) and d(7.1) == 0.0
    assert d(11.0) == pytest.approx(0.15 + 0.1 * math.sin(165.0))


def test_plant_clamps_and_rejects_nonfinite_torque():
    plant = Plant(torque_limit=2.0)
    assert plant.clamp(10.0) == 2.0 and plant.clamp(-10.0) == -2.0
    assert plant.clamp(math.nan) == 0.0 and plant.clamp(math.inf) == 0.0
    plant.step(math.nan, 1e-3)
    assert plant.applied_torque == 0.0 and np.all(np.isfinite(plant.x))


def test_plant_detects_and_holds_a_fall():
    """Past fall_limit the state freezes at the last one inside; time and torque go on."""
    plant = Plant(theta0=0.5, fall_limit=0.8)
    steps = 0
    while not plant.fallen:
        plant.step(0.0, 1e-3)
        steps += 1
        assert steps < 3000, 'never fell'
    held = plant.x.copy()
    assert 0.7 < held[0] <= 0.8
    for _ in range(100):
        plant.step(1.0, 1e-3)
    np.testing.assert_array_equal(plant.x, held)
    assert plant.applied_torque == 1.0 and plant.t == pytest.approx((steps + 100) * 1e-3)


@pytest.mark.parametrize('bad', [{'i2': -1.0}, {'m': math.nan}])
def test_bad_physical_parameters_raise(bad):
    with pytest.raises(ValueError):
        IwipParams(**bad)


def test_impossible_uncertainty_raises():
    with pytest.raises(ValueError):
        LumpedParams(1.0, 1.0, 0.1).scaled(-1.0, 0.0)
