"""
``iwip reproduce``: the paper's Tables 3, 4, 6 and 7 re-run through the ROS nodes.

Every case runs as ``iwip experiment --composed`` (plant, differentiator and controller as
nodes on one executor, lockstep, recorded by ``bag_recorder``); metrics are read back from
the bags. With ``--offline`` every case runs in the offline simulator instead (the same core
classes, no ROS; its rows are kept in ``run.npz`` for the figures). The sensitivity sweeps
always run on the batch engine (the offline simulator's numbers, bit for bit, compiled;
with ``--quick``, as short runs as the cases). Writes ``docs/reproduction.md`` and its
figures, with the provenance of the code that made them and the path that made the
numbers. Earlier runs and figures are replaced only with ``--force``.
"""
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
import json
import math
import os
from pathlib import Path
import shutil
import time

import numpy as np

from ..helpers import progress
from ..helpers.summary import json_ready
from ...core.batch import base_config, COLUMNS, run_batch
from ...core.disturbances import Sum
from ...core.metrics import improvement
from ...core.presets import CONTROLLER_PRESETS
from ...core.run_description import describe_run
from ...core.scenarios import scenario
from ...core.simulation import simulate_with_result
from ...recording.provenance import describe, provenance

# Table 3, 4, 6, 7 of the paper, as printed.
PAPER = {
    'table3': {'smc': {'iae': 0.0965, 'ise': 0.0086}, 'rise': {'iae': 0.02, 'ise': 0.0014}},
    'table4': {'smc': {'iae': 0.6228, 'ise': 0.0728}, 'rise': {'iae': 0.0533, 'ise': 0.0017}},
    'table6': {'smc': {'rmse': 0.0051, 'ise': 0.0239, 'iae': 0.3961, 'e_tau': 189.8981},
               'rise-fd': {'rmse': 0.0012, 'ise': 0.0098, 'iae': 0.165, 'e_tau': 163.96},
               'rise-levant': {'rmse': 8.643e-4, 'ise': 0.0089, 'iae': 0.1548,
                               'e_tau': 134.09}},
    'table7': {'rise-fd': {'rmse': 9.265e-3, 'ise': 14.4905e-3, 'iae': 0.3680434,
                           'e_tau': 218.7362},
               'rise-levant': {'rmse': 5.853e-3, 'ise': 14.35766e-3, 'iae': 0.322133,
                               'e_tau': 206.8575}},
}

SIM_READINGS = ('table2-theta0', 'table2-theta0-no-e2', 'table2-tau-u', 'table2-tau-u-e2',
                'rise-tuned')
EXP_READINGS = ('table2-theta0', 'table2-theta0-no-e2', 'table5-tau-u')
SMC_PRESETS = ('smc-paper-like', 'smc-well-tuned')
QUICK_DURATION = {'sim1-20': 6.0, 'sim2': 14.0, 'exp1': 6.0, 'exp2': 18.0}
# The path that made the numbers, by --offline; the report and the JSON name it.
PATHS = {False: 'ROS nodes, composed lockstep', True: 'offline simulator'}
OFFLINE_ROWS = 'run.npz'  # an offline run's rows (simulation.CSV_COLUMNS), for the figures


@dataclass(frozen=True)
class Case:
    """One recorded run: the table it feeds, its role there, and how it runs."""

    table: str
    role: str          # smc, rise, rise-fd, rise-levant
    scenario: str
    preset: str
    estimator: str

    @property
    def name(self) -> str:
        """Directory name of the run."""
        return f'{self.table}-{self.role}-{self.preset}-{self.estimator}'


def cases(quick: bool = False) -> list:
    """All runs of the reproduction (``quick``: fewer readings)."""
    smc = [p for p in SMC_PRESETS if p in CONTROLLER_PRESETS]
    sim_readings = SIM_READINGS[:3] if quick else SIM_READINGS
    exp_readings = EXP_READINGS[:1] if quick else EXP_READINGS
    out = []
    for table, scen in (('table3', 'sim1-20'), ('table4', 'sim2')):
        out += [Case(table, 'smc', scen, p, 'true') for p in smc]
        out += [Case(table, 'rise', scen, p, 'true') for p in sim_readings]
    out += [Case('table6', 'smc', 'exp1', p, 'finite-difference') for p in smc]
    for table, scen in (('table6', 'exp1'), ('table7', 'exp2')):
        for p in exp_readings:
            out += [Case(table, 'rise-fd', scen, p, 'finite-difference'),
                    Case(table, 'rise-levant', scen, p, 'levant')]
    return out


