"""
The evaluation indices (eqs. 73-76) against values computed by hand.

Small hand-made series check each formula to the last bit (the rectangle rule on the
recorded stamps, the sums of eq. 76, the settling rule, the window); long series of known
signals check the integrals against their closed forms.
"""
import math

from iwip_rise_ros.core.metrics import (compute_metrics, error_indices, improvement,
                                        settling_time, tracking_reference)
from iwip_rise_ros.core.model import LumpedParams
import numpy as np
import pytest


def test_error_indices_of_a_hand_made_series():
    """Uneven stamps: each sample holds until the next one, the last for the last interval."""
    t = [0.0, 0.5, 1.5, 2.0]
    e = [1.0, -2.0, 3.0, -1.0]
    # intervals 0.5, 1.0, 0.5, and 0.5 again for the last sample
    got = error_indices(t, e)
    assert got['ise'] == pytest.approx(1 * 0.5 + 4 * 1.0 + 9 * 0.5 + 1 * 0.5, rel=1e-15)
    assert got['iae'] == pytest.approx(1 * 0.5 + 2 * 1.0 + 3 * 0.5 + 1 * 0.5, rel=1e-15)
    assert got['rmse'] == pytest.approx(math.sqrt((1 + 4 + 9 + 1) / 4), rel=1e-15)


def test_error_indices_of_one_sample_and_of_none():
    """One sample spans no time: no integral (NaN, not a perfect 0), RMSE = |e|; none: NaN."""
    one = error_indices([3.0], [-0.5])
    assert math.isnan(one['ise']) and math.isnan(one['iae']) and one['rmse'] == 0.5
    assert all(math.isnan(v) for v in error_indices([], []).values())


def test_integrals_of_a_sine_over_whole_periods():
    """Error A sin(w t) over two periods: ISE = A^2 T / 2, IAE = 2 A T / pi, RMSE = A / sqrt 2."""
    amplitude, omega = 0.05, 2.0 * math.pi
    duration = 2.0
    t = np.linspace(0.0, duration, 20001)
    got = error_indices(t, amplitude * np.sin(omega * t))
    assert got['ise'] == pytest.approx(amplitude ** 2 * duration / 2, rel=1e-9)
    assert got['iae'] == pytest.approx(2 * amplitude * duration / math.pi, rel=1e-6)
    assert got['rmse'] == pytest.approx(amplitude / math.sqrt(2), rel=1e-3)


def test_integrals_of_a_decaying_error():
    """Error a exp(-t / tau) on [0, T]: ISE = a^2 tau/2 (1 - exp(-2T/tau)), IAE = a tau (...)."""
    a, tau, duration, h = 0.2, 0.5, 3.0, 1e-4
    t = np.arange(0.0, duration, h)
    got = error_indices(t, a * np.exp(-t / tau))
    # The rectangle rule holds each sample over the next h: an O(h / tau) relative error.
    assert got['ise'] == pytest.approx(a * a * tau / 2 * (1 - math.exp(-2 * duration / tau)),
                                       rel=2 * h / tau)
    assert got['iae'] == pytest.approx(a * tau * (1 - math.exp(-duration / tau)), rel=h / tau)
    rms = math.sqrt(a * a * tau / 2 * (1 - math.exp(-2 * duration / tau)) / duration)
    assert got['rmse'] == pytest.approx(rms, rel=2 * h / tau)


def test_torque_indices_of_a_hand_made_series():
    """E_tau = sum |tau| (eq. 76, a sum), peak max |tau|, TV = sum |tau_k - tau_k-1|."""
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    torque = [1.0, -2.0, 3.0, 3.0, -0.5]
    zero = [0.0] * 5
    got = compute_metrics(t, zero, zero, torque)
    assert got['e_tau'] == 1.0 + 2.0 + 3.0 + 3.0 + 0.5
    assert got['peak_torque'] == 3.0
    assert got['torque_tv'] == 3.0 + 5.0 + 0.0 + 3.5
    assert got['samples'] == 5


