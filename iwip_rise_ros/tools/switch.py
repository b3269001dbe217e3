"""
``iwip switch --to smc``: move the active role to another controller, with no gap.

The hand-over of the topic contract (:mod:`iwip_rise_ros.contract.topics`): the target
is configured if it must be, given ``handover_at`` when ``--at`` is set, and activated
through its ``~/change_state`` service, exactly what ``ros2 lifecycle set`` does; the
controller answering yields by itself at the claimed sample. The command then waits
until every other controller of ``--controllers`` reports ``inactive``.
"""
import time

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.parameter import Parameter

from .cli import UsageError
from ..contract.topics import CONTROLLER_NODES

KIND_NODES = {node.split('_')[0]: node for node in CONTROLLER_NODES}
RESEND = 1.0    # s (wall) without an answer before a request is sent again
POLL = 0.02     # s (wall) between the checks that the others are inactive


def add_arguments(parser):
    """Add the options of ``iwip switch``."""
    parser.add_argument('--to', required=True, help='rise, smc, or a controller node name')
    parser.add_argument('--at', type=float, default=0.0,
                        help='hand over at the sample stamped at this time [s] (default: '
                        'as soon as the contract allows)')
    parser.add_argument('--namespace', default='', help='namespace of the loop')
    parser.add_argument('--controllers', default=','.join(CONTROLLER_NODES),
                        help='comma-separated controller nodes of the loop')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='give up after this many seconds (wall)')


class Absent(UsageError):
    """A controller's service is not there."""


class _Caller:
    """A short-lived node calling lifecycle and parameter services."""

    def __init__(self, timeout: float):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('iwip_switch', context=self.context,
                                      start_parameter_services=False)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.deadline = time.monotonic() + timeout
        self.clients = {}    # service name -> client, made once: each new client is a
        #                      discovery round for every participant of the loop

    def call(self, srv_type, name: str, request, timeout: float = None, resend=True):
        """
        Call service ``name``; send the request again every RESEND s without an answer.

        A response can be lost when the request reaches the server before its response
        writer has matched this client's reader (discovery still under way on a loaded
        machine), so an unanswered request is sent again; ``resend`` false (a request
        that is not idempotent) makes one attempt only.
        """
        deadline = self.deadline if timeout is None else min(
            self.deadline, time.monotonic() + timeout)
        client = self.clients.get(name)
        if client is None:
            client = self.clients[name] = self.node.create_client(srv_type, name)
        while not client.wait_for_service(timeout_sec=0.05):
            if time.monotonic() > deadline:
                raise Absent(f'no service {name} (is the controller running?)')
        while True:
            future = client.call_async(request)
            sent = time.monotonic()
            while not future.done():
                if time.monotonic() > deadline:
                    client.remove_pending_request(future)
                    raise UsageError(f'{name} did not answer')
                if resend and time.monotonic() - sent > RESEND:
                    break
                self.executor.spin_once(timeout_sec=0.01)
            if future.done():
                return future.result()
            client.remove_pending_request(future)

    def in_graph(self, node: str) -> bool:
        """Whether ``node`` (a fully qualified name) is in the discovered graph."""
        return node in {(ns.rstrip('/') + '/' + name) for name, ns in
                        self.node.get_node_names_and_namespaces()}

    def state(self, node: str, timeout: float = None) -> str:
        return self.call(GetState, f'{node}/get_state', GetState.Request(),
                         timeout).current_state.label

    def transition(self, node: str, transition_id: int, label: str, goal: str):
        """Ask ``node`` for a transition; an unanswered request is checked against ``goal``."""
        request = ChangeState.Request(transition=Transition(id=transition_id))
        while True:
            try:
                answer = self.call(ChangeState, f'{node}/change_state', request,
                                   timeout=RESEND, resend=False)
            except UsageError:
                if time.monotonic() > self.deadline:
                    raise
                if self.state(node) == goal:   # done; only its response was lost
                    return
                continue
            if not answer.success and self.state(node) != goal:   # not a repeat of a
                raise UsageError(f'{node} refused to {label} (see its log)')  # done request
            return

    def close(self):
        for client in self.clients.values():
            self.node.destroy_client(client)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def run(args) -> int:
    """Activate the target, wait for the others to become inactive; 0 on success."""
    names = [n.strip() for n in args.controllers.split(',') if n.strip()]
    target = KIND_NODES.get(args.to, args.to)
    if target not in names:
        raise UsageError(f'--to {args.to!r}: not one of {", ".join(names)}')
    if not args.at >= 0.0:
        raise UsageError(f'--at must be >= 0, got {args.at!r}')
    prefix = '/' + args.namespace.strip('/') + '/' if args.namespace.strip('/') else '/'
    caller = _Caller(args.timeout)
    try:
        full = prefix + target
        state = caller.state(full)
        if state == 'active':
            print(f'{full} is already active')
            return 0
        if state == 'unconfigured':
            caller.transition(full, Transition.TRANSITION_CONFIGURE, 'configure', 'inactive')
        request = SetParameters.Request(parameters=[
            Parameter('handover_at', value=float(args.at)).to_parameter_msg()])
        (result,) = caller.call(SetParameters, f'{full}/set_parameters', request).results
        if not result.successful:
            raise UsageError(f'{full}: handover_at refused: {result.reason}')
        caller.transition(full, Transition.TRANSITION_ACTIVATE, 'activate', 'active')
        others = [prefix + n for n in names if n != target]
        while True:
            states = {}
            for other in others:
                try:
                    states[other] = caller.state(other, None if caller.in_graph(other)
                                                 else 2.0)
                except Absent:
                    states[other] = 'absent'
            others = [n for n in others if states[n] != 'absent']
            if all(s != 'active' for s in states.values()):
                break
            if time.monotonic() > caller.deadline:
                raise UsageError(f'{", ".join(n for n, s in states.items() if s == "active")}'
                                 ' still active')
            time.sleep(POLL)
        print(f'{full} active; ' + ', '.join(f'{n} {s}' for n, s in states.items()))
        return 0
    finally:
        caller.close()