def existing_outputs(selected, runs_dir: Path, doc: Path) -> list:
    """Return the run directories and figure folders a reproduction would replace."""
    paths = [runs_dir / case.name for case in selected]
    paths += [doc.parent / 'figures' / table for table in sorted({c.table for c in selected})]
    return [path for path in paths if path.exists()]


def run_case(case: Case, out: Path, duration, offline: bool) -> dict:
    """
    Run one case into ``out``: over the ROS nodes, or offline; return its summary.

    Offline, the rows of the run go to ``out/run.npz`` for the figures and the summary carries
    the keys the report reads (metrics, preset, scenario, provenance).
    """
    if offline:
        result, summary = simulate_with_result(describe_run(
            preset=case.preset, estimator=case.estimator, scenario_name=case.scenario,
            duration=duration))
        out.mkdir(parents=True)
        np.savez(out / OFFLINE_ROWS, **result.columns)
        summary.update(preset=case.preset, scenario=case.scenario, provenance=provenance())
        return summary
    from .experiment import ExperimentError, run_experiment
    try:
        return run_experiment(out, preset=case.preset, estimator=case.estimator,
                              scenario_name=case.scenario, duration=duration, composed=True,
                              show_progress=False)
    except ExperimentError as exc:
        return {'error': str(exc), 'fell': True}


def run_cases(selected, runs_dir: Path, quick: bool, offline: bool) -> dict:
    """
    Run each case (``run_case``), replacing earlier runs; {case name: summary}.

    Offline runs share no state, so they go to one process per core; over the ROS nodes the
    cases run one after the other (a lockstep loop already takes the machine).
    """
    jobs = []
    for case in selected:
        out = runs_dir / case.name
        if out.exists():
            shutil.rmtree(out)  # run() refused unless --force
        jobs.append((case, out, QUICK_DURATION.get(case.scenario) if quick else None, offline))
    results = {}
    with progress.bar(len(jobs), 'reproduce', unit='run') as bar:
        done = pooled(_timed_case, jobs) if offline else map(_timed_case, jobs)
        for (case, *_), (summary, seconds) in zip(jobs, done):
            results[case.name] = summary
            progress.note(f'{case.name}: {"fell" if summary.get("fell") else "up"} '
                          f'({seconds:.0f} s)')
            bar.update()
    return results


def batch_row(**kwargs) -> dict:
    """Run ``describe_run(**kwargs)`` on the batch engine; its row (``batch.COLUMNS``)."""
    config = base_config(describe_run(**kwargs))
    out = run_batch(config, [config.values])
    return {name: out[name][0] for name in COLUMNS}


def pooled(function, jobs: list):
    """``map(function, jobs)`` in one process per core, in order (the jobs share no state)."""
    with ProcessPoolExecutor(min(len(jobs), os.cpu_count() or 1)) as pool:
        yield from pool.map(function, jobs)


def _figures_of(job: tuple) -> str:
    return figures_of(*job)


def _timed_case(job: tuple) -> tuple:
    start = time.monotonic()
    return run_case(*job), time.monotonic() - start


def _fmt(value) -> str:
    if value is None:
        return 'n/a'
    if value != value:
        return 'nan'
    return f'{value:.4g}'


def metric_of(summary: dict, key: str, error: str = 'tracking'):
    """One index of a run summary, None if the run failed (``e_tau`` is top-level)."""
    if not summary or 'metrics' not in summary:
        return None
    m = summary['metrics']
    return m[key] if key in ('e_tau', 'peak_torque', 'torque_tv') else m[error][key]


