"""Offline closed loop in one process, no ROS: plant -> sensor -> estimator -> controller."""
from dataclasses import dataclass
import math

import numpy as np

from .checks import positive, require
from .controllers import RiseController, SmcController
from .differentiators import make_estimator
from .metrics import compute_metrics, tracking_reference
from .model import NOMINAL
from .plant import Plant
from .presets import controller_preset, DEFAULT_PRESET, levant_preset
from .scenarios import scenario
from .sensor import SensorModel

CSV_COLUMNS = ('t', 'theta1', 'theta1_dot', 'theta2', 'theta2_dot', 'theta1_meas',
               'theta1_est', 'theta1_dot_est', 'torque', 'disturbance')

CONTROLLERS = {'rise': RiseController, 'smc': SmcController}


@dataclass
class RunResult:
    """Arrays of one run, one row per control period (see ``CSV_COLUMNS``)."""

    columns: dict
    fell: bool

    def metrics(self, window=None) -> dict:
        """Compute the evaluation indices of the run (metrics.compute_metrics)."""
        c = self.columns
        ref = tracking_reference(c['theta1'], c['theta1_dot'], c['theta2_dot'], NOMINAL)
        return compute_metrics(c['t'], c['theta1'], ref, c['torque'], window)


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
        theta1_meas, _, wheel_speed = plant.measure()
        if estimator is None:
            theta1_est, theta1_dot_est = x[0], x[1]
        else:
            theta1_est, theta1_dot_est, _ = estimator.update(theta1_meas, period)
        torque = controller.step((theta1_est, theta1_dot_est, wheel_speed), period)
        plant.step(torque, period)
        rows[k] = (t, x[0], x[1], x[2], x[3], theta1_meas, theta1_est, theta1_dot_est,
                   plant.applied_torque, plant.disturbance(t))
        if plant.fallen:
            rows = rows[:k + 1]
            break
    return RunResult({name: rows[:, i] for i, name in enumerate(CSV_COLUMNS)}, plant.fallen)


def resolve_controller(kind, preset_name):
    """Return (kind, preset name, preset) from the --controller and --preset flags."""
    if preset_name is None:
        kind = kind or 'rise'
        preset_name = DEFAULT_PRESET[kind]
    preset = controller_preset(preset_name)
    if kind is not None and kind != preset.kind:
        raise ValueError(f'preset {preset_name!r} is for the {preset.kind} controller, '
                         f'not {kind}')
    return preset.kind, preset_name, preset


def build_run(controller=None, preset=None, estimator='levant', levant='standard',
              scenario_name='nominal', seed=0, period=None, **overrides):
    """
    Build (plant, estimator, controller, scenario, period, preset name) for one run.

    ``overrides`` replace Scenario fields (theta0, uncertainty, uncertainty_I0,
    uncertainty_m0, actuation_delay, noise_std, encoder_cpr, duration); None values keep
    the scenario's.
    """
    kind, preset_name, preset_ = resolve_controller(controller, preset)
    scen = scenario(scenario_name).with_overrides(**overrides)
    period = preset_.period if period is None else period
    period = positive('--period', period)
    sensor = SensorModel(scen.noise_std, scen.encoder_cpr, seed)
    plant = Plant(scen.theta0, uncertainty=scen.plant_uncertainty,
                  disturbance=scen.disturbance, added_mass=scen.added_mass, sensor=sensor,
                  torque_limit=preset_.gains.torque_limit,
                  actuation_delay=scen.actuation_delay)
    est = None
    if estimator != 'true':
        lev = levant_preset(levant)
        est = make_estimator(estimator, lev.lipschitz, lev.lambdas)
        est.reset(scen.theta1_hat0)
    return plant, est, CONTROLLERS[kind](preset_.gains), scen, period, preset_name


def simulate(**kwargs) -> dict:
    """Run one offline closed loop (``build_run`` arguments); return its summary."""
    return simulate_run(**kwargs)[1]


def simulate_run(**kwargs) -> tuple:
    """Run one offline closed loop (``build_run`` arguments); return (RunResult, summary)."""
    plant, est, ctrl, scen, period, _ = build_run(**kwargs)
    result = run_closed_loop(plant, est, ctrl, scen.duration, period)
    kind = 'rise' if isinstance(ctrl, RiseController) else 'smc'
    return result, run_summary(result.columns, result.metrics(), result.fell, kind,
                               kwargs.get('estimator', 'levant'), scen.duration, period)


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
