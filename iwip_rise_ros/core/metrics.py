"""
Evaluation indices of the paper (eqs. 73-76) and chattering/settling measures; no ROS.

Errors are reported twice: ``tracking`` uses e = theta1 - theta1d (what the paper's tables
match), ``theta1`` uses e = theta1 (distance from upright). theta1d is computed from the
true state with the nominal model (eq. 37), so a bag and an in-process run give the same
numbers.
"""
import math

import numpy as np

from . import equations
from .model import LumpedParams, NOMINAL


def tracking_reference(theta1, theta1_dot, wheel_speed, p: LumpedParams = NOMINAL):
    """theta1d = -atan(z1) of eq. 37 along a trajectory (core.equations.desired_angle)."""
    rates = np.asarray(theta1_dot, dtype=float).tolist()
    wheel = np.asarray(wheel_speed, dtype=float).tolist()
    return np.array([equations.desired_angle(a, w, p.I0, p.i2)[0]
                     for a, w in zip(rates, wheel)])


def _accumulated(t, theta1, e, torque, band: float) -> tuple:
    """Run core.equations.accumulate over the samples; return core.equations.indices."""
    acc = [0.0] * equations.N_ACC
    for row in zip(np.asarray(t, dtype=float).tolist(),
                   np.asarray(theta1, dtype=float).tolist(),
                   np.asarray(e, dtype=float).tolist(),
                   np.asarray(torque, dtype=float).tolist()):
        equations.accumulate(acc, *row, band)
    return equations.indices(acc)


def error_indices(t, e) -> dict:
    """
    ISE = int e^2 dt (eq. 73), IAE = int |e| dt (eq. 74), RMSE (eq. 75).

    Integrals use the sample intervals (rectangle rule on the recorded stamps, the last
    sample weighing the interval before it). Fewer than two samples span no interval: the
    integrals are NaN, not 0 (a run that fell at its first sample must not score a perfect
    ISE).
    """
    ise, iae, rmse = _accumulated(t, e, e, np.zeros(len(t)), 1.0)[:3]
    return {'ise': ise, 'iae': iae, 'rmse': rmse}


def settling_time(t, theta1, band: float = 1e-2) -> float:
    """First time after which |theta1| stays within ``band``; NaN if it never settles."""
    return _accumulated(t, theta1, theta1, np.zeros(len(t)), band)[9]


def compute_metrics(t, theta1, theta1d, torque, window=None, band: float = 1e-2) -> dict:
    """
    All indices over ``window`` = (t0, t1) or the whole run (core.equations.accumulate).

    E_tau = sum |tau_i| over samples (eq. 76, a sum, not N m); ``torque_tv`` is the total
    variation sum |tau_i - tau_i-1| (chattering); ``peak_torque`` max |tau|.
    """
    t = np.asarray(t, dtype=float)
    keep = np.ones(t.shape, dtype=bool)
    if window is not None:
        t0, t1 = window
        keep = (t >= t0) & (t <= t1)
    t = t[keep]
    theta1 = np.asarray(theta1, dtype=float)[keep]
    error = theta1 - np.asarray(theta1d, dtype=float)[keep]
    out = _accumulated(t, theta1, error, np.asarray(torque, dtype=float)[keep], band)
    return metrics_dict(out)


def metrics_dict(out) -> dict:
    """Return the dict of compute_metrics from a tuple of core.equations.indices."""
    return {
        'theta1': {'ise': out[3], 'iae': out[4], 'rmse': out[5]},
        'tracking': {'ise': out[0], 'iae': out[1], 'rmse': out[2]},
        'e_tau': out[6], 'peak_torque': out[7], 'torque_tv': out[8],
        'settling_time': out[9], 'samples': int(out[10]),
    }


def improvement(baseline: float, value: float) -> float:
    """Improvement in percent as the paper's tables give it: 100 (baseline - value) / baseline."""
    if baseline == 0.0 or not math.isfinite(baseline):
        return math.nan
    return 100.0 * (baseline - value) / baseline