# Rows of each table: (label, role, preset or None for the column's reading, paper role).
ROWS = {
    'table3': [('SMC paper-like', 'smc', 'smc-paper-like', 'smc'),
               ('SMC well-tuned', 'smc', 'smc-well-tuned', None),
               ('RISE', 'rise', None, 'rise')],
    'table6': [('SMC paper-like (finite difference)', 'smc', 'smc-paper-like', 'smc'),
               ('original RISE (finite difference)', 'rise-fd', None, 'rise-fd'),
               ('RISE + Levant', 'rise-levant', None, 'rise-levant'),
               ('SMC well-tuned (finite difference)', 'smc', 'smc-well-tuned', None)],
    'table7': [('RISE without differentiator', 'rise-fd', None, 'rise-fd'),
               ('RISE with differentiator', 'rise-levant', None, 'rise-levant')],
}
ROWS['table4'] = ROWS['table3']
# Improvements: (label, base row index, target row index), in percent of the base.
IMPROVEMENTS = {
    'table3': [('RISE vs SMC paper-like %', 0, 2), ('RISE vs SMC well-tuned %', 1, 2)],
    'table6': [('original RISE vs SMC paper-like %', 0, 1),
               ('RISE + Levant vs SMC paper-like %', 0, 2),
               ('RISE + Levant vs original RISE %', 1, 2),
               ('RISE + Levant vs SMC well-tuned %', 3, 2)],
    'table7': [('with vs without differentiator %', 0, 1)],
}
IMPROVEMENTS['table4'] = IMPROVEMENTS['table3']
KEYS = {'table3': ('iae', 'ise'), 'table4': ('iae', 'ise'),
        'table6': ('rmse', 'ise', 'iae', 'e_tau'), 'table7': ('rmse', 'ise', 'iae', 'e_tau')}


def _by_key(results: dict, selected) -> dict:
    return {(c.table, c.role, c.preset): results.get(c.name) for c in selected}


def comparison(table: str, results: dict, selected, readings) -> str:
    """Markdown: the paper's number beside ours, one column per reading of the paper."""
    runs = _by_key(results, selected)
    head = ['index', 'run', 'paper'] + [f'ours `{r}`' for r in readings]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for key in KEYS[table]:
        values = []
        for label, role, preset, paper_role in ROWS[table]:
            paper = PAPER[table][paper_role][key] if paper_role else None
            ours = [runs.get((table, role, preset or r)) for r in readings]
            values.append((paper, ours))
            cells = ['fell' if s and s.get('fell') else _fmt(metric_of(s, key)) for s in ours]
            lines.append('| ' + ' | '.join([key.upper(), label, _fmt(paper)] + cells) + ' |')
        for label, base, target in IMPROVEMENTS[table]:
            (pb, ob), (pt, ot) = values[base], values[target]
            paper = improvement(pb, pt) if pb is not None and pt is not None else None
            cells = []
            for b, t in zip(ob, ot):
                ok = b and t and not b.get('fell') and not t.get('fell')
                cells.append(_fmt(improvement(metric_of(b, key), metric_of(t, key)))
                             if ok else 'n/a')
            lines.append('| ' + ' | '.join([key.upper(), label, _fmt(paper)] + cells) + ' |')
    return '\n'.join(lines)


def finding(results: dict, selected, table: str, key: str, base, target) -> dict:
    """
    Whether ``target`` (role, preset) beats ``base`` on ``key``.

    ``holds`` is None when either run is not part of the reproduction, False when either fell.
    """
    runs = _by_key(results, selected)
    b = runs.get((table,) + base)
    t = runs.get((table,) + target)
    if b is None or t is None:
        return {'holds': None, 'base': metric_of(b, key), 'target': metric_of(t, key)}
    if b.get('fell') or t.get('fell'):
        return {'holds': False, 'base': metric_of(b, key), 'target': metric_of(t, key)}
    vb, vt = metric_of(b, key), metric_of(t, key)
    return {'holds': vt < vb, 'base': vb, 'target': vt}


