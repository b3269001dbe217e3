"""
The nodes' ``main()``: one executor, a loop that sleeps to the nodes' deadlines, exit codes.

A node with ``deadline_ns()`` (the realtime plant) gets ``on_deadline(now_ns)`` called
at that steady-clock time: the loop spins the executor only until the earliest
deadline, so steps land on absolute deadlines rather than on an rclpy timer (a 1 kHz
rclpy timer delivers ~950 Hz here). The scheduling parameters (``realtime_priority``,
``cpu``; contract.parameters.SCHEDULING) of the nodes apply to the whole process.
"""
import ctypes
import os
from pathlib import Path
import signal
import sys
import time

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

SPIN_TIMEOUT = 0.1   # s: the longest wait, so a shutdown is seen this soon
BUS_SLICE = 10_000_000         # ns: the longest run of local deliveries without a spin
BUS_CHECK_PERIOD = 1_000_000_000   # ns: how often the local topics' writers are counted
PR_SET_TIMERSLACK = 29     # prctl(2) option (linux/prctl.h)
TIMER_SLACK_NS = 1000      # the kernel's default is 50 us


def reduce_timer_slack(ns: int = TIMER_SLACK_NS) -> bool:
    """
    Set the calling thread's timer slack to ``ns``; threads it starts later inherit it.

    With the default 50 us the kernel may wake a sleep to a deadline that much late
    (docs/benchmarks.md: realtime composed, lateness p50 0.13 -> 0.08 ms with 1 us).
    Return whether it was set (not on a system without prctl).
    """
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_TIMERSLACK, ns, 0, 0, 0) == 0
    except (OSError, AttributeError):    # pragma: no cover - not Linux
        return False


def make_executor():
    """Return an EventsExecutor (2-4x the SingleThreadedExecutor here), else single-threaded."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - rclpy without the experimental executor
        return rclpy.executors.SingleThreadedExecutor()
    return EventsExecutor()


def log(logger, level: str, text: str):
    """
    Log ``text`` at ``level`` ('info', 'warning' or 'error'), the core's (level, text) pairs.

    One call site a severity: rclpy raises ValueError ("Logger severity cannot be changed
    between calls") when one line logs at two severities, which crashed the controller
    when its fallback logs went from a warning to an info.
    """
    if level == 'error':
        logger.error(text)
    elif level == 'warning':
        logger.warning(text)
    else:
        logger.info(text)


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
        log(wanted[0].get_logger(), level, text)
    return lines


def spin(executor, nodes, stop=(), bus=None):
    """
    Spin ``executor`` until shutdown or ``stop``, calling the nodes' on_deadline in time.

    With a ``bus`` (nodes.local_bus), its queued deliveries are made between the spins,
    never past a node's deadline unless the bus is behind (then the loop's backlog goes
    first, up to ``BUS_SLICE``), with a spin of the executor at least every
    ``BUS_SLICE``; an outside writer of its topics is warned about (checked every
    ``BUS_CHECK_PERIOD``).
    """
    timed = [node for node in nodes if hasattr(node, 'deadline_ns')]
    check_at = spun_at = 0
    while rclpy.ok() and not stop:
        timeout = SPIN_TIMEOUT
        now = time.monotonic_ns()
        soonest = None      # the earliest deadline [ns]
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
            soonest = deadline if soonest is None else min(soonest, deadline)
        if bus is not None:
            if bus.pending():
                end = now + BUS_SLICE
                bus.drain(end if soonest is None else min(end, soonest), end)
                if time.monotonic_ns() - spun_at < BUS_SLICE:
                    # The deadlines again (a delivery may have set one: the plant starts
                    # on its first answer), then the rest of the queue or the sleep.
                    continue
                timeout = 0.0   # the executor at least every slice
            if now >= check_at:
                check_at = now + BUS_CHECK_PERIOD
                for topic in bus.outside_writers(nodes[0]):
                    nodes[0].get_logger().warning(
                        f'{topic} has a writer outside this process: it is not heard, the '
                        'composed nodes hand that topic over in process (run the nodes as '
                        'processes to mix them)')
        executor.spin_once(timeout_sec=timeout)
        spun_at = time.monotonic_ns()


def run_nodes(factories, args=None, bus=None) -> int:
    """
    Create the nodes from ``factories`` and spin them on one executor until shut down.

    ``bus``: the nodes' LocalBus (``composed``), drained by the spin loop. The process's
    timer slack is 1 us (``reduce_timer_slack``), so that sleeps end on their deadlines.

    The Jazzy main() pattern, with rclpy's signal handlers replaced: SIGINT and SIGTERM
    only raise a flag that the spin loop checks at least every 0.1 s (it spins until the
    next deadline of a node that has one, the plant, then calls its ``on_deadline``), so
    that no callback is cut off mid-publish (no "publisher's context is invalid" from a
    timer) and the nodes are destroyed before the context, each after its ``on_stop()`` if
    it has one (the watchdog's last zero); ExternalShutdownException or a node shutting the
    context down end it too. Invalid parameters or an unreadable params
    file at start-up print one line and return 2.
    """
    stop = []
    reduce_timer_slack()    # before rclpy.init: its threads inherit it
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
        apply_scheduling(nodes)
        try:
            spin(executor, nodes, stop, bus)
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
        if bus is not None:
            bus.flush_sinks()       # a recorder in process gets the last samples
        for node in nodes:
            if hasattr(node, 'on_stop') and rclpy.ok():
                node.on_stop()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def first_line(exc) -> str:
    """Return the first non-empty line of an exception's message (rcl's are multi-line)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__
