"""``iwip sweep``: outputs, syntax errors, and chunks in-process, on local and remote Dask."""
import argparse
import json
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import time

from iwip_rise_ros.core import sweep as core_sweep
from iwip_rise_ros.core.batch import base_config, class_one_config, COLUMNS, run_batch, UNITS
from iwip_rise_ros.core.simulation import simulate
from iwip_rise_ros.tools.cli import describe_from_args, main
from iwip_rise_ros.tools.workflows import sweep
import numpy as np
import pyarrow.parquet as pq
import pytest

GRID = ['--grid', 'plant.uncertainty_I0=-0.2:0.6:2', '--grid', 'plant.uncertainty_m0=0,0.5,1.5',
        '--duration', '1', '--scenario', 'exp1', '--no-progress']


def read(out: Path) -> dict:
    return pq.read_table(out / 'runs.parquet').to_pydict()


def test_grid_sweep_writes_one_row_per_run_as_iwip_sim_computes_it(tmp_path, capsys):
    out = tmp_path / 'grid'
    assert main(['sweep', *GRID, '--out', str(out), '--json']) == 0
    table = pq.read_table(out / 'runs.parquet')
    rows = table.to_pydict()
    assert list(rows) == ['run', 'plant.uncertainty_I0', 'plant.uncertainty_m0', *COLUMNS]
    assert len(rows['run']) == 2 * 3
    assert json.loads(table.schema.metadata[b'units'])['tracking_iae'] == UNITS['tracking_iae']
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((out / 'summary.json').read_text())
    assert summary['runs'] == 6 and summary['columns']['peak_torque']['unit'] == 'N m'
    assert summary['provenance']['versions']['numpy'] == np.__version__
    assert {'figures/stay_up_and_settle.png', 'figures/tracking_iae.png'} <= \
        set(summary['figures'])
    i = 5   # dI0 = 0.6, dm0 = 1.5: the same run through iwip sim's engine
    assert (rows['plant.uncertainty_I0'][i], rows['plant.uncertainty_m0'][i]) == (0.6, 1.5)
    want = simulate(scenario_name='exp1', duration=1.0, uncertainty_I0=0.6, uncertainty_m0=1.5)
    m = want['metrics']
    assert rows['fell'][i] == want['fell']
    assert rows['tracking_iae'][i] == pytest.approx(m['tracking']['iae'], rel=1e-9)
    assert rows['theta1_rmse'][i] == pytest.approx(m['theta1']['rmse'], rel=1e-9)
    assert rows['torque_tv'][i] == pytest.approx(m['torque_tv'], rel=1e-9)
    assert rows['final_wheel_speed'][i] == pytest.approx(want['final']['wheel_speed'],
                                                         rel=1e-9)


def test_a_tora_sweep_runs_its_loop_on_the_batch_engine(tmp_path, capsys):
    """``--system tora``: the plant's spring against the RISE ks, each run the batch's."""
    out = tmp_path / 'tora'
    assert main(['sweep', '--system', 'tora', '--grid', 'plant.k=150,250', '--grid',
                 'rise_controller.ks=10,40', '--duration', '2', '--no-progress',
                 '--no-figures', '--out', str(out), '--json']) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['base']['system'] == 'tora' and summary['base']['preset'] == 'tora-rise'
    assert summary['base']['noise_std'] == 1e-5 and summary['runs'] == 4
    rows = read(out)
    config = class_one_config('tora', duration=2.0)
    want = run_batch(config, [config.run_values({'plant.k': 250.0,
                                                 'rise_controller.ks': 40.0})])
    assert (rows['plant.k'][3], rows['rise_controller.ks'][3]) == (250.0, 40.0)
    assert rows['theta1_iae'][3] == want['theta1_iae'][0] and not any(rows['fell'])
    assert max(rows['theta1_rmse']) < 0.02      # m: regulated from 0.02 m, each of them
    assert main(['sweep', '--system', 'tora', '--theta0', '0.1', '--out', str(out)]) == 2
    assert '--theta0' in capsys.readouterr().err


def test_monte_carlo_sweep_draws_within_its_distributions(tmp_path):
    out = tmp_path / 'mc'
    args = ['sweep', '--samples', '6', '--dist', 'plant.uncertainty_I0=uniform(-0.5,1.0)',
            '--dist', 'plant.encoder_cpr=choice(1024,4096)', '--dist',
            'levant_differentiator.lipschitz=loguniform(3e3,3e4)', '--scenario', 'noisy',
            '--duration', '0.5', '--format', 'csv', '--no-progress', '--out', str(out)]
    assert main(args) == 0
    lines = (out / 'runs.csv').read_text().splitlines()
    header = [h.strip('"') for h in lines[0].split(',')]
    assert header[:4] == ['run', 'plant.uncertainty_I0', 'plant.encoder_cpr',
                          'levant_differentiator.lipschitz']
    assert len(lines) == 1 + 6
    values = np.array([[float(v) for v in line.split(',')[1:4]] for line in lines[1:]])
    assert np.all((values[:, 0] >= -0.5) & (values[:, 0] <= 1.0))
    assert set(values[:, 1]) <= {1024.0, 4096.0}
    assert np.all((values[:, 2] >= 3e3) & (values[:, 2] <= 3e4))
    assert (out / 'figures' / 'tracking_iae_distribution.png').stat().st_size > 1000
    assert main(args + ['--out', str(tmp_path / 'again')]) == 0
    assert (tmp_path / 'again' / 'runs.csv').read_text() == (out / 'runs.csv').read_text()


