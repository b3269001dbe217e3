"""``iwip sim``: the offline closed loop (plant, sensor, estimator, controller) without ROS."""
import csv
import json
import math
import sys

from .controllers import RiseController, SmcController
from .differentiators import ESTIMATORS, make_estimator
from .plant import Plant
from .presets import controller_preset, DEFAULT_PRESET, levant_preset
from .scenarios import scenario
from .sensor import SensorModel
from .simulation import CSV_COLUMNS, run_closed_loop

CONTROLLERS = {'rise': RiseController, 'smc': SmcController}


def add_arguments(parser):
    """Declare the flags of ``iwip sim``."""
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
    parser.add_argument('--theta0', type=float, help='initial pendulum angle [rad]')
    parser.add_argument('--seed', type=int, default=0, help='noise seed')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--csv', metavar='FILE', help='write one row per control period')


def resolve_controller(kind, preset_name):
    """Return (kind, preset name, preset) from the --controller and --preset flags."""
    if preset_name is None:
        kind = kind or 'rise'
        preset_name = DEFAULT_PRESET[kind]
    preset = controller_preset(preset_name)
    if kind is not None and kind != preset.kind:
        raise ValueError(f'preset {preset_name!r} is for the {preset.kind} controller, '
                         f'not {kind}')
    return preset.kind, preset_name, preset


def build_run(controller=None, preset=None, estimator='levant', levant='standard',
              scenario_name='nominal', seed=0, period=None, **overrides):
    """
    Build (plant, estimator, controller, scenario, period, preset name) for one run.

    ``overrides`` replace Scenario fields (theta0, uncertainty, noise_std, encoder_cpr,
    duration); None values keep the scenario's.
    """
    kind, preset_name, preset_ = resolve_controller(controller, preset)
    scen = scenario(scenario_name).with_overrides(**overrides)
    period = preset_.period if period is None else period
    if not (math.isfinite(period) and period > 0.0):
        raise ValueError(f'--period must be > 0, got {period!r}')
    sensor = SensorModel(scen.noise_std, scen.encoder_cpr, seed)
    plant = Plant(scen.theta0, uncertainty=(scen.uncertainty, scen.uncertainty),
                  disturbance=scen.disturbance, added_mass=scen.added_mass, sensor=sensor,
                  torque_limit=preset_.gains.torque_limit)
    est = None
    if estimator != 'true':
        lev = levant_preset(levant)
        est = make_estimator(estimator, lev.lipschitz, lev.lambdas)
        est.reset(scen.theta1_hat0)
    return plant, est, CONTROLLERS[kind](preset_.gains), scen, period, preset_name


def simulate(**kwargs) -> dict:
    """Run one offline closed loop (``build_run`` arguments); return its summary."""
    plant, est, ctrl, scen, period, _ = build_run(**kwargs)
    result = run_closed_loop(plant, est, ctrl, scen.duration, period)
    kind = 'rise' if isinstance(ctrl, RiseController) else 'smc'
    return run_summary(result.columns, result.metrics(), result.fell, kind,
                       kwargs.get('estimator', 'levant'), scen.duration, period)


def run_summary(columns, metrics, fell, kind, estimator, duration, period) -> dict:
    """
    Return the JSON summary of a run: ``iwip sim --json`` and ``metrics.json``.

    ``columns`` hold theta1, theta1_dot and theta2_dot of the true state (simulation or bag).
    """
    return {
        'controller': kind, 'estimator': estimator, 'duration': duration, 'period': period,
        'fell': bool(fell),
        'final': {'theta1': float(columns['theta1'][-1]),
                  'theta1_dot': float(columns['theta1_dot'][-1]),
                  'wheel_speed': float(columns['theta2_dot'][-1])},
        'metrics': metrics,
    }


def format_table(summary_: dict) -> str:
    """Format a human-readable metrics table of a summary."""
    m = summary_['metrics']
    lines = [f"controller {summary_['controller']}, estimator {summary_['estimator']}, "
             f"{summary_['duration']:g} s at {summary_['period'] * 1e3:g} ms, "
             f"fell: {summary_['fell']}",
             f"{'error':<28}{'ISE':>12}{'IAE':>12}{'RMSE':>12}"]
    for key, label in (('tracking', 'e = theta1 - theta1d'), ('theta1', 'e = theta1')):
        e = m[key]
        lines.append(f"{label:<28}{e['ise']:>12.5g}{e['iae']:>12.5g}{e['rmse']:>12.5g}")
    lines.append(f"E_tau {m['e_tau']:.5g}  peak torque {m['peak_torque']:.4g} N m  "
                 f"torque TV {m['torque_tv']:.5g} N m  settling {m['settling_time']:.3g} s")
    f = summary_['final']
    lines.append(f"final theta1 {f['theta1']:.3e} rad, theta1_dot {f['theta1_dot']:.3e} rad/s, "
                 f"wheel {f['wheel_speed']:.3e} rad/s")
    return '\n'.join(lines)


def json_ready(value):
    """Return ``value`` with NaN and infinities as None, so that it dumps as valid JSON."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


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
        args.seed, args.period, theta0=args.theta0, uncertainty=args.uncertainty,
        noise_std=args.noise_std, encoder_cpr=args.encoder_cpr, duration=args.duration)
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
        json.dump(json_ready(out), sys.stdout)
        print()
    else:
        print(format_table(out))
    return 1 if result.fell else 0
