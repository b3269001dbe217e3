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

A controller itself sends a zero too, where its command holds (without sim time), following
:class:`ControllerZero`, the rules C1-C3:

- C1: once it answered with a non-zero torque and then answered nothing for
  ``input_timeout`` (its input stale, or every sample refused), exactly one zero;
- C2: when it is deactivated or stops (SIGINT, SIGTERM, shutdown) owing a zero, one zero,
  unless a peer has claimed the loop;
- C3: a yield to a peer's claim (a hand-over) sends none: the peer answers.
"""
import math
from typing import Optional


class _ZeroWhenDue:
    """
    The timeout of W3 and C1: ``tick`` gives one zero once ``deadline_ns`` has passed.

    A subclass says when (``deadline_ns``, None: not due) and forgets it (``_zero_sent``).
    """

    def tick(self, now_ns: int) -> Optional[float]:
        """Return 0.0 once the deadline has passed (then None until it is set again)."""
        due = self.deadline_ns()
        if due is None or now_ns < due:
            return None
        self._zero_sent()
        return 0.0


class CommandWatchdog(_ZeroWhenDue):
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

    def _zero_sent(self):
        self.timed_out = True

    def stop(self) -> Optional[float]:
        """Return the last zero of W4 (None if nothing was ever sent)."""
        if self.last_ns is None:
            return None
        self.timed_out = True
        return 0.0


class ControllerZero(_ZeroWhenDue):
    """
    A controller's own last zero, where its command holds (rules C1-C3 of the module).

    Only without sim time (a real actuator, or ros2_control holding the last command): in
    simulation the plant's ``command_timeout`` zeroes a stale effort itself. Time is the
    steady clock in integer nanoseconds, as for :class:`CommandWatchdog`.
    """

    def __init__(self, timeout_ns: int):
        """Owe no zero until a non-zero answer; ``timeout_ns`` 0: no C1."""
        self.timeout_ns = timeout_ns
        self.last_ns = None     # when the last non-zero answer went out (None: none owed)

    def answered(self, now_ns: int, torque: float):
        """Note an answer published at ``now_ns``: a non-zero one is owed a zero."""
        self.last_ns = now_ns if torque != 0.0 else None

    def yielded(self):
        """Note a yield to a peer's claim (C3): the peer answers, no zero is owed."""
        self.last_ns = None

    def deadline_ns(self) -> Optional[int]:
        """Return when the C1 zero is due, None when none is."""
        if self.last_ns is None or not self.timeout_ns:
            return None
        return self.last_ns + self.timeout_ns

    def _zero_sent(self):
        self.last_ns = None

    def stop(self, peer_claimed: bool) -> Optional[float]:
        """Return the C2 zero of a deactivation or a stop; None if not owed or a peer claimed."""
        owed, self.last_ns = self.last_ns is not None, None
        return 0.0 if owed and not peer_claimed else None
