"""Automatic gain tuning: the optimizer, the simulated objective and ``iwip tune``."""
import json

from iwip_rise_ros.core import controllers
from iwip_rise_ros.core.presets import controller_preset
from iwip_rise_ros.core.tuning import (FALL_PENALTY, make_problem, minimize_box, score, simulate,
                                       tune)
from iwip_rise_ros.tools.cli import main

import numpy as np

import pytest

import yaml

FAST = {'search_duration': 2.0, 'search_period': 2e-3}


def log_quadratic(target):
    return lambda x: float(np.sum((np.log(x) - np.log(target)) ** 2))


def log_rosenbrock(x):
    a, b = np.log(x)
    return float((1.0 - a) ** 2 + 100.0 * (b - a * a) ** 2)


def test_log_quadratic_converges_near_its_minimum():
    target = np.array([2.0, 0.05, 30.0])
    out = minimize_box(log_quadratic(target), [1.0, 1.0, 1.0], [0.01] * 3, [100.0] * 3,
                       budget=300)
    assert np.allclose(np.log(out.x), np.log(target), atol=1e-2)
    assert out.value < 1e-4 and len(out.history) <= 300


def test_bounds_are_respected_and_a_minimum_outside_ends_on_the_corner():
    seen = []

    def objective(x):
        seen.append(np.array(x))
        return log_quadratic([1e-3, 1e3])(x)

    lower, upper = [0.1, 0.5], [10.0, 20.0]
    out = minimize_box(objective, [1.0, 1.0], lower, upper, budget=80)
    seen = np.array(seen)
    assert len(seen) == len(out.history) <= 80
    assert np.all(seen >= lower) and np.all(seen <= upper)
    assert out.x == pytest.approx((0.1, 20.0), rel=1e-2)


def test_a_one_gain_minimum_on_a_bound_stops_before_the_budget():
    out = minimize_box(lambda x: float(x[0]), [2.0], [0.1], [10.0], budget=1000)
    assert out.x == pytest.approx((0.1,)) and len(out.history) < 1000


def test_a_non_finite_start_loses_to_finite_points():
    def objective(x):
        return float('nan') if x[0] > 1.5 else float(x[0])

    out = minimize_box(objective, [2.0], [0.1], [10.0], budget=100)
    assert out.x == pytest.approx((0.1,), rel=1e-5) and out.value == pytest.approx(0.1, rel=1e-5)


def test_search_is_deterministic_for_a_seed_and_the_seed_matters():
    args = (log_rosenbrock, [1.0, 1.0], [0.1, 0.1], [10.0, 10.0], 60)
    first, again = minimize_box(*args, seed=3), minimize_box(*args, seed=3)
    other = minimize_box(*args, seed=4)
    assert first == again
    assert other.history != first.history


def test_tuning_the_smc_improves_on_the_start_within_a_small_budget():
    problem = make_problem('smc', scenarios=('sim1-20',), **FAST)
    result = tune(problem, budget=22)
    assert len(result.history) == 22
    assert result.objective_best < 0.8 * result.objective_start
    before, after = result.before['sim1-20/true'], result.after['sim1-20/true']
    assert after['metrics']['tracking']['iae'] < before['metrics']['tracking']['iae']
    assert not after['fell'] and after['metrics']['peak_torque'] <= 5.0
    assert result.best.torque_limit == controller_preset('smc-paper-like').gains.torque_limit
    for name, (lo, hi) in zip(problem.names, problem.bounds):
        assert lo <= getattr(result.best, name) <= hi


def test_a_fall_costs_more_than_the_penalty():
    gains = controllers.SmcGains(switching_gain=0.01, equivalent_control=False)
    result = simulate('smc-paper-like', gains, 'sim1-0', duration=3.0)
    assert result.fell
    assert score(result, 'tracking-iae', 3.0)['value'] > FALL_PENALTY


@pytest.mark.parametrize('changes', [
    {'names': ('nonsense',)}, {'names': ('ks',)}, {'names': ('switching_gain',) * 2},
    {'bounds': {'switching_gain': (0.0, 5.0)}}, {'bounds': {'switching_gain': (-1.0, 5.0)}},
    {'bounds': {'switching_gain': (3.0, 2.0)}}, {'bounds': {'switching_gain': (2.0, 3.0)}},
    {'bounds': {'boundary_layer': (0.1, 1.0)}, 'names': ('switching_gain',)},
    {'metric': 'nonsense'}, {'scenarios': ('nonsense',)}, {'scenarios': ()},
    {'scenarios': ('exp1:nonsense',)},
    {'estimator': 'nonsense'}, {'tv_weight': -1.0}, {'search_period': 0.0},
    {'preset': 'table2-theta0'}, {'changes': {'torque_limit': 7.0}},
    {'changes': {'switching_gain': -1.0}}, {'changes': {'nonsense': 1.0}}])
