"""
RISE (paper eqs. 37-48) and first-order sliding-mode controllers for the IWIP; no ROS.

Both share the outer loop of eqs. 31-38: z1 = (I0 + i2) theta1' + i2 theta2' and the
desired pendulum angle theta1d = -atan(z1). Each controller has ``reset()``,
``set_gains(gains)`` (atomic: the next step uses the whole new set) and
``step(estimate, dt)`` returning the wheel torque in N m, where ``estimate`` is
``(theta1, theta1_dot, wheel_speed)``. Non-finite input, non-positive ``dt`` and
out-of-range gains raise ``ValueError``; no torque is produced from them.
"""
from dataclasses import dataclass, fields
import math

import numpy as np

from .model import LumpedParams, NOMINAL
from ..contract.parameters import check_fields, RISE_GAINS, SMC_GAINS


def _require(cond: bool, message: str):
    if not cond:
        raise ValueError(message)


def _finite(name: str, value) -> float:
    value = float(value)
    _require(math.isfinite(value), f'{name} must be finite, got {value!r}')
    return value


@dataclass(frozen=True)
class DesiredTrajectory:
    """theta1d and its derivatives from the Lyapunov design of eqs. 37-43."""

    theta1d: float
    theta1d_dot: float
    theta1d_ddot: float
    z1: float


def desired_trajectory(theta1: float, theta1_dot: float, wheel_speed: float,
                       p: LumpedParams) -> DesiredTrajectory:
    """
    theta1d = -atan(z1) (eq. 37) with theta1d' = -m0 g sin(theta1) / (1 + z1^2).

    Eq. 38 lacks the minus sign; theta1d'' follows from z1' = m0 g sin(theta1) (eq. 34).
    The arctangent is numpy's, as in core.batch and metrics.tracking_reference.
    """
    z1 = (p.I0 + p.i2) * theta1_dot + p.i2 * wheel_speed
    q = 1.0 + z1 * z1
    mg = p.m0 * p.g
    s = math.sin(theta1)
    d1 = -mg * s / q
    d2 = -mg * math.cos(theta1) * theta1_dot / q + 2.0 * mg * mg * z1 * s * s / (q * q)
    return DesiredTrajectory(-float(np.arctan(z1)), d1, d2, z1)


def _check_estimate(estimate, dt: float) -> tuple:
    _require(len(estimate) == 3, 'estimate must be (theta1, theta1_dot, wheel_speed)')
    values = tuple(_finite(name, v) for name, v in
                   zip(('theta1', 'theta1_dot', 'wheel_speed'), estimate))
    _require(math.isfinite(dt) and dt > 0.0, f'dt must be finite and > 0, got {dt!r}')
    return values


def _saturate(tau: float, limit: float) -> float:
    return max(-limit, min(limit, tau))


@dataclass(frozen=True)
class RiseGains:
    """
    Gains of eqs. 46-48 and the open choices of paper-notes.md.

    ``torque_scale`` maps u to torque (tau = torque_scale * u): 1 reads u as a torque,
    Theta0 = 0.0092 is Table 2's scaling. ``use_initial_e2`` keeps the -(ks+1) e2(0) term
    of eq. 47. ``torque_limit`` saturates the command [N m]. ``anti_windup`` stops the
    integration of v_f while the command is saturated and e2 would drive it further.
    """

    alpha1: float = RISE_GAINS['alpha1'].default
    alpha2: float = RISE_GAINS['alpha2'].default
    beta: float = RISE_GAINS['beta'].default
    ks: float = RISE_GAINS['ks'].default
    torque_scale: float = RISE_GAINS['torque_scale'].default
    use_initial_e2: bool = RISE_GAINS['use_initial_e2'].default
    torque_limit: float = RISE_GAINS['torque_limit'].default
    anti_windup: bool = RISE_GAINS['anti_windup'].default

    def __post_init__(self):
        """Check every gain against its row of contract.parameters.RISE_GAINS."""
        check_fields(self, RISE_GAINS)


