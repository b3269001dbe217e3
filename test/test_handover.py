"""
The hand-over rules of the topic contract (docs/contract.md, rules 1-4), without ROS.

Each rule is a table of event sequences with the decision expected at every sample, played
on :class:`Handover`. Each table also catches at least one deliberately broken rule (a
subclass that gets that rule wrong), as test_metrics catches wrong formulas: a table that
cannot fail proves nothing. Stamps in ms, one period = 1 ms.
"""
from iwip_rise_ros.contract.handover import FAILOVER_ARMING, Handover, Peer
from iwip_rise_ros.contract.stamps import from_seconds
from iwip_rise_ros.contract.topics import HANDOVER_LEAD, PEER_WINDOW
import pytest

MS = 1_000_000
ME, OTHER = '/rise_controller', '/smc_controller'   # OTHER > ME: it wins a tie
THIRD = '/adaptive_rise_controller'


def summary(decision) -> str:
    """'claim@k!' (announced), 'failover', 'yield:<peer>', then take, answer or track."""
    parts = []
    if decision.fail_over:
        parts.append('failover')
    if decision.claim is not None:
        parts.append(f'claim@{decision.claim // MS}' + ('!' if decision.announce else ''))
    if decision.yield_to is not None:
        parts.append(f'yield:{decision.yield_to}')
    parts.append('take' if decision.take_over else 'answer' if decision.answer else 'track')
    return ' '.join(parts)


def play(events, cls=Handover, **settings) -> list:
    """Play ``events`` on a fresh ``cls``; return the summaries of the samples."""
    machine = cls(ME, **settings)
    out = []
    for event in events:
        kind, *args = event
        if kind == 'sample':
            decision = machine.sample(args[0] * MS, MS)
            machine.stepped(decision)
            out.append(summary(decision))
        elif kind == 'peer':
            name, stamp, answered, since = args
            machine.peer(name, stamp * MS, answered, None if since is None else since * MS)
        elif kind == 'efforts':        # n efforts, each dated by the sample handled then
            handled, n = args
            for _ in range(n):
                machine.effort(None if handled is None else handled * MS)
        else:
            getattr(machine, kind)()
    return out


def samples(*stamps):
    return [('sample', k) for k in stamps]


def armed(last_effort=10, failover_timeout=0.003):
    """Return events and settings of a standby armed for failover up to ``last_effort``."""
    return [('efforts', last_effort, FAILOVER_ARMING)], {
        'failover': True, 'failover_timeout': failover_timeout}


L = HANDOVER_LEAD

# Rule 1: a claim. An activation with no answering peer in sight answers at once, holding the
# applied torque; with one it claims k + LEAD (announced) and tracks until then;
# handover_at later than k claims that stamp, whoever answers meanwhile.
CLAIMS = {
    'alone: answers at once': (
        [('activate',), *samples(5, 6, 7)], {}, ['claim@5 take', 'answer', 'answer']),
    'a standby tracks': ([*samples(5, 6)], {}, ['track', 'track']),
    'peer answering: lead': (
        [('peer', OTHER, 4, True, 0), ('activate',), *samples(5, 6, 5 + L - 1, 5 + L, 6 + L)],
        {}, [f'claim@{5 + L}! track', 'track', 'track', 'take', 'answer']),
    'inactive peer: no claim in sight': (
        [('peer', OTHER, 4, False, None), ('activate',), *samples(5)], {}, ['claim@5 take']),
    'a claim ahead, nobody answering: answers at once, yields at it': (
        [('peer', OTHER, 0, False, 2000), ('activate',), *samples(0),
         ('peer', OTHER, 1999, False, 2000), *samples(1999, 2000)], {},
        ['claim@0 take', 'answer', f'yield:{OTHER} track']),
    'peer older than PEER_WINDOW: not in sight': (
        [('peer', OTHER, 0, True, 0), ('activate',), *samples(PEER_WINDOW + 1)], {},
        [f'claim@{PEER_WINDOW + 1} take']),
    'peer at the edge of PEER_WINDOW: in sight': (
        [('peer', OTHER, 0, True, 0), ('activate',), *samples(PEER_WINDOW)], {},
        [f'claim@{PEER_WINDOW + L}! track']),
    'handover_at ahead: that stamp': (
        [('activate',), *samples(5, 499, 500)], {'handover_at': 0.5},
        ['claim@500! track', 'track', 'take']),
    'handover_at past: the lead': (
        [('peer', OTHER, 4, True, 0), ('activate',), *samples(5)], {'handover_at': 0.002},
        [f'claim@{5 + L}! track']),
    'deactivated before its claim: no answer': (
        [('peer', OTHER, 4, True, 0), ('activate',), *samples(5), ('deactivate',),
         *samples(5 + L)], {}, [f'claim@{5 + L}! track', 'track']),
    'restart: claims again': (
        [('activate',), *samples(5, 6), ('restart',), *samples(0)], {},
        ['claim@5 take', 'answer', 'claim@0 take']),
}

