"""
``iwip robustness``: robustness maps of every RISE reading against the SMC baselines.

Then, for the TORA and the acrobot (``--systems``), an uncertainty map on two plant rows and
a region of attraction, RISE against the SMC (CLASS_ONE, docs/class-one.md section 8).

Writes ``docs/robustness.md`` and ``docs/figures/robustness/``. Every run is the loop of
``iwip sim`` (Levant estimator, scenario ``noisy``: 1e-3 rad noise, 4096 counts/rev, 8 s)
on the batch engine, with one or two settings swept (MAPS). A run "stays up and settles"
when it does not fall and |theta1| stays within 0.01 rad from some time on (settling_time
finite). Runs of one controller kind and period go to one batch, cut into chunks.
"""
import os
from pathlib import Path
import time

import numpy as np

from .sweep import execute
from ...core.batch import base_config, class_one_config
from ...core.presets import CONTROLLER_PRESETS, KINDS
from ...core.systems import SYSTEMS
from ...recording.provenance import describe, provenance, ROOT

CONTROLLERS = ('table2-theta0', 'table2-theta0-no-e2', 'table2-tau-u', 'table2-tau-u-e2',
               'table5-theta0', 'table5-tau-u', 'rise-tuned', 'rise-robust',
               'adaptive-rise-nominal', 'adaptive-rise-robust', 'smc-paper-like',
               'smc-well-tuned', 'smc-robust')
MEASURES = (('uncertainty_area', 'parametric-uncertainty region', False),
            ('inner_worst_iae', 'worst tracking IAE inside +-50 %', True),
            ('attraction_area', 'region of attraction', False),
            ('max_noise_at_4096', 'noise tolerance (sigma)', False),
            ('max_sawtooth_up', 'disturbance tolerance', False),
            ('max_period_ms', 'control period tolerance', False),
            ('max_delay_at_1ms', 'actuation delay tolerance', False))
BASELINE = 'smc-robust'     # the robust-tuned SMC adaptive RISE is judged against (issue 20)
DURATION = 8.0
FULL_SCALE = 2.75           # iwip robustness's default grids, those of docs/robustness.md


def _maps(scale: float) -> dict:
    """Return name -> (grids [(param, values)], fixed overrides, description)."""
    def count(n):
        return max(3, int(round(n * scale)))
    return {
        'uncertainty': ([('plant.uncertainty_I0', np.linspace(-0.6, 1.5, count(15))),
                         ('plant.uncertainty_m0', np.linspace(-0.6, 1.5, count(15)))], {},
                        'plant I0 and m0 from -60 % to +150 % (the controllers keep nominal)'),
        'attraction': ([('plant.theta0', np.linspace(-0.8, 0.8, count(17))),
                        ('plant.theta1_dot0', np.linspace(-3.0, 3.0, count(13)))], {},
                       'initial theta1(0) [rad] x theta1_dot(0) [rad/s], the estimate '
                       'starting at the first sample'),
        'sensor': ([('plant.noise_std', np.array([0.0, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2])),
                    ('plant.encoder_cpr', np.array([0, 256, 1024, 4096, 16384]))], {},
                   'noise sigma [rad] x encoder counts/rev (0: none)'),
        'disturbance': ([('plant.sawtooth_amplitude', np.linspace(0.0, 3.0, count(13)))],
                        {'plant.sawtooth_start': 1.0, 'plant.sawtooth_duration': 3.0,
                         'plant.sine_offset': 0.15, 'plant.sine_amplitude': 0.1,
                         'plant.sine_start': 4.5, 'plant.sine_end': 7.5},
                        'scenario 2 moved into 8 s: a sawtooth of the swept amplitude [N m] '
                        '(1 s period) on [1, 4) s, then 0.1 sin(15 t) + 0.15 N m on [4.5, 7.5) s'),
        'timing': ([('plant.rate', 1000.0 / np.arange(1, 11)),
                    ('plant.actuation_delay', np.arange(0, 6))], {},
                   'control period 1 to 10 ms (plant.rate = 1000/k Hz) x actuation delay '
                   '0 to 5 periods'),
    }


