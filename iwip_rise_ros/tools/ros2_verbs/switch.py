"""
``iwip switch --to smc``: move the active role to another controller, with no gap.

The hand-over of the topic contract (:mod:`iwip_rise_ros.contract.topics`): the target
is configured if it must be, given ``handover_at`` when ``--at`` is set, and activated
through its ``~/change_state`` service, exactly what ``ros2 lifecycle set`` does; the
controller answering yields by itself at the claimed sample. The command then waits
until every other controller of ``--controllers`` reports ``inactive``. One not in the
graph counts as absent only once discovery has settled (``RosSession.settle``, a second or
so after the activation): a young process may see the target's services before another
controller's, and that one, still active, must not be taken for absent (it once let the
command exit 0 before the hand-over); a loop runs some of the kinds only.
"""
import time

from lifecycle_msgs.msg import Transition
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from ..cli import UsageError
from ..helpers.ros_session import RosSession
from ...contract.topics import CONTROLLER_NODES

KIND_NODES = {node.removesuffix('_controller'): node for node in CONTROLLER_NODES}
POLL = 0.02     # s (wall) between the checks that the others are inactive
DISCOVERY = 10.0    # s (wall) at most to let discovery settle when a controller is unseen


def add_arguments(parser):
    """Add the options of ``iwip switch``."""
    parser.add_argument('--to', required=True,
                        help=f'{", ".join(KIND_NODES)} or a controller node name')
    parser.add_argument('--at', type=float, default=0.0,
                        help='hand over at the sample stamped at this time [s] (default: '
                        'as soon as the contract allows)')
    parser.add_argument('--namespace', default='', help='namespace of the loop')
    parser.add_argument('--controllers', default=','.join(CONTROLLER_NODES),
                        help='comma-separated controller nodes of the loop (one not '
                        'running makes the command wait for discovery to settle)')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='give up after this many seconds (wall)')


def run(args) -> int:
    """Activate the target, wait for the others to become inactive; 0 on success."""
    names = [n.strip() for n in args.controllers.split(',') if n.strip()]
    target = KIND_NODES.get(args.to, args.to)
    if target not in names:
        raise UsageError(f'--to {args.to!r}: not one of {", ".join(names)}')
    if not args.at >= 0.0:
        raise UsageError(f'--at must be >= 0, got {args.at!r}')
    prefix = '/' + args.namespace.strip('/') + '/' if args.namespace.strip('/') else '/'
    deadline = time.monotonic() + args.timeout

    def left() -> float:
        return max(deadline - time.monotonic(), 0.0)

    with RosSession() as session:
        full = prefix + target
        state = session.state(full, left())
        if state == 'active':
            print(f'{full} is already active')
            return 0
        if state == 'unconfigured':
            session.transition(full, Transition.TRANSITION_CONFIGURE, 'configure', 'inactive',
                               left())
        request = SetParameters.Request(parameters=[
            Parameter('handover_at', value=float(args.at)).to_parameter_msg()])
        (result,) = session.call(SetParameters, f'{full}/set_parameters', request,
                                 left()).results
        if not result.successful:
            raise UsageError(f'{full}: handover_at refused: {result.reason}')
        session.transition(full, Transition.TRANSITION_ACTIVATE, 'activate', 'active', left())
        others = [prefix + n for n in names if n != target]
        if not all(session.in_graph(other) for other in others):
            session.settle(timeout=min(DISCOVERY, left()))
        states = {other: 'absent' for other in others if not session.in_graph(other)}
        others = [other for other in others if other not in states]
        while True:
            for other in others:
                states[other] = session.state(other, left())
            if all(s != 'active' for s in states.values()):
                break
            if left() < 5 * POLL:     # not a last query with no time left: the true reason
                raise UsageError(f'{", ".join(n for n, s in states.items() if s == "active")}'
                                 f' still active after {args.timeout:g} s')
            time.sleep(POLL)
        print(f'{full} active; ' + ', '.join(f'{n} {s}' for n, s in states.items()))
        return 0
