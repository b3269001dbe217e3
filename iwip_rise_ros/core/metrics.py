"""
Evaluation indices of the paper (eqs. 73-76) and chattering/settling measures; no ROS.

Errors are reported twice: ``tracking`` uses e = theta1 - theta1d (what the paper's tables
match), ``theta1`` uses e = theta1 (distance from upright). theta1d is computed from the
true state with the nominal model (eq. 37), so a bag and an in-process run give the same
numbers.
"""
import math

import numpy as np

from .model import angular_momentum, LumpedParams, NOMINAL


def tracking_reference(theta1, theta1_dot, wheel_speed, p: LumpedParams = NOMINAL):
    """theta1d = -atan(z1) of eq. 37 along a trajectory (arrays)."""
    return -np.arctan(angular_momentum(np.asarray(theta1_dot), np.asarray(wheel_speed), p))


def error_indices(t, e) -> dict:
    """
    ISE = int e^2 dt (eq. 73), IAE = int |e| dt (eq. 74), RMSE (eq. 75).

    Integrals use the sample intervals (rectangle rule on the recorded stamps).
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    if t.size == 0:
        return {'ise': math.nan, 'iae': math.nan, 'rmse': math.nan}
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2] if t.size > 1 else 0.0))
    return {'ise': float(np.sum(e * e * dt)), 'iae': float(np.sum(np.abs(e) * dt)),
            'rmse': float(np.sqrt(np.mean(e * e)))}


def settling_time(t, theta1, band: float = 1e-2) -> float:
    """First time after which |theta1| stays within ``band``; NaN if it never settles."""
    t = np.asarray(t, dtype=float)
    outside = np.nonzero(np.abs(np.asarray(theta1)) > band)[0]
    if outside.size == 0:
        return float(t[0]) if t.size else math.nan
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < t.size else math.nan


def compute_metrics(t, theta1, theta1d, torque, window=None, band: float = 1e-2) -> dict:
    """
    All indices over ``window`` = (t0, t1) or the whole run.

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
    theta1d = np.asarray(theta1d, dtype=float)[keep]
    torque = np.asarray(torque, dtype=float)[keep]
    return {
        'theta1': error_indices(t, theta1),
        'tracking': error_indices(t, theta1 - theta1d),
        'e_tau': float(np.sum(np.abs(torque))),
        'peak_torque': float(np.max(np.abs(torque))) if torque.size else math.nan,
        'torque_tv': float(np.sum(np.abs(np.diff(torque)))),
        'settling_time': settling_time(t, theta1, band),
        'samples': int(t.size),
    }


def improvement(baseline: float, value: float) -> float:
    """Improvement in percent as the paper's tables give it: 100 (baseline - value) / baseline."""
    if baseline == 0.0 or not math.isfinite(baseline):
        return math.nan
    return 100.0 * (baseline - value) / baseline
