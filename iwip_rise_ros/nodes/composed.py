"""
The ``composed`` executable: plant, differentiator and one controller in one process.

The ROS composition pattern for fast runs: the three nodes, on the same topics and with
the same parameters (``--params-file`` sections by node name), spin on one executor and
hand the loop topics to one another in process (nodes.local_bus: every message is still
published for outside readers; a writer of those topics outside the process is not heard).
``--standby`` adds the other controller as a standby (autostart false), ready for
``iwip switch`` or ``ros2 lifecycle set``.
Usage: ``composed [--controller rise|smc] [--standby rise|smc] [--ros-args ...]``.
"""
import argparse
import sys

from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from .controller import ControllerNode, KINDS
from .differentiator import DifferentiatorNode
from .local_bus import LocalBus
from .plant import PlantNode
from .runtime import run_nodes


def main(args=None) -> int:
    """Run plant + levant_differentiator + <kind>_controller on one executor."""
    argv = sys.argv if args is None else args
    parser = argparse.ArgumentParser(prog='composed', description=__doc__.splitlines()[0])
    parser.add_argument('--controller', choices=sorted(KINDS), default='rise',
                        help='which controller node to run (default: rise)')
    parser.add_argument('--standby', choices=sorted(KINDS),
                        help='also run this controller, inactive (autostart false)')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    if options.standby == options.controller:
        print(f'composed: --standby must differ from --controller {options.controller}',
              file=sys.stderr)
        return 2
    bus = LocalBus()
    factories = [lambda: PlantNode(bus=bus), lambda: DifferentiatorNode(bus=bus),
                 lambda: ControllerNode(options.controller, bus=bus)]
    if options.standby:
        factories.append(lambda: ControllerNode(options.standby, bus=bus, parameter_overrides=[
            Parameter('autostart', value=False)]))
    return run_nodes(factories, argv, bus)


if __name__ == '__main__':
    raise SystemExit(main())
