"""
``iwip report``: metrics, comparison tables and figures from recorded bags.

For each bag: ISE, IAE, RMSE for both error definitions (tracking e = theta1 - theta1d,
and e = theta1; a TORA's or an acrobot's bag, told by its joint names, tracks q1 -> 0
in both: ``BagData.system``), E_tau, peak torque, torque total variation and settling
time, computed by ``recorded_metrics.bag_metrics`` from ``ground_truth/joint_states``
over an optional window of sim time.
With ``--baseline`` every other bag gets the paper's improvement percentage
100 (baseline - value) / baseline (``metrics.improvement``). ``--json`` prints, ``--csv``
writes the same numbers; ``--figures DIR`` writes the PNGs of ``figures.write_figures``.
The JSON names the code that made the report (``provenance``) and, for each bag of ours,
the code that recorded it (``recorded_by``, from the bag's custom data; null otherwise).
"""
import csv
import json
import math
from pathlib import Path

from ..helpers.summary import json_ready
from ...core.metrics import improvement
from ...recording.bag_read import read_bag
from ...recording.provenance import provenance
from ...recording.recorded_metrics import bag_metrics
from ...recording.switches import answers

ERRORS = (('tracking', 'e = theta1 - theta1d'), ('theta1', 'e = theta1'))
ROUTE_A_ERRORS = (('tracking', 'e = q1 (route A)'), ('theta1', 'e = q1'))
MIXED_ERRORS = (('tracking', 'e = theta1 - theta1d or q1'), ('theta1', 'e = theta1 or q1'))
INDICES = (('rmse', 'RMSE'), ('ise', 'ISE'), ('iae', 'IAE'))
TORQUE = (('e_tau', 'E_tau'), ('peak_torque', 'peak torque [N m]'),
          ('torque_tv', 'torque TV [N m]'))
OTHER = (('settling_time', 'settling time [s]'), ('samples', 'samples'))


def add_arguments(parser) -> None:
    """Arguments of ``iwip report``."""
    parser.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 directories')
    parser.add_argument('--window', nargs=2, type=float, metavar=('T0', 'T1'),
                        help='metrics over T0 <= t <= T1 only (sim time, s)')
    parser.add_argument('--baseline', metavar='BAG',
                        help='bag the improvement percentages refer to (added if not listed)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--csv', metavar='FILE', help='write the numbers as CSV')
    parser.add_argument('--figures', metavar='DIR', help='write PNG figures into DIR')
    parser.add_argument('--zoom', nargs=2, type=float, metavar=('T0', 'T1'),
                        help='zoomed panels over T0..T1 in the figures')


def _window(values, flag: str):
    if values is None:
        return None
    t0, t1 = values
    if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
        raise ValueError(f'{flag} needs finite T0 < T1, got {t0:g} {t1:g}')
    return (t0, t1)


def labels_for(paths) -> list:
    """Short unique names of bag paths: as many trailing components as tell them apart."""
    parts = [Path(p).resolve().parts for p in paths]
    for depth in range(1, max(len(p) for p in parts) + 1):
        labels = ['/'.join(p[-depth:]) for p in parts]
        if len(set(labels)) == len(labels):
            return labels
    return [str(p) for p in paths]


def flat(metrics: dict) -> dict:
    """Flatten a metrics dict to {'tracking.ise': value, ..., 'e_tau': value, ...}."""
    out = {}
    for key, value in metrics.items():
        if isinstance(value, dict):
            out.update({f'{key}.{k}': v for k, v in value.items()})
        else:
            out[key] = value
    return out


def improvements(baseline: dict, metrics: dict) -> dict:
    """Improvement [%] of ``metrics`` over ``baseline`` for every error and torque index."""
    base, this = flat(baseline), flat(metrics)
    keys = [f'{e}.{i}' for e, _ in ERRORS for i, _ in INDICES] + [k for k, _ in TORQUE]
    return {key: improvement(base[key], this[key]) for key in keys}


def build_report(paths, window=None, baseline=None) -> dict:
    """
    Read the bags and compute the report: runs with metrics and improvements.

    ``baseline`` (a path) is put first if it is not among ``paths``. Raises ValueError
    (``bag_format.BagError``) for a bad bag or a window without samples.
    """
    paths = [Path(p) for p in paths]
    if baseline is not None and Path(baseline).resolve() not in [p.resolve() for p in paths]:
        paths.insert(0, Path(baseline))
    labels = labels_for(paths)
    runs, data = [], []
    for path, label in zip(paths, labels):
        bag = read_bag(path)
        metrics = bag_metrics(bag, window)
        if metrics['samples'] == 0:
            raise ValueError(f'{path}: no ground-truth sample in the window '
                             f'[{window[0]:g}, {window[1]:g}] s')
        data.append(bag)
        runs.append({'label': label, 'path': str(path), 'system': bag.system,
                     'storage': bag.storage, 'messages': bag.counts, 'metrics': metrics,
                     'recorded_by': bag.provenance})
        if bag.get('controller_state'):
            runs[-1]['switches'] = _switches(bag)
    base_label = None
    if baseline is not None:
        index = [p.resolve() for p in paths].index(Path(baseline).resolve())
        base_label = labels[index]
        others = sorted({run['system'] for run in runs} - {runs[index]['system']})
        if others:
            raise ValueError(f'--baseline {baseline} is a {runs[index]["system"]} run; the '
                             f'improvements compare runs of one system, not the '
                             f'{", ".join(others)}')
        for run in runs:
            if run['label'] != base_label:
                run['improvement'] = improvements(runs[index]['metrics'], run['metrics'])
    return {'window': list(window) if window else None, 'baseline': base_label,
            'runs': runs, 'provenance': provenance(), 'data': data}