class RiseController:
    """
    Robust integral of the sign of the error on the strict-feedback outer loop.

    e1 = theta1 - theta1d (eq. 44), e2 = e1' + alpha1 e1 (eq. 46, corrected),
    u = (ks + 1)(e2 - e2(0)) + v_f,  v_f' = (ks + 1) alpha2 e2 + beta sgn(e2)  (eqs. 47-48),
    tau = sat(torque_scale * u).
    """

    def __init__(self, gains: RiseGains = RiseGains(), model: LumpedParams = NOMINAL):
        """Use ``gains`` and the nominal ``model`` the controller believes in."""
        self.model = model
        self.set_gains(gains)
        self.reset()

    def set_gains(self, gains: RiseGains):
        """Replace the whole gain set; it applies from the next step."""
        _require(isinstance(gains, RiseGains), 'gains must be a RiseGains')
        self.gains = gains

    def reset(self):
        """Restart: v_f = 0 and e2(0) is taken at the next step."""
        self.vf = 0.0
        self.e2_initial = None
        self.last = None

    def step(self, estimate, dt: float) -> float:
        """Return the torque for ``estimate`` after ``dt`` seconds."""
        theta1, theta1_dot, wheel_speed = _check_estimate(estimate, dt)
        g = self.gains
        ref = desired_trajectory(theta1, theta1_dot, wheel_speed, self.model)
        e1 = theta1 - ref.theta1d
        e1_dot = theta1_dot - ref.theta1d_dot
        e2 = e1_dot + g.alpha1 * e1
        if self.e2_initial is None:
            self.e2_initial = e2
        offset = self.e2_initial if g.use_initial_e2 else 0.0
        vf_rate = (g.ks + 1.0) * g.alpha2 * e2 + g.beta * math.copysign(1.0, e2) * (e2 != 0.0)
        vf = self.vf + dt * vf_rate
        tau_raw = g.torque_scale * ((g.ks + 1.0) * (e2 - offset) + vf)
        tau = _saturate(tau_raw, g.torque_limit)
        if g.anti_windup and tau != tau_raw and vf_rate * tau_raw > 0.0:
            vf = self.vf
        self.vf = vf
        self.last = {'e1': e1, 'e2': e2, 'vf': vf, 'theta1d': ref.theta1d, 'z1': ref.z1}
        return tau


@dataclass(frozen=True)
class SmcGains:
    """
    First-order SMC on the same outer loop (the paper's baseline, law not given there).

    s = e1' + surface_slope e1; tau = [m0 g sin(theta1) + I0 (slope e1' - theta1d'')]
    + switching_gain sat(s / boundary_layer); the bracket only with ``equivalent_control``.
    """

    surface_slope: float = SMC_GAINS['surface_slope'].default
    switching_gain: float = SMC_GAINS['switching_gain'].default
    boundary_layer: float = SMC_GAINS['boundary_layer'].default
    equivalent_control: bool = SMC_GAINS['equivalent_control'].default
    torque_limit: float = SMC_GAINS['torque_limit'].default

    def __post_init__(self):
        """Check every gain against its row of contract.parameters.SMC_GAINS."""
        check_fields(self, SMC_GAINS)


class SmcController:
    """First-order sliding mode with a boundary layer, on the nominal model."""

    def __init__(self, gains: SmcGains = SmcGains(), model: LumpedParams = NOMINAL):
        """Use ``gains`` and the nominal ``model``."""
        self.model = model
        self.set_gains(gains)
        self.reset()

    def set_gains(self, gains: SmcGains):
        """Replace the whole gain set; it applies from the next step."""
        _require(isinstance(gains, SmcGains), 'gains must be a SmcGains')
        self.gains = gains

    def reset(self):
        """SMC has no memory; clear the diagnostics."""
        self.last = None

    def step(self, estimate, dt: float) -> float:
        """Return the torque for ``estimate``."""
        theta1, theta1_dot, wheel_speed = _check_estimate(estimate, dt)
        g = self.gains
        p = self.model
        ref = desired_trajectory(theta1, theta1_dot, wheel_speed, p)
        e1 = theta1 - ref.theta1d
        e1_dot = theta1_dot - ref.theta1d_dot
        s = e1_dot + g.surface_slope * e1
        tau = g.switching_gain * max(-1.0, min(1.0, s / g.boundary_layer))
        if g.equivalent_control:
            tau += (p.m0 * p.g * math.sin(theta1)
                    + p.I0 * (g.surface_slope * e1_dot - ref.theta1d_ddot))
        self.last = {'e1': e1, 's': s, 'theta1d': ref.theta1d, 'z1': ref.z1}
        return _saturate(tau, g.torque_limit)


def gains_from_dict(cls, values: dict):
    """Build ``cls`` (RiseGains or SmcGains) from a dict; unknown keys raise ValueError."""
    names = {f.name for f in fields(cls)}
    unknown = set(values) - names
    _require(not unknown, f'unknown {cls.__name__} fields: {sorted(unknown)}')
    return cls(**values)
