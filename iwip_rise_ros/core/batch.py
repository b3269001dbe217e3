"""
The closed loop of ``iwip sim`` over N independent runs, compiled by numba; no ROS.

Each run has its own parameters, named as the node parameters are (``plant.uncertainty_I0``,
``plant.noise_std``, ``levant_differentiator.lipschitz``, ``rise_controller.beta``, ...),
its own initial state, gains and noise seed. A run is first built as the scalar objects
(:func:`build_scalar`: core Plant, estimator, controller), which validates it and gives its
constants; :func:`run_batch` then steps all runs together with the same equations as the
scalar core: eq. 28 in RK4 with substeps (equations.rk4_period), the sensor (noise drawn
from each run's own generator exactly as SensorModel draws it, encoder), the estimator (Levant
eqs. 22-26 in each discretisation, finite difference, true state), RISE (eqs. 44-48),
adaptive RISE or SMC, the torque limit, the actuation delay and fall detection. Per-run
metrics are accumulated online as metrics.compute_metrics computes them over the whole run.
test/test_batch.py proves both engines agree.
"""
from dataclasses import dataclass, fields
import functools
import hashlib
import math
import os
import sys
import tempfile
import warnings

import numba
from numba.core.errors import NumbaIRAssumptionWarning, NumbaTypeSafetyWarning
from numba.extending import register_jitable
from numba.typed import List
import numpy as np

from . import equations
from .controllers import AdaptiveRiseController, RiseController, SmcController
from .differentiators import FiniteDifference, LevantDifferentiator
from .model import NOMINAL
from .run_description import build_loop, describe_run, LEVANT_NODE, PLANT_NODE as PLANT
from .run_description import PLANT_DEFAULTS  # the plant names a batch sweeps
from .simulation import run_closed_loop
from .systems import loop_parameters, node_table, settling_band, SYSTEMS
from ..contract.parameters import GAINS

SHARED = ('plant.added_mass_intervals', 'plant.substeps')
"""Settings common to all runs of a batch: they cannot be swept."""

COLUMNS = ('fell', 'fall_time', 'settling_time', 'tracking_ise', 'tracking_iae',
           'tracking_rmse', 'theta1_ise', 'theta1_iae', 'theta1_rmse', 'e_tau', 'peak_torque',
           'torque_tv', 'final_wheel_speed', 'samples')
"""Per-run results, as ``iwip sim --json`` computes them (fall_time: sim time of the fall)."""

UNITS = {'fell': 'bool', 'fall_time': 's', 'settling_time': 's', 'tracking_ise': 'rad^2 s',
         'tracking_iae': 'rad s', 'tracking_rmse': 'rad', 'theta1_ise': 'rad^2 s',
         'theta1_iae': 'rad s', 'theta1_rmse': 'rad', 'e_tau': 'N m (sum over samples)',
         'peak_torque': 'N m', 'torque_tv': 'N m', 'final_wheel_speed': 'rad/s',
         'samples': 'count'}


@dataclass(frozen=True)
class BatchConfig:
    """
    What every run of a batch shares (kind, estimator) and its base values.

    ``duration`` and ``period`` are the base run's; ``plant.duration`` and ``plant.rate``
    may differ per run.
    """

    kind: str
    estimator: str
    duration: float
    period: float
    values: dict
    system: str = 'iwip'

    @property
    def physical(self) -> tuple:
        """Return the names of the plant's physical rows (core.systems)."""
        return tuple(spec.name for spec in SYSTEMS[self.system].physical)

    @property
    def controller_node(self) -> str:
        """Node name of the controller: ``<kind>_controller``."""
        return f'{self.kind}_controller'

    def check_name(self, name: str):
        """Raise ValueError unless ``name`` is a per-run parameter of this batch."""
        if name in SHARED:
            raise ValueError(f'{name} is common to all runs; it cannot be swept')
        if name not in self.values:
            known = ', '.join(sorted(n for n in self.values if n not in SHARED))
            raise ValueError(f'unknown parameter {name!r} for a {self.kind} run with the '
                             f'{self.estimator} estimator; known: {known}')

    def run_values(self, overrides: dict) -> dict:
        """Return the base values with ``overrides`` (name -> value) in each base type."""
        values = dict(self.values)
        for name, value in overrides.items():
            self.check_name(name)
            kind = type(self.values[name])
            if kind is bool:
                values[name] = bool(value)
            elif kind is int:
                if float(value) != int(value):
                    raise ValueError(f'{name} must be an integer, got {value!r}')
                values[name] = int(value)
            else:
                values[name] = float(value)
        return values


