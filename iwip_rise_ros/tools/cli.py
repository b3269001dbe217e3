"""
The ``iwip`` command line: one subcommand a module, imported only when used.

Each subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int``.
Bad names and impossible values print one line and return exit code 2.
"""
import argparse
import importlib
import sys

COMMANDS = {
    'sim': ('iwip_rise_ros.tools.sim', 'closed loop in one process, no ROS'),
    'experiment': ('iwip_rise_ros.tools.experiment', 'closed loop over the ROS nodes, recorded'),
    'report': ('iwip_rise_ros.tools.report', 'metrics, tables and figures from bags'),
    'recover': ('iwip_rise_ros.tools.recover', 'rebuild a readable bag from a killed recording'),
    'reproduce': ('iwip_rise_ros.tools.reproduce', "reproduce the paper's tables and figures"),
    'tune': ('iwip_rise_ros.tools.tune', 'automatic gain tuning on the offline simulator'),
    'switch': ('iwip_rise_ros.tools.switch', 'move the active role to another controller'),
}


class UsageError(Exception):
    """A bad name or value given on the command line (exit code 2)."""


def _usage() -> str:
    lines = ['usage: iwip <command> [options]', '', 'commands:']
    lines += [f'  {name:<11} {help_}' for name, (_, help_) in COMMANDS.items()]
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Run the subcommand named by ``argv[0]``; return its exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ('-h', '--help'):
        print(_usage())
        return 0 if argv else 2
    name = argv[0]
    if name not in COMMANDS:
        print(f'iwip: unknown command {name!r}; choose one of {", ".join(COMMANDS)}',
              file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    parser = argparse.ArgumentParser(prog=f'iwip {name}', description=COMMANDS[name][1])
    module.add_arguments(parser)
    try:
        args = parser.parse_args(argv[1:])
        return module.run(args)
    except (UsageError, ValueError) as exc:
        print(f'iwip {name}: {exc}', file=sys.stderr)
        return 2
