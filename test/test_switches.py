"""recording.switches.answers on hand-made controller_state series (no ROS, no bag)."""
from iwip_rise_ros.recording.switches import answers
import numpy as np
import pytest


class Series:
    """A bag series: stamps ``t`` and named signals."""

    def __init__(self, t, **signals):
        self.t = np.asarray(t, dtype=float)
        self.signals = {name: np.asarray(v, dtype=float) for name, v in signals.items()}

    def signal(self, name):
        return self.signals[name]


class Data(dict):
    """What read_bag returns, for the two topics answers reads."""


def _data(stamps, rise, smc):
    """``rise``/``smc``: {stamp index: (active, torque)} of the samples each handled."""
    t = np.arange(stamps) * 1e-3

    def series(handled):
        keys = sorted(handled)
        return Series(t[keys], active=[handled[k][0] for k in keys],
                      torque=[handled[k][1] for k in keys])
    return Data({'joint_states': Series(t),
                 'controller_state': {'/rise_controller': series(rise),
                                      '/smc_controller': series(smc)}})


def test_a_clean_switch_with_its_jump_and_segments():
    rise = {k: (1, 0.1 * k) for k in range(5)} | {k: (0, 0.0) for k in range(5, 10)}
    smc = {k: (0, 0.0) for k in range(5)} | {k: (1, 0.45 + 0.01 * k) for k in range(5, 10)}
    result = answers(_data(10, rise, smc))
    assert result.samples == 10 and result.unanswered == result.doubled == []
    (switch,) = result.switches
    assert switch.t == pytest.approx(5e-3) and switch.gap == 0
    assert (switch.source, switch.target) == ('/rise_controller', '/smc_controller')
    assert switch.jump == pytest.approx(0.5 - 0.4) and switch.natural == pytest.approx(0.1)
    assert [seg[2] for seg in result.segments] == ['/rise_controller', '/smc_controller']


def test_a_gap_both_handled_is_a_gap_a_sample_one_never_saw_is_lost():
    rise = {k: (1, 0.0) for k in range(4)} | {4: (0, 0.0), 5: (0, 0.0)}
    smc = {k: (0, 0.0) for k in range(5)} | {k: (1, 0.0) for k in range(6, 10)}
    result = answers(_data(10, rise, smc))
    assert result.unanswered == pytest.approx([4e-3, 5e-3])
    assert result.lost == pytest.approx([5e-3])     # smc never handled sample 5
    assert result.gaps == pytest.approx([4e-3])     # both handled 4, neither answered
    assert result.switches[0].gap == 2


def test_a_sample_answered_twice_is_doubled():
    rise = {k: (1, 0.0) for k in range(6)}
    smc = {k: (int(k >= 4), 0.0) for k in range(6)}
    result = answers(_data(6, rise, smc))
    assert result.doubled == pytest.approx([4e-3, 5e-3]) and result.switches == []


def test_a_sample_whose_answerer_left_no_state_is_unattributed_not_a_switch():
    """RISE answers throughout, its states of 3 and 6 missing; smc answers 2-7 (a conflict)."""
    rise = {k: (1, 0.0) for k in range(10) if k not in (3, 6)}
    smc = {k: (int(2 <= k <= 7), 0.0) for k in range(10)}
    result = answers(_data(10, rise, smc))
    assert result.switches == [] and result.unanswered == []
    assert result.unattributed == pytest.approx([3e-3, 6e-3])
    assert result.doubled == pytest.approx([2e-3, 4e-3, 5e-3, 7e-3])


def test_a_killed_controller_leaves_a_switch_after_its_last_state():
    """RISE answers 0-4 and is gone; SMC handles everything and answers from 6."""
    rise = {k: (1, 0.0) for k in range(5)}
    smc = {k: (int(k >= 6), 0.0) for k in range(10)}
    result = answers(_data(10, rise, smc))
    (switch,) = result.switches
    assert switch.t == pytest.approx(6e-3) and switch.gap == 1
    assert result.lost == pytest.approx([5e-3]) and result.unattributed == []