def base_config(run=None, **flags) -> BatchConfig:
    """
    Return the runs of ``iwip sim`` with the same settings as per-run parameter values.

    ``run`` is a ``run_description.RunDescription``, else ``describe_run(**flags)``.
    """
    run = run or describe_run(**flags)
    values = {f'{node}.{k}': v for node, node_values in run.values().items()
              for k, v in node_values.items()}
    return BatchConfig(run.kind, run.estimator, float(run.duration), run.period, values)


def class_one_config(system: str, kind: str = 'rise', estimator: str = 'levant',
                     duration: float = 10.0, period: float = 1e-3, noise_std: float = None,
                     seed: int = 0, preset: str = None, actuation_delay: int = 0,
                     overrides=()) -> BatchConfig:
    """
    Return the runs of ``iwip sim --system tora|acrobot`` as per-run parameter values.

    The loop of core.systems.loop_parameters (``overrides``: (node or '', name, value)
    triples), each node's values named as its table (core.systems.node_table) names them.
    """
    given = loop_parameters(SYSTEMS[system], kind, estimator, duration, period, noise_std,
                            seed, None, actuation_delay, preset, overrides)
    values = {}
    for node, node_values in given.items():
        table = node_table(node, system)
        full = {**table.defaults(), **node_values}
        if node == PLANT:
            names = [n for n in PLANT_DEFAULTS if n in table] + [
                spec.name for spec in SYSTEMS[system].physical]
        elif node == LEVANT_NODE:
            names = ('lipschitz', 'lambda0', 'lambda1', 'lambda2', 'use_initial_estimate',
                     'initial_estimate')
        else:
            names = [n for n in table.specs if n != 'system' and (
                n in GAINS[kind] or n.startswith(('model_', 'outer_gain')))]
        values.update({f'{node}.{n}': full[n] for n in names})
    return BatchConfig(kind, estimator, float(duration), float(period), values, system)


def _nodes(values: dict) -> dict:
    """Split ``node.name`` values by node, in one pass: node -> {name: value}."""
    nodes = {}
    for key, value in values.items():
        node, _, name = key.partition('.')
        nodes.setdefault(node, {})[name] = value
    return nodes


def run_period(config: BatchConfig, values: dict) -> float:
    """Return the control period of a run: the base period unless plant.rate was changed."""
    rate = values[f'{PLANT}.rate']
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f'plant.rate must be > 0, got {rate!r}')
    period = config.period if rate == config.values[f'{PLANT}.rate'] else 1.0 / rate
    if period > run_duration(values):
        raise ValueError(f'plant.rate {rate!r} gives a period longer than the run')
    return period


def run_duration(values: dict) -> float:
    """Return the length of a run [s]: plant.duration."""
    duration = values[f'{PLANT}.duration']
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'plant.duration must be > 0, got {duration!r}')
    return duration


def build_scalar(config: BatchConfig, values: dict) -> tuple:
    """Build one run as the scalar core objects: (plant, estimator or None, controller, period)."""
    plant, est, controller = build_loop(config.kind, config.estimator, _nodes(values),
                                        config.system)
    return plant, est, controller, run_period(config, values)


def run_scalar(config: BatchConfig, values: dict):
    """Run one configuration on the scalar engine (simulation.run_closed_loop); a RunResult."""
    plant, est, controller, period = build_scalar(config, values)
    return run_closed_loop(plant, est, controller, run_duration(values), period), period


def result_row(result, period: float) -> dict:
    """Return the per-run columns of a scalar RunResult, from RunResult.metrics (``iwip sim``)."""
    m = result.metrics()
    c = result.columns
    row = {'fell': bool(result.fell),
           'fall_time': float(c['t'][-1] + period) if result.fell else math.nan,
           'settling_time': m['settling_time'], 'e_tau': m['e_tau'],
           'peak_torque': m['peak_torque'], 'torque_tv': m['torque_tv'],
           'final_wheel_speed': float(c['theta2_dot'][-1]), 'samples': m['samples']}
    for key in ('tracking', 'theta1'):
        row.update({f'{key}_{n}': m[key][n] for n in ('ise', 'iae', 'rmse')})
    return row


