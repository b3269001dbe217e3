"""
``iwip tune``: automatic gain tuning on the offline simulator (core.tuning).

It prints a params file of the best gains (``<kind>_controller: ros__parameters:``, for
``--ros-args --params-file`` or ``iwip experiment --params-file``), the before/after
metrics as comments; ``--json`` prints one JSON object instead.
"""
import dataclasses
import json
import sys

from ..cli import refuse_flags
from ..helpers import progress
from ..helpers.config_files import gain_parameters
from ..helpers.summary import json_ready
from ...core.differentiators import ESTIMATORS
from ...core.presets import KINDS, LEVANT_PRESETS
from ...core.run_description import ESTIMATOR_CHOICES
from ...core.tuning import (BUDGET, DEFAULT_PLANT_DISTRIBUTION, make_problem,
                            make_robust_problem, METRICS, parse_bounds, parse_changes,
                            parse_runs, PLANT_DISTRIBUTIONS, ROBUST_BUDGET, ROBUST_PLANTS,
                            split_list, TUNABLE, tune, tune_robust, TuningResult)
from ...recording.provenance import describe, provenance

SEARCH_DURATION = {'iwip': 5.0, 'tora': 10.0, 'acrobot': 10.0}
"""Default length of the --robust search runs [s]: the TORA's core settles slowly."""


