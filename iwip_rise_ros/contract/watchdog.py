"""
The safe command path to hardware (issue 21): a watchdog between controller and wheel; no ROS.

A forward effort controller of ros2_control (``JointGroupEffortController``) holds its last
command forever and drops NaN: a controller that dies, hangs or loses its input leaves the
wheel at its last torque. The ``command_watchdog`` node stands in between and follows
:class:`CommandWatchdog`, the rules W1-W4 of ``docs/contract.md``:

- W1: a finite command within ``limit`` is forwarded as it is;
- W2: a command that is not finite or beyond ``limit`` is replaced by zero (with the reason);
- W3: once no command came for ``timeout``, exactly one zero is sent, then nothing until
  the next command;
- W4: at its stop, once anything was sent, one zero is sent; before the first command,
  nothing.

Time is a steady clock in integer nanoseconds (the hardware's real time, also under sim
time); the node calls :meth:`CommandWatchdog.tick` at :meth:`CommandWatchdog.deadline_ns`.
"""
import math
from typing import Optional


class CommandWatchdog:
    """Forward commands; one zero when they stop (rules W1-W4 of the module)."""

    def __init__(self, timeout_ns: int, limit: float):
        """Send nothing until the first command."""
        self.timeout_ns, self.limit = timeout_ns, limit
        self.last_ns = None      # when the last command came (None: none yet, nothing sent)
        self.timed_out = False   # the zero of W3 (or W4) was sent since the last command

    def command(self, now_ns: int, value: float) -> tuple:
        """Return (the value to send, the reason it is not ``value``, '' if it is): W1, W2."""
        reason = ''
        if not math.isfinite(value):
            reason = f'command {value!r} is not finite: sent 0'
        elif abs(value) > self.limit:
            reason = f'command {value:g} N m is beyond the limit {self.limit:g} N m: sent 0'
        self.last_ns, self.timed_out = now_ns, False
        return (0.0 if reason else value), reason

    def deadline_ns(self) -> Optional[int]:
        """Return when the W3 zero is due, None when none is (no command, or sent)."""
        if self.last_ns is None or self.timed_out:
            return None
        return self.last_ns + self.timeout_ns

    def tick(self, now_ns: int) -> Optional[float]:
        """Return 0.0 once ``timeout`` has passed since the last command (W3), else None."""
        due = self.deadline_ns()
        if due is None or now_ns < due:
            return None
        self.timed_out = True
        return 0.0

    def stop(self) -> Optional[float]:
        """Return the last zero of W4 (None if nothing was ever sent)."""
        if self.last_ns is None:
            return None
        self.timed_out = True
        return 0.0
