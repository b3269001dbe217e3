"""
Benchmark: the batch engine against the scalar one, and the same sweep on a local Dask cluster.

10,000 runs x 10 s at 1 kHz (RISE table2-theta0 + Levant implicit, scenario ``noisy``: 1e-3
rad noise and a 4096 counts/rev encoder, 4 RK4 substeps), each run with its own noise seed.
Prints run-steps per second of both engines (measured in this invocation), their ratio,
the wall time, the peak resident memory, and the wall time of the same runs on a local
cluster of 2 Dask workers. Run: scripts/with-ros python benchmarks/bench_batch.py
"""
import argparse
import resource
import time

from iwip_rise_ros.core import batch
from iwip_rise_ros.tools.sweep import execute
import numpy as np


def main_bench():
    """Print the figures; ``--runs`` and ``--duration`` scale the workload down."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--runs', type=int, default=10_000)
    parser.add_argument('--duration', type=float, default=10.0)
    parser.add_argument('--workers', type=int, default=2)
    args = parser.parse_args()
    config = batch.base_config(estimator='levant', scenario_name='noisy',
                               duration=args.duration)
    runs = [config.run_values({'plant.seed': i}) for i in range(args.runs)]
    steps = int(round(args.duration / config.period))

    start = time.perf_counter()
    result, _ = batch.run_scalar(config, runs[0])
    scalar = time.perf_counter() - start
    scalar_rate = len(result.columns['t']) / scalar
    print(f'scalar engine: 1 run x {steps} steps in {scalar:.2f} s = '
          f'{scalar_rate:,.0f} run-steps/s')

    start = time.perf_counter()
    out = batch.run_batch(config, runs)
    wall = time.perf_counter() - start
    rate = float(out['samples'].sum()) / wall
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f'batch engine: {args.runs} runs x {steps} steps in {wall:.1f} s = '
          f'{rate:,.0f} run-steps/s = {rate / scalar_rate:.0f} x the scalar engine; '
          f'peak RSS {peak:,.0f} MB; {int(out["fell"].sum())} fell '
          f'(targets: < 60 s, < 2048 MB)')

    plain = [{'plant.seed': i} for i in range(args.runs)]
    start = time.perf_counter()
    cluster = execute(config, plain, workers=args.workers, progress=False)
    dask_wall = time.perf_counter() - start
    same = all(np.array_equal(cluster[n], out[n], equal_nan=n not in ('fell', 'samples'))
               for n in batch.COLUMNS)
    print(f'local Dask cluster of {args.workers} workers: {args.runs} runs in {dask_wall:.1f} s '
          f'(with start-up) = {float(cluster["samples"].sum()) / dask_wall:,.0f} run-steps/s; '
          f'same numbers as in-process: {same}')


if __name__ == '__main__':
    main_bench()
