"""
A hidden rclpy node for the ROS command-line verbs (``iwip param``, ``node``, ``topic``).

It runs on its own context and executor, on ``ROS_DOMAIN_ID`` like any node, so the verbs
work on any ROS 2 graph. Its name starts with ``_``: it is hidden from ``iwip node list``
as ``ros2`` hides its daemon's node.
"""
import os
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from .cli import UsageError


class NotFound(UsageError):
    """An unknown node, parameter or topic (one line, exit code 2)."""


def fully_qualified(name: str) -> str:
    """Return ``/name`` for ``name``; ``/ns/name`` stays as it is."""
    return name if name.startswith('/') else '/' + name


class RosSession:
    """One hidden node, spun only while a verb waits for an answer."""

    def __init__(self):
        """Initialise a private context and create the hidden node."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'_iwip_cli_{os.getpid()}', context=self.context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self):
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        """Use as a context manager."""
        return self

    def __exit__(self, *exc):
        """Close on leaving the block."""
        self.close()

    def spin(self, seconds: float):
        """Process callbacks (and discovery) for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))

    def spin_until(self, predicate, timeout: float) -> bool:
        """Spin until ``predicate()`` is true; return False after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= end:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def node_names(self) -> list:
        """Return the fully qualified names of the visible (not hidden) nodes, sorted."""
        names = set()
        for name, namespace in self.node.get_node_names_and_namespaces():
            if name.startswith('_'):
                continue
            names.add(namespace.rstrip('/') + '/' + name)
        return sorted(names)

    def wait_for_node(self, name: str, timeout: float) -> str:
        """Return the fully qualified ``name`` once discovered; NotFound after ``timeout``."""
        fqn = fully_qualified(name)
        if not self.spin_until(lambda: fqn in self.node_names(), timeout):
            raise NotFound(f'node {fqn} not found (waited {timeout:g} s on ROS_DOMAIN_ID '
                           f"{os.environ.get('ROS_DOMAIN_ID', '0')})")
        return fqn

    def call(self, srv_type, service: str, request, timeout: float):
        """Call ``service`` and return its response; NotFound if it never answers."""
        client = self.node.create_client(srv_type, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise NotFound(f'service {service} not available')
            future = client.call_async(request)
            if not self.spin_until(future.done, timeout):
                raise NotFound(f'service {service} did not answer within {timeout:g} s')
            return future.result()
        finally:
            self.node.destroy_client(client)