def describe(built: list) -> dict:
    """
    Return the kernel's per-run constants of runs built by :func:`build_scalar`.

    They are read from the public descriptions of the scalar objects (plant, estimator,
    controller, disturbance terms).

    An estimator, controller or disturbance the kernel cannot run raises ValueError with
    its name.
    """
    n = len(built)
    plants = [b[0] for b in built]
    kind = _controller_code([b[2] for b in built])
    estimator, levant = _estimator_code([b[1] for b in built], [b[3] for b in built])
    runs = np.zeros((n, len(_P)))
    ints = np.zeros((n, len(_Q)), dtype=np.int64)
    terms = [[r for r in p.disturbance_terms if not equations.vanishes(r)] for p in plants]
    width = max(len(t) for t in terms)
    table = np.zeros((n, max(width, 1), equations.TERM_WIDTH))
    systems = {p.code for p in plants}
    if len(systems) != 1:
        raise ValueError('a batch runs one class-I system')
    system = systems.pop()
    for i, (plant, est, ctrl, period) in enumerate(built):
        runs[i, :11] = (period, 0.0, 0.0, 0.0, 0.0, plant.x[0], plant.x[1],
                        plant.torque_limit, plant.fall_limit, plant.added_mass.mass,
                        plant.added_mass.arm)
        runs[i, 11] = plant.sensor.noise_std
        if system == equations.IWIP:
            p, m = plant.params, ctrl.model
            runs[i, 1:5] = (p.I0, p.m0, p.i2, p.g)
            runs[i, 12:16] = (m.I0, m.m0, m.i2, m.g)
        else:               # route A: the plant's params, the law's model and outer gains
            width = equations.PARAMS_WIDTH
            runs[i, 17:17 + width] = plant.system_params
            runs[i, 17 + width:17 + 2 * width] = ctrl.outer.params
            runs[i, 17 + 2 * width:19 + 2 * width] = ctrl.outer.gains
        runs[i, 19 + 2 * equations.PARAMS_WIDTH] = settling_band(system)
        if est is not None:
            runs[i, 16] = 0.0 if est.initial is None else est.initial
            ints[i, 3] = est.initial is not None
        ints[i, 0] = plant.actuation_delay
        ints[i, 1] = plant.sensor.encoder_cpr
        ints[i, 2] = len(terms[i])
        if terms[i]:
            table[i, :len(terms[i])] = terms[i]
    gains = np.array([[float(getattr(b[2].gains, f.name)) for f in fields(b[2].gains)]
                      for b in built])
    intervals = [p.added_mass.intervals for p in plants]
    if any(iv != intervals[0] for iv in intervals):
        raise ValueError('plant.added_mass_intervals must be common to all runs of a batch')
    substeps = {p.substeps for p in plants}
    if len(substeps) != 1:
        raise ValueError('plant.substeps must be common to all runs of a batch')
    return {'runs': runs, 'ints': ints, 'terms': table, 'gains': gains, 'levant': levant,
            'kind': kind, 'estimator': estimator, 'substeps': substeps.pop(), 'system': system,
            'intervals': np.array(intervals[0], dtype=float).reshape(-1, 2),
            'rngs': [p.sensor.rng for p in plants]}


_P = ('period', 'I0', 'm0', 'i2', 'g', 'theta0', 'theta1_dot0', 'torque_limit', 'fall_limit',
      'added_mass', 'added_mass_arm', 'noise_std', 'model_I0', 'model_m0', 'model_i2',
      'model_g', 'initial_estimate',
      *(f'params{j}' for j in range(equations.PARAMS_WIDTH)),        # route A: the plant's,
      *(f'model_params{j}' for j in range(equations.PARAMS_WIDTH)),  # the law's model
      'outer_gain1', 'outer_gain2', 'settling_band')
_Q = ('actuation_delay', 'encoder_cpr', 'terms', 'use_initial_estimate')
TRUE_STATE, FINITE_DIFFERENCE, LEVANT_STEP = 0, 1, 2
RISE, SMC, ADAPTIVE_RISE = 0, 1, 2


