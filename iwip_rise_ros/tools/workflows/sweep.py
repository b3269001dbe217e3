"""
``iwip sweep``: many closed loops on the batch engine over grids or Monte Carlo samples.

``--grid NODE.PARAM=low:high:count`` (or ``=v1,v2,...``) crosses grids; ``--samples N
--dist NODE.PARAM=uniform(a,b)`` draws N runs (normal, loguniform and choice too). Every
other setting comes from the flags of ``iwip sim``, with the same meaning and defaults.
Writes ``--out DIR``: ``runs.parquet`` (or ``runs.csv``), ``summary.json`` and ``figures/``.
Chunks run in-process, on a local Dask cluster (``--workers N``) or on a running one
(``--scheduler tcp://HOST:PORT``); the same flags give the same numbers in each mode.
"""
import json
from pathlib import Path
import sys
import time
import uuid

import numpy as np

from ..cli import add_run_arguments, class_one_flags, describe_from_args
from ..helpers.summary import json_ready
from ...core import sweep as core_sweep
from ...core.batch import base_config, class_one_config, COLUMNS, UNITS
from ...core.systems import SYSTEMS
from ...recording.provenance import provenance

CONNECT_TIMEOUT = 10.0   # s to reach a --scheduler (Dask's Client timeout)
FIGURE_COLUMNS = ('tracking_iae', 'theta1_iae', 'settling_time', 'peak_torque', 'torque_tv')


def add_arguments(parser):
    """Declare the flags of ``iwip sweep`` (those of ``iwip sim`` set the unswept values)."""
    add_run_arguments(parser)
    parser.add_argument('--system', default='iwip', choices=tuple(SYSTEMS),
                        help='the class-I plant (default iwip; tora and acrobot: their RISE or '
                             'SMC + Levant loop, docs/class-one.md)')
    parser.add_argument('--grid', action='append', default=[], metavar='NODE.PARAM=LO:HI:N',
                        help='grid of N values from LO to HI (or =v1,v2,...); repeat to cross')
    parser.add_argument('--dist', action='append', default=[],
                        metavar='NODE.PARAM=KIND(ARGS)',
                        help='Monte Carlo distribution: uniform(a,b), normal(mean,std), '
                             'loguniform(a,b) or choice(v1,...); needs --samples')
    parser.add_argument('--samples', type=int, default=0, help='Monte Carlo runs')
    parser.add_argument('--out', required=True, help='output directory')
    parser.add_argument('--format', choices=('parquet', 'csv'), default='parquet',
                        help='runs table format (default parquet)')
    parser.add_argument('--chunk-size', type=int, default=None,
                        help='runs per chunk (default: about 4 chunks per worker, <= 2000)')
    parser.add_argument('--workers', type=int, help='run the chunks on a local Dask cluster '
                                                    'of N worker processes')
    parser.add_argument('--scheduler', help='run the chunks on a Dask cluster: tcp://HOST:PORT')
    parser.add_argument('--connect-timeout', type=float, default=CONNECT_TIMEOUT,
                        help='seconds to reach the --scheduler before giving up (default '
                             f'{CONNECT_TIMEOUT:g})')
    parser.add_argument('--no-figures', action='store_true', help='skip figures/')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    parser.add_argument('--json', action='store_true', help='print summary.json')


