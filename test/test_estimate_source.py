"""
The lost-differentiator rule (docs/contract.md): which estimate drives a controller.

Tables of event sequences on :class:`EstimateSource`, each with at least one deliberately
broken variant that it catches. Stamps in ms; estimate_timeout 30 ms, handback_time 200 ms,
handback_tolerance 0.01 (the defaults).
"""
from iwip_rise_ros.contract.estimate_source import (EstimateSource, FALLBACK, FALLBACK_KEPT,
                                                    PRIMARY)
from iwip_rise_ros.contract.stamps import from_seconds
import pytest

MS = 1_000_000


def summary(decision) -> str:
    """'drive' or 'skip', with the switch ('->fallback (lag N ms)', '->primary')."""
    text = 'drive' if decision.drive else 'skip'
    if decision.switch == FALLBACK:
        text += f' ->fallback (lag {decision.lag // MS} ms)'
    elif decision.switch == PRIMARY:
        text += ' ->primary'
    return text


def play(events, cls=EstimateSource, **settings) -> list:
    """Events: ('js', k, theta1, rate) fallback estimates, ('est', k, theta1, rate), ..."""
    source = cls(**settings)
    out = []
    for kind, *args in events:
        if kind == 'js':
            out.append(summary(source.fallback_sample(args[0] * MS, *args[1:])))
        elif kind == 'est':
            out.append(summary(source.primary_sample(args[0] * MS, *args[1:])))
        else:
            getattr(source, kind)()
    return out


def both(*stamps, offset=0.0, rate_offset=0.0):
    """For each stamp: the fallback estimate, then the primary's (off by ``offset``)."""
    events = []
    for k in stamps:
        events += [('js', k, 0.1, 0.0), ('est', k, 0.1 + offset, rate_offset)]
    return events


def lost_at(k):
    """Both streams up to k, then joint_states alone until the fallback takes over."""
    return both(*range(k + 1)) + [('js', j, 0.1, 0.0) for j in range(k + 1, k + 32)]


LOST = ['skip', 'drive'] * 11 + ['skip'] * 30 + ['drive ->fallback (lag 31 ms)']

# Lag detection: the fallback takes over at the first joint_states sample more than
# estimate_timeout after the primary's last stamp (before any: the first joint_states one).
LAG = {
    'the primary drives, the fallback is skipped': (both(0, 1, 2), {}, ['skip', 'drive'] * 3),
    'lost after 10: takes over at 41': (lost_at(10), {}, LOST),
    'exactly the timeout: not yet': (
        both(0) + [('js', j, 0.1, 0.0) for j in range(1, 31)], {}, ['skip', 'drive'] +
        ['skip'] * 30),
    'never an estimate: from the first joint_states': (
        [('js', j, 0.1, 0.0) for j in range(5, 37)], {},
        ['skip'] * 31 + ['drive ->fallback (lag 31 ms)']),
    'timeout 0: never': (lost_at(10), {'estimate_timeout': 0.0},
                         ['skip', 'drive'] * 11 + ['skip'] * 31),
    'on the fallback: it drives, the primary is skipped': (
        lost_at(10) + [('js', 42, 0.1, 0.0), ('est', 42, 0.5, 0.0)], {},
        LOST + ['drive', 'skip']),
    'restart: the lag counts from the new first stamp': (
        both(0) + [('restart',)] + [('js', j, 0.1, 0.0) for j in range(100, 131)], {},
        ['skip', 'drive'] + ['skip'] * 31),
}

# Hand-back: estimates agreeing with the fallback's of the same stamp (theta1 and
# theta1_dot each within the tolerance) at every sample for handback_time hand back; that
# sample is still the fallback's.
BACK = lost_at(10)


def _back(offset=0.0, rate_offset=0.0, stamps=range(50, 251)):
    return BACK + both(*stamps, offset=offset, rate_offset=rate_offset)