def test_the_two_error_definitions():
    """``theta1`` integrates theta1, ``tracking`` theta1 - theta1d; same stamps."""
    t = [0.0, 1.0, 3.0]
    theta1 = [0.3, 0.1, 0.0]
    theta1d = [0.1, 0.2, -0.1]
    got = compute_metrics(t, theta1, theta1d, [0.0] * 3)
    assert got['theta1']['ise'] == pytest.approx(0.09 * 1 + 0.01 * 2 + 0.0 * 2, rel=1e-12)
    assert got['tracking']['ise'] == pytest.approx(0.04 * 1 + 0.01 * 2 + 0.01 * 2, rel=1e-12)
    assert got['tracking']['iae'] == pytest.approx(0.2 * 1 + 0.1 * 2 + 0.1 * 2, rel=1e-12)
    assert got['tracking']['rmse'] == pytest.approx(math.sqrt(0.06 / 3), rel=1e-12)


def test_settling_time():
    """The stamp after the last sample outside the band; NaN if the last is outside."""
    t = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert settling_time(t, [0.5, 0.02, 0.005, -0.02, 0.001, 0.0]) == 0.4
    assert settling_time(t, [0.5, 0.02, 0.005, -0.005, 0.001, 0.0]) == 0.2
    assert settling_time(t, [0.0] * 6) == 0.0
    assert math.isnan(settling_time(t, [0.0] * 5 + [0.02]))
    assert settling_time(t, [0.05, 0.05, 0.03, 0.0, 0.0, 0.0], band=0.04) == 0.2
    assert math.isnan(settling_time([], []))


def test_window_keeps_the_samples_inside_both_ends():
    """A window (t0, t1) keeps t0 <= t <= t1 and computes every index on those alone."""
    t = 0.5 * np.arange(10.0)
    theta1 = np.arange(10.0)
    torque = -np.arange(10.0)
    got = compute_metrics(t, theta1, np.zeros(10), torque, window=(1.5, 3.0))
    # samples 3, 4, 5, 6 (t = 1.5 ... 3.0), each held 0.5 s
    assert got['samples'] == 4
    assert got['theta1']['ise'] == (9.0 + 16.0 + 25.0 + 36.0) * 0.5
    assert got['theta1']['rmse'] == pytest.approx(math.sqrt(86.0 / 4), rel=1e-15)
    assert got['e_tau'] == 3.0 + 4.0 + 5.0 + 6.0
    assert got['peak_torque'] == 6.0 and got['torque_tv'] == 3.0
    assert math.isnan(got['settling_time'])
    got = compute_metrics(t, theta1, np.zeros(10), torque, window=(1.6, 1.9))
    assert got['samples'] == 0 and got['e_tau'] == 0.0
    assert math.isnan(got['theta1']['ise']) and math.isnan(got['peak_torque'])


def test_tracking_reference_is_minus_atan_of_the_angular_momentum():
    """theta1d = -atan((I0 + i2) theta1' + i2 theta2') (eqs. 31 and 37)."""
    p = LumpedParams(I0=0.5, m0=1.0, i2=0.25)
    got = tracking_reference([0.3, 0.0, 0.0], [1.0, 4.0, -1.0], [1.0, 0.0, -1.0], p)
    np.testing.assert_allclose(got, [-math.pi / 4, -math.atan(3.0), math.pi / 4], rtol=1e-15)


def test_improvement_as_the_papers_tables_give_it():
    """100 (baseline - value) / baseline; NaN without a usable baseline."""
    assert improvement(2.0, 1.5) == 25.0
    assert improvement(4.0, 5.0) == -25.0
    assert improvement(3.0, 3.0) == 0.0
    assert math.isnan(improvement(0.0, 1.0)) and math.isnan(improvement(math.nan, 1.0))
    assert math.isnan(improvement(math.inf, 1.0))