def _estimator_code(ests: list, periods) -> tuple:
    """(estimator code, Levant scheme, per-run Levant constants) of the runs' estimators."""
    kinds = {type(e) for e in ests}
    if len(kinds) != 1:
        raise ValueError(f'a batch runs one estimator, got {sorted(k.__name__ for k in kinds)}')
    kind = kinds.pop()
    constants = np.zeros((len(ests), 10))
    if kind is type(None):
        return (TRUE_STATE, 0), constants
    if kind is FiniteDifference:
        return (FINITE_DIFFERENCE, 0), constants
    if kind is not LevantDifferentiator:
        raise ValueError(f'the batch engine cannot run the estimator {kind.__name__}')
    schemes = {e.scheme_code for e in ests}
    if len(schemes) != 1:
        raise ValueError('a batch runs one Levant scheme')
    for i, (e, h) in enumerate(zip(ests, periods)):
        constants[i] = equations.levant_constants(e.lipschitz, *e.lambdas, float(h))
    return (LEVANT_STEP, schemes.pop()), constants


def _controller_code(ctrls: list) -> int:
    """Return the kernel's code of the runs' controller class."""
    kinds = {type(c) for c in ctrls}
    codes = {RiseController: RISE, SmcController: SMC, AdaptiveRiseController: ADAPTIVE_RISE}
    if len(kinds) != 1 or next(iter(kinds)) not in codes:
        names = sorted(k.__name__ for k in kinds)
        raise ValueError(f'the batch engine runs one of {", ".join(c.__name__ for c in codes)}; '
                         f'got {names}')
    return codes[kinds.pop()]


def run_batch(config: BatchConfig, runs: list) -> dict:
    """
    Run every entry of ``runs`` (dicts of full values, BatchConfig.run_values) at once.

    Returns a dict of per-run arrays, one per name of :data:`COLUMNS`. Each run's sensor
    noise is drawn in the kernel from the run's own generator (numba's port of numpy's
    Generator, the same bits) exactly as SensorModel.measure draws it: two normals a
    sample while noise_std > 0.
    """
    if not runs:
        return {name: np.empty(0) for name in COLUMNS}
    built = [build_scalar(config, values) for values in runs]
    d = describe(built)
    steps = np.array([int(round(run_duration(v) / b[3])) for v, b in zip(runs, built)],
                     dtype=np.int64)
    out = np.empty((len(runs), len(COLUMNS)))
    with warnings.catch_warnings():  # numba's pedantic notes on the inlined functions, and
        warnings.simplefilter('ignore', NumbaIRAssumptionWarning)   # its cast of a
        warnings.simplefilter('ignore', NumbaTypeSafetyWarning)     # generator's index
        _compiled()(d['system'], d['kind'], d['estimator'][0], d['estimator'][1],
                    d['substeps'], steps,
                    d['runs'], d['ints'], d['terms'], d['intervals'], d['gains'], d['levant'],
                    List(d['rngs']), np.array([NOMINAL.I0, NOMINAL.i2]), out)
    result = {name: out[:, i] for i, name in enumerate(COLUMNS)}
    result['fell'] = result['fell'] != 0.0
    result['samples'] = result['samples'].astype(np.int64)
    return result


