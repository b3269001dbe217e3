"""
Automatic gain tuning on the offline simulator (the paper's future work); no ROS.

A bounded CMA-ES search (the ``cma`` package) in log-gain space picks some fields of RiseGains or
SmcGains to minimise one metric summed over runs, each a scenario with the estimator
it feeds the controller (``sim1-20`` on the true state, ``exp1:levant``). The torque
limit is not tuned: it stays the preset's (5 N m for the RISE and SMC presets), so the
peak torque is bounded by saturation. A fall costs ``FALL_PENALTY`` (more the earlier it falls) and
``tv_weight`` optionally charges the torque total variation (chattering). The search
may run shorter and coarser than the real runs; the start and best gains are then
re-checked at each scenario's full duration and the preset's control period.
"""
import dataclasses
import math

import numpy as np

from .checks import require
from .controllers import gains_from_dict
from .differentiators import ESTIMATORS
from .presets import controller_preset, levant_preset
from .run_description import describe_run, resolve_controller
from .scenarios import scenario
from .simulation import run_closed_loop
from .systems import SYSTEMS

METRICS = {
    'tracking-iae': ('tracking', 'iae'), 'tracking-ise': ('tracking', 'ise'),
    'theta1-iae': ('theta1', 'iae'), 'theta1-ise': ('theta1', 'ise'), 'e-tau': ('e_tau',),
}

TUNABLE = {
    'rise': {'alpha1': (0.5, 200.0), 'alpha2': (0.01, 100.0), 'beta': (0.01, 500.0),
             'ks': (0.1, 2000.0), 'torque_scale': (1e-4, 10.0)},
    'smc': {'surface_slope': (0.1, 200.0), 'switching_gain': (0.01, 20.0),
            'boundary_layer': (1e-4, 10.0)},
    # The upper bounds of the projection start above the initial gains of the presets
    # (beta_hat(0) <= 1, ks_hat(0) <= 60), so every point of the box is a valid set.
    'adaptive_rise': {'alpha1': (0.5, 200.0), 'alpha2': (0.01, 100.0),
                      'torque_scale': (1e-4, 10.0), 'beta_max': (1.0, 500.0),
                      'ks_max': (60.0, 2000.0), 'beta_rate': (0.01, 1e3),
                      'ks_rate': (0.01, 1e4), 'dead_zone': (0.01, 10.0)},
}

FALL_PENALTY = 1e6
BUDGET = 60
"""Simulations of an ``iwip tune`` search (not --robust) by default."""


class _Exhausted(Exception):
    """The evaluation budget is spent."""


@dataclasses.dataclass(frozen=True)
class Search:
    """Outcome of :func:`minimize_box`: best point, its value, all values in order."""

    x: tuple
    value: float
    history: tuple