# Rule 2: the controller answering sees a newer claim placed ahead (a planned hand-over):
# it answers the samples before ``since`` and yields at ``since``.
YIELDS = {
    'answers until since, yields at it': (
        [('activate',), *samples(1), ('peer', OTHER, 10, False, 110), *samples(11, 109, 110)],
        {}, ['claim@1 take', 'answer', 'answer', f'yield:{OTHER} track']),
    'an older claim is not followed': (
        [('peer', THIRD, 1, True, 0), ('peer', OTHER, 1, False, 50), ('activate',),
         *samples(2, 50, 2 + L)], {}, [f'claim@{2 + L}! track', 'track', 'take']),
    'after the yield: a standby': (
        [('activate',), *samples(1), ('peer', OTHER, 10, False, 20), *samples(20, 21)],
        {}, ['claim@1 take', f'yield:{OTHER} track', 'track']),
}

# Rule 3: conflicts. Two answer the same sample: the newest claim ((since, name)) wins; a
# claim not ahead of where it was first seen counts only once its owner answers.
CONFLICTS = {
    'a newer claim, answered: yield': (
        [('activate',), *samples(1), ('peer', OTHER, 30, True, 30), *samples(31)], {},
        ['claim@1 take', f'yield:{OTHER} track']),
    'a newer claim, not yet answered: keep answering': (
        [('activate',), *samples(1), ('peer', OTHER, 30, False, 30), *samples(31, 32),
         ('peer', OTHER, 32, True, 30), *samples(33)], {},
        ['claim@1 take', 'answer', 'answer', f'yield:{OTHER} track']),
    'an older claim: it yields, not I': (
        [('peer', OTHER, 1, True, 1), ('activate',), *samples(2), *samples(3 + L)], {},
        [f'claim@{2 + L}! track', 'take']),
    'same since: the greater name wins': (
        [('activate',), *samples(7), ('peer', OTHER, 7, True, 7), *samples(8)], {},
        ['claim@7 take', f'yield:{OTHER} track']),
    'a peer out of the window: ignored': (
        [('activate',), *samples(1), ('peer', OTHER, 30, True, 30),
         *samples(31 + PEER_WINDOW)], {}, ['claim@1 take', 'answer']),
}

# Rule 4: failover. A standby with failover, armed by FAILOVER_ARMING efforts, activates at
# the first sample more than failover_timeout after the one handled when the last effort
# came, and answers that very sample (no lead, even with a claim in sight).
FAILOVERS = {
    'fails over past the timeout': (
        samples(11, 13, 14, 15), ['track', 'track', 'failover claim@14 take', 'answer'], {}),
    'with a claim in sight: no lead': (
        [('peer', OTHER, 12, True, 0), *samples(14)], ['failover claim@14 take'], {}),
    'a later effort re-dates it': (
        [*samples(12), ('efforts', 12, 1), *samples(14, 15, 16)],
        ['track', 'track', 'track', 'failover claim@16 take'], {}),
    'a longer timeout': (samples(14, 20, 21), ['track', 'track', 'failover claim@21 take'],
                         {'failover_timeout': 0.01}),
}


def failover_case(name):
    events, expected, extra = FAILOVERS[name]
    prefix, settings = armed(**extra)
    return prefix + events, settings, expected


NOT_ARMED = {
    'too few efforts': ([('efforts', 10, FAILOVER_ARMING - 1), *samples(100)],
                        {'failover': True}, ['track']),
    'failover off': ([('efforts', 10, FAILOVER_ARMING), *samples(100)], {}, ['track']),
    'restart disarms': ([('efforts', 10, FAILOVER_ARMING), ('restart',), *samples(100)],
                        {'failover': True}, ['track']),
    'disarm': ([('efforts', 10, FAILOVER_ARMING), ('disarm',), *samples(100)],
               {'failover': True}, ['track']),
    'an active one never fails over': (
        [('activate',), *samples(10), ('efforts', 10, FAILOVER_ARMING), *samples(100)],
        {'failover': True}, ['claim@10 take', 'answer']),
    'no effort dated before any sample': (
        [('efforts', None, FAILOVER_ARMING), *samples(100)], {'failover': True}, ['track']),
}

TABLES = {'claims': CLAIMS, 'yields': YIELDS, 'conflicts': CONFLICTS,
          'failovers': {name: failover_case(name) for name in FAILOVERS},
          'not armed': NOT_ARMED}


def _play_all(table, cls=Handover) -> list:
    """Return the names of the rows of ``table`` that ``cls`` gets wrong."""
    wrong = []
    for name, (events, settings, expected) in table.items():
        try:
            if play(events, cls, **settings) != expected:
                wrong.append(name)
        except (TypeError, AttributeError):     # None dated effort on a broken machine
            wrong.append(name)
    return wrong


@pytest.mark.parametrize('table', sorted(TABLES))
def test_the_rules_hold(table):
    rows = TABLES[table]
    for name, (events, settings, expected) in rows.items():
        assert play(events, **settings) == expected, name