def _loop(system, kind, estimator, scheme, substeps, steps, runs, ints, terms, intervals,
          gains, levant, rngs, nominal, out):
    """
    Run the closed loop of simulation.run_closed_loop for every run (prange: one run a thread).

    Every equation is core.equations'; the order of operations is the scalar engine's.
    ``system``: the class-I code; the TORA and the acrobot run route A (controllers.RouteA)
    on their params, model and outer gains in ``runs``.
    """
    width = equations.PARAMS_WIDTH
    for r in numba.prange(len(steps)):
        h = runs[r, 0]
        plant_params = (runs[r, 17], runs[r, 18], runs[r, 19], runs[r, 20], runs[r, 21],
                        runs[r, 22], runs[r, 23], runs[r, 24])
        model = (runs[r, 25], runs[r, 26], runs[r, 27], runs[r, 28], runs[r, 29],
                 runs[r, 30], runs[r, 31], runs[r, 32])
        outer1, outer2 = runs[r, 17 + 2 * width], runs[r, 18 + 2 * width]
        band = runs[r, 19 + 2 * width]
        x0, x1, x2, x3 = runs[r, 5], runs[r, 6], 0.0, 0.0
        ring = np.zeros(ints[r, 0] + 1)
        acc = np.zeros(equations.N_ACC)
        cpr = ints[r, 1]
        dist = List.empty_list(_ROW)
        for j in range(ints[r, 2]):
            dist.append(_row(terms[r, j]))
        g = gains[r]
        c = (levant[r, 0], levant[r, 1], levant[r, 2], levant[r, 3], levant[r, 4],
             levant[r, 5], levant[r, 6], levant[r, 7], levant[r, 8], levant[r, 9])
        z0 = z1 = z2 = 0.0
        vf = e2_initial = 0.0
        beta, ks = g[2], g[3]
        blend_from = blend_elapsed = 0.0
        blending = False
        t = 0.0
        fell = False
        final = 0.0
        rng = rngs[r]
        for k in range(steps[r]):
            noise0 = noise1 = 0.0
            if runs[r, 11] > 0.0:        # SensorModel.measure: normal(0, std, 2)
                noise0 = 0.0 + runs[r, 11] * rng.standard_normal()
                noise1 = 0.0 + runs[r, 11] * rng.standard_normal()
            if system == equations.IWIP:
                noise1 = 0.0             # theta2's: the IWIP's laws read no theta2
            meas = equations.measure(x0, x2, x3, noise0, noise1, cpr)
            q2 = meas[1]
            if estimator == TRUE_STATE:
                th, thd, q2 = x0, x1, x2
            elif k == 0:
                th = equations.first_estimate(meas[0], runs[r, 16], ints[r, 3] != 0)
                thd = 0.0
                z0, z1, z2 = th, 0.0, 0.0
            elif estimator == FINITE_DIFFERENCE:
                th, thd, _ = equations.finite_difference(meas[0], z0, z1, h)
                z0, z1 = th, thd
            else:
                z0, z1, z2 = equations.levant_step(z0, z1, z2, meas[0], h, scheme, c)
                th, thd = z0, z1
            if system == equations.IWIP:
                theta1d, theta1d_dot, zz = equations.reference(th, thd, meas[2], runs[r, 12],
                                                               runs[r, 13], runs[r, 14],
                                                               runs[r, 15])
                e1 = th - theta1d
                e1_dot = thd - theta1d_dot
            else:
                q2d, q2d_dot, q2d_ddot, _, _ = equations.class_one_reference(
                    system, th, thd, q2, meas[2], model, outer1, outer2)
                e1 = q2d - q2
                e1_dot = q2d_dot - meas[2]
            if kind == RISE:
                raw, _, vf, e2_initial = equations.rise_law(
                    e1, e1_dot, h, vf, e2_initial, k > 0, 0.0, False, g[0], g[1], g[2], g[3],
                    g[4], g[5] != 0.0, g[6], g[7] != 0.0)
                limit = g[6]
            elif kind == ADAPTIVE_RISE:
                raw, _, vf, e2_initial, beta, ks = equations.adaptive_rise_law(
                    e1, e1_dot, h, vf, e2_initial, k > 0, 0.0, False, beta, ks, g[0], g[1],
                    g[4], g[5] != 0.0, g[6], g[7] != 0.0, g[8], g[9], g[10], g[11], g[12],
                    g[13], g[14], g[15], g[16])
                limit = g[6]
            else:
                bracket = 0.0
                if g[3] != 0.0 and system == equations.IWIP:
                    d2 = equations.reference_acceleration(th, thd, zz, runs[r, 13],
                                                          runs[r, 15])
                    bracket = equations.iwip_equivalent_control(th, g[0], e1_dot, d2,
                                                                runs[r, 12], runs[r, 13],
                                                                runs[r, 15])
                elif g[3] != 0.0:
                    bracket = equations.collocated_equivalent_control(
                        system, th, thd, q2, meas[2], model, g[0], e1_dot, q2d_ddot)
                raw, _, _, blending, blend_from, blend_elapsed = equations.smc_law(
                    e1, e1_dot, h, blend_from, blend_elapsed, blending, 0.0, False, g[0], g[1],
                    g[2], g[3] != 0.0, bracket, g[5])
                limit = g[4]
            command = equations.delay_line(ring, k, equations.saturate(raw, limit))
            tau = equations.clamp_torque(command, runs[r, 7])
            if system == equations.IWIP:
                reference = equations.desired_angle(x1, x3, nominal[0], nominal[1])[0]
                equations.accumulate(acc, t, x0, x0 - reference, tau, band)
                i0, m0 = runs[r, 1], runs[r, 2]
                if equations.mass_on(t, runs[r, 9], intervals):
                    i0, m0 = equations.with_added_mass(i0, m0, runs[r, 9], runs[r, 10])
                # The constant code lets LLVM drop the other systems' branches of the
                # inlined RK4 (a runtime code costs the IWIP's kernel 10 %).
                n0, n1, n2, n3 = equations.rk4_period(
                    x0, x1, x2, x3, tau, t, h, substeps, equations.IWIP,
                    (i0, m0, runs[r, 3], runs[r, 4], 0.0, 0.0, 0.0, 0.0), dist)
            else:                   # route A regulates q1 (simulation.RunResult.regulated)
                equations.accumulate(acc, t, x0, x0, tau, band)
                params_now = plant_params
                if equations.mass_on(t, runs[r, 9], intervals):
                    params_now = equations.class_one_with_added_mass(system, plant_params,
                                                                     runs[r, 9], runs[r, 10])
                n0, n1, n2, n3 = equations.rk4_period(x0, x1, x2, x3, tau, t, h, substeps,
                                                      system, params_now, dist)
            final = x3
            t += h
            if equations.has_fallen(n0, n1, n2, n3, runs[r, 8]):
                fell = True
                break
            x0, x1, x2, x3 = n0, n1, n2, n3
        ind = equations.indices(acc)
        out[r, 0] = 1.0 if fell else 0.0
        out[r, 1] = t if fell else np.nan
        out[r, 2] = ind[9]
        for j in range(9):
            out[r, 3 + j] = ind[j]
        out[r, 12] = final
        out[r, 13] = ind[10]


