"""
The ``composed`` executable: plant, differentiator and one controller in one process.

The ROS composition pattern for fast runs: the three nodes, on the same topics and with
the same parameters (``--params-file`` sections by node name), spin on one executor.
Usage: ``composed [--controller rise|smc] [--ros-args ...]``.
"""
import argparse
import sys

from rclpy.utilities import remove_ros_args

from .controller import ControllerNode, KINDS
from .differentiator import DifferentiatorNode
from .plant import PlantNode
from .runtime import run_nodes


def main(args=None) -> int:
    """Run plant + levant_differentiator + <kind>_controller on one executor."""
    argv = sys.argv if args is None else args
    parser = argparse.ArgumentParser(prog='composed', description=__doc__.splitlines()[0])
    parser.add_argument('--controller', choices=sorted(KINDS), default='rise',
                        help='which controller node to run (default: rise)')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    return run_nodes([PlantNode, DifferentiatorNode,
                      lambda: ControllerNode(options.controller)], argv)


if __name__ == '__main__':
    raise SystemExit(main())
