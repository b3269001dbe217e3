"""
Admission of joint-state samples: physical plausibility and stamp rules (contract.topics).

ROS-free: the nodes (``nodes.messages.SampleInput``) feed it stamps in integer
nanoseconds, the values of a parsed JointState and, with ``use_sim_time``, their clock.
"""
from dataclasses import dataclass
import math

from ..contract.parameters import PLAUSIBILITY, STAMP_RULES

SHOWN = 80   # characters of bad input quoted in a reason (a 10,000-name message stays short)


def quote(value) -> str:
    """Return ``repr(value)`` cut to SHOWN characters, with the full length if cut."""
    text = repr(value)
    if len(text) <= SHOWN:
        return text
    return f'{text[:SHOWN]}... ({len(text)} characters)'


@dataclass(frozen=True)
class Bounds:
    """Physical bounds of a sample; defaults from ``contract.parameters.PLAUSIBILITY``."""

    max_angle: float = PLAUSIBILITY[0].default
    max_velocity: float = PLAUSIBILITY[1].default
    max_wheel_speed: float = PLAUSIBILITY[2].default
    max_torque: float = PLAUSIBILITY[3].default

    @classmethod
    def from_values(cls, values: dict) -> 'Bounds':
        """Build from a node's parameter values (the PLAUSIBILITY rows)."""
        return cls(**{spec.name: values[spec.name] for spec in PLAUSIBILITY})

    def violation(self, theta1: float, theta1_dot: float, wheel_speed: float,
                  efforts=()) -> str:
        """
        Return why the sample is implausible ('' if it is not).

        ``theta1_dot`` may be NaN (joint_states carries no pendulum speed): then unchecked.
        The reason names the kind first ('angle', 'velocity', 'wheel speed', 'torque'),
        so that drops are counted by kind.
        """
        if not abs(theta1) <= self.max_angle:
            return f'angle: |theta1| = {abs(theta1):.3g} rad > max_angle {self.max_angle:g}'
        if not math.isnan(theta1_dot) and not abs(theta1_dot) <= self.max_velocity:
            return (f'velocity: |theta1_dot| = {abs(theta1_dot):.3g} rad/s > max_velocity '
                    f'{self.max_velocity:g}')
        if not abs(wheel_speed) <= self.max_wheel_speed:
            return (f'wheel speed: {abs(wheel_speed):.3g} rad/s > max_wheel_speed '
                    f'{self.max_wheel_speed:g}')
        for value in efforts:
            if not abs(value) <= self.max_torque:
                return f'torque: |{value:.3g}| N m > max_torque {self.max_torque:g}'
        return ''