def add_arguments(parser):
    """Declare the flags of ``iwip tune``."""
    parser.add_argument('--controller', choices=sorted(TUNABLE),
                        help="default: the preset's kind, else rise")
    parser.add_argument('--preset', help='start preset (default: ' + ', '.join(
        f'{k.default_preset} for {n}' for n, k in KINDS.items()) + ')')
    parser.add_argument('--scenarios', default='sim1-20',
                        help='comma-separated scenario[:estimator] runs whose scores are '
                             'summed (estimator default: --estimator)')
    parser.add_argument('--gains', help='comma-separated fields to tune (default: all of '
                                        + '; '.join(f'{k}: {", ".join(v)}'
                                                    for k, v in TUNABLE.items()) + ')')
    parser.add_argument('--set', help='field=value,... of the start gains (not torque_limit), '
                                      'e.g. anti_windup=true')
    parser.add_argument('--bounds', help='name=low:high,... overriding the default ranges')
    parser.add_argument('--metric', default='tracking-iae',
                        help=f'one of {", ".join(METRICS)} (default tracking-iae)')
    parser.add_argument('--budget', type=int,
                        help=f'simulations in the search (default {BUDGET}; --robust: gain '
                             f'sets, default {ROBUST_BUDGET})')
    parser.add_argument('--seed', type=int, default=0, help='seed of the simplex rotations')
    parser.add_argument('--estimator', choices=ESTIMATOR_CHOICES,
                        help='"true" (default; levant with --robust) or one of '
                             + ', '.join(ESTIMATORS))
    parser.add_argument('--levant-preset', default='standard', choices=sorted(LEVANT_PRESETS),
                        help='Levant L/lambda preset (default standard)')
    parser.add_argument('--tv-weight', type=float, default=0.0,
                        help='objective += weight * torque total variation (default 0)')
    parser.add_argument('--search-duration', type=float,
                        help="cap on the search runs' length [s] (default: scenario)")
    parser.add_argument('--search-period', type=float,
                        help='control period of the search runs [s] (default: preset)')
    parser.add_argument('--check', help='extra scenario[:estimator] runs, re-checked '
                                        'only, e.g. sim2,exp1:levant')
    parser.add_argument('--robust', action='store_true',
                        help='tune against a distribution of plants on the batch engine: '
                             'mean + mean of the worst decile of the metric, falls penalised')
    parser.add_argument('--plants', type=int, default=ROBUST_PLANTS,
                        help=f'--robust: plants drawn from --dist (default {ROBUST_PLANTS})')
    parser.add_argument('--dist', action='append', metavar='NODE.PARAM=KIND(ARGS)',
                        help='--robust: plant distribution as iwip sweep --dist (default: '
                             + ' '.join(DEFAULT_PLANT_DISTRIBUTION) + '; with --system, '
                             "the system's: core.tuning.PLANT_DISTRIBUTIONS)")
    parser.add_argument('--robust-scenario', default='noisy',
                        help='--robust: base scenario of every plant (default noisy)')
    parser.add_argument('--system', default='iwip', choices=tuple(PLANT_DISTRIBUTIONS),
                        help='the class-I plant (default iwip; tora and acrobot: with --robust, '
                             'their route-A loop and presets, docs/class-one.md)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def _labels(runs) -> list:
    return [f'{name}/{estimator}' for name, estimator in runs]


def _tuned_values(result: TuningResult) -> dict:
    return {n: getattr(result.best, n) for n in result.problem.names}


def _yaml_value(value) -> str:
    """Write a value as YAML of its ROS type: a double always has a point (5.0, not 5)."""
    return str(value).lower() if isinstance(value, bool) else repr(float(value))


def format_result(result: TuningResult) -> str:
    """Format the best gains as a params file, the before/after metrics as comments."""
    p = result.problem
    runs = ','.join(_labels(p.runs))
    start = p.preset + ''.join(f', {n}={v}' for n, v in p.changes)
    lines = [f'# iwip tune: {p.kind} from {start}, {p.metric} over {runs}, '
             f'{len(result.history)} evaluations',
             f'# search objective {result.objective_start:.6g} -> {result.objective_best:.6g}',
             f'# {describe()}',
             f'{p.kind}_controller:', '  ros__parameters:']
    for name, value in gain_parameters(result.best).items():
        mark = '  # tuned' if name in p.names else ''
        lines.append(f'    {name}: {_yaml_value(value)}{mark}')
    lines.append(f"# {'run':<22}{'':>7}{'trk IAE':>10}{'trk ISE':>10}{'th1 IAE':>10}"
                 f"{'E_tau':>9}{'peak':>7}{'TV':>9}  fell")
    for label in result.before:
        for tag, s in (('before', result.before[label]), ('after', result.after[label])):
            m = s['metrics']
            lines.append(f"# {label:<22}{tag:>7}{m['tracking']['iae']:>10.5f}"
                         f"{m['tracking']['ise']:>10.6f}{m['theta1']['iae']:>10.5f}"
                         f"{m['e_tau']:>9.1f}{m['peak_torque']:>7.3f}{m['torque_tv']:>9.2f}"
                         f"  {s['fell']}")
    return '\n'.join(lines)


def format_robust(result) -> str:
    """Format the best gains as YAML, the start/best figures on fresh plants as comments."""
    p = result.problem
    lines = [f'# iwip tune --robust: {p.kind} from {p.preset}, {p.metric}, '
             f'{len(p.plants)} plants, {len(result.history)} evaluations',
             f'# search objective {result.objective_start:.6g} -> {result.objective_best:.6g}',
             f'system: {p.config.system}', f'kind: {p.kind}', 'gains:']
    for name, value in dataclasses.asdict(result.best).items():
        text = str(value).lower() if isinstance(value, bool) else f'{value:.6g}'
        lines.append(f'  {name}: {text}' + ('  # tuned' if name in p.names else ''))
    lines.append(f"# fresh plants {'':>6}{'objective':>12}{'mean':>10}{'worst 10%':>11}"
                 f"{'worst':>10}  falls")
    for tag, r in (('start', result.before), ('best', result.after)):
        lines.append(f"# {tag:<19}{r['objective']:>12.5g}{r['mean']:>10.5f}"
                     f"{r['worst_tail_mean']:>11.5g}{r['worst']:>10.5f}  {r['falls']}")
    return '\n'.join(lines)


def run_robust(args) -> int:
    """``iwip tune --robust``: exit code 0, or 1 if the best gains fall on a fresh plant."""
    if args.system != 'iwip':
        refuse_flags(args, (), {'levant_preset': 'standard', 'robust_scenario': 'noisy'},
                     f'the {args.system} runs its stated loop (docs/class-one.md)')
    problem = make_robust_problem(
        args.controller, args.preset, split_list(args.gains) if args.gains else None,
        parse_bounds(args.bounds), args.estimator or 'levant', args.levant_preset,
        args.robust_scenario, args.search_duration or SEARCH_DURATION[args.system],
        args.plants, tuple(args.dist) if args.dist else None, args.seed, args.metric,
        parse_changes(args.set, args.controller, args.preset, args.system), args.system)
    budget = ROBUST_BUDGET if args.budget is None else args.budget
    result = tune_robust(problem, budget, args.seed, args.seed + 1)
    if args.json:
        json.dump(json_ready({
            'system': args.system, 'controller': problem.kind, 'preset': problem.preset,
            'metric': problem.metric,
            'plants': len(problem.plants), 'evaluations': len(result.history),
            'objective_start': result.objective_start, 'objective_best': result.objective_best,
            'tuned': {n: getattr(result.best, n) for n in problem.names},
            'gains': dataclasses.asdict(result.best), 'before': result.before,
            'after': result.after}), sys.stdout)
        print()
    else:
        print(format_robust(result))
    return 1 if result.after['falls'] else 0


def run(args) -> int:
    """Run ``iwip tune``; exit code 0, or 1 if the best gains fall in a re-check."""
    if args.robust:
        return run_robust(args)
    if args.system != 'iwip':
        raise ValueError('--system tunes on the batch engine: add --robust')
    args.estimator = args.estimator or 'true'
    args.budget = BUDGET if args.budget is None else args.budget
    problem = make_problem(args.controller, args.preset, split_list(args.scenarios),
                           split_list(args.gains) if args.gains else None, args.metric,
                           args.estimator, args.levant_preset, parse_bounds(args.bounds),
                           args.tv_weight, args.search_duration, args.search_period,
                           parse_changes(args.set, args.controller, args.preset))
    checks = parse_runs(split_list(args.check or ''), args.estimator)
    with progress.bar(args.budget, 'tune', unit='sim') as bar:
        result = tune(problem, args.budget, args.seed, checks, on_evaluation=bar.update)
    if args.json:
        out = {'controller': problem.kind, 'preset': problem.preset,
               'changes': dict(problem.changes), 'metric': problem.metric,
               'runs': _labels(problem.runs), 'evaluations': len(result.history),
               'objective_start': result.objective_start,
               'objective_best': result.objective_best, 'tuned': _tuned_values(result),
               'gains': dataclasses.asdict(result.best), 'before': result.before,
               'after': result.after, 'provenance': provenance()}
        json.dump(json_ready(out), sys.stdout, allow_nan=False)
        print()
    else:
        print(format_result(result))
    return 1 if any(s['fell'] for s in result.after.values()) else 0
