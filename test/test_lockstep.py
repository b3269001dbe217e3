"""The lockstep handshake of the topic contract (contract.lockstep), without ROS."""
from iwip_rise_ros.contract.lockstep import (ADVANCE, Handshake, LAGGING, OFFER, REPEAT,
                                             START, TIMEOUT)
import pytest


def _offered(subscribers=1, lockstep=True) -> Handshake:
    shake = Handshake(subscribers, timeout=1.0, lockstep=lockstep)
    assert shake.poll(0.0, subscribers) == OFFER
    shake.published(0, 0.0)
    return shake


def test_sample_0_waits_for_the_ground_truth_subscribers():
    """Nothing is offered until N subscribers match; then sample 0 is offered once."""
    shake = Handshake(2, timeout=1.0, lockstep=True)
    assert shake.poll(0.0, 0) is None and shake.poll(0.1, 1) is None
    assert shake.poll(0.2, 2) == OFFER
    shake.published(0, 0.2)
    assert shake.poll(0.3, 2) == REPEAT


def test_sample_0_is_repeated_until_answered_and_subscribed():
    """Repeats go on until an answer came AND the subscribers are (still) there."""
    shake = _offered(subscribers=1)
    assert [shake.poll(t, 1) for t in (0.1, 0.2, 0.3)] == [REPEAT] * 3
    shake.published(0, 0.3)
    # The answer arrives while the recorder is gone: no start yet, but the answer counts.
    action, latency = shake.effort(0.5, 0.35, subscribers=0)
    assert action is None and abs(latency - 0.05) < 1e-12 and not shake.started
    assert shake.poll(0.4, 0) == REPEAT
    assert shake.poll(0.5, 1) == START and shake.started
    assert shake.poll(0.6, 1) is None or shake.lockstep


def test_an_answer_with_the_subscribers_there_starts_time():
    """The first effort to sample 0 with N subscribers starts the run at once."""
    shake = _offered(subscribers=0)
    assert shake.effort(0.1, 0.01, 0) == (START, 0.01)


def test_answers_match_samples_by_order_and_advance_once():
    """The first effort after sample k answers k; a second one does not advance again."""
    shake = _offered(subscribers=0)
    shake.effort(0.1, 0.01, 0)
    shake.published(1, 0.02)
    action, latency = shake.effort(0.2, 0.025, 0)
    assert action == ADVANCE and abs(latency - 0.005) < 1e-12 and shake.torque_k == 1
    assert shake.effort(0.3, 0.026, 0) == (None, None)      # a duplicate: no second advance
    assert shake.torque == 0.3 and shake.torque_k == 1       # but the latest torque holds
    shake.published(2, 0.03)
    assert shake.effort(0.4, 0.031, 0)[0] == ADVANCE and shake.torque_k == 2


def test_lockstep_timeout_advances_and_a_late_answer_counts_for_the_next_sample():
    """No answer within the timeout: TIMEOUT; the late answer then answers sample k+1."""
    shake = _offered(subscribers=0)
    shake.effort(0.1, 0.01, 0)
    shake.published(1, 1.0)
    assert shake.poll(1.5, 0) is None
    assert shake.poll(2.0, 0) == TIMEOUT
    shake.published(2, 2.0)
    action, _ = shake.effort(0.7, 2.1, 0)      # the answer to 1, arriving late
    assert action == ADVANCE and shake.torque_k == 2
    shake.timeout = 0.05                       # a parameter change applies at once
    shake.published(3, 2.2)
    assert shake.poll(2.26, 0) == TIMEOUT


def test_realtime_answers_only_update_the_torque():
    """In realtime the schedule advances: efforts never do, and there are no timeouts."""
    shake = _offered(subscribers=0, lockstep=False)
    assert shake.effort(0.1, 0.01, 0)[0] == START
    shake.published(1, 0.02)
    assert shake.effort(0.2, 0.021, 0)[0] is None and shake.torque == 0.2
    shake.published(2, 0.03)
    assert shake.poll(100.0, 0) is None


def test_the_command_goes_to_zero_once_stale_and_nothing_happens_when_done():
    """The torque holds for max_age s of samples, then zero; after done, no action."""
    shake = _offered(subscribers=0)
    assert shake.command(0, 1e-3, 0.05) == 0.0            # no effort yet
    shake.effort(1.5, 0.01, 0)
    assert shake.command(50, 1e-3, 0.05) == 1.5
    assert shake.command(51, 1e-3, 0.05) == 0.0
    shake.done = True
    shake.published(1, 0.02)
    assert shake.effort(1.0, 0.03, 0)[0] is None and shake.poll(10.0, 0) is None


def _running(window=5, lockstep=True, recorder_timeout=1.0) -> Handshake:
    """Return a started run at sample 1 (published at t = 0), recorder window ``window``."""
    shake = Handshake(0, timeout=1.0, lockstep=lockstep, window=window,
                      recorder_timeout=recorder_timeout)
    shake.poll(0.0, 0)
    shake.published(0, 0.0)
    assert shake.effort(0.0, 0.0, 0)[0] == START
    shake.published(1, 0.0)
    return shake