CLASS_ONE = {
    'tora': ((('plant.k', 0.5, 2.0), ('plant.m', 0.5, 2.0)),
             (('plant.theta0', -0.09, 0.09), ('plant.theta1_dot0', -1.0, 1.0)),
             'the spring k and the proof mass m from 0.5 to 2 x nominal',
             'cart q1(0) [m] x q1_dot(0) [m/s]', 20.0),
    'acrobot': ((('plant.lc2', 0.8, 1.2), ('plant.m2', 0.5, 1.5)),
                (('plant.theta0', -0.1, 0.1), ('plant.theta1_dot0', -0.5, 0.5)),
                "link 2's centre of mass lc2 from 0.8 to 1.2 x, its mass m2 from 0.5 to 1.5 x",
                'shoulder q1(0) [rad] x q1_dot(0) [rad/s]', 10.0),
}
"""Per system: the uncertainty map's two plant rows as factors of nominal (the controllers
keep their model_* rows), the attraction map's start box, what each sweeps, and the run
length [s] (the TORA's lightly damped core, zeta 0.13, settles slowly)."""


def class_one_maps(system: str, scale: float) -> dict:
    """Return name -> (grids, fixed, description) of a TORA or acrobot section."""
    def count(n):
        return max(3, int(round(n * scale)))
    uncertain, start, u_text, a_text, _ = CLASS_ONE[system]
    nominal = class_one_config(system).values
    return {
        'uncertainty': ([(name, nominal[name] * np.linspace(lo, hi, count(15)))
                         for name, lo, hi in uncertain], {}, u_text),
        'attraction': ([(name, np.linspace(lo, hi, n))
                        for (name, lo, hi), n in zip(start, (count(17), count(13)))], {},
                       a_text),
    }


def class_one_pairs(system: str) -> tuple:
    """
    Return the (RISE, SMC) preset pairs of a system's section, each compared with the other.

    Its hand-picked presets, then those ``iwip tune --robust`` found (``<preset>-robust``)
    when it has both.
    """
    picked = SYSTEMS[system].regulation.presets
    pairs = [(picked['rise'], picked['smc'])]
    tuned = tuple(f'{name}-robust' for name in pairs[0])
    if all(name in CONTROLLER_PRESETS for name in tuned):
        pairs.append(tuned)
    return tuple(pairs)


def class_one_presets(system: str) -> tuple:
    """Return the (kind, preset) of every preset of :func:`class_one_pairs`, in its order."""
    return tuple((kind, name) for pair in class_one_pairs(system)
                 for kind, name in zip(('rise', 'smc'), pair))


def run_class_one(systems, scale=FULL_SCALE, workers=None, scheduler=None,
                  progress=True) -> dict:
    """Return system -> (maps, {(preset, map): result columns}) of class_one_presets."""
    out = {}
    for system in systems:
        maps, results = class_one_maps(system, scale), {}
        for kind, preset in class_one_presets(system):
            config = class_one_config(system, kind, duration=CLASS_ONE[system][4],
                                      preset=preset)
            runs, labels = [], []
            for map_name, (grids, fixed, _) in maps.items():
                for point in _cross(grids):
                    runs.append({**fixed, **point})
                    labels.append(map_name)
            columns = execute(config, runs, None, workers, scheduler, progress)
            labels = np.array(labels)
            for map_name in maps:
                results[(preset, map_name)] = {n: v[labels == map_name]
                                               for n, v in columns.items()}
        out[system] = (maps, results)
    return out


