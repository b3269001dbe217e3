"""
The one rclpy session of the command line and of ``iwip experiment``'s monitor.

``iwip param``, ``switch``, ``node``, ``topic`` and ``bag play`` use it. A session is one
node on a private context and executor, on ``ROS_DOMAIN_ID`` like any node, so the verbs
work on any ROS 2 graph. The verbs' node is hidden (its name starts with ``_``), as
``ros2`` hides its daemon's node.

What it does once for all of them:

- **the graph that is there**: :meth:`RosSession.settle` spins until discovery has settled,
  that is the graph (nodes, topics and their endpoints) unchanged for ``settle`` seconds and
  every endpoint's node known, bounded by a timeout; :meth:`wait_for_topic` and
  :meth:`wait_for_node` wait for a name, as ``ros2 topic echo`` does;
- **service calls**: one client a service, made once (each new client is a discovery round
  for every participant); an unanswered idempotent request is sent again every ``RESEND``
  seconds, since a response is lost when the request reaches the server before its response
  writer has matched this client's reader (discovery still under way on a loaded machine);
- **lifecycle transitions**: a ChangeState is not idempotent, so it is sent once per
  ``RESEND`` and an unanswered one is checked against the node's state (done, only its
  response was lost) before it is sent again.
"""
import contextlib
import os
import signal
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from ..cli import UsageError

RESEND = 1.0        # s (wall) without an answer before a request is sent again
SETTLE = 1.0        # s (wall) the graph must stay unchanged to count as discovered
SETTLE_LOOKS = 20   # ... and over this many looks at it (a starved process looks less often)
ANNOUNCEMENT = 3.2  # s (wall): Fast DDS's participant announcement period (3 s), and margin
TICK = 0.02         # s (wall) of one spin while waiting
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'   # rmw's node name of an endpoint not yet attributed


class NotFound(UsageError):
    """An unknown node, parameter, service or topic (one line, exit code 2)."""


def fully_qualified(name: str) -> str:
    """Return ``/name`` for ``name``; ``/ns/name`` stays as it is."""
    return name if name.startswith('/') else '/' + name


@contextlib.contextmanager
def deferred_sigint():
    """
    Hold a Ctrl-C back until the block ends, then raise it (or call the handler) there.

    A KeyboardInterrupt raised while rclpy converts a taken message comes out of the
    executor as a RuntimeError ("Unable to convert call argument"), so the executor is never
    interrupted inside; an ignored or default SIGINT is left as it is.
    """
    previous = signal.getsignal(signal.SIGINT)
    if not callable(previous):
        yield
        return
    caught = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        previous(signal.SIGINT, caught[0])


def _domain() -> str:
    return os.environ.get('ROS_DOMAIN_ID', '0')


class Settling:
    """
    When discovery counts as settled.

    The graph unchanged for ``settle`` s and over ``looks`` looks at it, with every
    endpoint's node known, and not before one participant announcement period
    (``ANNOUNCEMENT``) has passed: a participant whose first announcements were lost (to
    a loaded machine, or sent before this one listened) is heard at its next periodic one.
    Wall time alone is not enough on a loaded machine: a process
    starved of CPU sees no change because its discovery threads do not run either, so the
    looks count too. An empty graph never counts as settled (a young participant may not
    have heard anyone yet): it is given the whole ``timeout``.
    """

    def __init__(self, settle: float, timeout: float, start: float, looks: int = SETTLE_LOOKS,
                 first: float = ANNOUNCEMENT):
        """Start watching at time ``start`` [s]; settle no earlier than ``start + first``."""
        self.settle, self.looks, self.end = settle, looks, start + timeout
        self.earliest = start + first
        self.last, self.since, self.seen = None, start, 0

    def update(self, now: float, graph, known: bool):
        """Return True (settled), False (timed out) or None (keep spinning) at ``now``."""
        if graph != self.last:
            self.last, self.since, self.seen = graph, now, 0
        self.seen += 1
        if any(graph) and known and now - self.since >= self.settle and \
                self.seen > self.looks and now >= self.earliest:
            return True
        return False if now >= self.end else None


