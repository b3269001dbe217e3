"""The batch engine (core/batch.py) against the scalar one (core/simulation.py)."""
import math

from iwip_rise_ros.core import batch
from iwip_rise_ros.core.plant import Plant
from iwip_rise_ros.core.simulation import simulate
import numpy as np
import pytest

ESTIMATORS = ('true', 'levant', 'levant-euler', 'levant-taylor', 'finite-difference')


def assert_rows_equal(got: dict, i: int, want: dict):
    """Bit for bit: both engines run the same core.equations in the same order."""
    for name in batch.COLUMNS:
        a, b = float(got[name][i]), float(want[name])
        assert a == b or (math.isnan(a) and math.isnan(b)), (name, a, b)


def random_overrides(rng, config) -> dict:
    """Draw a random plant, sensor, disturbance, delay and gain set around ``config``."""
    node = config.controller_node
    kind = rng.integers(0, 4)   # none, sawtooth, biased sine, added mass
    out = {'plant.uncertainty_I0': rng.uniform(-0.5, 1.0),
           'plant.uncertainty_m0': rng.uniform(-0.5, 1.0),
           'plant.theta0': rng.uniform(-0.4, 0.4), 'plant.theta1_dot0': rng.uniform(-1, 1),
           'plant.noise_std': rng.choice([0.0, 1e-3, 5e-3]),
           'plant.encoder_cpr': int(rng.choice([0, 1024, 4096])),
           'plant.seed': int(rng.integers(0, 1000)),
           'plant.actuation_delay': int(rng.integers(0, 3)),
           'plant.sawtooth_amplitude': rng.uniform(0.1, 0.5) if kind == 1 else 0.0,
           'plant.sawtooth_start': 0.3,
           'plant.sine_offset': rng.uniform(0.0, 0.2) if kind == 2 else 0.0,
           'plant.sine_amplitude': 0.1 if kind == 2 else 0.0, 'plant.sine_start': 0.5,
           'plant.sine_end': 1.0, 'plant.added_mass': 0.5 if kind == 3 else 0.0,
           'plant.rate': rng.choice([1000.0, 500.0]),
           # The torque limit of the plant and of the controller: saturation is reached.
           'plant.torque_limit': rng.uniform(0.5, 5.0)}
    for name, value in config.values.items():
        if name.startswith(node + '.') and type(value) is float and 'model_' not in name:
            out[name] = value * rng.uniform(0.5, 2.0)
    for gain in ('beta', 'ks'):     # adaptive RISE: the initial gain within its projection
        names = [f'{node}.{gain}_min', f'{node}.{gain}', f'{node}.{gain}_max']
        if all(n in out for n in names):
            out.update(zip(names, sorted(out[n] for n in names)))
    if config.estimator.startswith('levant'):
        out['levant_differentiator.lipschitz'] = 10 ** rng.uniform(3.0, 4.5)
    return out


@pytest.mark.parametrize('kind', ['rise', 'smc', 'adaptive_rise'])
def test_batch_and_scalar_agree_bit_for_bit_on_random_configurations(kind):
    # 3 controllers x 5 estimators x 5 random runs = 75 configurations, each with its own
    # plant, noise seed, encoder, delay, disturbance kind, torque limits, gains and L; some
    # fall (a fall at the same sample is part of bit-for-bit equality: samples, fall_time).
    rng = np.random.default_rng({'rise': 7, 'smc': 8, 'adaptive_rise': 9}[kind])
    fell = 0
    for estimator in ESTIMATORS:
        scen = 'exp2' if estimator != 'true' else 'sim1-20'
        config = batch.base_config(controller=kind, estimator=estimator, scenario_name=scen,
                                   duration=1.5)
        runs = [config.run_values(random_overrides(rng, config)) for _ in range(5)]
        got = batch.run_batch(config, runs)
        for i, values in enumerate(runs):
            result, period = batch.run_scalar(config, values)
            assert_rows_equal(got, i, batch.result_row(result, period))
        fell += int(got['fell'].sum())
        assert got['samples'].min() > 0
    assert fell > 0