class StampGate:
    """
    Places sample stamps (integer ns) against the last one accepted and the node's clock.

    ``classify(ns, now)`` returns ``(kind, value)``: ``('first', None)``, ``('new', dt)``,
    ``('repeat', None)`` for the stamp already accepted, ``('restart', None)`` when the
    source restarted (a new plant, a replayed bag: the stamps went back and the clock with
    them), ``('resync', dt)`` when a stream resumed after a gap, or ``('reject', reason)``.
    The rules are those of the topic contract (contract.topics): with a clock (``now`` not
    None: the node's sim time, ``stalled`` the wall time since it last moved), a stamp
    ahead of it by more than ``future_tolerance`` (plus ``stalled``) or older than
    ``max_age`` is rejected, and a stamp ahead of the last accepted by more than
    ``max_jump`` periods is a resync; without a clock, it is rejected. A stamp behind the
    last accepted is rejected, unless ``RUN`` rejected samples in a row form a consistent
    run (each after the previous by at most ``max_jump`` periods and, with a clock, no
    more than that behind it): the run's last sample then starts the stamps over, as a
    'restart' if the clock went back too (or without a clock), else as a 'resync' (the
    accepted stamp it went back below was junk ahead). Junk cannot move the clock, so one
    real restart gives one 'restart'.
    """

    RUN = 10

    def __init__(self, period: float = 1e-3, future_tolerance: float = STAMP_RULES[0].default,
                 max_jump: int = STAMP_RULES[1].default, max_age: float = 0.0):
        """Period and tolerances in seconds; ``max_age`` 0: no age check."""
        self.period_ns = int(round(period * 1e9))
        self.future_ns = int(round(future_tolerance * 1e9))
        self.max_jump = max_jump
        self.max_age_ns = int(round(max_age * 1e9))
        self.last_ns = None
        self.max_clock = None   # the latest clock seen since the stamps started over
        self._run = []          # stamps of the consecutive rejected samples, a candidate run

    @property
    def jump_ns(self) -> int:
        """Return the largest admitted step between consecutive stamps [ns]."""
        return self.max_jump * self.period_ns

    def _clock_reason(self, ns: int, now, stalled: int) -> str:
        if now is None:
            return ''
        if ns > now + stalled + self.future_ns:
            return (f'stamp ahead of the clock: {quote(ns * 1e-9)} s > clock '
                    f'{now * 1e-9:.6f} s + future_tolerance {self.future_ns * 1e-9:g} s')
        if self.max_age_ns and now - ns > self.max_age_ns:
            return f'older than input_timeout {self.max_age_ns * 1e-9:g} s'
        return ''

    def classify(self, ns: int, now=None, stalled: int = 0) -> tuple:
        """
        Place stamp ``ns`` (clock ``now`` in ns, None without one); see the class doc.

        ``stalled``: wall ns since the clock last moved; the future check allows for it
        (after a stall a node handles queued samples before the queued /clock).
        """
        reason = self._clock_reason(ns, now, stalled)
        clock_went_back = now is not None and self.max_clock is not None and \
            now < self.max_clock - self.jump_ns
        if now is not None and (self.max_clock is None or now > self.max_clock):
            self.max_clock = now
        if reason:
            self._run.clear()   # a sample outside the clock breaks any run
            return 'reject', reason
        last = self.last_ns
        if last is None:
            return 'first', None
        if ns == last:
            return 'repeat', None
        if last < ns <= last + self.jump_ns:
            self._run.clear()
            return 'new', (ns - last) * 1e-9
        if last < ns and now is not None:
            self._run.clear()   # a gap, but within the clock: the stream resumes
            return 'resync', (ns - last) * 1e-9
        run = self._run
        if now is not None and now - ns > self.jump_ns:
            run.clear()     # far behind the clock: not a restart (the clock did not go back)
            return 'reject', 'stamp went backwards'
        if run and not run[-1] <= ns <= run[-1] + self.jump_ns:
            run.clear()
        run.append(ns)
        if len(run) >= self.RUN:
            run.clear()
            if ns > last:
                return 'resync', (ns - last) * 1e-9
            if now is None or clock_went_back:
                self.max_clock = now
                return 'restart', None
            return 'resync', None   # back below an accepted stamp that was ahead (junk)
        if ns < last:
            return 'reject', 'stamp went backwards'
        return 'reject', (f'stamp jumped ahead: {(ns - last) * 1e-9:.6f} s, more than '
                          f'max_stamp_jump {self.max_jump} periods')

    def accept(self, ns: int):
        """Record ``ns`` as the last accepted stamp."""
        self.last_ns = ns

    def forget(self):
        """Start over: the next stamp is a first one."""
        self.last_ns = None
        self._run.clear()


class RateMeter:
    """Messages and rejected messages per second over the last whole second (fixed memory)."""

    def __init__(self):
        """Nothing counted yet."""
        self.rate = 0.0         # messages/s over the last complete window
        self.junk_rate = 0.0    # rejected messages/s over the last complete window
        self._start = None
        self._count = 0
        self._junk = 0

    def count(self, now: float, junk: bool) -> bool:
        """Count one message at wall time ``now`` [s]; True when a window just closed."""
        if self._start is None:
            self._start = now
        self._count += 1
        self._junk += junk
        elapsed = now - self._start
        if elapsed < 1.0:
            return False
        self.rate, self.junk_rate = self._count / elapsed, self._junk / elapsed
        self._start, self._count, self._junk = now, 0, 0
        return True
