"""Offline closed loop in one process, no ROS: plant -> sensor -> estimator -> controller."""
from dataclasses import dataclass
import math

import numpy as np

from . import equations
from .checks import positive, require
from .metrics import compute_metrics, tracking_reference
from .model import NOMINAL
from .run_description import describe_run
from .systems import settling_band

CSV_COLUMNS = ('t', 'theta1', 'theta1_dot', 'theta2', 'theta2_dot', 'theta1_meas',
               'theta1_est', 'theta1_dot_est', 'torque', 'disturbance')


@dataclass
class RunResult:
    """
    Arrays of one run, one row per control period (see ``CSV_COLUMNS``).

    ``regulated``: a route-A run (the TORA, the acrobot), whose q1 is brought to 0: its
    tracking error is q1 itself, not theta1 - theta1d of eq. 38. ``band``: the settling
    band of |q1| (the system's, core.systems.settling_band).
    """

    columns: dict
    fell: bool
    regulated: bool = False
    band: float = 1e-2

    def metrics(self, window=None) -> dict:
        """Compute the evaluation indices of the run (metrics.compute_metrics)."""
        c = self.columns
        ref = np.zeros_like(c['theta1']) if self.regulated else tracking_reference(
            c['theta1'], c['theta1_dot'], c['theta2_dot'], NOMINAL)
        return compute_metrics(c['t'], c['theta1'], ref, c['torque'], window, self.band)


def run_closed_loop(plant, estimator, controller, duration: float, period: float) -> RunResult:
    """
    Run for ``duration`` s at ``period`` s; ``estimator`` None feeds the true state.

    At each sample t_k: measure, estimate, compute the torque, hold it over [t_k, t_k+1).
    """
    duration = positive('duration', duration)
    require(math.isfinite(period) and 0.0 < period <= duration,
            f'period must be in (0, duration], got {period!r}')
    n = int(round(duration / period))
    rows = np.empty((n, len(CSV_COLUMNS)))
    for k in range(n):
        x = plant.x.copy()
        t = plant.t
        theta1_meas, theta2_meas, wheel_speed = plant.measure()
        if estimator is None:          # the true state (the IWIP's laws leave theta2)
            theta1_est, theta1_dot_est, theta2_est = x[0], x[1], x[2]
        else:
            theta1_est, theta1_dot_est, _ = estimator.update(theta1_meas, period)
            theta2_est = theta2_meas
        torque = controller.step((theta1_est, theta1_dot_est, theta2_est, wheel_speed),
                                 period)
        plant.step(torque, period)
        rows[k] = (t, x[0], x[1], x[2], x[3], theta1_meas, theta1_est, theta1_dot_est,
                   plant.applied_torque, plant.disturbance(t))
        if plant.fallen:
            rows = rows[:k + 1]
            break
    return RunResult({name: rows[:, i] for i, name in enumerate(CSV_COLUMNS)}, plant.fallen,
                     plant.code != equations.IWIP, settling_band(plant.code))


def simulate_run(run) -> RunResult:
    """Run the offline closed loop of a ``run_description.RunDescription``."""
    plant, est, ctrl = run.build()
    return run_closed_loop(plant, est, ctrl, run.duration, run.period)


def simulate(**kwargs) -> dict:
    """Run one offline closed loop (``describe_run`` arguments); return its summary."""
    return simulate_with_result(describe_run(**kwargs))[1]


def simulate_with_result(run) -> tuple:
    """Run the offline closed loop of ``run`` (a RunDescription); return (RunResult, summary)."""
    result = simulate_run(run)
    return result, run_summary(result.columns, result.metrics(), result.fell, run.kind,
                               run.estimator, run.duration, run.period)


def run_summary(columns, metrics, fell, kind, estimator, duration, period) -> dict:
    """
    Return the JSON summary of a run: ``iwip sim --json`` and ``metrics.json``.

    ``columns`` hold theta1, theta1_dot and theta2_dot of the true state (simulation or bag).
    """
    return {
        'controller': kind, 'estimator': estimator, 'duration': duration, 'period': period,
        'fell': bool(fell),
        'final': {'theta1': float(columns['theta1'][-1]),
                  'theta1_dot': float(columns['theta1_dot'][-1]),
                  'wheel_speed': float(columns['theta2_dot'][-1])},
        'metrics': metrics,
    }