def test_bad_problems_raise_value_error(changes):
    with pytest.raises(ValueError):
        make_problem(**{'kind': 'smc', **changes})


def test_simulate_refuses_gains_with_another_torque_limit():
    with pytest.raises(ValueError):
        simulate('smc-paper-like', controllers.SmcGains(torque_limit=7.0), 'sim1-0', duration=0.1)


def test_set_changes_the_start_but_not_the_torque_limit():
    problem = make_problem('rise', changes={'anti_windup': True, 'ks': 200.0}, names=('ks',))
    assert problem.start.anti_windup and problem.start.ks == 200.0
    assert problem.start.torque_limit == 5.0


def test_each_run_names_its_estimator_or_takes_the_default():
    problem = make_problem('smc', scenarios=('sim1-0', 'exp1:levant'), estimator='true')
    assert problem.runs == (('sim1-0', 'true'), ('exp1', 'levant'))


@pytest.mark.parametrize('budget', [0, -3, 2.5])
def test_bad_budget_raises_value_error(budget):
    with pytest.raises(ValueError):
        minimize_box(log_rosenbrock, [1.0, 1.0], [0.1, 0.1], [10.0, 10.0], budget)


@pytest.mark.parametrize('args', [
    ['--gains', 'nonsense'], ['--bounds', 'switching_gain=0:5'], ['--bounds', 'oops'],
    ['--budget', '0'], ['--metric', 'nonsense'], ['--check', 'sim1-0:nonsense'],
    ['--set', 'torque_limit=7'], ['--set', 'equivalent_control=yes'], ['--set', 'oops']])
def test_cli_bad_inputs_exit_two_with_one_line(args, capsys):
    assert main(['tune', '--controller', 'smc', *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err


def test_cli_prints_a_params_file_of_loadable_gains(capsys):
    common = ['tune', '--controller', 'smc', '--gains', 'switching_gain', '--budget', '3',
              '--scenarios', 'sim1-0', '--search-duration', '1', '--search-period', '5e-3']
    assert main(common) == 0
    block = yaml.safe_load(capsys.readouterr().out)
    assert list(block) == ['smc_controller']
    gains = controllers.gains_from_dict(controllers.SmcGains,
                                        block['smc_controller']['ros__parameters'])
    preset = controller_preset('smc-paper-like').gains
    assert gains.surface_slope == preset.surface_slope
    assert main(common + ['--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out['tuned']) == {'switching_gain'} and out['evaluations'] == 3
    assert out['tuned']['switching_gain'] == pytest.approx(gains.switching_gain, rel=1e-5)
    assert set(out['after']) == {'sim1-0/true'}


def test_robust_tuning_improves_its_objective_on_a_small_budget():
    from iwip_rise_ros.core.tuning import make_robust_problem, tune_robust
    problem = make_robust_problem('smc', 'smc-paper-like', plants=4, duration=1.5,
                                  scenario_name='sim1-0', estimator='true',
                                  dists=('plant.uncertainty_I0=uniform(-0.5,1.0)',
                                         'plant.uncertainty_m0=uniform(-0.5,1.0)'))
    result = tune_robust(problem, budget=15)
    assert len(result.history) == 15
    assert result.objective_best < 0.8 * result.objective_start
    assert result.after['objective'] < result.before['objective']
    assert result.best.torque_limit == 5.0
    for name, (lo, hi) in zip(problem.names, problem.bounds):
        assert lo <= getattr(result.best, name) <= hi


def test_robust_tuning_of_the_tora_keeps_its_torque_limit_and_improves():
    """``iwip tune --robust --system tora``: its route-A loop, its preset and 0.1 N m limit."""
    from iwip_rise_ros.core.tuning import make_robust_problem, tune_robust
    problem = make_robust_problem('smc', plants=4, duration=3.0, system='tora',
                                  metric='theta1-iae', names=('surface_slope',
                                                              'switching_gain'))
    assert problem.preset == 'tora-smc' and problem.config.system == 'tora'
    assert all(130.4 <= p['plant.k'] <= 260.8 for p in problem.plants)
    result = tune_robust(problem, budget=12)
    assert len(result.history) == 12 and result.objective_best <= result.objective_start
    assert result.best.torque_limit == 0.1 and result.after['falls'] == 0


@pytest.mark.parametrize('args,message', [
    (['--system', 'tora'], '--system tunes on the batch engine: add --robust'),
    (['--system', 'tora', '--robust', '--preset', 'rise-tuned'], "preset 'rise-tuned' is for "
     'the iwip rise controller; the tora has tora-rise, tora-smc'),
    (['--system', 'acrobot', '--robust', '--robust-scenario', 'exp1'],
     'not with --robust-scenario'),
    (['--system', 'tora', '--robust', '--set', 'torque_limit=1'], 'torque_limit is the '
     'constraint'),
])
def test_cli_tune_system_refuses_what_it_cannot_do(args, message, capsys):
    assert main(['tune', *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