def sensitivity(quick: bool = False) -> str:
    """
    Offline sweeps over the choices the paper leaves open; markdown tables.

    Each sweep ends with what its rows show, counted from them (``quick``: each sweep's first
    and last values only, in runs as short as the cases', ``QUICK_DURATION``).
    """
    lines = []

    def row(cells):
        lines.append('| ' + ' | '.join(cells) + ' |')

    def verdict(claim: str, wins: list):
        held = {0: 'none', len(wins): 'every one'}.get(sum(wins), str(sum(wins)))
        lines.extend(['', f'{claim}: holds at {held} of the {len(wins)} values swept.'])

    def run(scenario_name: str, **kwargs) -> dict:
        duration = QUICK_DURATION[scenario_name] if quick else None
        return batch_row(scenario_name=scenario_name, duration=duration, **kwargs)

    def swept(values: tuple) -> tuple:
        return (values[0], values[-1]) if quick else values

    noise_cases = swept(((0.0, 4096), (5e-4, 4096), (1e-3, 4096), (2e-3, 4096), (1e-3, 1024),
                         (1e-3, 16384)))
    masses = swept((0.25, 0.5, 1.0))
    saw, sine = scenario('sim2').disturbance.parts
    periods = swept((0.5, 1.0, 3.0))
    estimators = ('levant', 'finite-difference')
    presets = ('smc-paper-like', 'table2-theta0', 'table2-tau-u')
    runs = iter([
        *[run('exp1', preset='table2-theta0', estimator=e, noise_std=noise, encoder_cpr=cpr)
          for noise, cpr in noise_cases for e in estimators],
        *[run('exp2', preset='table2-theta0', estimator=e,
              added_mass=replace(scenario('exp2').added_mass, mass=mass))
          for mass in masses for e in estimators],
        *[run('sim2', preset=p, estimator='true',
              disturbance=Sum((replace(saw, period=period), sine)))
          for period in periods for p in presets]])
    lines += ['', '**Sensor noise and encoder** (exp1, `table2-theta0`): E_tau and torque TV of '
              'RISE + Levant against RISE on the finite difference.', '',
              '| noise std [rad] | encoder [counts/rev] | E_tau Levant | E_tau FD | '
              'TV Levant | TV FD | Levant wins both |', '|---|---|---|---|---|---|---|']
    wins = []
    for noise, cpr in noise_cases:
        lev, fd = next(runs), next(runs)
        wins.append(not lev['fell'] and lev['e_tau'] < fd['e_tau']
                    and lev['torque_tv'] < fd['torque_tv'])
        row([_fmt(noise), str(cpr), 'fell' if lev['fell'] else _fmt(lev['e_tau']),
             'fell' if fd['fell'] else _fmt(fd['e_tau']), _fmt(lev['torque_tv']),
             _fmt(fd['torque_tv']), 'yes' if wins[-1] else 'no'])
    verdict('Levant lowers both E_tau and the torque variation against the finite difference',
            wins)
    lines += ['', '**Added mass** (exp2, `table2-theta0`): tracking IAE.', '',
              '| mass [kg] at 0.1 m | IAE Levant | IAE FD | Levant better |', '|---|---|---|---|']
    wins = []
    for mass in masses:
        res = [next(runs) for _ in estimators]
        vals = ['fell' if r['fell'] else _fmt(r['tracking_iae']) for r in res]
        wins.append(not any(r['fell'] for r in res) and (
            res[0]['tracking_iae'] < res[1]['tracking_iae']))
        row([_fmt(mass)] + vals + ['yes' if wins[-1] else 'no'])
    verdict('Levant tracks better than the finite difference under the added mass', wins)
    lines += ['', '**Sawtooth period** (sim2, true state): tracking IAE of RISE against the '
              'paper-like SMC.', '',
              '| period [s] | SMC paper-like | `table2-theta0` | `table2-tau-u` | RISE wins |',
              '|---|---|---|---|---|']
    wins = []
    for period in periods:
        res = [next(runs) for _ in presets]
        iae = [math.inf if r['fell'] else r['tracking_iae'] for r in res]
        wins.append(iae[0] < math.inf and min(iae[1:]) < iae[0])
        row([_fmt(period)] + ['fell' if r['fell'] else _fmt(v) for r, v in zip(res, iae)]
            + ['yes' if wins[-1] else 'no'])
    verdict('RISE tracks better than the paper-like SMC under the disturbances', wins)
    return '\n'.join(lines)


