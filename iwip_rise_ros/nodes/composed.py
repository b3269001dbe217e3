"""
The ``composed`` executable: plant, differentiator and one controller in one process.

The ROS composition pattern for fast runs: the three nodes, on the same topics and with
the same parameters (``--params-file`` sections by node name), spin on one executor and
hand the loop topics to one another in process (nodes.local_bus: every message is still
published for outside readers; a writer of those topics outside the process is not heard).
``--standby`` adds the other controller as a standby (autostart false), ready for
``iwip switch`` or ``ros2 lifecycle set``. ``--record`` adds the bag_recorder (its
parameters, ``bag_path`` ..., by its section or ``-p``), fed by the bus: a recorder in
another process costs every writer of the loop its DDS deliveries (docs/benchmarks.md).
Usage: ``composed [--controller rise|smc] [--standby rise|smc] [--record] [--ros-args ...]``.
"""
import argparse
import sys

from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from .bag_recorder import BagRecorder, close_and_report
from .controller import ControllerNode, KINDS
from .differentiator import DifferentiatorNode
from .local_bus import LOCAL_TOPICS, LocalBus, RECORDER_TOPICS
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
    parser.add_argument('--record', action='store_true',
                        help='also run the bag_recorder, in process (its -p bag_path:=...)')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    if options.standby == options.controller:
        print(f'composed: --standby must differ from --controller {options.controller}',
              file=sys.stderr)
        return 2
    bus = LocalBus(LOCAL_TOPICS | RECORDER_TOPICS if options.record else LOCAL_TOPICS)
    factories = [lambda: PlantNode(bus=bus), lambda: DifferentiatorNode(bus=bus),
                 lambda: ControllerNode(options.controller, bus=bus)]
    if options.standby:
        factories.append(lambda: ControllerNode(options.standby, bus=bus, parameter_overrides=[
            Parameter('autostart', value=False)]))
    recorders = []

    def recorder():
        recorders.append(BagRecorder(bus=bus))
        return recorders[-1]
    if options.record:
        factories.append(recorder)
    code = run_nodes(factories, argv, bus)
    for node in recorders:      # destroyed: the bag is closed with what it got
        code = close_and_report(node) or code
    return code


if __name__ == '__main__':
    raise SystemExit(main())
