"""
The closed loop of ``iwip sim`` vectorised over N independent runs (numpy arrays); no ROS.

Each run has its own parameters, named as the node parameters are (``plant.uncertainty_I0``,
``plant.noise_std``, ``levant_differentiator.lipschitz``, ``rise_controller.beta``, ...),
its own initial state, gains and noise seed. A run is first built as the scalar objects
(:func:`build_scalar`: core Plant, estimator, controller), which validates it and gives its
constants; :func:`run_batch` then steps all runs together with the same equations as the
scalar core: eq. 28 in RK4 with substeps (model.rk4_step), the sensor (noise drawn from
each run's own generator exactly as SensorModel draws it, encoder), the estimator (Levant
eqs. 22-26 in each discretisation, finite difference, true state), RISE (eqs. 44-48) or
SMC, the torque limit, the actuation delay and fall detection. Per-run metrics are
accumulated online as metrics.compute_metrics computes them over the whole run.
test/test_batch.py proves both engines agree.
"""
from dataclasses import asdict, dataclass, fields
import math

import numpy as np

from .controllers import gains_from_dict, RiseGains, SmcGains
from .differentiators import make_estimator
from .model import LumpedParams, NOMINAL
from .plant import plant_from_parameters
from .presets import levant_preset
from .scenarios import scenario, scenario_parameters
from .simulation import CONTROLLERS, resolve_controller, run_closed_loop
from ..contract.parameters import PLANT as PLANT_TABLE

PLANT = 'plant'
LEVANT = 'levant_differentiator'
GAINS = {'rise': RiseGains, 'smc': SmcGains}

PLANT_DEFAULTS = {name: PLANT_TABLE[name].default for name in (
    'i1', 'i2', 'l', 'L', 'm', 'M', 'g', 'theta0', 'theta1_dot0', 'uncertainty',
    'uncertainty_I0', 'uncertainty_m0', 'actuation_delay', 'noise_std', 'encoder_cpr', 'seed',
    'sawtooth_amplitude', 'sawtooth_start', 'sawtooth_duration', 'sawtooth_period',
    'sine_offset', 'sine_amplitude', 'sine_omega', 'sine_start', 'sine_end', 'added_mass',
    'added_mass_arm', 'added_mass_intervals', 'torque_limit', 'fall_limit', 'substeps', 'rate',
    'duration')}
"""Plant node parameters the loop uses, with the node's defaults (checked by a test)."""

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

    @property
    def controller_node(self) -> str:
        """Node name of the controller: rise_controller or smc_controller."""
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


def base_config(controller=None, preset=None, estimator='levant', levant='standard',
                scenario_name='nominal', seed=0, period=None, **overrides) -> BatchConfig:
    """
    Return the settings of ``iwip sim`` with the same flags as per-run parameter values.

    Arguments mean what they mean for ``simulation.build_run``.
    """
    kind, _, preset_ = resolve_controller(controller, preset)
    scen = scenario(scenario_name).with_overrides(**overrides)
    period = preset_.period if period is None else float(period)
    if not (math.isfinite(period) and 0.0 < period <= scen.duration):
        raise ValueError(f'--period must be in (0, duration], got {period!r}')
    if estimator != 'true':
        make_estimator(estimator)
    plant = dict(PLANT_DEFAULTS)
    plant.update(scenario_parameters(scen))
    plant.update(seed=int(seed), torque_limit=float(preset_.gains.torque_limit),
                 rate=1.0 / period)
    lev = levant_preset(levant)
    levant_values = {'lipschitz': float(lev.lipschitz),
                     'use_initial_estimate': scen.theta1_hat0 is not None,
                     'initial_estimate': 0.16 if scen.theta1_hat0 is None
                     else float(scen.theta1_hat0)}
    levant_values.update({f'lambda{i}': float(v) for i, v in enumerate(lev.lambdas)})
    ctrl = asdict(preset_.gains)
    ctrl.update({f'model_{n}': float(getattr(NOMINAL, n)) for n in ('I0', 'm0', 'i2', 'g')})
    values = {f'{PLANT}.{k}': v for k, v in plant.items()}
    if estimator != 'true':
        values.update({f'{LEVANT}.{k}': v for k, v in levant_values.items()})
    values.update({f'{kind}_controller.{k}': v for k, v in ctrl.items()})
    return BatchConfig(kind, estimator, float(scen.duration), period, values)