def minimize_box(objective, start, lower, upper, budget: int, seed: int = 0,
                 step: float = 0.3, vectorised: bool = False) -> Search:
    """
    Minimise ``objective`` over the positive box [lower, upper] in log space (CMA-ES).

    Coordinates are scaled so that each log-range is [0, 1]; the search is the ``cma``
    package's CMA-ES with those bounds, started at ``start`` with step ``step`` and seeded by
    ``seed`` (for one coordinate: scipy's bounded Powell search). It stops after ``budget``
    evaluations (the start point first) or when CMA-ES converges. With ``vectorised``,
    ``objective`` takes an (m, n) array of points (one CMA-ES generation) and returns m
    values, so a batch engine can run them together. Non-finite values count as inf.
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    x0 = np.asarray(start, dtype=float)
    require(lower.shape == upper.shape == x0.shape and x0.ndim == 1 and x0.size > 0,
            'start, lower and upper must be 1-D of one length')
    require(bool(np.all(np.isfinite(upper)) and np.all(lower > 0.0) and np.all(upper > lower)),
            'bounds must be finite with 0 < lower < upper')
    require(bool(np.all((x0 >= lower) & (x0 <= upper))),
            'start must lie within the bounds')
    require(int(budget) == budget and budget >= 1,
            f'budget must be an integer >= 1, got {budget!r}')
    lo = np.log(lower)
    span = np.log(upper) - lo
    cache = {}
    history = []

    def evaluate(points) -> list:
        points = np.clip(np.atleast_2d(np.asarray(points, dtype=float)), 0.0, 1.0)
        keys = [tuple(np.round(u, 12)) for u in points]
        new = [i for i, key in enumerate(keys) if key not in cache]
        new = [i for j, i in enumerate(new) if keys[i] not in (keys[k] for k in new[:j])]
        room = budget - len(history)
        todo = new[:max(room, 0)]
        if todo:
            xs = np.clip(np.exp(lo + points[todo] * span), lower, upper)
            values = objective(xs) if vectorised else [objective(x) for x in xs]
            for i, value in zip(todo, values):
                value = float(value)
                cache[keys[i]] = value if math.isfinite(value) else math.inf
                history.append(cache[keys[i]])
        if len(todo) < len(new):
            raise _Exhausted
        return [cache[key] for key in keys]

    u0 = np.clip((np.log(x0) - lo) / span, 0.0, 1.0)
    try:
        evaluate(u0)
        if u0.size == 1:
            from scipy.optimize import minimize
            minimize(lambda u: evaluate(u)[0], u0, method='Powell', bounds=[(0.0, 1.0)],
                     options={'maxfev': 10 * budget, 'xtol': 1e-6})
        else:
            import cma
            es = cma.CMAEvolutionStrategy(u0, step, {'bounds': [0.0, 1.0], 'seed': seed + 1,
                                                     'verbose': -9, 'tolx': 1e-6,
                                                     'maxfevals': 10 * budget})
            while not es.stop():
                points = es.ask()
                es.tell(points, evaluate(points))
    except _Exhausted:
        pass
    key = min(cache, key=cache.get)
    return Search(tuple(float(v) for v in np.clip(np.exp(lo + np.array(key) * span), lower,
                                                  upper)), cache[key], tuple(history))


def simulate(preset: str, gains, name: str, estimator: str = 'true',
             levant: str = 'standard', duration: float = None, period: float = None,
             seed: int = 0):
    """Run ``preset``'s loop with ``gains`` on scenario ``name`` as ``iwip sim``; a RunResult."""
    run = describe_run(preset=preset, estimator=estimator, levant=levant, scenario_name=name,
                       seed=seed, period=period, duration=duration)
    plant, est, ctrl = run.build()
    require(gains.torque_limit == plant.torque_limit,
            f'gains must keep the torque limit of {preset!r}, {plant.torque_limit} N m')
    ctrl.set_gains(gains)
    return run_closed_loop(plant, est, ctrl, run.duration, run.period)


def score(result, metric: str, duration: float, tv_weight: float = 0.0) -> dict:
    """Return the objective term of one run with its metrics (falls are penalised)."""
    m = result.metrics()
    value = m
    for key in METRICS[metric]:
        value = value[key]
    value += tv_weight * m['torque_tv']
    if result.fell:
        value = FALL_PENALTY * (2.0 - result.columns['t'][-1] / duration)
    return {'value': float(value), 'fell': bool(result.fell), 'metrics': m}


@dataclasses.dataclass(frozen=True)
class Problem:
    """What to tune: gains, bounds, (scenario, estimator) runs, metric, search settings."""

    kind: str
    preset: str
    start: object
    names: tuple
    bounds: tuple
    runs: tuple = (('sim1-20', 'true'),)
    metric: str = 'tracking-iae'
    levant: str = 'standard'
    tv_weight: float = 0.0
    search_duration: float = None
    search_period: float = None
    period: float = 1e-3
    changes: tuple = ()

    def gains(self, x):
        """Return the start gains with the tuned fields set to ``x``."""
        return dataclasses.replace(self.start, **{n: float(v) for n, v in zip(self.names, x)})

    def evaluate(self, gains, runs=None, search=False) -> dict:
        """Score ``gains`` on each run (search settings, or full runs at the period)."""
        out = {}
        for name, estimator in runs or self.runs:
            duration = scenario(name).duration
            period = self.period
            if search:
                duration = min(duration, self.search_duration or duration)
                period = self.search_period or period
            result = simulate(self.preset, gains, name, estimator, self.levant, duration,
                              period)
            out[f'{name}/{estimator}'] = score(result, self.metric, duration, self.tv_weight)
        return out

    def objective(self, x) -> float:
        """Sum of the scenario scores of the search runs for tuned values ``x``."""
        return sum(s['value'] for s in self.evaluate(self.gains(x), search=True).values())