@pytest.mark.parametrize('flags', [
    ['--grid', 'plant.uncertainty_I0=-0.6:1.5'],
    ['--grid', 'plant.uncertainty_I0=a:b:3'],
    ['--grid', 'uncertainty_I0=0:1:3'],
    ['--grid', 'plant.nonsense=0:1:3'],
    ['--grid', 'plant.substeps=1:8:3'],
    ['--grid', 'plant.encoder_cpr=0:1:3'],
    ['--grid', 'rise_controller.alpha1=-1:1:3'],
    ['--samples', '5', '--dist', 'plant.noise_std=uniform(0.1)'],
    ['--samples', '5', '--dist', 'plant.noise_std=gauss(0,1)'],
    ['--samples', '5', '--dist', 'plant.noise_std=uniform(x,1)'],
    ['--dist', 'plant.noise_std=uniform(0,1)'],
    ['--grid', 'plant.theta0=0:1:2', '--grid', 'plant.theta0=0:1:2'],
    ['--grid', 'plant.theta0=0:1:2', '--connect-timeout', '0'],
    [],
])
def test_bad_syntax_is_one_line_and_exit_code_two(tmp_path, capsys, flags):
    assert main(['sweep', *flags, '--out', str(tmp_path / 'x'), '--no-progress']) == 2
    err = capsys.readouterr().err
    assert err.startswith('iwip sweep: ') and err.count('\n') == 1, err
    assert not (tmp_path / 'x').exists()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster():
    """Start a real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1."""
    from distributed import Client
    dask = str(Path(sys.executable).parent / 'dask')
    port = free_port()
    address = f'tcp://127.0.0.1:{port}'
    procs = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    for _ in range(2):
        procs.append(subprocess.Popen(
            [dask, 'worker', address, '--nthreads', '1', '--no-nanny', '--no-dashboard',
             '--host', '127.0.0.1'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env={**os.environ, 'OMP_NUM_THREADS': '1'}, start_new_session=True))
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout=5) as client:
                    client.wait_for_workers(2, timeout=60)
                    workers = client.scheduler_info()['workers']
                break
            except OSError:
                assert time.monotonic() < deadline, 'the scheduler did not start'
                time.sleep(0.5)
        yield address, procs, workers
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in procs:
            try:
                proc.wait(timeout=3)   # a worker whose scheduler went first can wait 20 s
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def small_sweep():
    parser = argparse.ArgumentParser()
    sweep.add_arguments(parser)
    args = parser.parse_args(['--out', 'unused', '--scenario', 'noisy', '--duration', '0.4',
                              '--samples', '24', '--seed', '3', '--dist',
                              'plant.uncertainty_I0=uniform(-0.5,1.0)', '--dist',
                              'plant.seed=choice(1,2,3,4)'])
    config = base_config(describe_from_args(args))
    runs = core_sweep.plan(config, [], [core_sweep.parse_dist(d) for d in args.dist],
                           args.samples, args.seed)
    return config, runs


def assert_same(a: dict, b: dict):
    for name in COLUMNS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_dask_scheduler_gives_the_in_process_numbers_even_if_a_worker_dies(
        dask_cluster, tmp_path):
    address, procs, _ = dask_cluster
    config, runs = small_sweep()
    local = sweep.execute(config, runs, chunk_size=4, progress=False)
    remote = sweep.execute(config, runs, chunk_size=4, scheduler=address, progress=False)
    assert_same(local, remote)
    assert len(remote['fell']) == len(runs) == 24

    def kill_a_worker(done):
        if done == 1:
            procs[2].kill()

    survived = sweep.execute(config, runs, chunk_size=2, scheduler=address, progress=False,
                             on_chunk=kill_a_worker)
    assert procs[2].wait(timeout=10) != 0
    assert_same(local, survived)
    # Through the command line too: the same table as in-process.
    common = ['sweep', *GRID, '--no-figures']
    assert main(common + ['--out', str(tmp_path / 'a')]) == 0
    assert main(common + ['--out', str(tmp_path / 'b'), '--scheduler', address]) == 0
    a, b = read(tmp_path / 'a'), read(tmp_path / 'b')
    assert list(a) == list(b)
    for name in a:
        np.testing.assert_array_equal(np.array(a[name], dtype=float),
                                      np.array(b[name], dtype=float), err_msg=name)


def test_local_cluster_gives_the_in_process_numbers():
    config, runs = small_sweep()
    local = sweep.execute(config, runs, chunk_size=6, progress=False)
    cluster = sweep.execute(config, runs, chunk_size=6, workers=2, progress=False)
    assert_same(local, cluster)


def test_an_unreachable_scheduler_is_one_line_and_exit_code_two(tmp_path, capsys):
    port = free_port()
    assert main(['sweep', *GRID, '--out', str(tmp_path / 'x'),
                 '--scheduler', f'tcp://127.0.0.1:{port}', '--connect-timeout', '1']) == 2
    assert capsys.readouterr().err.count('\n') == 1