def _node(values: dict, node: str) -> dict:
    prefix = node + '.'
    return {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}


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
    plant = plant_from_parameters(_node(values, PLANT))
    est = None
    if config.estimator != 'true':
        lev = _node(values, LEVANT)
        est = make_estimator(config.estimator, lev['lipschitz'],
                             (lev['lambda0'], lev['lambda1'], lev['lambda2']))
        est.reset(lev['initial_estimate'] if lev['use_initial_estimate'] else None)
    ctrl = _node(values, config.controller_node)
    model = LumpedParams(**{n: ctrl.pop(f'model_{n}') for n in ('I0', 'm0', 'i2', 'g')})
    controller = CONTROLLERS[config.kind](gains_from_dict(GAINS[config.kind], ctrl), model)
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


def _spow(x, p):
    """Signed power |x|^p sgn(x), as differentiators._spow."""
    return np.sign(x) * np.power(np.abs(x), p)


def _cubic_root(a, b, c):
    """Solve the cubic of differentiators._positive_cubic_root for arrays (same rule)."""
    x = np.minimum(np.minimum(np.power(c, 1 / 3), c / b), np.sqrt(c / a))
    going = np.ones(x.shape, dtype=bool)
    for _ in range(60):
        f = ((x + a) * x + b) * x - c
        step = f / ((3.0 * x + 2.0 * a) * x + b)
        new = x - step
        x = np.where(going, new, x)
        going &= ~(np.abs(step) <= 1e-15 * np.maximum(new, 1e-300))
        if not going.any():
            break
    return x


def _array(items, name, dtype=float):
    return np.array([getattr(item, name) for item in items], dtype=dtype)


class _Loop:
    """Per-run constants and state of a batch, built from the scalar objects of each run."""

    def __init__(self, config: BatchConfig, runs: list):
        built = [build_scalar(config, values) for values in runs]
        plants = [b[0] for b in built]
        ctrls = [b[2] for b in built]
        self.n = len(runs)
        self.h = np.array([b[3] for b in built])
        self.steps = np.array([int(round(run_duration(v) / h)) for v, h in zip(runs, self.h)])
        self.substeps = plants[0].substeps
        params = [p.params for p in plants]
        self.I0, self.m0 = _array(params, 'I0'), _array(params, 'm0')
        self.i2, self.g = _array(params, 'i2'), _array(params, 'g')
        self.x0 = np.array([p.x[0] for p in plants])
        self.x1 = np.array([p.x[1] for p in plants])
        self.tlim = _array(plants, 'torque_limit')
        self.fall_limit = _array(plants, 'fall_limit')
        self.delay = _array(plants, 'actuation_delay', int)
        saws = [p.disturbance.parts[0] for p in plants]
        sines = [p.disturbance.parts[1] for p in plants]
        self.saw = {n: _array(saws, n) for n in ('amplitude', 'start', 'duration', 'period')}
        self.saw['end'] = self.saw['start'] + self.saw['duration']
        self.sine = {n: _array(sines, n) for n in ('offset', 'amplitude', 'omega', 'start',
                                                   'end')}
        self.disturbed = bool(np.any(self.saw['amplitude'] != 0.0)
                              or np.any(self.sine['offset'] != 0.0)
                              or np.any(self.sine['amplitude'] != 0.0))
        masses = [p.added_mass for p in plants]
        self.mass, self.arm = _array(masses, 'mass'), _array(masses, 'arm')
        self.intervals = masses[0].intervals
        sensors = [p.sensor for p in plants]
        self.noise_std = _array(sensors, 'noise_std')
        cpr = _array(sensors, 'encoder_cpr', int)
        self.quantised = cpr > 0
        self.qstep = np.array([2.0 * math.pi / c if c else 1.0 for c in cpr])
        self.rngs = [s.rng for s in sensors]
        self.estimator = config.estimator
        self._levant_constants([b[1] for b in built])
        self.kind = config.kind
        self.gains = {f.name: _array([c.gains for c in ctrls], f.name,
                                     bool if f.type is bool else float)
                      for f in fields(GAINS[config.kind])}
        models = [c.model for c in ctrls]
        self.model = {n: _array(models, n) for n in ('I0', 'm0', 'i2', 'g')}

    def _levant_constants(self, ests):
        """Per-run constants of the estimator, computed in scalar arithmetic as the core does."""
        h = self.h.tolist()
        if self.estimator == 'true':
            return
        initial = [e._initial for e in ests]
        self.use_initial = np.array([v is not None for v in initial])
        self.initial = np.array([0.0 if v is None else float(v) for v in initial])
        if self.estimator == 'finite-difference':
            return
        self.scheme = ests[0].scheme
        lam = [e.lambdas for e in ests]
        big_l = [e.lipschitz for e in ests]
        rows = []
        for (lam0, lam1, lam2), L, hk in zip(lam, big_l, h):
            k1 = lam1 * lam2 ** 0.5
            rows.append((lam2 * L ** (1 / 3), lam1 * L ** 0.5, -lam0 * L, 0.5 * hk * hk,
                         hk ** 3 * lam0 * L, hk * lam2 * L ** (1 / 3),
                         hk * hk * k1 * L ** (2 / 3), hk * lam0 * L, k1 * L ** (2 / 3),
                         hk * hk))
        names = ('lam2l', 'lam1l', 'mlam0l', 'hh2', 'c3', 'a', 'b', 'hk2l', 'k1l', 'hh')
        self.lev = dict(zip(names, np.array(rows).T))

    def disturbance(self, t):
        """Pendulum torque of every run at its time ``t`` (disturbances.Sum of the two)."""
        if not self.disturbed:
            return 0.0
        saw, sine = self.saw, self.sine
        on = (saw['start'] <= t) & (t < saw['end'])
        phase = np.mod((t - saw['start']) / saw['period'], 1.0)
        d = np.where(on, saw['amplitude'] * phase, 0.0)
        on = (sine['start'] <= t) & (t < sine['end'])
        return d + np.where(on, sine['offset'] + sine['amplitude'] * np.sin(sine['omega'] * t),
                            0.0)


