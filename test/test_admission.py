"""core.admission: plausibility bounds, stamp rules and restart detection, ROS-free."""
import math

from iwip_rise_ros.core.admission import Bounds, quote, RateMeter, StampGate

MS = 1_000_000


def test_bounds_drop_absurd_but_finite_values_and_name_their_kind():
    bounds = Bounds()
    assert bounds.violation(0.1, 1.0, 300.0, (0.0, 4.9)) == ''
    assert bounds.violation(0.1, math.nan, 300.0) == ''     # no pendulum speed sensor
    assert bounds.violation(1e308, 0.0, 0.0).startswith('angle:')
    assert bounds.violation(0.0, -1e3, 0.0).startswith('velocity:')
    assert bounds.violation(0.0, 0.0, 1e6).startswith('wheel speed:')
    assert bounds.violation(0.0, 0.0, 0.0, (0.0, 50.0)).startswith('torque:')


def test_future_stamps_are_rejected_against_the_clock_and_do_not_move_the_reference():
    gate = StampGate(1e-3, future_tolerance=0.01, max_jump=50)
    assert gate.classify(100 * MS, now=100 * MS) == ('first', None)
    gate.accept(100 * MS)
    future = (2 ** 31 - 1) * 1_000_000_000
    for _ in range(20):                      # a burst: none accepted, none starts a run
        kind, reason = gate.classify(future, now=100 * MS)
        assert kind == 'reject' and reason.startswith('stamp ahead of the clock')
    kind, dt = gate.classify(101 * MS, now=101 * MS)
    assert kind == 'new' and math.isclose(dt, 1e-3)


def test_a_jump_of_more_than_max_jump_periods_is_rejected_without_a_clock():
    gate = StampGate(1e-3, max_jump=50)
    gate.accept(0)
    assert gate.classify(51 * MS)[0] == 'reject'
    assert gate.classify(50 * MS)[0] == 'new'


def test_a_restart_needs_a_consistent_run_and_the_clock_going_back():
    gate = StampGate(1e-3, future_tolerance=0.01, max_jump=50)
    gate.accept(5000 * MS)
    # Well-formed junk: backwards, consistent, but far behind the clock: never a restart.
    for k in range(100):
        assert gate.classify(k * MS, now=5000 * MS)[0] == 'reject'
    # A restarted plant: its clock went back too.
    kinds = [gate.classify(k * MS, now=k * MS)[0] for k in range(StampGate.RUN)]
    assert kinds == ['reject'] * (StampGate.RUN - 1) + ['restart']


def test_an_inconsistent_run_is_no_restart_and_a_resumed_stream_resyncs():
    gate = StampGate(1e-3, max_jump=50)
    gate.accept(5000 * MS)
    junk = [(100 * k + 1) * MS for k in range(3 * StampGate.RUN)]    # 100 periods apart
    assert all(gate.classify(ns)[0] == 'reject' for ns in junk)
    kinds = [gate.classify((9000 + k) * MS)[0] for k in range(StampGate.RUN)]
    assert kinds[-1] == 'resync' and set(kinds[:-1]) == {'reject'}


def test_rate_meter_and_quote_are_bounded():
    meter = RateMeter()
    for i in range(2001):
        meter.count(i * 1e-3, junk=i % 2 == 0)
    assert 990 < meter.rate < 1010 and 490 < meter.junk_rate < 510
    text = quote(['x'] * 10_000)
    assert len(text) < 120 and '50000 characters' in text


def test_with_a_clock_a_gap_resyncs_at_once_and_far_junk_is_still_refused():
    gate = StampGate(1e-3, future_tolerance=0.05, max_jump=50)
    gate.accept(1000 * MS)
    assert gate.classify(2000 * MS, now=2000 * MS) == ('resync', 1.0)
    assert gate.classify(2100 * MS, now=2000 * MS)[0] == 'reject'


def test_going_back_below_junk_ahead_is_a_resync_not_a_restart():
    gate = StampGate(1e-3, future_tolerance=1.0, max_jump=50)
    gate.accept(1000 * MS)
    assert gate.classify(1500 * MS, now=1000 * MS)[0] == 'resync'      # junk within the clock
    gate.accept(1500 * MS)
    kinds = [gate.classify((1001 + k) * MS, now=(1001 + k) * MS)[0]
             for k in range(StampGate.RUN)]
    assert kinds[-1] == 'resync' and 'restart' not in kinds
