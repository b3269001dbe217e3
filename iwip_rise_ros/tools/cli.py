"""
The ``iwip`` command line: one subcommand a module, imported only when used.

Each subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int``
(``module:name``: ``add_name_arguments`` and ``run_name``, several commands a module).
Bad names and impossible values print one line and return exit code 2; Ctrl-C ends with
one line and 130 (after the ``finally`` blocks stopped any child node); a closed stdout
pipe (``iwip report --json BAG | head``) ends quietly with 141, as SIGPIPE would.
"""
import argparse
import importlib
import os
import signal
import sys

COMMANDS = {
    'sim': ('iwip_rise_ros.tools.sim', 'closed loop in one process, no ROS'),
    'experiment': ('iwip_rise_ros.tools.experiment', 'closed loop over the ROS nodes, recorded'),
    'report': ('iwip_rise_ros.tools.report', 'metrics, tables and figures from bags'),
    'recover': ('iwip_rise_ros.tools.recover', 'rebuild a readable bag from a killed recording'),
    'reproduce': ('iwip_rise_ros.tools.reproduce', "reproduce the paper's tables and figures"),
    'tune': ('iwip_rise_ros.tools.tune', 'automatic gain tuning on the offline simulator'),
    'sweep': ('iwip_rise_ros.tools.sweep', 'many closed loops over grids or Monte Carlo'),
    'robustness': ('iwip_rise_ros.tools.robustness', 'robustness maps: docs/robustness.md'),
    'param': ('iwip_rise_ros.tools.param', 'list/get/set/describe/dump/load node parameters'),
    'node': ('iwip_rise_ros.tools.graph:node', 'list the nodes of the ROS graph'),
    'topic': ('iwip_rise_ros.tools.graph:topic', 'list/echo/hz/info of topics'),
    'bag': ('iwip_rise_ros.tools.bag', 'info and play of rosbag2 bags'),
    'replay': ('iwip_rise_ros.tools.replay', 'offline re-run of differentiator + controller'),
    'switch': ('iwip_rise_ros.tools.switch', 'move the active role to another controller'),
}


class UsageError(Exception):
    """A bad name or value given on the command line (exit code 2)."""


def _usage() -> str:
    lines = ['usage: iwip <command> [options]   (iwip --version, iwip <command> -h)', '',
             'commands:']
    lines += [f'  {name:<11} {help_}' for name, (_, help_) in COMMANDS.items()]
    return '\n'.join(lines)


def load_command(name: str) -> tuple:
    """Return the argument parser and the run function of command ``name``."""
    module_name, _, part = COMMANDS[name][0].partition(':')
    module = importlib.import_module(module_name)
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