def make_problem(kind: str = None, preset: str = None, scenarios=('sim1-20',), names=None,
                 metric: str = 'tracking-iae', estimator: str = 'true',
                 levant: str = 'standard', bounds: dict = None, tv_weight: float = 0.0,
                 search_duration: float = None, search_period: float = None,
                 changes: dict = None) -> Problem:
    """
    Check every input and build a :class:`Problem`; bad input raises ValueError.

    ``changes`` sets fields of the preset's gains before the search (its start), all
    but ``torque_limit``, which is the constraint.
    """
    kind, preset, p = resolve_controller(kind, preset)
    start, names, box = _search_box(kind, p, names, bounds, changes)
    require(metric in METRICS, f'unknown metric {metric!r}; choose one of {sorted(METRICS)}')
    runs = parse_runs(scenarios, estimator)
    require(len(runs) > 0, 'at least one scenario is needed')
    levant_preset(levant)
    require(math.isfinite(tv_weight) and tv_weight >= 0.0,
            f'tv_weight must be finite and >= 0, got {tv_weight!r}')
    for label, value in (('search duration', search_duration),
                         ('search period', search_period)):
        require(value is None or (math.isfinite(value) and value > 0.0),
                f'{label} must be > 0, got {value!r}')
    return Problem(kind, preset, start, names, box, runs, metric, levant,
                   float(tv_weight), search_duration, search_period, p.period,
                   tuple(dict(changes or {}).items()))


def _search_box(kind: str, p, names, bounds, changes) -> tuple:
    """
    Return (start gains, tuned names, their bounds) of preset ``p``, each checked.

    ``changes`` sets fields of the preset's gains before the search (its start), all but
    ``torque_limit``, which is the constraint.
    """
    changes = dict(changes or {})
    require('torque_limit' not in changes,
            'torque_limit is the constraint, not a choice; pick a preset with another limit')
    start = gains_from_dict(type(p.gains), {**dataclasses.asdict(p.gains), **changes})
    tunable = TUNABLE[kind]
    names = tuple(names or tunable)
    unknown = [n for n in names if n not in tunable]
    require(not unknown, f'unknown {kind} gain(s) {unknown}; tunable: {sorted(tunable)}')
    require(len(set(names)) == len(names), f'gain names repeat: {list(names)}')
    given = dict(bounds or {})
    require(set(given) <= set(names),
            f'bounds for gains not tuned: {sorted(set(given) - set(names))}')
    box = []
    for n in names:
        lo, hi = (float(v) for v in given.get(n, tunable[n]))
        require(math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi,
                f'bounds of {n} must be finite with 0 < low < high, got {lo!r}:{hi!r}')
        value = getattr(start, n)
        require(lo <= value <= hi, f'start {n} = {value!r} lies outside {lo!r}:{hi!r}')
        box.append((lo, hi))
    return start, names, tuple(box)


@dataclasses.dataclass(frozen=True)
class TuningResult:
    """Start and best gains, the search's objective values and the full-run re-checks."""

    problem: Problem
    best: object
    objective_start: float
    objective_best: float
    history: tuple
    before: dict
    after: dict


def tune(problem: Problem, budget: int = BUDGET, seed: int = 0, checks=(),
         on_evaluation=None) -> TuningResult:
    """
    Search ``problem`` with ``budget`` evaluations, then re-check at full runs.

    ``checks`` lists extra (scenario, estimator) runs re-checked but not tuned on;
    ``before``/``after`` map 'scenario/estimator' to the scores of the start and best gains.
    ``on_evaluation()``, if given, is called after each evaluation of the search.
    """
    x0 = [getattr(problem.start, n) for n in problem.names]
    lower, upper = zip(*problem.bounds)

    def objective(x):
        value = problem.objective(x)
        if on_evaluation is not None:
            on_evaluation()
        return value

    search = minimize_box(objective, x0, lower, upper, budget, seed)
    best = problem.gains(search.x)
    runs = problem.runs + tuple(checks)
    before = problem.evaluate(problem.start, runs)
    after = problem.evaluate(best, runs)
    return TuningResult(problem, best, search.history[0], search.value, search.history,
                        before, after)


def split_list(text: str) -> list:
    """Split a comma-separated list, dropping blanks."""
    return [item.strip() for item in text.split(',') if item.strip()]


def parse_bounds(text: str) -> dict:
    """Parse 'name=low:high,...' into {name: (low, high)}."""
    out = {}
    for item in split_list(text or ''):
        name, sep, rest = item.partition('=')
        low, sep2, high = rest.partition(':')
        require(sep and sep2, f'bounds must read name=low:high, got {item!r}')
        try:
            out[name.strip()] = (float(low), float(high))
        except ValueError:
            raise ValueError(f'bounds must be numbers, got {item!r}') from None
    return out