FIGURE_OF = {'table3': 'Figure 3', 'table4': 'Figure 4', 'table6': 'Figures 6 and 7',
             'table7': 'Figure 9'}
ZOOM = {'table3': None, 'table4': (9.0, 14.0), 'table6': (6.0, 7.0), 'table7': (10.0, 17.0)}


def recorded_run(run_dir: Path):
    """Return the run in ``run_dir``: its bag, or offline its rows as a bag; None if none."""
    from ...recording.bag_read import read_bag
    from ...recording.bag_write import run_data
    if (run_dir / 'bag').is_dir():
        return read_bag(run_dir / 'bag')
    if (run_dir / OFFLINE_ROWS).is_file():
        with np.load(run_dir / OFFLINE_ROWS) as rows:
            return run_data(dict(rows), run_dir)
    return None


def figures_of(table, selected, results, runs_dir: Path, fig_dir: Path, reading) -> str:
    """Overlay the SMC runs and the first reading's RISE runs of ``table``; markdown links."""
    from ...recording.figures import write_figures
    chosen = [c for c in selected if c.table == table and (c.role == 'smc' or
                                                           c.preset == reading)]
    runs = [(c, recorded_run(runs_dir / c.name)) for c in chosen
            if not results.get(c.name, {}).get('error')]
    runs = [(c, data) for c, data in runs if data is not None]
    if not runs:
        return ''
    labels = [f'{c.role} {c.preset}' + (f' ({c.estimator})' if c.estimator != 'true' else '')
              for c, _ in runs]
    out = fig_dir / table
    if out.exists():
        shutil.rmtree(out)  # run() refused unless --force
    paths = write_figures([data for _, data in runs], out, labels=labels, zoom=ZOOM[table])
    lines = [f"Analogues of the paper's {FIGURE_OF[table]} (`{reading}` and the SMC):", '']
    lines += [f'![{table} {p.stem}](figures/{table}/{p.name})' for p in paths]
    return '\n'.join(lines)


def write_report(doc: Path, selected, results: dict, runs_dir: Path, quick: bool,
                 seconds: float, path: str):
    """Write docs/reproduction.md: tables, figures, findings, sweeps and errata."""
    from .reproduction_text import ERRATA, DISCUSSION, INTRO, RUNS
    doc.parent.mkdir(parents=True, exist_ok=True)
    fig_dir = doc.parent / 'figures'
    fig_dir.mkdir(exist_ok=True)
    parts = [INTRO.format(mode='quick (short runs, fewer readings)' if quick else 'full',
                          path=path, minutes=seconds / 60.0, runs=RUNS[path]),
             f'**Code.** {describe()}.', '']
    titles = {'table3': 'Table 3: scenario 1, +20 % on I0 and m0 (simulation, true state)',
              'table4': 'Table 4: scenario 2, sawtooth and sinusoid (simulation, true state)',
              'table6': 'Table 6: experiment-analog scenario 1 (noise, encoder, '
                        'theta1_hat(0) = 0.16)',
              'table7': 'Table 7: experiment-analog scenario 2 (added mass)'}
    readings = {table: sorted({c.preset for c in selected if c.table == table
                               and c.role.startswith('rise')},
                              key=lambda p: (SIM_READINGS + EXP_READINGS).index(p))
                for table in titles}
    figures = pooled(_figures_of, [(table, selected, results, runs_dir, fig_dir,
                                    readings[table][0]) for table in titles])
    for (table, title), links in zip(titles.items(), figures):
        parts += [f'## {title}', '', comparison(table, results, selected, readings[table]), '',
                  links, '', DISCUSSION[table], '']
    checks = [
        ('RISE beats the SMC on IAE, +20 %', 'table3', 'iae'),
        ('RISE beats the SMC on ISE, +20 %', 'table3', 'ise'),
        ('RISE beats the SMC on IAE, disturbances', 'table4', 'iae'),
        ('RISE beats the SMC on ISE, disturbances', 'table4', 'ise'),
    ]
    parts += ['## Qualitative findings, by reading', '',
              '| finding | reading | holds vs paper-like SMC | holds vs well-tuned SMC |',
              '|---|---|---|---|']
    for label, table, key in checks:
        for reading in SIM_READINGS:
            if not any(c.preset == reading and c.table == table for c in selected):
                continue
            a = finding(results, selected, table, key, ('smc', 'smc-paper-like'),
                        ('rise', reading))
            b = finding(results, selected, table, key, ('smc', 'smc-well-tuned'),
                        ('rise', reading))
            parts.append(f'| {label} | `{reading}` | {_verdict(a)} | {_verdict(b)} |')
    for key in ('e_tau', 'torque_tv'):
        f = finding(results, selected, 'table6', key, ('rise-fd', EXP_READINGS[0]),
                    ('rise-levant', EXP_READINGS[0]))
        parts.append(f'| Levant beats the finite difference on {key} under noise | '
                     f'`{EXP_READINGS[0]}` | {_verdict(f)} | - |')
    parts += ['', '## Sensitivity to the choices the paper leaves open', '',
              'Offline simulator (the same core, without ROS), '
              + ("each sweep's ends, in runs as short as the cases'." if quick
                 else 'full-length runs.'),
              sensitivity(quick), '', ERRATA]
    doc.write_text('\n'.join(parts) + '\n')


