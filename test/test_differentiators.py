"""Levant differentiator (eqs. 22-26, corrected) and the finite difference."""
import math

from iwip_rise_ros.core.differentiators import (
    FiniteDifference, LEVANT_SCHEMES, LevantDifferentiator, make_estimator)
import numpy as np
import pytest


def velocity_errors(est, h, duration=8.0, noise=0.0, seed=0, amp=1.0, omega=2.0):
    rng = np.random.default_rng(seed)
    errs = []
    for k in range(int(duration / h)):
        t = k * h
        sample = amp * math.sin(omega * t) + (rng.uniform(-noise, noise) if noise else 0.0)
        _, v, _ = est.update(sample, h)
        if t > duration / 2:
            errs.append(v - amp * omega * math.cos(omega * t))
    return np.array(errs)


@pytest.mark.parametrize('scheme', LEVANT_SCHEMES)
def test_velocity_error_falls_with_the_step(scheme):
    worst = [np.max(np.abs(velocity_errors(LevantDifferentiator(10.0, scheme=scheme), h)))
             for h in (1e-2, 1e-3, 1e-4)]
    assert worst[0] > 3 * worst[1] > 9 * worst[2]
    assert worst[2] < 1e-3


@pytest.mark.parametrize('scheme', LEVANT_SCHEMES)
def test_noise_error_grows_like_eps_to_two_thirds(scheme):
    """Velocity RMS error ~ L^(1/3) eps^(2/3) (Levant 2003): fit the exponent over a decade."""
    eps = np.array([1e-3, 3e-3, 1e-2])
    rms = [np.sqrt(np.mean(velocity_errors(
        LevantDifferentiator(8.0, scheme=scheme), 1e-3, noise=e, seed=1) ** 2)) for e in eps]
    slope = np.polyfit(np.log(eps), np.log(rms), 1)[0]
    assert 0.5 < slope < 0.85, slope


def test_implicit_does_not_chatter_with_overestimated_lipschitz():
    """L 1000 times too large: the implicit scheme stays smooth, explicit Euler chatters."""
    h = 1e-3
    tv = {}
    for scheme in ('implicit', 'euler'):
        est = LevantDifferentiator(8000.0, scheme=scheme)
        v = [est.update(math.sin(2 * k * h), h)[1] for k in range(4000)][2000:]
        tv[scheme] = np.sum(np.abs(np.diff(v)))
    true_v = [2 * math.cos(2 * k * h) for k in range(2000, 4000)]
    true_tv = np.sum(np.abs(np.diff(true_v)))
    assert tv['implicit'] < 1.5 * true_tv
    assert tv['euler'] > 4 * true_tv


def test_finite_difference_is_the_backward_difference():
    fd = FiniteDifference()
    fd.update(1.0, 0.1)
    assert fd.update(1.5, 0.1) == pytest.approx((1.5, 5.0, 50.0))


def test_initial_estimate_is_honoured():
    est = make_estimator('levant')
    est.reset(0.16)
    assert est.update(0.2, 1e-3)[0] == 0.16


@pytest.mark.parametrize('name', ['levant', 'levant-euler', 'levant-taylor', 'finite-difference'])
@pytest.mark.parametrize('sample,dt', [(math.nan, 1e-3), (math.inf, 1e-3), (0.1, 0.0),
                                       (0.1, -1e-3), (0.1, math.nan)])
def test_bad_input_raises_and_keeps_state(name, sample, dt):
    est, twin = make_estimator(name), make_estimator(name)
    for k in range(5):
        est.update(0.1 * k, 1e-3)
        twin.update(0.1 * k, 1e-3)
    with pytest.raises(ValueError):
        est.update(sample, dt)
    assert est.update(0.55, 1e-3) == twin.update(0.55, 1e-3)


@pytest.mark.parametrize('kwargs', [{'lipschitz': -1.0}, {'lambdas': (1.0, -1.0, 2.0)},
                                    {'lambdas': (1.0, 2.0)}, {'scheme': 'rk4'}])
def test_bad_levant_parameters_raise(kwargs):
    with pytest.raises(ValueError):
        LevantDifferentiator(**kwargs)
