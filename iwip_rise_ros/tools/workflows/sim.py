"""
``iwip sim``: the offline closed loop (plant, sensor, estimator, controller) without ROS.

``--system tora|acrobot`` runs that system's RISE or SMC + Levant loop
(run_description.class_one_loop: the nodes' objects); ``--controller none`` integrates the
unforced plant of ``--system`` (iwip, tora, acrobot): a drop test, a check of the model
anyone can make.
"""
import csv
import json
import sys

from ..cli import (add_run_arguments, class_one_flags, class_one_run_length, describe_from_args,
                   IWIP_FLAGS, refuse_flags)
from ..helpers.summary import format_table, json_ready, regulation_text
from ...core.run_description import class_one_loop, parse_override
from ...core.simulation import CSV_COLUMNS, run_closed_loop, simulate_with_result
from ...core.systems import regulation_summary, STATE, SYSTEMS, UNFORCED_COLUMNS, unforced_run
from ...recording.provenance import provenance

_CONTROLLED_FLAGS = ('preset', 'noise_std', 'actuation_delay') + IWIP_FLAGS
_CONTROLLED_DEFAULTS = {'estimator': 'levant', 'seed': 0, 'levant_preset': 'standard',
                        'scenario': 'nominal'}
"""Those of any controlled run: not for --controller none."""


def add_arguments(parser):
    """Declare the flags of ``iwip sim``."""
    add_run_arguments(parser, unforced=True)
    parser.add_argument('--system', default='iwip', choices=tuple(SYSTEMS),
                        help='the class-I plant (default iwip; tora and acrobot: their RISE or '
                             'SMC + Levant loop, or --controller none; docs/class-one.md)')
    parser.add_argument('--initial', nargs=4, type=float,
                        metavar=('Q1', 'Q1_DOT', 'Q2', 'Q2_DOT'),
                        help='the initial state of --controller none or of a tora or acrobot run '
                             "(default: the system's, docs/class-one.md)")
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--csv', metavar='FILE', help='write one row per control period')


def run(args) -> int:
    """Run ``iwip sim``; exit code 0, or 1 if a controlled pendulum fell."""
    csv_file = None
    if args.csv:
        try:
            csv_file = open(args.csv, 'w', newline='')
        except OSError as exc:
            raise ValueError(f'--csv {args.csv}: {exc.strerror}') from None
    if args.controller == 'none':
        return _run_unforced(args, csv_file)
    if args.system != 'iwip':
        return _run_regulation(args, csv_file)
    if args.initial is not None:
        raise ValueError('--initial: only with --controller none (a controlled run starts '
                         "at --theta0 or its scenario's)")
    result, out = simulate_with_result(describe_from_args(args))
    if csv_file:
        _write_csv(csv_file, CSV_COLUMNS, result.columns)
    _emit(args, out, lambda: format_table(out))
    return 1 if result.fell else 0


def _emit(args, out: dict, text):
    """Print ``out`` as one JSON object with the provenance under --json, else ``text()``."""
    if args.json:
        out['provenance'] = provenance()
        json.dump(json_ready(out), sys.stdout)
        print()
    else:
        print(text())


def _write_csv(handle, names, columns):
    """Write ``columns`` (name -> array) as rows of ``names`` into the open file ``handle``."""
    with handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        rows = zip(*(columns[name] for name in names))
        writer.writerows([f'{v:.10g}' for v in row] for row in rows)


def _run_regulation(args, csv_file) -> int:
    """``iwip sim --system tora|acrobot``: its route-A loop; exit code 1 if it fell."""
    plant_system = SYSTEMS[args.system]
    flags = class_one_flags(args, 'nominal')
    kind, duration, period = flags['kind'], flags['duration'], flags['period']
    plant, estimator, controller = class_one_loop(args.system, initial=args.initial, **flags)
    result = run_closed_loop(plant, estimator, controller, duration, period)
    c = result.columns
    if csv_file:
        names = tuple(name.replace('theta', 'q') for name in CSV_COLUMNS)
        _write_csv(csv_file, names, {new: c[old] for new, old in zip(names, CSV_COLUMNS)})
    out = {'system': plant_system.name, 'controller': kind,
           'preset': args.preset or plant_system.regulation.presets[kind],
           'estimator': args.estimator,
           'joints': list(plant_system.joints), 'duration': duration, 'period': period,
           **regulation_summary(c, period, result.fell)}
    _emit(args, out, lambda: regulation_text(out))
    return 1 if result.fell else 0


def _run_unforced(args, csv_file) -> int:
    """``iwip sim --controller none``: the drop test of ``--system``; exit code 0."""
    refuse_flags(args, _CONTROLLED_FLAGS, _CONTROLLED_DEFAULTS,
                 '--controller none integrates the bare plant')
    plant = SYSTEMS[args.system]
    overrides = {}
    for text in args.overrides:
        node, name, value = parse_override(text)
        if node not in ('', 'plant'):
            raise ValueError(f"-p {text}: --controller none has only the plant's physical "
                             'parameters')
        overrides[name] = value
    values = plant.values(overrides)
    duration, period = class_one_run_length(args)
    initial = plant.initial if args.initial is None else tuple(args.initial)
    result = unforced_run(plant, plant.params(overrides), initial, duration, period)
    columns = result['columns']
    if csv_file:
        _write_csv(csv_file, UNFORCED_COLUMNS, columns)
    names = tuple(STATE)
    out = {'system': plant.name, 'controller': 'none', 'joints': list(plant.joints),
           'coordinates': list(plant.coordinates), 'parameters': values,
           'duration': duration, 'period': period, 'fell': result['fell'],
           'fall_limit': plant.fall_limit,
           'fall_time': float(columns['t'][-1]) if result['fell'] else None,
           'energy_drift': result['energy_drift'],
           'initial': dict(zip(names, initial)),
           'final': {name: float(columns[name][-1]) for name in names}}
    fall = f"fell at {out['fall_time']:.3f} s (|q1| > {plant.fall_limit:g})" \
        if out['fell'] else 'did not fall'
    final = ', '.join(f'{name} {value:.4g}' for name, value in out['final'].items())
    _emit(args, out, lambda: (
        f'{plant.name} unforced ({plant.joints[0]} q1: {plant.coordinates[0]}; '
        f'{plant.joints[1]} q2: {plant.coordinates[1]}), {duration:g} s at '
        f'{period * 1e3:g} ms: {fall}\nenergy drift {out["energy_drift"]:.2e} '
        f'(relative)\nfinal {final}'))
    return 0