def parse_changes(text: str, kind: str = None, preset: str = None,
                  system: str = 'iwip') -> dict:
    """Parse 'name=value,...' (true/false for switches) against the preset's gain fields."""
    if system == 'iwip':
        gains = resolve_controller(kind, preset)[2].gains
    else:
        gains = controller_preset(preset or SYSTEMS[system].regulation.presets[
            kind or 'rise']).gains
    out = {}
    for item in split_list(text or ''):
        name, sep, value = (part.strip() for part in item.partition('='))
        require(sep and hasattr(gains, name), f'--set wants field=value of '
                                              f'{type(gains).__name__}, got {item!r}')
        if isinstance(getattr(gains, name), bool):
            require(value in ('true', 'false'), f'{name} must be true or false, got {value!r}')
            out[name] = value == 'true'
        else:
            try:
                out[name] = float(value)
            except ValueError:
                raise ValueError(f'{name} must be a number, got {value!r}') from None
    return out


def parse_runs(items, estimator: str = 'true') -> tuple:
    """Turn 'scenario[:estimator]' items into (scenario, estimator) pairs, checking both."""
    out = []
    for item in items:
        name, _, chosen = item.partition(':')
        chosen = chosen or estimator
        scenario(name)
        require(chosen == 'true' or chosen in ESTIMATORS,
                f'unknown estimator {chosen!r}; choose one of {ESTIMATORS + ("true",)}')
        out.append((name, chosen))
    return tuple(out)


DEFAULT_PLANT_DISTRIBUTION = ('plant.uncertainty_I0=uniform(-0.5,1.0)',
                              'plant.uncertainty_m0=uniform(-0.5,1.0)',
                              'plant.theta0=uniform(-0.3,0.3)')
"""Plants of ``iwip tune --robust`` unless --dist is given: -50 % to +100 % on I0 and m0."""
PLANT_DISTRIBUTIONS = {
    'iwip': DEFAULT_PLANT_DISTRIBUTION,
    'tora': ('plant.k=uniform(130.4,260.8)', 'plant.m=uniform(0.0672,0.1344)',
             'plant.theta0=uniform(-0.04,0.04)'),
    'acrobot': ('plant.lc2=uniform(0.95,1.05)', 'plant.m2=uniform(0.8,1.2)',
                'plant.theta0=uniform(-0.04,0.04)'),
}
"""Per system, the plants of ``iwip tune --robust --system`` unless --dist is given: the
TORA's k and m from 0.7 to 1.4 x, the acrobot's lc2 within 5 % and m2 within 20 % (its
robustness map: 10 % on lc2 unbalances both controllers), and the start (m or rad)."""
ROBUST_PLANTS = 100
ROBUST_BUDGET = 2000
"""``iwip tune --robust`` by default: 2,000 gain sets, each on 100 plants (2 x 10^5 runs of
5 s on the batch engine, under 10 minutes on 2 cores; docs/benchmarks.md)."""

ROBUST_METRICS = {'tracking-iae': 'tracking_iae', 'tracking-ise': 'tracking_ise',
                  'theta1-iae': 'theta1_iae', 'theta1-ise': 'theta1_ise', 'e-tau': 'e_tau'}


@dataclasses.dataclass(frozen=True)
class RobustProblem:
    """
    Gains against a distribution of plants, on the batch engine (core.batch).

    The objective of a gain set is mean(J) + mean(worst ``tail`` fraction of J) over the
    plants, J the metric of each run, or FALL_PENALTY (2 - t_fall / duration) for a fall.
    """

    kind: str
    preset: str
    start: object
    names: tuple
    bounds: tuple
    config: object
    plants: tuple
    dists: tuple
    metric: str = 'tracking-iae'
    tail: float = 0.1

    def gains(self, x):
        """Return the start gains with the tuned fields set to ``x``."""
        return dataclasses.replace(self.start, **{n: float(v) for n, v in zip(self.names, x)})

    def scores(self, gain_sets, plants=None) -> np.ndarray:
        """Per-run scores, one row per gain set, one column per plant (one batch)."""
        from .batch import run_batch
        plants = self.plants if plants is None else plants
        node = self.config.controller_node
        runs = []
        for gains in gain_sets:
            tuned = {f'{node}.{n}': getattr(gains, n) for n in self.names}
            runs += [self.config.run_values({**plant, **tuned}) for plant in plants]
        out = run_batch(self.config, runs)
        value = np.where(out['fell'], FALL_PENALTY * (2.0 - out['fall_time']
                                                      / self.config.duration),
                         out[ROBUST_METRICS[self.metric]])
        return value.reshape(len(gain_sets), len(plants))

    def combine(self, scores: np.ndarray) -> np.ndarray:
        """Return mean + mean of the worst tail of each row of scores."""
        worst = max(1, int(math.ceil(self.tail * scores.shape[1])))
        tail = np.sort(scores, axis=1)[:, -worst:]
        return scores.mean(axis=1) + tail.mean(axis=1)

    def objective(self, xs) -> np.ndarray:
        """Objective of each row of ``xs`` (tuned values), all plants in one batch."""
        return self.combine(self.scores([self.gains(x) for x in xs]))

    def report(self, gains, plants=None) -> dict:
        """Objective, mean, worst-tail and worst metric, and falls of ``gains``."""
        scores = self.scores([gains], plants)
        fell = scores[0] >= FALL_PENALTY
        kept = scores[0][~fell]
        worst = max(1, int(math.ceil(self.tail * scores.shape[1])))
        return {'objective': float(self.combine(scores)[0]), 'plants': int(scores.shape[1]),
                'falls': int(fell.sum()),
                'mean': float(kept.mean()) if kept.size else math.nan,
                'worst_tail_mean': float(np.sort(scores[0])[-worst:].mean()),
                'worst': float(kept.max()) if kept.size else math.nan}


