"""
Parameter sweeps on the batch engine: grids, Monte Carlo samples, chunks; no ROS.

A sweep is a base :class:`~iwip_rise_ros.core.batch.BatchConfig` (the flags of ``iwip sim``)
and a list of runs, each a dict of swept ``NODE.PARAM`` values. Grids are crossed with each
other and with ``samples`` Monte Carlo draws from the distributions (one generator seeded
by the sweep's seed), so the same flags give the same runs. Runs are cut into chunks of
consecutive runs; each run's numbers do not depend on the chunking (core.batch).
"""
import itertools
import math
import re

import numpy as np

from .batch import BatchConfig, build_scalar, COLUMNS, run_batch

_NUMBER = r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?'
_GRID = re.compile(rf'^\s*({_NUMBER})\s*:\s*({_NUMBER})\s*:\s*(\d+)\s*$')
_LIST = re.compile(rf'^\s*{_NUMBER}(?:\s*,\s*{_NUMBER})*\s*$')
_DIST = re.compile(r'^\s*(\w+)\s*\((.*)\)\s*$')
DISTRIBUTIONS = {'uniform': 2, 'normal': 2, 'loguniform': 2, 'choice': None}


def _split(text: str, flag: str) -> tuple:
    name, sep, spec = text.partition('=')
    name = name.strip()
    if not sep or not re.fullmatch(r'[A-Za-z_]\w*\.[A-Za-z_]\w*', name):
        raise ValueError(f'{flag} wants NODE.PARAM=..., got {text!r}')
    return name, spec


def parse_grid(text: str) -> tuple:
    """'NODE.PARAM=low:high:count' (count >= 1 points, linspace) or '=v1,v2,...'."""
    name, spec = _split(text, '--grid')
    match = _GRID.match(spec)
    if match:
        low, high, count = float(match[1]), float(match[2]), int(match[3])
        if count < 1:
            raise ValueError(f'--grid {name}: the count must be >= 1, got {count}')
        return name, np.linspace(low, high, count)
    if _LIST.match(spec):
        return name, np.array([float(v) for v in spec.split(',')])
    raise ValueError(f'--grid {name}: want low:high:count or v1,v2,..., got {spec!r}')


def parse_dist(text: str) -> tuple:
    """'NODE.PARAM=uniform(a,b)' | normal(mean,std) | loguniform(a,b) | choice(v1,...)."""
    name, spec = _split(text, '--dist')
    match = _DIST.match(spec)
    if not match or match[1] not in DISTRIBUTIONS:
        raise ValueError(f'--dist {name}: want one of {", ".join(DISTRIBUTIONS)} as '
                         f'kind(args), got {spec!r}')
    kind, args = match[1], match[2]
    if not _LIST.match(args):
        raise ValueError(f'--dist {name}: {kind} wants numbers, got {args!r}')
    values = tuple(float(v) for v in args.split(','))
    wanted = DISTRIBUTIONS[kind]
    if wanted is not None and len(values) != wanted:
        raise ValueError(f'--dist {name}: {kind} wants {wanted} numbers, got {len(values)}')
    if kind in ('uniform', 'loguniform') and not values[0] < values[1]:
        raise ValueError(f'--dist {name}: {kind}(a, b) wants a < b')
    if kind == 'loguniform' and values[0] <= 0.0:
        raise ValueError(f'--dist {name}: loguniform wants a > 0')
    if kind == 'normal' and values[1] < 0.0:
        raise ValueError(f'--dist {name}: normal wants std >= 0')
    return name, (kind, values)


def draw(rng, dist: tuple, n: int) -> np.ndarray:
    """``n`` values of a parsed distribution."""
    kind, v = dist
    if kind == 'uniform':
        return rng.uniform(v[0], v[1], n)
    if kind == 'normal':
        return rng.normal(v[0], v[1], n)
    if kind == 'loguniform':
        return np.exp(rng.uniform(math.log(v[0]), math.log(v[1]), n))
    return rng.choice(np.array(v), n)


def plan(config: BatchConfig, grids=(), dists=(), samples: int = 0, seed: int = 0) -> list:
    """
    Return the runs of a sweep: dicts of swept values, grids crossed with the samples.

    Every run is checked (names, types and the values the core accepts): a bad one raises
    ValueError naming it.
    """
    grids, dists = list(grids), list(dists)
    names = [n for n, _ in grids] + [n for n, _ in dists]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f'swept more than once: {", ".join(repeated)}')
    if dists and samples < 1:
        raise ValueError('--dist needs --samples N >= 1')
    if samples and not dists:
        raise ValueError('--samples needs at least one --dist')
    if not names:
        raise ValueError('nothing to sweep: give --grid or --dist with --samples')
    for name in names:
        config.check_name(name)
    rng = np.random.default_rng([int(seed), 9])
    drawn = [(name, draw(rng, dist, samples)) for name, dist in dists]
    runs = []
    for point in itertools.product(*(values for _, values in grids)):
        base = {name: float(v) for (name, _), v in zip(grids, point)}
        for i in range(max(1, samples)):
            runs.append({**base, **{name: float(values[i]) for name, values in drawn}})
    for i, run in enumerate(runs):
        try:
            build_scalar(config, config.run_values(run))
        except ValueError as exc:
            raise ValueError(f'run {i} {run}: {exc}') from None
    return runs


def chunks(runs: list, size: int) -> list:
    """Consecutive (start, runs) slices of at most ``size`` runs."""
    if int(size) != size or size < 1:
        raise ValueError(f'chunk size must be a positive integer, got {size!r}')
    return [(start, runs[start:start + size]) for start in range(0, len(runs), size)]


def run_chunk(config: BatchConfig, start: int, runs: list) -> tuple:
    """Run one chunk on the batch engine: (start, {column: array}). Picklable for Dask."""
    out = run_batch(config, [config.run_values(run) for run in runs])
    return start, {name: np.asarray(out[name]) for name in COLUMNS}


def table(runs: list, results: dict) -> dict:
    """Columns of the sweep: run index, swept values (named as given), then COLUMNS."""
    columns = {'run': np.arange(len(runs))}
    for name in (runs[0] if runs else {}):
        columns[name] = np.array([run[name] for run in runs])
    columns.update(results)
    return columns


def merge(parts: list, n: int) -> dict:
    """Join chunk results (start, columns) into whole columns; every run exactly once."""
    out = {}
    seen = np.zeros(n, dtype=int)
    for start, columns in parts:
        for name, values in columns.items():
            if name not in out:
                out[name] = np.empty(n, dtype=values.dtype)
            out[name][start:start + len(values)] = values
        seen[start:start + len(columns['fell'])] += 1
    if n and not np.all(seen == 1):
        raise RuntimeError(f'sweep lost or repeated runs: {np.count_nonzero(seen != 1)}')
    return out
