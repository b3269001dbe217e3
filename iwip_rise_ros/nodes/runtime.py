"""The nodes' ``main()``: one executor, the Jazzy shutdown pattern, exit codes."""
import signal
import sys

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions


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

    The Jazzy main() pattern, with rclpy's signal handlers replaced: SIGINT and SIGTERM
    only raise a flag that the spin_once loop checks every 0.1 s, so that no callback is
    cut off mid-publish (no "publisher's context is invalid" from a timer) and the nodes
    are destroyed before the context; ExternalShutdownException or a node shutting the
    context down end it too. Invalid parameters or an unreadable params file at start-up
    print one line and return 2.
    """
    stop = []
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:     # e.g. a malformed --params-file, an unsafe YAML tag
        print(f'error: {first_line(exc)}', file=sys.stderr)
        return 2
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda number, frame: stop.append(number))
    nodes = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # EventsExecutor.spin() fires no callbacks with this rclpy (7.1.5, PyPI);
        # spin_once in a loop does, and returns within 0.1 s of a signal.
        while rclpy.ok() and not stop:
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if rclpy.ok():
                    raise
                # A node shut the context down under a running callback (its publish
                # failed): that is the end of the run, not an error.
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException, RCLError) as exc:
        print(f'error: {first_line(exc)}', file=sys.stderr)
        code = 2
    except OSError as exc:      # an output directory that cannot be written, a full disk
        print(f'error: {exc.strerror or exc}: {exc.filename or ""}'.rstrip(': '),
              file=sys.stderr)
        code = 1
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def first_line(exc) -> str:
    """Return the first non-empty line of an exception's message (rcl's are multi-line)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__
