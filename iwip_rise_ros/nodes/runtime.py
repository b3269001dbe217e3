"""
The nodes' ``main()``: one executor, a loop that sleeps to the nodes' deadlines, exit codes.

A node with ``deadline_ns()`` (the realtime plant) gets ``on_deadline(now_ns)`` called
at that steady-clock time: the loop spins the executor only until the earliest
deadline, so steps land on absolute deadlines rather than on an rclpy timer (a 1 kHz
rclpy timer delivers ~950 Hz here). The scheduling parameters (``realtime_priority``,
``cpu``; contract.parameters.SCHEDULING) of the nodes apply to the whole process.
"""
import os
from pathlib import Path
import signal
import sys
import time

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException

SPIN_TIMEOUT = 0.1   # s: the longest wait, so a shutdown is seen this soon


def make_executor():
    """Return an EventsExecutor (2-4x the SingleThreadedExecutor here), else single-threaded."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - rclpy without the experimental executor
        return rclpy.executors.SingleThreadedExecutor()
    return EventsExecutor()


def _threads() -> list:
    """Return the thread ids of this process (DDS threads included)."""
    try:
        return [int(task.name) for task in Path('/proc/self/task').iterdir()]
    except OSError:   # pragma: no cover - no procfs
        return [0]


def apply_scheduling(nodes) -> list:
    """
    Apply the nodes' ``realtime_priority`` (SCHED_FIFO) and ``cpu`` to every thread.

    The highest priority and the first CPU asked for win. Returns what was done or
    refused, one line each, as logged through the first node that asked.
    """
    wanted = [n for n in nodes if n.has_parameter('realtime_priority')]
    priority = max((n.get_parameter('realtime_priority').value for n in wanted), default=0)
    cpus = [n.get_parameter('cpu').value for n in wanted if n.get_parameter('cpu').value >= 0]
    lines = []
    if priority > 0:
        try:
            for tid in _threads():
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            lines.append(('info', f'SCHED_FIFO priority {priority} on every thread'))
        except (OSError, AttributeError) as exc:
            lines.append(('warning', f'SCHED_FIFO priority {priority} refused ({exc}); '
                                     'running on the normal scheduler'))
    if cpus:
        try:
            for tid in _threads():
                os.sched_setaffinity(tid, {cpus[0]})
            lines.append(('info', f'pinned to CPU {cpus[0]}'))
        except (OSError, AttributeError) as exc:
            lines.append(('warning', f'CPU affinity {cpus[0]} refused ({exc})'))
    for level, text in lines:
        getattr(wanted[0].get_logger(), level)(text)
    return lines


def spin(executor, nodes):
    """Spin ``executor`` until shutdown, calling the nodes' on_deadline at their deadlines."""
    timed = [node for node in nodes if hasattr(node, 'deadline_ns')]
    while rclpy.ok():
        timeout = SPIN_TIMEOUT
        now = time.monotonic_ns()
        for node in timed:
            deadline = node.deadline_ns()
            if deadline is None:
                continue
            if deadline <= now:
                node.on_deadline(now)
                now = time.monotonic_ns()
                deadline = node.deadline_ns()
                if deadline is None:
                    continue
            timeout = min(timeout, max(0.0, (deadline - now) * 1e-9))
        executor.spin_once(timeout_sec=timeout)


def run_nodes(factories, args=None) -> int:
    """
    Create the nodes from ``factories`` and spin them on one executor until shut down.

    The Jazzy main() pattern: spin (as a spin_once loop: EventsExecutor.spin() fires no
    callbacks with this rclpy, 7.1.5 from PyPI); KeyboardInterrupt (SIGINT) and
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
        apply_scheduling(nodes)
        try:
            spin(executor, nodes)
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