def run_batch(config: BatchConfig, runs: list) -> dict:
    """
    Run every entry of ``runs`` (dicts of full values, BatchConfig.run_values) at once.

    Returns a dict of per-run arrays, one per name of :data:`COLUMNS`.
    """
    if not runs:
        return {name: np.empty(0) for name in COLUMNS}
    with np.errstate(all='ignore'):
        return _run(_Loop(config, runs))


def _run(lp: _Loop) -> dict:  # noqa: C901 (one loop, kept in one piece like the scalar one)
    n, h = lp.n, lp.h
    idx = np.arange(n)
    x0, x1, x3 = lp.x0.copy(), lp.x1.copy(), np.zeros(n)
    t = np.zeros(n)
    fallen = np.zeros(n, dtype=bool)
    # Sensor noise in blocks: each run's generator draws (theta1, theta2) per sample.
    block = max(1, min(int(lp.steps.max()), 4_000_000 // n))
    draws = np.zeros((n, block, 2))
    noisy = np.nonzero(lp.noise_std > 0.0)[0]
    noise = np.zeros((n, block))
    # Actuation delay: a ring of past commands per run.
    ring = np.zeros((int(lp.delay.max()) + 1, n))
    # Estimator and controller state.
    z = [None, np.zeros(n), np.zeros(n)]
    fd_prev = [np.zeros(n), np.zeros(n)]
    vf = np.zeros(n)
    e2_initial = None
    # Online metrics (metrics.compute_metrics over the whole run).
    acc = {k: np.zeros(n) for k in ('tr_ise', 'tr_iae', 'tr_sq', 'th_ise', 'th_iae', 'th_sq',
                                    'e_tau', 'peak', 'tv')}
    pend = {k: np.zeros(n) for k in ('tr_e2', 'tr_ae', 'th_e2', 'th_ae', 'dt')}
    last_dt = np.zeros(n)
    count = np.zeros(n, dtype=np.int64)
    prev_tau = np.zeros(n)
    last_out = np.full(n, -1, dtype=np.int64)
    settle_at = np.full(n, math.nan)
    final_wheel = np.zeros(n)
    fall_time = np.full(n, math.nan)
    pn = NOMINAL
    g = lp.gains
    mdl = lp.model
    S = lp.substeps
    dt = h / S
    hdt, dt6 = 0.5 * dt, dt / 6.0
    for k in range(int(lp.steps.max())):
        live = ~fallen & (k < lp.steps)
        if not live.any():
            break
        j = k % block
        if j == 0:
            for i in noisy:
                lp.rngs[i].standard_normal(out=draws[i])
            noise = lp.noise_std[:, None] * draws[:, :, 0]
        # Measure (sensor.SensorModel.measure): theta1 with noise, quantised.
        meas = x0 + noise[:, j]
        meas = np.where(lp.quantised, lp.qstep * np.round(meas / lp.qstep), meas)
        wheel = x3
        # Estimate.
        if lp.estimator == 'true':
            th, thd = x0, x1
        elif lp.estimator == 'finite-difference':
            if k == 0:
                start = np.where(lp.use_initial, lp.initial, meas)
                fd_prev = [start, np.zeros(n)]
                th, thd = start, np.zeros(n)
            else:
                v = (meas - fd_prev[0]) / h
                fd_prev = [meas, v]
                th, thd = meas, v
        else:
            if k == 0:
                z = [np.where(lp.use_initial, lp.initial, meas), np.zeros(n), np.zeros(n)]
            else:
                z = _levant(lp, z, meas, h)
            th, thd = z[0], z[1]
        # Control (controllers.desired_trajectory, RiseController / SmcController.step).
        z1 = (mdl['I0'] + mdl['i2']) * thd + mdl['i2'] * wheel
        q = 1.0 + z1 * z1
        mg = mdl['m0'] * mdl['g']
        s = np.sin(th)
        d1 = -mg * s / q
        e1 = th - -np.arctan(z1)
        e1_dot = thd - d1
        if lp.kind == 'rise':
            e2 = e1_dot + g['alpha1'] * e1
            if e2_initial is None:
                e2_initial = e2
            offset = np.where(g['use_initial_e2'], e2_initial, 0.0)
            vf_rate = (g['ks'] + 1.0) * g['alpha2'] * e2 + g['beta'] * np.sign(e2)
            vf_new = vf + h * vf_rate
            tau_raw = g['torque_scale'] * ((g['ks'] + 1.0) * (e2 - offset) + vf_new)
            tau = np.maximum(-g['torque_limit'], np.minimum(g['torque_limit'], tau_raw))
            hold = g['anti_windup'] & (tau != tau_raw) & (vf_rate * tau_raw > 0.0)
            vf = np.where(hold, vf, vf_new)
        else:
            sv = e1_dot + g['surface_slope'] * e1
            tau = g['switching_gain'] * np.maximum(-1.0, np.minimum(1.0, sv / g['boundary_layer']))
            d2 = (-mg * np.cos(th) * thd / q + 2.0 * mg * mg * z1 * s * s / (q * q))
            eq = mg * s + mdl['I0'] * (g['surface_slope'] * e1_dot - d2)
            tau = np.where(g['equivalent_control'], tau + eq, tau)
            tau = np.maximum(-g['torque_limit'], np.minimum(g['torque_limit'], tau))
        # Plant (plant.Plant.step): delay, clamp, RK4 over the period.
        if ring.shape[0] > 1:
            ring[k % ring.shape[0]] = tau
            tau = ring[(k - lp.delay) % ring.shape[0], idx]
        tau = np.where(np.isfinite(tau), np.maximum(-lp.tlim, np.minimum(lp.tlim, tau)), 0.0)
        I0, m0 = lp.I0, lp.m0
        if lp.intervals and np.any(lp.mass > 0.0):
            on = (lp.mass > 0.0) & np.any([(a <= t) & (t < b) for a, b in lp.intervals], axis=0)
            I0 = np.where(on, I0 + lp.mass * lp.arm ** 2, I0)
            m0 = np.where(on, m0 + lp.mass * lp.arm, m0)
        m0g = m0 * lp.g
        tau_i2 = tau / lp.i2
        a0, a1, a3 = x0, x1, x3
        for sub in range(S):
            tk = t + sub * dt
            dmid = lp.disturbance(tk + 0.5 * dt)
            f1 = (m0g * np.sin(a0) + lp.disturbance(tk) - tau) / I0
            b0, b1 = a0 + hdt * a1, a1 + hdt * f1
            f2 = (m0g * np.sin(b0) + dmid - tau) / I0
            c0, c1 = a0 + hdt * b1, a1 + hdt * f2
            f3 = (m0g * np.sin(c0) + dmid - tau) / I0
            e0, e1_ = a0 + dt * c1, a1 + dt * f3
            f4 = (m0g * np.sin(e0) + lp.disturbance(tk + dt) - tau) / I0
            a0, a1, a3 = (a0 + dt6 * (a1 + 2.0 * b1 + 2.0 * c1 + e1_),
                          a1 + dt6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4),
                          a3 + dt6 * ((tau_i2 - f1) + 2.0 * (tau_i2 - f2)
                                      + 2.0 * (tau_i2 - f3) + (tau_i2 - f4)))
        t_next = t + h
        # Record the row of sample k (pre-step state, applied torque) in the metrics.
        ref = -np.arctan((pn.I0 + pn.i2) * x1 + pn.i2 * x3)
        tr = x0 - ref
        later = live & (k > 0)
        for key, val in (('tr_ise', pend['tr_e2']), ('tr_iae', pend['tr_ae']),
                         ('th_ise', pend['th_e2']), ('th_iae', pend['th_ae'])):
            acc[key] += np.where(later, val * pend['dt'], 0.0)
        last_dt = np.where(later, pend['dt'], last_dt)
        pend['tr_e2'] = np.where(live, tr * tr, pend['tr_e2'])
        pend['tr_ae'] = np.where(live, np.abs(tr), pend['tr_ae'])
        pend['th_e2'] = np.where(live, x0 * x0, pend['th_e2'])
        pend['th_ae'] = np.where(live, np.abs(x0), pend['th_ae'])
        pend['dt'] = np.where(live, t_next - t, pend['dt'])
        acc['tr_sq'] += np.where(live, tr * tr, 0.0)
        acc['th_sq'] += np.where(live, x0 * x0, 0.0)
        acc['e_tau'] += np.where(live, np.abs(tau), 0.0)
        acc['peak'] = np.where(live, np.maximum(acc['peak'], np.abs(tau)), acc['peak'])
        acc['tv'] += np.where(later, np.abs(tau - prev_tau), 0.0)
        prev_tau = np.where(live, tau, prev_tau)
        out = live & (np.abs(x0) > 1e-2)
        last_out = np.where(out, k, last_out)
        settle_at = np.where(out, t_next, settle_at)
        final_wheel = np.where(live, x3, final_wheel)
        count += live
        # Fall detection (Plant.step): the state is frozen at the fall.
        bad = (np.abs(a0) > lp.fall_limit) | ~np.isfinite(a0) | ~np.isfinite(a1) \
            | ~np.isfinite(a3)
        newly = live & bad
        fallen |= newly
        fall_time = np.where(newly, t_next, fall_time)
        keep = live & ~bad
        x0 = np.where(keep, a0, x0)
        x1 = np.where(keep, a1, x1)
        x3 = np.where(keep, a3, x3)
        t = t_next
    for key, val in (('tr_ise', pend['tr_e2']), ('tr_iae', pend['tr_ae']),
                     ('th_ise', pend['th_e2']), ('th_iae', pend['th_ae'])):
        acc[key] += val * last_dt
    settling = np.where(last_out < 0, 0.0, np.where(last_out + 1 < count, settle_at, math.nan))
    return {
        'fell': fallen, 'fall_time': fall_time, 'settling_time': settling,
        'tracking_ise': acc['tr_ise'], 'tracking_iae': acc['tr_iae'],
        'tracking_rmse': np.sqrt(acc['tr_sq'] / count),
        'theta1_ise': acc['th_ise'], 'theta1_iae': acc['th_iae'],
        'theta1_rmse': np.sqrt(acc['th_sq'] / count), 'e_tau': acc['e_tau'],
        'peak_torque': acc['peak'], 'torque_tv': acc['tv'], 'final_wheel_speed': final_wheel,
        'samples': count,
    }


def _levant(lp: _Loop, z: list, f, h) -> list:
    """One step of differentiators.LevantDifferentiator for every run."""
    c = lp.lev
    z0, z1, z2 = z
    if lp.scheme != 'implicit':
        v0 = z1 - c['lam2l'] * _spow(z0 - f, 2 / 3)
        v1 = z2 - c['lam1l'] * _spow(z1 - v0, 0.5)
        v2 = c['mlam0l'] * np.sign(z2 - v1)
        z0n = z0 + h * v0
        if lp.scheme == 'taylor':
            z0n = z0n + c['hh2'] * z2
        return [z0n, z1 + h * v1, z2 + h * v2]
    p = z0 + h * z1 + c['hh'] * z2 - f
    inside = np.abs(p) <= c['c3']
    s = np.where(inside, p / c['c3'], np.sign(p))
    rest = np.where(inside, 1.0, np.abs(p) - c['c3'])
    sigma = np.where(inside, 0.0, s * np.power(_cubic_root(c['a'], c['b'], rest), 3.0))
    z2n = z2 - c['hk2l'] * s
    z1n = z1 + h * (z2n - c['k1l'] * _spow(sigma, 1 / 3))
    return [f + sigma, z1n, z2n]
