"""``iwip sim``: the offline closed loop (plant, sensor, estimator, controller) without ROS."""
import csv
import json
import sys

from .summary import format_table, json_ready
from ..core.controllers import RiseController
from ..core.differentiators import ESTIMATORS
from ..core.simulation import build_run, CONTROLLERS, CSV_COLUMNS, run_closed_loop, run_summary
from ..recording.provenance import provenance


def add_run_arguments(parser):
    """Declare the flags that set up a run (shared with ``iwip sweep``)."""
    parser.add_argument('--controller', choices=sorted(CONTROLLERS),
                        help="default: the preset's kind, else rise")
    parser.add_argument('--estimator', default='levant', choices=ESTIMATORS + ('true',),
                        help='velocity estimator; "true" feeds the true state (default levant)')
    parser.add_argument('--preset', help='controller preset (default: table2-theta0 for rise, '
                                         'smc-paper-like for smc)')
    parser.add_argument('--levant-preset', default='standard', help='Levant L/lambda preset')
    parser.add_argument('--scenario', default='nominal', help='scenario name (scenarios.py)')
    parser.add_argument('--duration', type=float, help='run length [s] (default: scenario)')
    parser.add_argument('--period', type=float, help='control period [s] (default: preset)')
    parser.add_argument('--noise-std', type=float, help='angle noise std [rad]')
    parser.add_argument('--encoder-cpr', type=int, help='encoder counts per revolution')
    parser.add_argument('--uncertainty', type=float, help='plant I0 and m0 error, fraction')
    parser.add_argument('--uncertainty-I0', type=float, dest='uncertainty_I0',
                        help='plant I0 error added to --uncertainty, fraction')
    parser.add_argument('--uncertainty-m0', type=float, dest='uncertainty_m0',
                        help='plant m0 error added to --uncertainty, fraction')
    parser.add_argument('--actuation-delay', type=int,
                        help='whole control periods between command and torque (default 0)')
    parser.add_argument('--theta0', type=float, help='initial pendulum angle [rad]')
    parser.add_argument('--seed', type=int, default=0, help='noise seed')


def add_arguments(parser):
    """Declare the flags of ``iwip sim``."""
    add_run_arguments(parser)
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--csv', metavar='FILE', help='write one row per control period')


SCENARIO_FLAGS = ('theta0', 'uncertainty', 'uncertainty_I0', 'uncertainty_m0',
                  'actuation_delay', 'noise_std', 'encoder_cpr', 'duration')


def sim_overrides(args) -> dict:
    """Scenario overrides given by the flags (None: the scenario's value)."""
    return {name: getattr(args, name) for name in SCENARIO_FLAGS}


def run(args) -> int:
    """Run ``iwip sim``; exit code 0, or 1 if the pendulum fell."""
    csv_file = None
    if args.csv:
        try:
            csv_file = open(args.csv, 'w', newline='')
        except OSError as exc:
            raise ValueError(f'--csv {args.csv}: {exc.strerror}') from None
    plant, estimator, controller, scen, period, _ = build_run(
        args.controller, args.preset, args.estimator, args.levant_preset, args.scenario,
        args.seed, args.period, **sim_overrides(args))
    kind = 'rise' if isinstance(controller, RiseController) else 'smc'
    result = run_closed_loop(plant, estimator, controller, scen.duration, period)
    out = run_summary(result.columns, result.metrics(), result.fell, kind, args.estimator,
                      scen.duration, period)
    if csv_file:
        with csv_file as handle:
            writer = csv.writer(handle)
            writer.writerow(CSV_COLUMNS)
            rows = zip(*(result.columns[name] for name in CSV_COLUMNS))
            writer.writerows([f'{v:.10g}' for v in row] for row in rows)
    if args.json:
        out['provenance'] = provenance()
        json.dump(json_ready(out), sys.stdout)
        print()
    else:
        print(format_table(out))
    return 1 if result.fell else 0