def _verdict(result: dict) -> str:
    return {True: 'yes', False: 'NO', None: 'not run'}[result['holds']]


def add_arguments(parser):
    """Declare the flags of ``iwip reproduce``."""
    parser.add_argument('--quick', action='store_true', help='short runs, fewer readings')
    parser.add_argument('--offline', action='store_true',
                        help='run every case in the offline simulator (same core, no ROS)')
    parser.add_argument('--runs', default='runs/reproduce',
                        help='where the runs go (bags; offline, run.npz)')
    parser.add_argument('--doc', default='docs/reproduction.md', help='report to write')
    parser.add_argument('--json-out', metavar='FILE',
                        help='also write all summaries to FILE (what --reuse reads)')
    parser.add_argument('--reuse', action='store_true',
                        help='rewrite the report from the --json-out FILE of an earlier run')
    parser.add_argument('--json', action='store_true',
                        help='print one JSON object: report path, path of the numbers, '
                             'seconds, provenance, runs')
    parser.add_argument('--force', action='store_true',
                        help='replace the runs and figures of an earlier reproduction')


def run(args) -> int:
    """Run the reproduction and write the report."""
    start = time.monotonic()
    selected = cases(args.quick)
    runs_dir, doc = Path(args.runs), Path(args.doc)
    if args.reuse and not (args.json_out and Path(args.json_out).is_file()):
        raise ValueError('--reuse needs the --json-out FILE of an earlier run')
    existing = existing_outputs(selected, runs_dir, doc)
    if args.reuse:  # the runs are read, only the figures are replaced
        existing = [path for path in existing if path.parent != runs_dir]
    if existing and not args.force:
        raise ValueError(f'{existing[0]} exists (and {len(existing) - 1} more outputs of an '
                         'earlier reproduction); give --force to replace them')
    path = PATHS[args.offline]
    if args.reuse:
        saved = json.loads(Path(args.json_out).read_text())
        results, seconds = saved['runs'], saved['seconds']
        path = saved.get('path', PATHS[False])  # files older than --offline: ROS runs
        if args.offline and path != PATHS[True]:
            raise ValueError(f'--offline: the runs of {args.json_out} came from the {path}')
    else:
        results = run_cases(selected, runs_dir, args.quick, args.offline)
        seconds = time.monotonic() - start
    out = {'doc': str(doc), 'path': path, 'seconds': seconds, 'provenance': provenance(),
           'runs': results}
    if args.json_out and not args.reuse:
        Path(args.json_out).write_text(json.dumps(json_ready(out), indent=1))
    write_report(doc, selected, results, runs_dir, args.quick, seconds, path)
    if args.json:
        print(json.dumps(json_ready(out)))
    else:
        print(f'wrote {doc} ({time.monotonic() - start:.0f} s)')
    return 0