AGREE = ['drive', 'skip'] * 200 + ['drive', 'skip ->primary']
HANDBACK = {
    'agreement for handback_time: hands back': (_back(), {}, LOST + AGREE),
    'then the primary drives again': (
        _back() + both(251), {}, LOST + AGREE + ['skip', 'drive']),
    'one disagreement restarts the count': (
        BACK + both(*range(50, 100)) + both(100, offset=0.02) + both(*range(101, 302)), {},
        LOST + ['drive', 'skip'] * 251 + ['drive', 'skip ->primary']),
    'theta1_dot must agree too': (_back(rate_offset=0.02), {}, LOST + ['drive', 'skip'] * 201),
    'within the tolerance': (_back(offset=0.009, rate_offset=-0.009), {}, LOST + AGREE),
    'a stamp without a fallback estimate disagrees': (
        BACK + both(*range(50, 100)) + [('est', 100, 0.1, 0.0)] + both(*range(101, 302)), {},
        LOST + ['drive', 'skip'] * 50 + ['skip'] + ['drive', 'skip'] * 200
        + ['drive', 'skip ->primary']),
}


def test_estimates_kept_are_bounded_oldest_first():
    source = EstimateSource()
    for k in range(FALLBACK_KEPT + 10):
        source.fallback_sample(k * MS, 0.1, 0.0)
    assert len(source.estimates) == FALLBACK_KEPT
    assert next(iter(source.estimates)) == 10 * MS


def test_takeovers_are_counted():
    source = EstimateSource()
    for event in lost_at(10):
        (source.fallback_sample if event[0] == 'js' else source.primary_sample)(
            event[1] * MS, *event[2:])
    assert source.fallback and source.takeovers == 1


TABLES = {'lag': LAG, 'handback': HANDBACK}


@pytest.mark.parametrize('table', sorted(TABLES))
def test_the_rules_hold(table):
    for name, (events, settings, expected) in TABLES[table].items():
        assert play(events, **settings) == expected, name


# --- broken rules ---------------------------------------------------------------------------

class LagFromFirst(EstimateSource):
    """Lag broken: measured from the first joint_states stamp, always."""

    def fallback_sample(self, ns, theta1, theta1_dot):
        saved, self.primary_ns = self.primary_ns, None
        try:
            return super().fallback_sample(ns, theta1, theta1_dot)
        finally:
            self.primary_ns = saved


class ZeroIsImmediate(EstimateSource):
    """Lag broken: estimate_timeout 0 takes over at once instead of never."""

    def fallback_sample(self, ns, theta1, theta1_dot):
        if self.estimate_timeout == 0.0:
            self.estimate_timeout = 1e-12
        return super().fallback_sample(ns, theta1, theta1_dot)


class AtTheTimeout(EstimateSource):
    """Lag broken: takes over at the timeout, not after it."""

    def late(self, lag):
        return lag >= from_seconds(self.estimate_timeout)


class NoCountRestart(EstimateSource):
    """Hand-back broken: a disagreement does not restart the agreement time."""

    def primary_sample(self, ns, theta1, theta1_dot):
        since = self.agree_since
        decision = super().primary_sample(ns, theta1, theta1_dot)
        if self.agree_since is None and since is not None and self.fallback:
            self.agree_since = since
        return decision


class AngleOnly(EstimateSource):
    """Hand-back broken: only theta1 is compared."""

    def agrees(self, ns, theta1, theta1_dot):
        fallback = self.estimates.get(ns)
        return fallback is not None and abs(fallback[0] - theta1) < self.handback_tolerance


class AnyStamp(EstimateSource):
    """Hand-back broken: compared with the latest fallback estimate, whatever its stamp."""

    def agrees(self, ns, theta1, theta1_dot):
        if not self.estimates:
            return False
        last = next(reversed(self.estimates))
        return super().agrees(last, theta1, theta1_dot)


class DrivesOnHandback(EstimateSource):
    """Hand-back broken: the hand-back sample is driven by the primary as well."""

    def primary_sample(self, ns, theta1, theta1_dot):
        decision = super().primary_sample(ns, theta1, theta1_dot)
        return type(decision)(True, decision.switch) if decision.switch else decision


BROKEN = [(LagFromFirst, 'lag'), (ZeroIsImmediate, 'lag'), (AtTheTimeout, 'lag'),
          (NoCountRestart, 'handback'), (AngleOnly, 'handback'), (AnyStamp, 'handback'),
          (DrivesOnHandback, 'handback')]


@pytest.mark.parametrize('cls, table', BROKEN, ids=[f'{c.__name__}-{t}' for c, t in BROKEN])
def test_each_broken_rule_fails_its_table(cls, table):
    wrong = [name for name, (events, settings, expected) in TABLES[table].items()
             if play(events, cls, **settings) != expected]
    assert wrong, f'{cls.__name__} passes the {table} table'