def class_one_overrides(rng, config) -> dict:
    """Draw a random plant (rows and model apart), start, sensor, disturbance and gains."""
    node = config.controller_node
    scale = 0.02 if config.system == 'tora' else 0.05     # q1 [m] or [rad]
    kind = rng.integers(0, 4)   # none, sawtooth, biased sine (on q1: N or N m), added mass
    out = {'plant.theta0': rng.uniform(-2.0, 2.0) * scale,
           'plant.theta1_dot0': rng.uniform(-1.0, 1.0) * scale,
           'plant.noise_std': rng.choice([0.0, 1e-6, 1e-5]),
           'plant.encoder_cpr': int(rng.choice([0, 1 << 16])),
           'plant.seed': int(rng.integers(0, 1000)),
           'plant.actuation_delay': int(rng.integers(0, 3)),
           'plant.sawtooth_amplitude': rng.uniform(0.01, 0.1) if kind == 1 else 0.0,
           'plant.sawtooth_start': 0.3,
           'plant.sine_offset': rng.uniform(0.0, 0.05) if kind == 2 else 0.0,
           'plant.sine_amplitude': 0.02 if kind == 2 else 0.0, 'plant.sine_start': 0.5,
           'plant.sine_end': 1.0, 'plant.rate': rng.choice([1000.0, 500.0]),
           'plant.added_mass': rng.uniform(0.1, 0.5) if kind == 3 else 0.0,
           'plant.added_mass_arm': rng.uniform(0.2, 0.8)}
    for name, value in config.values.items():
        plant_row = name.startswith('plant.') and name[6:] in config.physical
        if plant_row or (name.startswith(node + '.') and type(value) is float
                         and 'outer_gain2' not in name):
            out[name] = value * rng.uniform(0.8, 1.25)   # the model and the plant apart
    return out


@pytest.mark.parametrize('system', ['tora', 'acrobot'])
@pytest.mark.parametrize('kind', ['rise', 'smc'])
def test_route_a_batch_and_scalar_agree_bit_for_bit(system, kind):
    """
    The TORA and the acrobot on the batch engine (route A): 2 x 2 x 3 x 4 = 48 random runs.

    Each with its own plant rows and controller model, start, noise (on both angles),
    encoder, delay, disturbance or added mass, rate and gains, under every estimator kind;
    some fall.
    """
    rng = np.random.default_rng(11 + 2 * (system == 'tora') + (kind == 'smc'))
    fell = heavy = 0
    for estimator in ('true', 'levant', 'finite-difference'):
        config = batch.class_one_config(system, kind, estimator, duration=1.5, overrides=[
            ('plant', 'added_mass_intervals', (0.4, 1.0))])       # common to all runs
        runs = [config.run_values(class_one_overrides(rng, config)) for _ in range(4)]
        heavy += sum(values['plant.added_mass'] > 0.0 for values in runs)
        got = batch.run_batch(config, runs)
        for i, values in enumerate(runs):
            result, period = batch.run_scalar(config, values)
            assert_rows_equal(got, i, batch.result_row(result, period))
        fell += int(got['fell'].sum())
    assert 0 < got['samples'].min()
    assert fell > 0 or system == 'tora', 'no acrobot run fell: the falls go untested'
    assert heavy > 0, 'no run had an added mass'
    print(f'{system} {kind}: {fell} of 12 fell, {heavy} with an added mass')


def test_every_disturbance_kind_is_exercised_by_the_equality_test():
    rng = np.random.default_rng(7)
    config = batch.base_config(estimator='levant', scenario_name='exp2', duration=1.5)
    kinds = set()
    for _ in range(10):
        o = random_overrides(rng, config)
        kinds.add((o['plant.sawtooth_amplitude'] > 0, o['plant.sine_offset'] > 0,
                   o['plant.added_mass'] > 0))
    assert kinds == {(False, False, False), (True, False, False), (False, True, False),
                     (False, False, True)}


def test_what_the_kernel_cannot_run_is_an_error_with_its_name():
    config = batch.base_config(estimator='levant', scenario_name='exp2', duration=0.1)
    plant, est, ctrl, period = batch.build_scalar(config, config.run_values({}))

    class Kalman:
        initial = None

    with pytest.raises(ValueError, match='Kalman'):
        batch.describe([(plant, Kalman(), ctrl, period)])

    class Lqr:
        pass

    with pytest.raises(ValueError, match='Lqr'):
        batch.describe([(plant, est, Lqr(), period)])
    with pytest.raises(ValueError, match='function'):
        Plant(disturbance=lambda t: 0.0)


@pytest.mark.parametrize('flags', [
    {'controller': 'rise', 'estimator': 'levant', 'scenario_name': 'exp2', 'duration': 2.0},
    {'preset': 'smc-well-tuned', 'estimator': 'true', 'scenario_name': 'sim2',
     'duration': 15.0},
    {'preset': 'rise-tuned', 'estimator': 'levant-euler', 'scenario_name': 'noisy', 'seed': 4,
     'uncertainty': 0.3, 'duration': 2.0},
])
def test_unswept_batch_run_is_iwip_sim(flags):
    want = simulate(**flags)
    config = batch.base_config(**flags)
    got = batch.run_batch(config, [config.run_values({})])
    m = want['metrics']
    assert bool(got['fell'][0]) == want['fell']
    assert got['samples'][0] == m['samples']
    for key in ('tracking', 'theta1'):
        for name in ('ise', 'iae', 'rmse'):
            assert got[f'{key}_{name}'][0] == m[key][name]
    for name in ('e_tau', 'peak_torque', 'torque_tv', 'settling_time'):
        assert got[name][0] == pytest.approx(m[name], rel=0.0, abs=0.0, nan_ok=True)
    assert got['final_wheel_speed'][0] == want['final']['wheel_speed']


