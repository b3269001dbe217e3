"""
The watchdog's rules W1-W4 and a controller's own zero C1-C3 (contract/watchdog.py), no ROS.

Each case is a sequence of events, ``('command', ms, value)``, ``('tick', ms)`` or
``('stop',)``, and what the watchdog sends for each (``None``: nothing); a command's
reason is checked by its words. Every rule has a deliberately broken variant that the
tables catch.
"""
import math

from iwip_rise_ros.contract.watchdog import CommandWatchdog, ControllerZero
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


# The controller's own zero (ControllerZero, C1-C3): events ('answer', ms, torque),
# ('tick', ms), ('yield',), ('stop', peer_claimed) and what it sends for each.
CONTROLLER_CASES = {
    'C1 one zero once nothing was answered for the timeout, then silence': [
        (('answer', 0, 1.5), None), (('tick', 19), None), (('answer', 10, -1.0), None),
        (('tick', 29), None), (('tick', 30), 0.0), (('tick', 31), None),
        (('tick', 1000), None), (('stop', False), None)],
    'C1 nothing owed before a non-zero answer, or after a zero one': [
        (('tick', 1000), None), (('answer', 1000, 0.0), None), (('tick', 2000), None),
        (('stop', False), None)],
    'C2 one zero at a deactivation or stop owing one': [
        (('answer', 0, 2.0), None), (('stop', False), 0.0), (('stop', False), None),
        (('tick', 100), None)],
    'C2 none when a peer has claimed the loop': [
        (('answer', 0, 2.0), None), (('stop', True), None), (('tick', 100), None)],
    'C3 a yield owes nothing': [
        (('answer', 0, 2.0), None), (('yield',), None), (('tick', 100), None),
        (('stop', False), None)],
}


def _replay_controller(zero_type, events) -> list:
    zero, sent = zero_type(TIMEOUT_MS * MS), []
    for event in events:
        kind = event[0]
        if kind == 'answer':
            zero.answered(event[1] * MS, event[2])
            sent.append(None)
        elif kind == 'tick':
            sent.append(zero.tick(event[1] * MS))
        elif kind == 'yield':
            zero.yielded()
            sent.append(None)
        else:
            sent.append(zero.stop(event[1]))
    return sent


@pytest.mark.parametrize('name', CONTROLLER_CASES)
def test_the_controllers_own_zero_follows_rules_c1_to_c3(name):
    events = CONTROLLER_CASES[name]
    assert _replay_controller(ControllerZero, [e for e, _ in events]) == [
        want for _, want in events]


class ZeroEveryTick(ControllerZero):
    """Broken C1: a zero at every tick past the timeout."""

    def tick(self, now_ns):
        due = self.deadline_ns()
        return 0.0 if due is not None and now_ns >= due else None


class ZeroDespiteAPeer(ControllerZero):
    """Broken C2: a zero at a stop even when a peer has claimed the loop."""

    def stop(self, peer_claimed):
        return super().stop(False)


class ZeroAfterAYield(ControllerZero):
    """Broken C3: a yield keeps the zero owed."""

    def yielded(self):
        pass


@pytest.mark.parametrize('broken', [ZeroEveryTick, ZeroDespiteAPeer, ZeroAfterAYield])
def test_each_broken_controller_zero_rule_fails_a_table(broken):
    assert any(_replay_controller(broken, [e for e, _ in events]) != [w for _, w in events]
               for events in CONTROLLER_CASES.values())