def class_one_section(system: str, maps: dict, results: dict, directory: Path,
                      doc: Path) -> list:
    """Return the markdown lines of a system's section; write its figure into directory."""
    pairs = class_one_presets(system)
    names = [name for _, name in pairs]
    unit = 'm' if system == 'tora' else 'rad'
    band = SYSTEMS[system].regulation.settling_band
    runs = sum(r['fell'].size for r in results.values())
    lines = [f'## The {system}', '',
             f'{runs} runs of route A (docs/class-one.md), RISE against the SMC: the '
             f'hand-picked presets (`{names[0]}`, `{names[1]}`), then those `iwip tune '
             f'--robust` found ({", ".join(f"`{n}`" for n in names[2:]) or "none"}); all '
             "with the Levant differentiator on q1 and the system's sensor noise "
             f"({class_one_config(system).values['plant.noise_std']:g}),"
             f' {CLASS_ONE[system][4]:g} s. A run is **regulated** when it does not fall '
             f'(|q1| <= {SYSTEMS[system].fall_limit:g} {unit}) and |q1| stays within '
             f'{band:g} {unit} from some time on.', '',
             '| map | preset | up / regulated | median q1 IAE of those |', '|---|---|---|---|']
    verdicts = []
    for map_name, (grids, _, text) in maps.items():
        ok = {name: ok_of(results[(name, map_name)]) for name in names}
        for name in names:
            iae = results[(name, map_name)]['theta1_iae'][ok[name]]
            up = ~results[(name, map_name)]['fell']
            lines.append(f'| {map_name}: {text} | `{name}` | {int(up.sum())} / '
                         f'{int(ok[name].sum())} of {ok[name].size} ({100 * ok[name].mean():.0f}'
                         f' %) | {_fmt(float(np.median(iae)) if iae.size else np.nan)} |')
        for rise, smc in class_one_pairs(system):
            a, b = float(ok[rise].mean()), float(ok[smc].mean())
            verdicts.append(f'- {map_name}, `{rise}` against `{smc}`: RISE regulates '
                            f'{100 * a:.0f} % of the grid, the SMC {100 * b:.0f} %: '
                            f'{_verdict(a, b, False, "RISE", "the SMC")}.')
    path = _class_one_figure(system, maps, results, names, directory, unit)
    lines += ['', *verdicts, '', f'![{system}]({path.relative_to(doc.parent).as_posix()})',
              '']
    return lines


