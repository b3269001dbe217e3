"""
The ``iwip`` command line: one subcommand a module, imported only when used.

Each subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int``
(``module:name``: ``add_name_arguments`` and ``run_name``, several commands a module).
Bad names and impossible values print one line and return exit code 2; Ctrl-C ends with
one line and 130 (after the ``finally`` blocks stopped any child node); a closed stdout
pipe (``iwip report --json BAG | head``) ends quietly with 141, as SIGPIPE would.

The clients of a running loop (:data:`YIELDING`) run at nice :data:`CLIENT_NICE`, so that the
loop's processes get the CPU first on a busy machine.

The flags that describe a run (``sim``, ``sweep``, ``experiment``, ``replay``) are declared
once by :func:`add_run_arguments` and turned into one checked
``core.run_description.RunDescription`` by :func:`describe_from_args`.
"""
import argparse
import importlib
import os
import signal
import sys

COMMANDS = {
    'sim': ('.workflows.sim', 'closed loop in one process, no ROS'),
    'experiment': ('.workflows.experiment', 'closed loop over the ROS nodes, recorded'),
    'report': ('.workflows.report', 'metrics, tables and figures from bags'),
    'recover': ('.ros2_verbs.recover', 'rebuild a readable bag from a killed recording'),
    'reproduce': ('.workflows.reproduce', "reproduce the paper's tables and figures"),
    'tune': ('.workflows.tune', 'automatic gain tuning on the offline simulator'),
    'sweep': ('.workflows.sweep', 'many closed loops over grids or Monte Carlo'),
    'robustness': ('.workflows.robustness', 'robustness maps: docs/robustness.md'),
    'param': ('.ros2_verbs.param', 'list/get/set/describe/dump/load node parameters'),
    'node': ('.ros2_verbs.graph:node', 'list the nodes of the ROS graph'),
    'topic': ('.ros2_verbs.graph:topic', 'list/echo/hz/info of topics'),
    'bag': ('.ros2_verbs.bag', 'info and play of rosbag2 bags'),
    'replay': ('.workflows.replay', 'offline re-run of differentiator + controller'),
    'switch': ('.ros2_verbs.switch', 'move the active role to another controller'),
}

YIELDING = ('switch', 'param', 'node', 'topic')
"""The commands that are clients of a running loop (not ``bag play``: it may be a loop's
source). Measured: ``iwip switch`` started every 2 s cost the composed swap loop 0.6-0.8 % of
its periods at nice 0 and 0.25-0.47 % at nice 10 (docs/benchmarks.md)."""
CLIENT_NICE = 10


class UsageError(Exception):
    """A bad name or value given on the command line (exit code 2)."""


def add_run_arguments(parser, scenario: str = 'nominal', plant: bool = True,
                      unforced: bool = False):
    """
    Declare the flags that describe a run; ``scenario`` is the default scenario.

    With ``unforced`` (``iwip sim``), ``--controller none`` is a choice too: no controller.

    Without ``plant`` (``iwip replay``: the bag is the plant) only the controller,
    estimator and ``-p`` flags, and ``--estimator`` has no default (the params file's).
    """
    from ..core.presets import KINDS, LEVANT_PRESETS
    from ..core.run_description import ESTIMATOR_CHOICES
    from ..core.scenarios import SCENARIOS
    parser.add_argument('--controller', choices=sorted(KINDS) + (['none'] if unforced else []),
                        help="default: the preset's kind, else rise"
                        + ('; none: the unforced plant (a drop test)' if unforced else ''))
    parser.add_argument('--preset', help='controller preset (default: '
                        + ', '.join(f'{k.default_preset} for {n}' for n, k in KINDS.items())
                        + '; presets.py)')
    if plant:
        parser.add_argument('--estimator', default='levant', choices=ESTIMATOR_CHOICES,
                            help='velocity estimator; "true" feeds the true state (an ideal '
                                 'rate sensor; default levant)')
    else:
        parser.add_argument('--estimator', choices=ESTIMATOR_CHOICES[:-1],
                            help="default: the params file's, else levant")
    parser.add_argument('--levant-preset', default='standard', choices=sorted(LEVANT_PRESETS),
                        help='Levant L/lambda preset (default standard)')
    parser.add_argument('-p', dest='overrides', action='append', default=[],
                        metavar='[NODE.]NAME:=VALUE',
                        help='set one node parameter (repeatable; NODE may be left out when '
                             'one node of the run has NAME), e.g. -p rise_controller.ks:=100.0')
    if not plant:
        return
    parser.add_argument('--scenario', default=scenario,
                        help=f'one of {", ".join(SCENARIOS)} (default {scenario})')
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
    parser.add_argument('--seed', type=int, default=0, help='sensor noise seed')