def _switches(bag) -> dict:
    """Return the switches (gap, torque jump) and the metrics of each segment between them."""
    result = answers(bag)
    return {
        'samples': result.samples, 'unanswered': len(result.unanswered),
        'lost': len(result.lost), 'answered_twice': len(result.doubled),
        'switches': [{'t': s.t, 'from': s.source, 'to': s.target, 'gap': s.gap,
                      'jump': s.jump} for s in result.switches],
        'segments': [{'t0': t0, 't1': t1, 'controller': node,
                      'metrics': bag_metrics(bag, (t0, t1))}
                     for t0, t1, node in result.segments]}


def format_switches(report: dict) -> str:
    """Format the switches of each run and the theta1 (q1) indices of each segment."""
    lines = []
    for run in report['runs']:
        sw = run.get('switches')
        if not sw:
            continue
        lines.append(f'{run["label"]}: {len(sw["switches"])} switches; samples without an '
                     f'answer {sw["unanswered"]} ({sw["lost"]} lost before a controller), '
                     f'answered twice {sw["answered_twice"]}')
        lines += [f'  switch at {s["t"]:.3f} s {s["from"]} -> {s["to"]}: gap {s["gap"]} '
                  f'samples, torque jump {s["jump"]:.3g} N m' for s in sw['switches']]
        angle = 'theta1' if run['system'] == 'iwip' else 'q1'
        for seg in sw['segments']:
            m = seg['metrics']['theta1']
            lines.append(f'  segment {seg["t0"]:.3f}-{seg["t1"]:.3f} s {seg["controller"]}: '
                         f'{angle} IAE {_cell(m["iae"])} ISE {_cell(m["ise"])} RMSE '
                         f'{_cell(m["rmse"])}')
    return '\n'.join(lines)


def _cell(value) -> str:
    if isinstance(value, int):
        return str(value)
    return 'nan' if not math.isfinite(value) else f'{value:.4g}'


def format_report(report: dict) -> str:
    """Format the comparison table as text, as the paper's tables (improvement in %)."""
    runs = report['runs']
    window = report['window']
    head = ('whole run' if window is None else f'window [{window[0]:g}, {window[1]:g}] s')
    if report['baseline']:
        head += f'; improvement % vs {report["baseline"]} in parentheses'
    rows = []
    iwip = {run['system'] == 'iwip' for run in runs}
    for error, title in {(True,): ERRORS, (False,): ROUTE_A_ERRORS}.get(tuple(iwip),
                                                                        MIXED_ERRORS):
        rows.append((title, None))
        rows += [(f'  {name}', f'{error}.{key}') for key, name in INDICES]
    rows += [(name, key) for key, name in TORQUE + OTHER]
    table = []
    for name, key in rows:
        cells = []
        for r in runs if key else ():
            text = _cell(flat(r['metrics'])[key])
            if key in r.get('improvement', {}):
                text += f' ({_cell(r["improvement"][key])})'
            cells.append(text)
        table.append((name, cells))
    width = 2 + max([len(r['label']) for r in runs]
                    + [len(cell) for _, cells in table for cell in cells])
    lines = [head, ' ' * 22 + ''.join(f'{r["label"]:>{width}}' for r in runs)]
    lines += [(f'{name:<22}' + ''.join(f'{cell:>{width}}' for cell in cells)).rstrip()
              for name, cells in table]
    return '\n'.join(lines)


def report_json(report: dict) -> str:
    """Dump the report as one JSON object (NaN written as null)."""
    return json.dumps(json_ready({k: v for k, v in report.items() if k != 'data'}))


def write_csv(report: dict, path) -> None:
    """One row a (bag, quantity): label, path, quantity, value, improvement_pct."""
    with open(path, 'w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(('label', 'path', 'quantity', 'value', 'improvement_pct'))
        for r in report['runs']:
            impr = r.get('improvement', {})
            for key, value in flat(r['metrics']).items():
                writer.writerow((r['label'], r['path'], key, repr(value),
                                 repr(impr[key]) if key in impr else ''))


def run(args) -> int:
    """Run ``iwip report``; 0 on success (bad bags raise ValueError: exit 2)."""
    window = _window(args.window, '--window')
    zoom = _window(args.zoom, '--zoom')
    if zoom is not None and not args.figures:
        raise ValueError('--zoom applies to the figures: give --figures DIR too')
    report = build_report(args.bags, window, args.baseline)
    try:
        if args.csv:
            write_csv(report, args.csv)
        written = []
        if args.figures:
            systems = sorted({run['system'] for run in report['runs']})
            if len(systems) > 1:
                raise ValueError(f'--figures draws the runs of one system on common axes; '
                                 f'these are of the {" and the ".join(systems)}')
            from ...recording.figures import write_figures
            written = write_figures(report['data'], args.figures,
                                    [r['label'] for r in report['runs']], zoom)
    except OSError as exc:
        raise ValueError(f'cannot write output: {exc}') from None
    if args.json:
        print(report_json(report))
    else:
        print(format_report(report))
        if any(run.get('switches') for run in report['runs']):
            print(format_switches(report))
        for path in written:
            print(f'written: {path}')
    return 0