class RosSession:
    """One node, spun only while a caller waits for the graph or for an answer."""

    def __init__(self, name: str = None, domain_id: int = None, signals: bool = True):
        """
        Initialise a private context and create the node.

        ``name`` defaults to a hidden ``_iwip_cli_<pid>``; ``signals`` false leaves Ctrl-C
        to Python (a caller whose ``finally`` must stop child processes).
        """
        from rclpy.signals import SignalHandlerOptions
        self.context = rclpy.Context()
        options = {} if signals else {'signal_handler_options': SignalHandlerOptions.NO}
        if domain_id is not None:
            options['domain_id'] = domain_id
        rclpy.init(context=self.context, **options)
        self.node = rclpy.create_node(name or f'_iwip_cli_{os.getpid()}',
                                      context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clients = {}    # service name -> client
        self.started = time.monotonic()

    def close(self):
        """Destroy the clients and the node and shut the context down."""
        for client in self.clients.values():
            self.node.destroy_client(client)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        """Use as a context manager."""
        return self

    def __exit__(self, *exc):
        """Close on leaving the block."""
        self.close()

    # -- spinning ---------------------------------------------------------------------------
    def spin_once(self, timeout: float):
        """One executor turn of at most ``timeout`` s; a Ctrl-C comes out after it."""
        with deferred_sigint():
            self.executor.spin_once(timeout_sec=timeout)

    def spin(self, seconds: float):
        """Process callbacks (and discovery) for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.spin_once(min(0.05, max(end - time.monotonic(), 0.0)))

    def spin_until(self, predicate, timeout: float) -> bool:
        """Spin until ``predicate()`` is true; return False after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= end:
                return False
            self.spin_once(TICK)
        return True

    # -- the graph --------------------------------------------------------------------------
    def node_names(self) -> list:
        """Return the fully qualified names of the visible (not hidden) nodes, sorted."""
        names = set()
        for name, namespace in self.node.get_node_names_and_namespaces():
            if name.startswith('_'):
                continue
            names.add(namespace.rstrip('/') + '/' + name)
        return sorted(names)

    def topic_types(self) -> dict:
        """Return ``{topic: [type, ...]}`` of the discovered topics."""
        return dict(self.node.get_topic_names_and_types())

    def endpoints(self, topic: str) -> tuple:
        """Return (publishers, subscriptions) of ``topic``, without this session's own."""
        own = self.node.get_name()
        pubs = [i for i in self.node.get_publishers_info_by_topic(topic) if i.node_name != own]
        subs = [i for i in self.node.get_subscriptions_info_by_topic(topic)
                if i.node_name != own]
        return pubs, subs

    def snapshot(self) -> tuple:
        """
        Return (the visible graph, comparable; whether every endpoint's node is known).

        Hidden nodes (this session's, other verbs') are left out, so that verbs started
        together do not keep each other from settling.
        """
        own = self.node.get_name()
        topics, ends, known = [], [], True
        for topic, types in sorted(self.topic_types().items()):
            pubs, subs = self.endpoints(topic)
            shown = 0
            for kind, infos in (('pub', pubs), ('sub', subs)):
                for info in infos:
                    if info.node_name.startswith(UNKNOWN_NODE):
                        known = False
                    elif info.node_name.startswith('_'):
                        continue
                    shown += 1
                    ends.append((topic, kind, info.node_namespace, info.node_name))
            if shown:
                topics.append((topic, tuple(types)))
        nodes = tuple(n for n in self.node_names() if n.rsplit('/', 1)[-1] != own)
        return (nodes, tuple(topics), tuple(sorted(ends))), known

    def settle(self, settle: float = SETTLE, timeout: float = 10.0,
               first: float = ANNOUNCEMENT) -> bool:
        """
        Spin until discovery has settled (:class:`Settling`); False after ``timeout`` s.

        Not before ``first`` s after this session started (its participant's announcements).
        """
        now = time.monotonic()
        rule = Settling(settle, timeout, now, first=first - (now - self.started))
        while True:
            verdict = rule.update(time.monotonic(), *self.snapshot())
            if verdict is not None:
                return verdict
            self.spin(TICK)

    def wait_for_node(self, name: str, timeout: float) -> str:
        """Return the fully qualified ``name`` once discovered; NotFound after ``timeout``."""
        fqn = fully_qualified(name)
        if not self.spin_until(lambda: fqn in self.node_names(), timeout):
            raise NotFound(f'node {fqn} not found (waited {timeout:g} s on ROS_DOMAIN_ID '
                           f'{_domain()})')
        return fqn

    def in_graph(self, node: str) -> bool:
        """Whether ``node`` (a fully qualified name) is in the discovered graph."""
        return node in self.node_names()

    def wait_for_topic(self, topic: str, timeout: float, publisher: bool = False) -> str:
        """Return ``topic``'s type once discovered (with a publisher if asked); else NotFound."""
        def found():
            types = self.topic_types().get(topic)
            return types and (not publisher or self.endpoints(topic)[0])
        if not self.spin_until(found, timeout):
            what = 'has no publisher' if topic in self.topic_types() else 'not found'
            raise NotFound(f'topic {topic} {what} (waited {timeout:g} s on ROS_DOMAIN_ID '
                           f'{_domain()})')
        return self.topic_types()[topic][0]

    # -- services ---------------------------------------------------------------------------
    def client(self, srv_type, service: str):
        """Return the one client of ``service``, made on first use."""
        client = self.clients.get(service)
        if client is None:
            client = self.clients[service] = self.node.create_client(srv_type, service)
        return client

    def call(self, srv_type, service: str, request, timeout: float, resend: bool = True):
        """
        Call ``service`` and return its response; NotFound if it is absent or never answers.

        An unanswered request is sent again every RESEND s (``resend`` false, for a request
        that is not idempotent: one attempt).
        """
        deadline = time.monotonic() + timeout
        client = self.client(srv_type, service)
        while not client.wait_for_service(timeout_sec=0.05):
            if time.monotonic() > deadline:
                raise NotFound(f'service {service} not available (waited {timeout:g} s on '
                               f'ROS_DOMAIN_ID {_domain()})')
        while True:
            future = client.call_async(request)
            sent = time.monotonic()
            while not future.done():
                if time.monotonic() > deadline:
                    client.remove_pending_request(future)
                    raise NotFound(f'service {service} did not answer within {timeout:g} s')
                if resend and time.monotonic() - sent > RESEND:
                    break
                self.spin_once(0.01)
            if future.done():
                return future.result()
            client.remove_pending_request(future)

    def state(self, node: str, timeout: float) -> str:
        """Return the lifecycle state label of ``node``."""
        from lifecycle_msgs.srv import GetState
        return self.call(GetState, f'{node}/get_state', GetState.Request(),
                         timeout).current_state.label

    def transition(self, node: str, transition_id: int, label: str, goal: str,
                   timeout: float):
        """
        Ask ``node`` for a lifecycle transition to state ``goal``; UsageError if refused.

        An unanswered request is not sent blindly again: the node's state tells whether it
        was done (only its response was lost).
        """
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        deadline = time.monotonic() + timeout
        request = ChangeState.Request(transition=Transition(id=transition_id))
        while True:
            left = deadline - time.monotonic()
            try:
                answer = self.call(ChangeState, f'{node}/change_state', request,
                                   timeout=min(RESEND, max(left, 0.0)), resend=False)
            except NotFound:
                if time.monotonic() > deadline:
                    raise
                if self.state(node, max(deadline - time.monotonic(), 0.1)) == goal:
                    return
                continue
            if not answer.success and self.state(node, max(left, 0.1)) != goal:
                raise UsageError(f'{node} refused to {label} (see its log)')
            return