def execute(config, runs: list, chunk_size: int = None, workers: int = None,
            scheduler: str = None, progress: bool = True, on_chunk=None,
            connect_timeout: float = CONNECT_TIMEOUT) -> dict:
    """
    Run ``runs`` in chunks and return the result columns (core.batch.COLUMNS).

    Chunks go to a Dask cluster at ``scheduler``, to a local one of ``workers`` processes,
    or run in this process. Dask reschedules the chunks of a worker that dies, so no run is
    lost; ``on_chunk(done_chunks)`` is called after each chunk arrives. A scheduler not
    reached within ``connect_timeout`` s is a ValueError.
    """
    from tqdm import tqdm
    if workers is not None and workers < 1:
        raise ValueError(f'--workers must be >= 1, got {workers}')
    if workers and scheduler:
        raise ValueError('give --workers or --scheduler, not both')
    slots = workers or (2 if scheduler else 1)
    size = chunk_size or max(1, min(2000, -(-len(runs) // (4 * slots))))
    parts = core_sweep.chunks(runs, size)
    done = []
    bar = tqdm(total=len(runs), unit='run', disable=not progress, file=sys.stderr,
               desc='sweep', smoothing=0.1)

    def arrived(part):
        done.append(part)
        bar.update(len(part[1]['fell']))
        if on_chunk is not None:
            on_chunk(len(done))

    try:
        if not (workers or scheduler):
            for start, chunk in parts:
                arrived(core_sweep.run_chunk(config, start, chunk))
        else:
            _dask(config, parts, workers, scheduler, arrived, connect_timeout)
    finally:
        bar.close()
    return core_sweep.merge(done, len(runs))


def _dask(config, parts, workers, scheduler, arrived, connect_timeout):
    import distributed
    cluster = None
    if workers:
        # One numba thread a worker process: the workers are the parallelism.
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           env={'NUMBA_NUM_THREADS': '1'})
    try:
        with distributed.Client(scheduler or cluster, timeout=connect_timeout) as client:
            token = uuid.uuid4().hex[:8]
            futures = [client.submit(core_sweep.run_chunk, config, start, chunk,
                                     key=f'iwip-sweep-{token}-{start}', retries=3)
                       for start, chunk in parts]
            for future in distributed.as_completed(futures):
                arrived(future.result())
    except OSError as exc:
        raise ValueError(f'--scheduler {scheduler}: {exc}') from None
    finally:
        if cluster is not None:
            cluster.close()


def summarise(columns: dict, runs: list) -> dict:
    """Return counts and statistics of every result column over the runs."""
    n = len(runs)
    fell = columns['fell']
    settled = ~fell & np.isfinite(columns['settling_time'])
    stats = {}
    for name in COLUMNS:
        if name == 'fell':
            continue
        values = np.asarray(columns[name], dtype=float)
        finite = values[np.isfinite(values)]
        stats[name] = {'unit': UNITS[name], 'finite': int(finite.size)}
        if finite.size:
            stats[name].update(mean=float(finite.mean()), median=float(np.median(finite)),
                               p90=float(np.percentile(finite, 90)),
                               min=float(finite.min()), max=float(finite.max()))
    return {'runs': n, 'fell': int(fell.sum()), 'fell_fraction': float(fell.mean()) if n else 0.0,
            'stay_up_and_settle_fraction': float(settled.mean()) if n else 0.0,
            'columns': stats}


def write_table(path: Path, columns: dict, fmt: str) -> Path:
    """Write the runs table (parquet with the units in its metadata, or csv)."""
    import pyarrow as pa
    units = {name: UNITS.get(name, '') for name in columns}
    table = pa.table({name: np.asarray(values) for name, values in columns.items()})
    table = table.replace_schema_metadata({'units': json.dumps(units)})
    if fmt == 'csv':
        import pyarrow.csv
        target = path / 'runs.csv'
        pyarrow.csv.write_csv(table, target)
    else:
        import pyarrow.parquet
        target = path / 'runs.parquet'
        pyarrow.parquet.write_table(table, target)
    return target


def write_figures(path: Path, columns: dict, grids: list, samples: int) -> list:
    """Heatmaps of 2-D grids, curves of 1-D grids, histograms and ECDFs of Monte Carlo runs."""
    from ...recording import sweep_figures as figs
    path.mkdir(parents=True, exist_ok=True)
    out = []
    fell = columns['fell']
    if len(grids) == 2 and not samples:
        (xn, x), (yn, y) = grids
        ok = ~fell & np.isfinite(columns['settling_time'])
        out.append(figs.heatmap(path / 'stay_up_and_settle.png', xn, x, yn, y, ok.astype(float),
                                'stays up and settles (1) or not (0)',
                                title='stay up and settle'))
        for name in FIGURE_COLUMNS:
            out.append(figs.heatmap(path / f'{name}.png', xn, x, yn, y, columns[name],
                                    f'{name} [{UNITS[name]}]', fell))
    elif len(grids) == 1 and not samples:
        name, x = grids[0]
        for col in FIGURE_COLUMNS:
            y = np.where(fell, np.nan, columns[col])
            out.append(figs.curves(path / f'{col}.png', name, {col: (x, y)},
                                   f'{col} [{UNITS[col]}]', 'gaps: fell'))
    if samples:
        for col in FIGURE_COLUMNS:
            out.append(figs.histogram_ecdf(path / f'{col}_distribution.png', col,
                                           np.where(fell, np.nan, columns[col]),
                                           f'{col} [{UNITS[col]}]'))
    return out


def run(args) -> int:
    """Run ``iwip sweep``; exit code 0 (2 for bad flags)."""
    grids = [core_sweep.parse_grid(text) for text in args.grid]
    dists = [core_sweep.parse_dist(text) for text in args.dist]
    if args.samples < 0:
        raise ValueError(f'--samples must be >= 0, got {args.samples}')
    if not args.connect_timeout > 0:
        raise ValueError(f'--connect-timeout must be > 0, got {args.connect_timeout}')
    if args.system == 'iwip':
        description = describe_from_args(args)
        config = base_config(description)
        base = {'controller': description.kind, 'preset': description.preset,
                'estimator': description.estimator, 'levant_preset': description.levant,
                'scenario': description.scenario, 'duration': description.duration,
                'period': description.period, 'seed': description.seed,
                'overrides': [f'{n}.{k}:={v}' for n, k, v in description.overrides]}
    else:
        flags = class_one_flags(args, 'nominal')
        config = class_one_config(args.system, **flags)
        base = {'system': args.system, 'controller': flags['kind'],
                'preset': flags['preset'] or SYSTEMS[args.system].regulation.presets[
                    flags['kind']], 'noise_std': config.values['plant.noise_std'],
                **{k: flags[k] for k in ('estimator', 'duration', 'period', 'seed')},
                'overrides': list(args.overrides)}
    runs = core_sweep.plan(config, grids, dists, args.samples, args.seed)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f'--out {args.out}: {exc.strerror}') from None
    start = time.perf_counter()
    results = execute(config, runs, args.chunk_size, args.workers, args.scheduler,
                      not args.no_progress, connect_timeout=args.connect_timeout)
    wall = time.perf_counter() - start
    columns = core_sweep.table(runs, results)
    table_path = write_table(out, columns, args.format)
    summary = {
        'command': 'iwip sweep', 'argv': sys.argv[1:],
        'base': base,
        'swept': {**{name: {'grid': values.tolist()} for name, values in grids},
                  **{name: {'dist': f'{kind}{values}'} for name, (kind, values) in dists}},
        'samples': args.samples, 'table': table_path.name,
        'mode': (f'scheduler {args.scheduler}' if args.scheduler else
                 f'local cluster of {args.workers}' if args.workers else 'in-process'),
        'wall_time': wall, 'run_steps_per_second': float(np.sum(results['samples'])) / wall,
        **summarise(results, runs), 'provenance': provenance(),
    }
    if not args.no_figures:
        figures = write_figures(out / 'figures', columns, grids, args.samples)
        summary['figures'] = [str(p.relative_to(out)) for p in figures]
    text = json.dumps(json_ready(summary), indent=1)
    (out / 'summary.json').write_text(text + '\n')
    if args.json:
        print(text)
    else:
        print(f"{summary['runs']} runs in {wall:.1f} s: {summary['fell']} fell, "
              f"{100 * summary['stay_up_and_settle_fraction']:.1f} % stay up and settle; "
              f'wrote {out}')
    return 0