def _cache_dir() -> str:
    """
    Numba's cache directory for the kernel, keyed by the source it is compiled from.

    Numba checks only the cached function's own file; the key (a hash of core.equations
    and this module) keeps a stale kernel from being loaded after an equation changed. Base:
    NUMBA_CACHE_DIR, else the user's cache directory, else the temporary one (a read-only
    clone works).
    """
    digest = hashlib.sha256()
    for module in (equations, sys.modules[__name__]):
        with open(module.__file__, 'rb') as f:
            digest.update(f.read())
    digest.update(numba.__version__.encode())
    bases = [os.environ.get('NUMBA_CACHE_DIR'),
             os.path.join(os.environ.get('XDG_CACHE_HOME') or os.path.expanduser('~/.cache'),
                          'iwip_rise_ros', 'numba'),
             os.path.join(tempfile.gettempdir(), f'iwip_rise_ros-numba-{os.getuid()}')]
    for base in bases:
        if not base:
            continue
        path = os.path.join(base, digest.hexdigest()[:16])
        try:
            os.makedirs(path, exist_ok=True)
        except OSError:
            continue
        if os.access(path, os.W_OK):
            return path
    raise RuntimeError('no writable directory for the numba cache (set NUMBA_CACHE_DIR)')


JITABLE = ('sawtooth', 'biased_sine', 'disturbance', 'mass_on', 'with_added_mass',
           'class_one_with_added_mass', 'derivatives',
           'acrobot_constants', 'acrobot_gravity', 'inertia', 'potential', 'class_one_terms',
           'collocated_terms', 'class_one_accelerations', 'system_derivatives', 'rk4_period',
           'has_fallen', 'saturate', 'clamp_torque', 'delay_line', 'quantise', 'measure', 'power',
           'signed_power', 'sign', 'positive_cubic_root', 'first_estimate', 'levant_step',
           'finite_difference', 'angular_momentum', 'desired_angle', 'reference',
           'reference_acceleration', 'rise_law', 'project', 'adapt_gain', 'adaptive_rise_law',
           'iwip_equivalent_control', 'smc_law', 'accumulate', 'indices', 'normal_form', 'gamma',
           'potential_curvature', 'class_one_reference', 'collocated_equivalent_control')
"""The functions of core.equations the kernel calls, compiled from their plain source."""
INLINED = ('disturbance', 'rk4_period', 'mass_on', 'delay_line', 'accumulate')
"""Those that take arrays, inlined into the kernel (numba IR): called, each call would cost
about 15 ns of reference counting, more than most of them compute."""


_ROW = numba.types.UniTuple(numba.float64, equations.TERM_WIDTH)


@register_jitable(inline='always')
def _row(values):
    """Return a disturbance term as a tuple (each row view of a 2-D array costs ~20 ns)."""
    return (values[0], values[1], values[2], values[3], values[4], values[5])


@functools.lru_cache(maxsize=None)
def _compiled():
    """
    Compile (or load from the cache) the kernel: numba njit, parallel over runs.

    :data:`INLINED` are inlined; the others take floats and tuples only.
    """
    for name in JITABLE:
        register_jitable(inline='always' if name in INLINED else 'never')(
            getattr(equations, name))
    numba.config.CACHE_DIR = _cache_dir()
    return numba.njit(parallel=True, cache=True)(_loop)
