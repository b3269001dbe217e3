"""
The command watchdog's rules W1-W4 (contract/watchdog.py) as tables of events, no ROS.

Each case is a sequence of events, ``('command', ms, value)``, ``('tick', ms)`` or
``('stop',)``, and what the watchdog sends for each (``None``: nothing); a command's
reason is checked by its words. Every rule has a deliberately broken variant that the
tables catch.
"""
import math

from iwip_rise_ros.contract.watchdog import CommandWatchdog
import pytest

TIMEOUT_MS = 20
LIMIT = 5.0
MS = 1_000_000

CASES = {
    'W1 forwarded as is, W3 one zero, then silence until the next command': [
        (('command', 0, 1.5), 1.5), (('tick', 10), None), (('command', 15, -2.0), -2.0),
        (('tick', 34), None), (('tick', 35), 0.0), (('tick', 40), None),
        (('tick', 1000), None), (('command', 1001, 0.5), 0.5), (('tick', 1021), 0.0)],
    'W4 nothing before the first command, not even at stop': [
        (('tick', 0), None), (('tick', 10_000), None), (('stop',), None)],
    'W2 a non-finite or too large command is replaced by zero, and is a command': [
        (('command', 0, math.nan), (0.0, 'not finite')),
        (('command', 1, math.inf), (0.0, 'not finite')),
        (('command', 2, 5.0), 5.0), (('command', 3, 5.01), (0.0, 'beyond the limit 5')),
        (('command', 4, -6.0), (0.0, 'beyond the limit 5')),
        (('tick', 23), None), (('tick', 24), 0.0)],
    'W4 one zero at stop once anything was sent': [
        (('command', 0, 1.0), 1.0), (('stop',), 0.0)],
    'W4 also after the zero of a timeout': [
        (('command', 0, 1.0), 1.0), (('tick', 20), 0.0), (('stop',), 0.0)],
}


def _replay(watchdog_type, events) -> list:
    """Feed ``events`` to a new watchdog; return what it sent for each, as the cases do."""
    dog = watchdog_type(TIMEOUT_MS * MS, LIMIT)
    out = []
    for event, _ in events:
        if event[0] == 'command':
            value, reason = dog.command(event[1] * MS, event[2])
            out.append((value, reason) if reason else value)
        elif event[0] == 'tick':
            out.append(dog.tick(event[1] * MS))
        else:
            out.append(dog.stop())
    return out


def _holds(watchdog_type, events) -> bool:
    for got, (_, want) in zip(_replay(watchdog_type, events), events):
        if isinstance(want, tuple):
            if not (isinstance(got, tuple) and got[0] == want[0] and want[1] in got[1]):
                return False
        elif got != want:
            return False
    return True


@pytest.mark.parametrize('case', sorted(CASES))
def test_the_watchdog_follows_its_rules(case):
    events = CASES[case]
    assert _holds(CommandWatchdog, events), list(zip(events, _replay(CommandWatchdog, events)))


def test_the_deadline_is_the_last_command_plus_the_timeout_until_the_zero():
    dog = CommandWatchdog(TIMEOUT_MS * MS, LIMIT)
    assert dog.deadline_ns() is None
    dog.command(7 * MS, 1.0)
    assert dog.deadline_ns() == 27 * MS
    assert dog.tick(27 * MS) == 0.0 and dog.deadline_ns() is None


class _Repeats(CommandWatchdog):
    def tick(self, now_ns):      # W3 broken: a zero at every tick past the timeout
        if self.last_ns is not None and now_ns >= self.last_ns + self.timeout_ns:
            return 0.0
        return None


class _ForwardsNan(CommandWatchdog):
    def command(self, now_ns, value):     # W2 broken: NaN goes through
        if math.isnan(value):
            self.last_ns, self.timed_out = now_ns, False
            return value, ''
        return super().command(now_ns, value)


class _NoLimit(CommandWatchdog):
    def command(self, now_ns, value):     # W2 broken: the limit is ignored
        self.limit = math.inf
        return super().command(now_ns, value)


class _Early(CommandWatchdog):
    def tick(self, now_ns):      # W4 broken: a zero before any command
        return 0.0 if self.last_ns is None else super().tick(now_ns)


class _SilentStop(CommandWatchdog):
    def stop(self):              # W4 broken: nothing at stop
        return None


class _Late(CommandWatchdog):
    def deadline_ns(self):       # W3 broken: twice the timeout
        due = super().deadline_ns()
        return None if due is None else due + self.timeout_ns


@pytest.mark.parametrize('broken', [_Repeats, _ForwardsNan, _NoLimit, _Early, _SilentStop,
                                    _Late], ids=lambda t: t.__name__)
def test_each_broken_rule_fails_a_table(broken):
    assert not all(_holds(broken, events) for events in CASES.values())
