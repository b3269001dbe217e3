"""
Inertia wheel inverted pendulum model (paper eqs. 27-36, Table 1); no ROS.

The plant state is ``x = [theta1, theta1_dot, theta2, theta2_dot]``: pendulum
angle from upright, its rate, wheel angle relative to the body and wheel rate
relative to the body.  Solving eq. 28 with a disturbance torque ``d`` on the
pendulum joint gives::

    I0 theta1'' = m0 g sin(theta1) + d - tau
    i2 (theta1'' + theta2'') = tau
"""
from dataclasses import dataclass, replace
import math

import numpy as np

from ..contract.parameters import PLANT


@dataclass(frozen=True)
class IwipParams:
    """Physical parameters of Table 1 (SI units; defaults and units: the plant's table)."""

    i1: float = PLANT['i1'].default   # body inertia [kg m^2]
    i2: float = PLANT['i2'].default   # wheel inertia [kg m^2]
    l: float = PLANT['l'].default     # body centre of mass position [m]
    L: float = PLANT['L'].default     # wheel centre of mass position [m]
    m: float = PLANT['m'].default     # body mass [kg]
    M: float = PLANT['M'].default     # wheel mass [kg]
    g: float = PLANT['g'].default     # gravity [m/s^2]

    def __post_init__(self):
        """Reject non-physical values."""
        for name in ('i1', 'i2', 'l', 'L', 'm', 'M', 'g'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'IwipParams.{name} must be finite and >= 0, got {value!r}')
        if self.i2 <= 0.0 or self.I0 <= 0.0:
            raise ValueError('IwipParams: i2 and I0 must be positive')

    @property
    def I0(self) -> float:  # noqa: N802 (paper's symbol)
        """Pendulum inertia about the pivot, eq. 29."""
        return self.m * self.l ** 2 + self.M * self.L ** 2 + self.i1

    @property
    def m0(self) -> float:
        """Gravity moment coefficient m l + M L, eq. 30."""
        return self.m * self.l + self.M * self.L


@dataclass(frozen=True)
class LumpedParams:
    """The constants the dynamics need: I0, m0, i2, g (eq. 28)."""

    I0: float
    m0: float
    i2: float
    g: float = 9.8

    @classmethod
    def from_physical(cls, p: IwipParams) -> 'LumpedParams':
        """Lump Table 1 parameters with eqs. 29-30."""
        return cls(I0=p.I0, m0=p.m0, i2=p.i2, g=p.g)

    def scaled(self, d_inertia: float, d_gravity: float) -> 'LumpedParams':
        """Scale I0 by (1 + d_inertia) and m0 by (1 + d_gravity) (scenario 1)."""
        if not (math.isfinite(d_inertia) and math.isfinite(d_gravity)):
            raise ValueError(f'uncertainty must be finite, got {d_inertia!r}, {d_gravity!r}')
        params = replace(self, I0=self.I0 * (1.0 + d_inertia), m0=self.m0 * (1.0 + d_gravity))
        if params.I0 <= 0.0 or params.m0 <= 0.0:
            raise ValueError('uncertainty leaves a non-positive I0 or m0')
        return params

    def with_added_mass(self, mass: float, arm: float) -> 'LumpedParams':
        """Add a point mass on the body: I0 += mass arm^2, m0 += mass arm."""
        return replace(self, I0=self.I0 + mass * arm ** 2, m0=self.m0 + mass * arm)


NOMINAL = LumpedParams.from_physical(IwipParams())


def derivatives(x, tau: float, d: float, p: LumpedParams) -> tuple:
    """Right-hand side of eq. 28 with torque ``tau`` and pendulum disturbance ``d``."""
    th1_dd = (p.m0 * p.g * math.sin(x[0]) + d - tau) / p.I0
    return x[1], th1_dd, x[3], tau / p.i2 - th1_dd


def rk4_step(x, tau: float, disturbance, t: float, h: float, p: LumpedParams,
             substeps: int = 4) -> np.ndarray:
    """
    Advance eq. 28 by ``h`` with a held torque, fixed-step RK4 in ``substeps``.

    ``disturbance`` is a callable of time (N m on the pendulum joint). Scalar arithmetic:
    this is on the critical path of every control period.
    """
    x = tuple(float(v) for v in x)
    dt = h / substeps
    for k in range(substeps):
        tk = t + k * dt
        dm = disturbance(tk + 0.5 * dt)
        k1 = derivatives(x, tau, disturbance(tk), p)
        k2 = derivatives([a + 0.5 * dt * b for a, b in zip(x, k1)], tau, dm, p)
        k3 = derivatives([a + 0.5 * dt * b for a, b in zip(x, k2)], tau, dm, p)
        k4 = derivatives([a + dt * b for a, b in zip(x, k3)], tau, disturbance(tk + dt), p)
        x = tuple(a + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                  for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4))
    return np.array(x)


def energy(x, p: LumpedParams) -> float:
    """Total energy of eq. 27: kinetic plus m0 g cos(theta1)."""
    kinetic = 0.5 * (p.I0 * x[1] ** 2 + p.i2 * (x[1] + x[3]) ** 2)
    return kinetic + p.m0 * p.g * math.cos(x[0])


def angular_momentum(theta1_dot, wheel_speed, p: LumpedParams):
    """z1 = (I0 + i2) theta1' + i2 theta2', the total angular momentum (eq. 31; arrays too)."""
    return (p.I0 + p.i2) * theta1_dot + p.i2 * wheel_speed


def to_strict_feedback(theta1: float, theta1_dot: float, wheel_speed: float,
                       p: LumpedParams) -> tuple:
    """Coordinates z1, z2, z3 of eqs. 31-33 (z1: total angular momentum)."""
    return angular_momentum(theta1_dot, wheel_speed, p), theta1, wheel_speed


def from_strict_feedback(z1: float, z2: float, z3: float, p: LumpedParams) -> tuple:
    """Invert eqs. 31-33: return theta1, theta1_dot, wheel speed."""
    theta1_dot = (z1 - p.i2 * z3) / (p.I0 + p.i2)
    return z2, theta1_dot, z3