def test_a_fall_is_marked_at_the_same_sample_in_both_engines():
    config = batch.base_config(preset='table5-theta0', estimator='levant',
                               scenario_name='exp1', duration=5.0)
    runs = [config.run_values({}), config.run_values({'plant.theta0': 0.6,
                                                      'plant.uncertainty_m0': 1.0})]
    got = batch.run_batch(config, runs)
    for i, values in enumerate(runs):
        result, period = batch.run_scalar(config, values)
        assert result.fell
        assert got['fell'][i]
        assert got['samples'][i] == len(result.columns['t']) < 5000
        assert got['fall_time'][i] == result.columns['t'][-1] + period
        assert_rows_equal(got, i, batch.result_row(result, period))


def test_runs_are_independent_of_how_a_batch_is_split():
    config = batch.base_config(estimator='levant', scenario_name='exp1', duration=1.0)
    runs = [config.run_values({'plant.seed': s, 'plant.uncertainty_I0': 0.1 * s})
            for s in range(6)]
    whole = batch.run_batch(config, runs)
    parts = [batch.run_batch(config, runs[:2]), batch.run_batch(config, runs[2:])]
    for name in batch.COLUMNS:
        joined = np.concatenate([p[name] for p in parts])
        np.testing.assert_array_equal(joined, whole[name])


def test_actuation_delay_holds_the_command_for_whole_periods():
    delayed = Plant(actuation_delay=2)
    applied = []
    for torque in (1.0, 2.0, 3.0, 4.0):
        delayed.step(torque, 1e-3)
        applied.append(delayed.applied_torque)
    assert applied == [0.0, 0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match='actuation_delay'):
        Plant(actuation_delay=1.5)


def test_uncertainty_terms_add_per_parameter():
    config = batch.base_config(scenario_name='sim1-20')
    values = config.run_values({'plant.uncertainty_I0': 0.3, 'plant.uncertainty_m0': -0.1})
    plant = batch.build_scalar(config, values)[0]
    nominal = batch.build_scalar(config, config.run_values({'plant.uncertainty': 0.0}))[0]
    assert plant.params.I0 == pytest.approx(nominal.params.I0 * 1.5)
    assert plant.params.m0 == pytest.approx(nominal.params.m0 * 1.1)


def test_bad_parameters_are_rejected_with_a_reason():
    config = batch.base_config()
    with pytest.raises(ValueError, match='unknown parameter'):
        config.run_values({'plant.nonsense': 1.0})
    with pytest.raises(ValueError, match='common to all runs'):
        config.run_values({'plant.substeps': 8})
    with pytest.raises(ValueError, match='integer'):
        config.run_values({'plant.encoder_cpr': 100.5})
    with pytest.raises(ValueError):
        batch.run_batch(config, [config.run_values({'rise_controller.alpha1': -1.0})])


def test_every_plant_row_is_a_batch_parameter_or_node_only():
    """A new plant parameter must be swept by the batch engine or named node-only here."""
    from iwip_rise_ros.contract.parameters import PLANT
    node_only = {'mode', 'exit_when_done', 'clock_decimation', 'pendulum_rate_sensor',
                 'ground_truth_subscribers', 'lockstep_timeout', 'command_timeout',
                 'max_torque', 'timing_report_period', 'defer_outputs', 'realtime_priority',
                 'cpu', 'unactuated_joint', 'actuated_joint',
                 'recorder_timeout', 'system'}   # system: BatchConfig.system, a batch's
    assert set(batch.PLANT_DEFAULTS) == set(PLANT.specs) - node_only
    assert batch.PLANT_DEFAULTS == {n: PLANT[n].default for n in batch.PLANT_DEFAULTS}


@pytest.mark.parametrize('system,kind', [('tora', 'rise'), ('tora', 'smc'),
                                         ('acrobot', 'rise'), ('acrobot', 'smc')])
def test_each_class_one_loop_is_regulated_on_the_batch_engine(system, kind):
    """The stated loop (0.02 start, the system's noise, Levant), 10 s: within 1e-3 and up."""
    config = batch.class_one_config(system, kind)
    got = batch.run_batch(config, [config.run_values({'plant.seed': s}) for s in range(3)])
    assert not got['fell'].any() and got['samples'].min() == 10000
    assert np.isfinite(got['settling_time']).all() and got['settling_time'].max() < 10.0
