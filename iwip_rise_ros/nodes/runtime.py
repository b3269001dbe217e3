"""The nodes' ``main()``: one executor, the Jazzy shutdown pattern, exit codes."""
import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException


def make_executor():
    """Return an EventsExecutor (2-4x the SingleThreadedExecutor here), else single-threaded."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - rclpy without the experimental executor
        return rclpy.executors.SingleThreadedExecutor()
    return EventsExecutor()


def run_nodes(factories, args=None) -> int:
    """
    Create the nodes from ``factories`` and spin them on one executor until shut down.

    The Jazzy main() pattern: spin (as a spin_once loop); KeyboardInterrupt (SIGINT) and
    ExternalShutdownException (SIGTERM, or a node ending the run) end it; nodes are
    destroyed; try_shutdown. SIGINT is restored to Python's handler when a non-interactive
    shell started the process with it ignored. Invalid parameters at start-up print the
    reason and return 2.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    rclpy.init(args=args)
    nodes = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # EventsExecutor.spin() fires no callbacks with this rclpy (7.1.5, PyPI);
        # spin_once in a loop does, and returns within 0.1 s of a shutdown.
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if rclpy.ok():
                    raise
                # SIGTERM shut the context down under a running callback (its publish
                # failed): that is the end of the run, not an error.
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:
        print(f'error: {exc}', file=sys.stderr)
        code = 2
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