def test_peers_are_frozen_records_and_the_first_sight_of_a_claim_is_kept():
    machine = Handover(ME)
    machine.peer(OTHER, 5 * MS, False, 50 * MS)
    machine.peer(OTHER, 6 * MS, True, 50 * MS)
    assert machine.peers[OTHER] == Peer(6 * MS, True, 50 * MS, 5 * MS)
    machine.peer(OTHER, 7 * MS, True, 60 * MS)       # a new claim: seen anew
    assert machine.peers[OTHER].seen == 7 * MS
    machine.peer(ME, 8 * MS, True, 1)                # its own state: ignored
    assert set(machine.peers) == {OTHER}
    with pytest.raises(AttributeError):
        machine.peers[OTHER].since = 0


# --- broken rules: each must fail its table -------------------------------------------------

class NoLead(Handover):
    """Rule 1 broken: claims at once even with a peer's claim in sight."""

    def _claim(self, ns, period_ns):
        at = from_seconds(self.handover_at)
        return (at, True) if at > ns else (ns, False)


class LeadForAnyClaim(Handover):
    """Rule 1 broken: the lead for any claim in sight, also one that nobody answers yet."""

    def _claim(self, ns, period_ns):
        at = from_seconds(self.handover_at)
        if at > ns:
            return at, True
        if all(peer.since is None for peer in self.current_peers(ns, period_ns).values()):
            return ns, False
        return ns + self.lead * period_ns, True


class NoWindow(Handover):
    """Rules 1 and 3 broken: every peer ever seen counts as current."""

    def current_peers(self, ns, period_ns):
        return dict(self.peers)


class NoHandoverAt(Handover):
    """Rule 1 broken: handover_at ignored."""

    def _claim(self, ns, period_ns):
        saved, self.handover_at = self.handover_at, 0.0
        try:
            return super()._claim(ns, period_ns)
        finally:
            self.handover_at = saved


class EarlyYield(Handover):
    """Rule 2 broken: yields as soon as a newer claim is seen, before its stamp."""

    def winner(self, ns, period_ns):
        mine = (self.since, self.name)
        for name, peer in self.current_peers(ns, period_ns).items():
            if peer.since is not None and (peer.since, name) > mine:
                return name
        return None


class TrustEveryClaim(Handover):
    """Rule 3 broken: a claim not ahead of where it was seen is honoured before it answers."""

    def winner(self, ns, period_ns):
        peers = {name: Peer(p.stamp, True, p.since, p.seen) for name, p in self.peers.items()}
        self.peers, saved = peers, self.peers
        try:
            return super().winner(ns, period_ns)
        finally:
            self.peers = saved


class OldestWins(Handover):
    """Rule 3 broken: the older claim wins."""

    def winner(self, ns, period_ns):
        mine = (self.since, self.name)
        for name, peer in self.current_peers(ns, period_ns).items():
            if peer.since is not None and (peer.since, name) < mine and peer.answered:
                return name
        return None


class SinceOnly(Handover):
    """Rule 3 broken: claims compared by since alone (a tie never resolves)."""

    def winner(self, ns, period_ns):
        for name, peer in self.current_peers(ns, period_ns).items():
            if peer.since is not None and peer.since <= ns and peer.since > self.since \
                    and (peer.since > peer.seen or peer.answered):
                return name
        return None


class NoArming(Handover):
    """Rule 4 broken: fails over before efforts have been flowing."""

    def failover_due(self, ns):
        if not self.failover or self.active or self.last_effort is None:
            return False
        return ns - self.last_effort > from_seconds(self.failover_timeout)


class FailoverAtTimeout(Handover):
    """Rule 4 broken: fails over at the timeout, not after it."""

    def failover_due(self, ns):
        if not self.failover or self.active or self.efforts_seen < self.arming:
            return False
        return ns - self.last_effort >= from_seconds(self.failover_timeout)


class FailoverWithLead(Handover):
    """Rule 4 broken: a failover claims with the lead like an activation."""

    def sample(self, ns, period_ns):
        if self.failover_due(ns):
            self.activate()
            self.failing_over = False
            self.efforts_seen = 0
            decision = super().sample(ns, period_ns)
            return type(decision)(**{**decision.__dict__, 'fail_over': True})
        return super().sample(ns, period_ns)


class ActiveFailsOver(Handover):
    """Rule 4 broken: an active controller may 'fail over' again (and reclaim)."""

    def failover_due(self, ns):
        saved, self.active = self.active, False
        try:
            return super().failover_due(ns)
        finally:
            self.active = saved


BROKEN = [(NoLead, 'claims'), (LeadForAnyClaim, 'claims'), (NoWindow, 'claims'),
          (NoWindow, 'conflicts'), (NoHandoverAt, 'claims'), (EarlyYield, 'yields'),
          (TrustEveryClaim, 'conflicts'), (OldestWins, 'conflicts'), (SinceOnly, 'conflicts'),
          (NoArming, 'not armed'), (FailoverAtTimeout, 'failovers'),
          (FailoverWithLead, 'failovers'), (ActiveFailsOver, 'not armed')]


@pytest.mark.parametrize('cls, table', BROKEN, ids=[f'{c.__name__}-{t}' for c, t in BROKEN])
def test_each_broken_rule_fails_its_table(cls, table):
    assert _play_all(TABLES[table], cls), f'{cls.__name__} passes the {table} table'