def _class_one_figure(system, maps, results, names, directory: Path, unit: str) -> Path:
    """One panel a (map, preset): log10 of q1's IAE where regulated."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ...recording.figures import STYLE
    directory.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(4.5 * len(names), 6.0), layout='constrained')
        FigureCanvasAgg(fig)
        axes = fig.subplots(len(maps), len(names), squeeze=False)
        for row, (map_name, (grids, _, text)) in zip(axes, maps.items()):
            (xn, x), (yn, y) = grids
            for ax, name in zip(row, names):
                r = results[(name, map_name)]
                value = np.where(ok_of(r), np.log10(np.maximum(r['theta1_iae'], 1e-9)),
                                 np.nan).reshape(len(x), len(y)).T
                mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(value), shading='nearest',
                                     cmap='viridis')
                ax.set_facecolor('0.8')
                ax.set_title(f'{map_name}, {name}: {int(ok_of(r).sum())}/{r["fell"].size} '
                             'regulated', fontsize=8)
                ax.set_xlabel(xn, fontsize=7)
                ax.set_ylabel(yn, fontsize=7)
                fig.colorbar(mesh, ax=ax, label=f'log10 q1 IAE [{unit} s]')
        fig.suptitle(f'the {system}: grey = fell or not regulated', fontsize=9)
        path = directory / f'{system}.png'
        fig.savefig(path, dpi=100)
    return path


def _cross(grids):
    mesh = np.meshgrid(*[v for _, v in grids], indexing='ij')
    return [{name: float(m.flat[i]) for (name, _), m in zip(grids, mesh)}
            for i in range(mesh[0].size)]


def plan(controllers, maps) -> list:
    """Group the runs by kind and period: (config, runs, labels [(preset, map)])."""
    groups = {}
    for name in controllers:
        preset = CONTROLLER_PRESETS[name]
        key = (preset.kind, preset.period)
        if key not in groups:
            groups[key] = (base_config(preset=name, estimator='levant', scenario_name='noisy',
                                       duration=DURATION), [], [])
        config, runs, labels = groups[key]
        node = config.controller_node
        gains = {f'{node}.{f}': getattr(preset.gains, f) for f in
                 KINDS[preset.kind].gains.__dataclass_fields__}
        gains['plant.torque_limit'] = preset.gains.torque_limit
        for map_name, (grids, fixed, _) in maps.items():
            for point in _cross(grids):
                runs.append({**gains, **fixed, **point})
                labels.append((name, map_name))
    return list(groups.values())


def run_maps(controllers=CONTROLLERS, scale=FULL_SCALE, workers=None, scheduler=None,
             progress=True) -> dict:
    """(preset, map) -> result columns, in grid order; with the wall time of the batches."""
    maps = _maps(scale)
    out = {}
    for config, runs, labels in plan(controllers, maps):
        results = execute(config, runs, None, workers, scheduler, progress)
        labels = np.array([f'{p}|{m}' for p, m in labels])
        for key in dict.fromkeys(labels):
            pick = labels == key
            out[tuple(key.split('|'))] = {n: v[pick] for n, v in results.items()}
    return out, maps


def ok_of(r: dict) -> np.ndarray:
    """Stays up and settles: not fallen and a finite settling time."""
    return ~r['fell'] & np.isfinite(r['settling_time'])


def _fmt(value, spec='.3g'):
    return '-' if value is None or not np.isfinite(value) else format(value, spec)


def analyse(results: dict, maps: dict, controllers) -> dict:
    """Return the numbers of the report, per controller."""
    rows = {}
    for name in controllers:
        row = {}
        (gi, di), (gm, dm) = maps['uncertainty'][0]
        r = results[(name, 'uncertainty')]
        ok = ok_of(r)
        row['uncertainty_area'] = float(ok.mean() * np.ptp(di) * np.ptp(dm))
        row['uncertainty_fraction'] = float(ok.mean())
        pts = _cross(maps['uncertainty'][0])
        inner = np.array([abs(p[gi]) <= 0.5 + 1e-9 and abs(p[gm]) <= 0.5 + 1e-9 for p in pts])
        row['inner_falls'] = int(r['fell'][inner].sum())
        row['inner_unsettled'] = int((~ok[inner]).sum())
        row['inner_worst_iae'] = float(np.max(np.where(r['fell'][inner], np.inf,
                                                       r['tracking_iae'][inner])))
        (_, t0), (_, w0) = maps['attraction'][0]
        r = results[(name, 'attraction')]
        row['attraction_area'] = float(ok_of(r).mean() * np.ptp(t0) * np.ptp(w0))
        r = results[(name, 'sensor')]
        pts = _cross(maps['sensor'][0])
        okc = ok_of(r)
        at4096 = [p['plant.noise_std'] for p, o in zip(pts, okc)
                  if o and p['plant.encoder_cpr'] == 4096]
        row['max_noise_at_4096'] = max(at4096) if at4096 else np.nan
        coarse = [p['plant.encoder_cpr'] for p, o in zip(pts, okc)
                  if o and p['plant.noise_std'] == 1e-3 and p['plant.encoder_cpr'] > 0]
        row['coarsest_cpr_at_1e-3'] = min(coarse) if coarse else np.nan
        row['sensor_ok'] = f'{int(okc.sum())}/{okc.size}'
        r = results[(name, 'disturbance')]
        amps = maps['disturbance'][0][0][1]
        up = amps[~r['fell']]
        row['max_sawtooth_up'] = float(up.max()) if up.size else np.nan
        row['max_sawtooth_settle'] = float(amps[ok_of(r)].max()) if ok_of(r).any() else np.nan
        r = results[(name, 'timing')]
        pts = _cross(maps['timing'][0])
        okt = ok_of(r)
        periods = [1.0 / p['plant.rate'] for p, o in zip(pts, okt)
                   if o and p['plant.actuation_delay'] == 0]
        row['max_period_ms'] = 1e3 * max(periods) if periods else np.nan
        delays = [p['plant.actuation_delay'] for p, o in zip(pts, okt)
                  if o and abs(p['plant.rate'] - 1000.0) < 1e-9]
        row['max_delay_at_1ms'] = max(delays) if delays else np.nan
        row['timing_ok'] = f'{int(okt.sum())}/{okt.size}'
        rows[name] = row
    return rows


def figures(results, maps, controllers, directory: Path) -> list:
    """One figure a map: a panel a controller (heatmaps), or curves for the 1-D map."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ...recording.figures import STYLE
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for map_name, (grids, _, text) in maps.items():
        with matplotlib.rc_context(STYLE):
            if len(grids) == 1:
                fig = Figure(figsize=(7.0, 4.0), layout='constrained')
                FigureCanvasAgg(fig)
                ax = fig.subplots()
                x = grids[0][1]
                for name in controllers:
                    r = results[(name, map_name)]
                    ax.plot(x, np.where(r['fell'], np.nan, r['tracking_iae']), marker='.',
                            label=name)
                ax.set_yscale('log')
                ax.set_xlabel(grids[0][0] + ' [N m]')
                ax.set_ylabel('tracking IAE [rad s] (gaps: fell)')
                ax.legend(fontsize=7, ncol=2)
            else:
                (xn, x), (yn, y) = grids
                cols = 4
                rows = -(-len(controllers) // cols)
                fig = Figure(figsize=(10.0, 2.4 * rows + 0.4), layout='constrained')
                FigureCanvasAgg(fig)
                axes = fig.subplots(rows, cols, squeeze=False).ravel()
                ix = np.arange(len(x)) if map_name in ('sensor', 'timing') else x
                iy = np.arange(len(y)) if map_name in ('sensor', 'timing') else y
                for ax, name in zip(axes, controllers):
                    r = results[(name, map_name)]
                    value = np.where(ok_of(r), np.log10(np.maximum(r['tracking_iae'], 1e-6)),
                                     np.nan).reshape(len(x), len(y)).T
                    mesh = ax.pcolormesh(ix, iy, np.ma.masked_invalid(value),
                                         shading='nearest', cmap='viridis', vmin=-3, vmax=1)
                    ax.set_facecolor('0.8')
                    ax.set_title(f'{name}: {int(ok_of(r).sum())}/{r["fell"].size} ok',
                                 fontsize=8)
                    if map_name in ('sensor', 'timing'):
                        ax.set_xticks(ix[::2], [f'{v:.2g}' for v in x[::2]], fontsize=6)
                        ax.set_yticks(iy, [f'{v:g}' for v in y], fontsize=6)
                    ax.set_xlabel(xn, fontsize=7)
                    ax.set_ylabel(yn, fontsize=7)
                for ax in axes[len(controllers):]:
                    ax.set_visible(False)
                fig.colorbar(mesh, ax=axes.tolist(),
                             label='log10 tracking IAE [rad s] (grey: fell or did not settle)')
            fig.suptitle(f'{map_name}: {text}', fontsize=9)
            path = directory / f'{map_name}.png'
            fig.savefig(path, dpi=100)
            paths.append(path)
    return paths


def _verdict(a: float, b: float, low: bool, a_name: str, b_name: str) -> str:
    """Say which of two values is better (``low``: the smaller; inf: a fall, the worst)."""
    if np.isnan(a) or np.isnan(b):
        return 'not comparable'
    if a == b:
        return 'a tie'
    return f'{a_name} is ahead' if (a < b) == low else f'{b_name} is ahead'


def document(rows, maps, controllers, wall, scale, prov, figure_paths, doc: Path,
             load, class_one=()) -> str:
    """
    Return the markdown of docs/robustness.md; ``load``: load averages before, after.

    ``class_one``: the markdown lines of the TORA's and the acrobot's sections.
    """
    rel = [p.relative_to(doc.parent) for p in figure_paths]
    n_runs = sum(int(np.prod([len(v) for _, v in grids])) for grids, _, _ in maps.values())
    rise = [c for c in controllers if CONTROLLER_PRESETS[c].kind == 'rise']
    smc = [c for c in controllers if CONTROLLER_PRESETS[c].kind == 'smc']

    def best(key, names, low=False):
        vals = {n: rows[n][key] for n in names if np.isfinite(rows[n][key])}
        if not vals:
            return '-', np.nan
        name = (min if low else max)(vals, key=vals.get)
        return name, vals[name]

    lines = [
        '# Robustness maps: RISE readings against the sliding-mode baselines', '',
        'Generated by `iwip robustness` (tools/workflows/robustness.py); do not edit by hand.', '',
        f'Code: {describe(prov)}.', '',
        '## Set-up', '',
        f'Every run is the closed loop of `iwip sim` on the batch engine (core/batch.py, '
        'proved equal to the scalar one by test/test_batch.py): Levant estimator (implicit, '
        "preset 'standard'), scenario `noisy` (1e-3 rad noise and a 4096 counts/rev encoder "
        f'unless swept), {DURATION:g} s, each preset at its own control period and torque '
        'limit. A run **stays up and settles** when it does not fall (|theta1| <= 1 rad) and '
        '|theta1| stays within 0.01 rad from some time on. Controllers keep the nominal model.',
        '',
        f'{len(controllers)} controllers x {n_runs} runs = {len(controllers) * n_runs} runs '
        f"(grid scale {scale:g}), and the runs of the other systems' sections below, in "
        f'{wall:.0f} s of wall time on {os.cpu_count()} cores (load average {load[0]} before, '
        f'{load[1]} after).', '',
        '| map | what is swept | grid |', '|---|---|---|']
    for name, (grids, _, text) in maps.items():
        lines.append(f'| {name} | {text} | ' + ' x '.join(
            f'{len(v)} values of `{n}` in [{v.min():g}, {v.max():g}]' for n, v in grids) + ' |')
    lines += ['', '## Numbers', '',
              '| controller | region dI0 x dm0 (area, fraction) | inside +-50 %: falls / '
              'unsettled / worst IAE | region of attraction [rad x rad/s] | max sigma at 4096 '
              'cpr | coarsest cpr at 1e-3 | sensor ok | max sawtooth, up / settled [N m] | '
              'max period, no delay [ms] | max delay at 1 ms | timing ok |',
              '|---|---|---|---|---|---|---|---|---|---|---|']
    for name in controllers:
        r = rows[name]
        lines.append(
            f"| {name} | {r['uncertainty_area']:.2f} ({100 * r['uncertainty_fraction']:.0f} %) "
            f"| {r['inner_falls']} / {r['inner_unsettled']} / {_fmt(r['inner_worst_iae'])} "
            f"| {r['attraction_area']:.2f} | {_fmt(r['max_noise_at_4096'])} "
            f"| {_fmt(r['coarsest_cpr_at_1e-3'], '.0f')} | {r['sensor_ok']} "
            f"| {_fmt(r['max_sawtooth_up'])} / {_fmt(r['max_sawtooth_settle'])} "
            f"| {_fmt(r['max_period_ms'])} | {_fmt(r['max_delay_at_1ms'], '.0f')} "
            f"| {r['timing_ok']} |")
    lines += ['', 'Areas are the fraction of grid points that stay up and settle times the box: '
              'the uncertainty box is 2.1 x 2.1 = 4.41 (fractions squared), the attraction box '
              '1.6 rad x 6 rad/s = 9.6 rad^2/s. Maxima at the end of a range (10 ms, 5 periods, '
              '3 N m, 0.03 rad) mean "at least". "inside +-50 %" is the stated set '
              '|dI0|, |dm0| <= 0.5 '
              'of the grid; worst IAE is the largest tracking IAE there (- if a run fell).', '']
    lines += ['## What it says about the robustness claim', '']
    for key, label, low in MEASURES:
        if key == 'inner_worst_iae':
            continue                # in the worst-case line below
        rn, rv = best(key, rise, low)
        sn, sv = best(key, smc, low)
        lines.append(f'- {label}: best RISE reading {rn} {_fmt(rv)}, best SMC {sn} {_fmt(sv)}: '
                     f'{_verdict(rv, sv, low, "RISE", "SMC")}.')
    worst = {n: rows[n]['inner_worst_iae'] for n in controllers}
    safe = [n for n in controllers if rows[n]['inner_falls'] == 0]
    lines += [
        '', '- Worst case inside the stated set |dI0|, |dm0| <= 50 %: ' + ', '.join(
            f'{n} {_fmt(worst[n])}' for n in controllers) + ' (tracking IAE [rad s]; -: '
        'a run fell). Never falls there: ' + (', '.join(safe) if safe else 'none') + '.', '',
        'The paper claims that RISE keeps the pendulum up under parametric uncertainty and '
        'disturbances where the SMC does worse. The maps above test that claim against two '
        'baselines: the paper-like SMC (slow surface, 1.2 N m) and SMC tuned under the same '
        '5 N m limit. Read the line of each map: where the best SMC row is ahead, the claim '
        'does not hold against a tuned baseline under these conditions (noise, encoder, '
        'torque limit); where a RISE row is ahead, it holds for that reading of the gains '
        'only. The readings of Table 2 with tau = u need a 0.2 ms period and hundreds of N m; '
        'the Table 5 readings fall or limit-cycle, as paper-notes.md found.', '']
    adaptive = [c for c in controllers if CONTROLLER_PRESETS[c].kind == 'adaptive_rise']
    if adaptive and BASELINE in controllers:
        lines += ['## Adaptive RISE against the robust-tuned SMC', '',
                  f'Each measure of the best adaptive RISE row ({", ".join(adaptive)}; '
                  f'docs/adaptive-rise.md) against `{BASELINE}` and the best fixed-gain RISE '
                  'reading:', '']
        for key, label, low in MEASURES:
            an, av = best(key, adaptive, low)
            bv = rows[BASELINE][key]
            rn, rv = best(key, rise, low)
            lines.append(f'- {label}: {an} {_fmt(av)}, {BASELINE} {_fmt(bv)} '
                         f'({_verdict(av, bv, low, "adaptive RISE", BASELINE)}), best fixed '
                         f'RISE {rn} {_fmt(rv)} ({_verdict(av, rv, low, "adaptive", "fixed")}).')
        lines.append('')
    lines += list(class_one)
    lines += ['## Figures', '']
    for path in rel:
        lines.append(f'![{path.stem}]({path.as_posix()})')
        lines.append('')
    flag = '' if scale == FULL_SCALE else f' --scale {scale:g}'
    lines += [f'Reproduce: `scripts/with-ros python -m iwip_rise_ros robustness{flag}` '
              '(`--workers 2` for a local Dask cluster).', '']
    return '\n'.join(lines)


def add_arguments(parser):
    """Declare the flags of ``iwip robustness``."""
    parser.add_argument('--out', default=str(ROOT / 'docs' / 'robustness.md'),
                        help='markdown file (figures go to figures/robustness/ beside it)')
    parser.add_argument('--scale', type=float, default=FULL_SCALE,
                        help=f'grid resolution factor (default {FULL_SCALE:g}: 41 x 41 '
                             'uncertainty, 47 x 36 attraction, 36 amplitudes; 1: 15 x 15, '
                             '17 x 13, 13)')
    parser.add_argument('--controllers', help='comma-separated presets (default: all of '
                                              + ', '.join(CONTROLLERS) + ')')
    parser.add_argument('--systems', default='tora,acrobot',
                        help='comma-separated class-I systems with a section of their own '
                             '(default tora,acrobot; empty: none)')
    parser.add_argument('--workers', type=int, help='local Dask cluster of N workers')
    parser.add_argument('--scheduler', help='Dask cluster tcp://HOST:PORT')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def _load_average() -> str:
    """Return the 1, 5 and 15 minute load averages, as the document states them."""
    return ' '.join(f'{v:.2f}' for v in os.getloadavg())


def run(args) -> int:
    """Run ``iwip robustness``; write the document and its figures."""
    controllers = tuple(c.strip() for c in args.controllers.split(',')) if args.controllers \
        else CONTROLLERS
    unknown = [c for c in controllers if c not in CONTROLLER_PRESETS]
    if unknown:
        raise ValueError(f'unknown presets {unknown}; choose from {sorted(CONTROLLER_PRESETS)}')
    if not (0.1 <= args.scale <= 10.0):
        raise ValueError(f'--scale must be in [0.1, 10], got {args.scale}')
    systems = tuple(name.strip() for name in args.systems.split(',') if name.strip())
    unknown = [name for name in systems if name not in CLASS_ONE]
    if unknown:
        raise ValueError(f'--systems: unknown {unknown}; choose from {", ".join(CLASS_ONE)}')
    doc = Path(args.out)
    prov = provenance()          # before the figures make the tree dirty
    load = [_load_average()]
    start = time.perf_counter()
    results, maps = run_maps(controllers, args.scale, args.workers, args.scheduler,
                             not args.no_progress)
    others = run_class_one(systems, args.scale, args.workers, args.scheduler,
                           not args.no_progress)
    wall = time.perf_counter() - start
    load.append(_load_average())
    rows = analyse(results, maps, controllers)
    directory = doc.parent / 'figures' / 'robustness'
    paths = figures(results, maps, controllers, directory)
    sections = [line for system, (m, r) in others.items()
                for line in class_one_section(system, m, r, directory, doc)]
    doc.write_text(document(rows, maps, controllers, wall, args.scale, prov, paths, doc, load,
                            sections))
    print(f'wrote {doc} and {len(paths)} figures ({wall:.0f} s)')
    return 0