def _play(shake: Handshake, events) -> list:
    """
    Feed events, return the actions; an ADVANCE or a step publishes the next sample.

    Events: ('ack', recorder, k, t), ('effort', t), ('poll', t).
    """
    actions = []
    for kind, *args in events:
        if kind == 'ack':
            action = shake.recorded(*args)
        elif kind == 'effort':
            action = shake.effort(0.1, args[0], 0)[0]
        else:
            action = shake.poll(args[0], 0)
        if action in (ADVANCE, TIMEOUT, LAGGING):
            shake.published(shake.k + 1, args[-1])
        actions.append(action)
    return actions


# (why, window, events, expected actions, expected last sample published); the answer's
# timeout and the recorder's are 1 s, unless a case says (recorder_timeout in RECORDER_WAIT)
RECORDER_WAIT = {'a recorder stalled longer than the answer timeout is waited for': 3.0}
RECORDER_CASES = [
    ('a recorder stalled longer than the answer timeout is waited for', 1,
     [('ack', 'r', 0, 0.0), ('effort', 0.1), ('poll', 1.2), ('poll', 2.5), ('ack', 'r', 1, 2.6),
      ('effort', 2.7), ('poll', 5.8)],
     [None, None, None, None, ADVANCE, None, LAGGING], 3),
    ('no recorder heard of: answers advance freely', 2,
     [('effort', 0.1), ('effort', 0.2), ('effort', 0.3)], [ADVANCE] * 3, 4),
    ('a recorder within the window does not hold the plant', 2,
     [('ack', 'r', 0, 0.0), ('effort', 0.1), ('effort', 0.2)], [None, ADVANCE, None], 2),
    ('held at the window; the acknowledgement that brings it within frees it', 2,
     [('ack', 'r', 0, 0.0), ('effort', 0.1), ('effort', 0.2), ('ack', 'r', 0, 0.3),
      ('ack', 'r', 1, 0.4), ('effort', 0.5)],
     [None, ADVANCE, None, None, ADVANCE, None], 3),
    ('the slowest recorder counts', 2,
     [('ack', 'fast', 5, 0.0), ('ack', 'slow', 0, 0.0), ('effort', 0.1), ('effort', 0.2),
      ('ack', 'fast', 9, 0.3), ('ack', 'slow', 1, 0.4)],
     [None, None, ADVANCE, None, None, ADVANCE], 3),
    ('a silent recorder is dropped after the timeout, then waited for again', 1,
     [('ack', 'r', 0, 0.0), ('effort', 0.1), ('poll', 0.5), ('poll', 1.1), ('effort', 1.2),
      ('ack', 'r', 1, 1.3), ('effort', 1.4), ('poll', 2.5)],
     [None, None, None, LAGGING, ADVANCE, None, None, LAGGING], 4),
    ('a timed-out answer does not wait for the recorder', 1,
     [('ack', 'r', 0, 0.0), ('poll', 1.0)], [None, TIMEOUT], 2),
]


@pytest.mark.parametrize('why, window, events, actions, last', RECORDER_CASES,
                         ids=[case[0] for case in RECORDER_CASES])
def test_the_lockstep_plant_never_runs_more_than_the_window_ahead_of_a_recorder(
        why, window, events, actions, last):
    """Recorders' acknowledgements hold an answered plant (no lost messages in a bag)."""
    shake = _running(window, recorder_timeout=RECORDER_WAIT.get(why, 1.0))
    assert _play(shake, events) == actions, why
    assert shake.k == last, why


def test_lagging_names_the_dropped_recorders_and_realtime_ignores_recorders():
    """LAGGING drops only the recorders behind; in realtime acknowledgements change nothing."""
    shake = _running(window=1)
    _play(shake, [('ack', 'ok', 1, 0.0), ('ack', 'late', 0, 0.0), ('effort', 0.1),
                  ('ack', 'ok', 2, 0.2)])
    assert shake.poll(1.2, 0) == LAGGING and shake.lagging == ('late',)
    assert set(shake.acks) == {'ok'}
    shake = _running(window=1, lockstep=False)
    assert shake.recorded('r', 0, 0.0) is None
    assert shake.effort(0.1, 0.1, 0)[0] is None and shake.poll(9.0, 0) is None


def test_the_last_sample_ends_the_run_once_answered_and_recorded_by_every_recorder():
    """Ending: the answer to the last sample advances only when each recorder reached it."""
    shake = _running(window=5)
    shake.recorded('r', 0, 0.0)
    shake.ending = True
    assert shake.effort(0.1, 0.1, 0)[0] is None          # r is 1 sample behind the last
    assert shake.recorded('r', 1, 0.2) == ADVANCE        # the node finishes on it
    shake = _running(window=5)
    shake.ending = True
    assert shake.effort(0.1, 0.1, 0)[0] == ADVANCE       # no recorder: at once