IWIP_FLAGS = ('encoder_cpr', 'uncertainty', 'uncertainty_I0', 'uncertainty_m0', 'theta0')
"""The run flags (None unless given) of the IWIP only: not (yet) for the TORA and the
acrobot."""


def refuse_flags(args, names, defaults: dict, what: str):
    """Raise ValueError ``what``, naming the flags of ``names`` given or off ``defaults``."""
    given = [name for name in names if getattr(args, name) is not None]
    given += [name for name, value in defaults.items() if getattr(args, name) != value]
    if given:
        flags = ', '.join('--' + name.replace('_', '-') for name in given)
        raise ValueError(f'{what}; not with {flags}')


def class_one_run_length(args) -> tuple:
    """Return (duration, period) of a TORA or acrobot run: the flags, else 10 s at 1 ms."""
    return (10.0 if args.duration is None else args.duration,
            1e-3 if args.period is None else args.period)


def class_one_flags(args, scenario: str) -> dict:
    """
    Return the flags of a TORA or acrobot run (``--system``) as core.systems.loop_parameters'.

    The IWIP's flags are refused (ValueError); ``scenario`` is the command's default one.
    """
    from ..core.presets import controller_preset
    from ..core.run_description import parse_override
    refuse_flags(args, IWIP_FLAGS, {'levant_preset': 'standard', 'scenario': scenario},
                 f'the {args.system} runs its stated loop (docs/class-one.md)')
    kind = args.controller or (controller_preset(args.preset).kind if args.preset else 'rise')
    duration, period = class_one_run_length(args)
    return {'kind': kind, 'estimator': args.estimator, 'duration': duration, 'period': period,
            'noise_std': args.noise_std, 'seed': args.seed, 'preset': args.preset,
            'actuation_delay': args.actuation_delay or 0,
            'overrides': [parse_override(text) for text in args.overrides]}


def describe_from_args(args, **changes):
    """Return the RunDescription of the flags of :func:`add_run_arguments` (``changes`` win)."""
    from ..core.run_description import describe_run, SCENARIO_FIELDS
    flags = {'controller': args.controller, 'preset': args.preset,
             'estimator': args.estimator, 'levant': args.levant_preset,
             'overrides': tuple(args.overrides)}
    if hasattr(args, 'scenario'):
        flags.update(scenario_name=args.scenario, seed=args.seed, period=args.period,
                     **{name: getattr(args, name) for name in SCENARIO_FIELDS})
    flags.update(changes)
    return describe_run(**flags)


def _usage() -> str:
    lines = ['usage: iwip <command> [options]   (iwip --version, iwip <command> -h)', '',
             'commands:']
    lines += [f'  {name:<11} {help_}' for name, (_, help_) in COMMANDS.items()]
    return '\n'.join(lines)


def load_command(name: str) -> tuple:
    """Return the argument parser and the run function of command ``name``."""
    module_name, _, part = COMMANDS[name][0].partition(':')
    module = importlib.import_module(module_name, __package__)
    suffix = f'_{part}' if part else ''
    parser = argparse.ArgumentParser(prog=f'iwip {name}', description=COMMANDS[name][1])
    getattr(module, f'add{suffix}_arguments')(parser)
    return parser, getattr(module, f'run{suffix}')


def main(argv=None) -> int:
    """Run the subcommand named by ``argv[0]``; return its exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ('-h', '--help'):
        print(_usage(), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    if argv[0] == '--version':
        from ..recording.provenance import describe
        print(f'iwip {describe()}')
        return 0
    name = argv[0]
    if name not in COMMANDS:
        print(f'iwip: unknown command {name!r}; choose one of {", ".join(COMMANDS)}',
              file=sys.stderr)
        return 2
    parser, run = load_command(name)
    # Ctrl-C must work even where a non-interactive shell started us with SIGINT ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        args = parser.parse_args(argv[1:])
        if name in YIELDING:
            os.nice(CLIENT_NICE)
        code = run(args)
        sys.stdout.flush()  # a closed pipe fails here, not at exit
        return code
    except (UsageError, ValueError) as exc:
        print(f'iwip {name}: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'iwip {name}: interrupted', file=sys.stderr)
        return 130
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error at exit
        return 141