def make_robust_problem(kind=None, preset=None, names=None, bounds=None, estimator='levant',
                        levant='standard', scenario_name='noisy', duration=5.0,
                        plants=ROBUST_PLANTS, dists=None, seed=0, metric='tracking-iae',
                        changes=None, system='iwip') -> RobustProblem:
    """
    Check every input and build a :class:`RobustProblem` (ValueError if bad).

    ``system`` 'tora' or 'acrobot': its route-A loop (core.batch.class_one_config), the
    preset one of its own (default: the kind's), the torque limit its preset's; no scenario
    or Levant preset (the system states them). ``dists`` default: PLANT_DISTRIBUTIONS.
    """
    from .batch import base_config, class_one_config
    from .sweep import parse_dist, plan
    require(metric in ROBUST_METRICS, f'unknown metric {metric!r}')
    require(int(plants) == plants and plants >= 1, f'plants must be >= 1, got {plants!r}')
    require(system in PLANT_DISTRIBUTIONS, f'unknown system {system!r}')
    if system == 'iwip':
        base = make_problem(kind, preset, (scenario_name,), names, metric, estimator, levant,
                            bounds, changes=changes)
        kind, preset, start, names, box = (base.kind, base.preset, base.start, base.names,
                                           base.bounds)
        config = base_config(preset=preset, estimator=estimator, levant=levant,
                             scenario_name=scenario_name, duration=duration)
    else:
        regulation = SYSTEMS[system].regulation
        preset = preset or regulation.presets[kind or 'rise']
        p = controller_preset(preset)
        require(p.system == system and p.kind == (kind or p.kind), f'preset {preset!r} is '
                f'for the {p.system} {p.kind} controller; the {system} has '
                f'{", ".join(regulation.presets.values())}')
        kind = p.kind
        start, names, box = _search_box(kind, p, names, bounds, changes)
        config = class_one_config(system, kind, estimator, duration, preset=preset)
    node = config.controller_node
    config = dataclasses.replace(config, values={
        **config.values, **{f'{node}.{k}': v for k, v in dataclasses.asdict(start).items()}})
    parsed = tuple(parse_dist(d) for d in (dists or PLANT_DISTRIBUTIONS[system]))
    sampled = plan(config, (), parsed, int(plants), seed)
    return RobustProblem(kind, preset, start, names, box, config, tuple(sampled), parsed,
                         metric)


@dataclasses.dataclass(frozen=True)
class RobustResult:
    """Start and best gains, the search history, and both on fresh validation plants."""

    problem: RobustProblem
    best: object
    objective_start: float
    objective_best: float
    history: tuple
    before: dict
    after: dict


def tune_robust(problem: RobustProblem, budget: int = ROBUST_BUDGET, seed: int = 0,
                validation_seed: int = 1) -> RobustResult:
    """CMA-ES over ``problem`` (a generation a batch); then start and best on fresh plants."""
    from .sweep import plan
    x0 = [getattr(problem.start, n) for n in problem.names]
    lower, upper = zip(*problem.bounds)
    search = minimize_box(problem.objective, x0, lower, upper, budget, seed, vectorised=True)
    best = problem.gains(search.x)
    fresh = plan(problem.config, (), problem.dists, len(problem.plants), validation_seed)
    return RobustResult(problem, best, search.history[0], search.value, search.history,
                        problem.report(problem.start, fresh), problem.report(best, fresh))
