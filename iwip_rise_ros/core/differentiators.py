"""
Position/velocity/acceleration estimators from sampled angles (paper eqs. 22-26); no ROS.

Every estimator has ``reset(initial=None)`` and ``update(sample, dt)`` returning
``(position, velocity, acceleration)`` estimates. Non-finite samples and non-positive
``dt`` raise ``ValueError`` and leave the state untouched.
"""
import math

import numpy as np

from .checks import finite, positive, require
from ..contract.parameters import ESTIMATORS, LEVANT

LEVANT_SCHEMES = ('euler', 'taylor', 'implicit')
DEFAULT_LAMBDAS = tuple(LEVANT[f'lambda{i}'].default for i in range(3))


def _pow(x: float, p: float) -> float:
    """x^p with numpy's power, so that core.batch (numpy arrays) computes the same bits."""
    return float(np.power(x, p))


def _spow(x: float, p: float) -> float:
    """Signed power |x|^p sgn(x)."""
    return math.copysign(_pow(abs(x), p), x) if x != 0.0 else 0.0


def _sgn(x: float) -> float:
    return float(x > 0.0) - float(x < 0.0)


def _positive_cubic_root(a: float, b: float, c: float) -> float:
    """Return the root x >= 0 of x^3 + a x^2 + b x = c, a, b >= 0, c > 0 (Newton, monotone)."""
    x = min(_pow(c, 1 / 3), c / b if b > 0.0 else math.inf,
            math.sqrt(c / a) if a > 0.0 else math.inf)
    for _ in range(60):
        f = ((x + a) * x + b) * x - c
        step = f / ((3.0 * x + 2.0 * a) * x + b)
        x -= step
        if abs(step) <= 1e-15 * max(x, 1e-300):
            break
    return x


class LevantDifferentiator:
    """
    Second-order Levant (2003) differentiator in the standard recursive form.

    With sigma = z0 - f and |f'''| <= L (paper eqs. 22-26, corrected as in paper-notes.md)::

        z0' = v0,  v0 = z1 - lambda2 L^(1/3) |z0 - f|^(2/3) sgn(z0 - f)
        z1' = v1,  v1 = z2 - lambda1 L^(1/2) |z1 - v0|^(1/2) sgn(z1 - v0)
        z2' = -lambda0 L sgn(z2 - v1)

    ``scheme`` chooses the discretisation:

    - ``euler``: explicit Euler, what the paper implies;
    - ``taylor``: explicit Euler plus the Taylor term h^2/2 z2 in z0 (Livne and Levant 2014);
    - ``implicit``: backward Euler of the equivalent non-recursive form with gains
      k0 = lambda2, k1 = lambda1 lambda2^(1/2), k2 = lambda0 (Mojallizadeh, Brogliato and
      Acary 2021); chattering-free even with an overestimated L.
    """

    def __init__(self, lipschitz: float = LEVANT['lipschitz'].default,
                 lambdas=DEFAULT_LAMBDAS, scheme: str = 'implicit'):
        """Set L, (lambda0, lambda1, lambda2) and the discretisation scheme."""
        if scheme not in LEVANT_SCHEMES:
            raise ValueError(f'unknown Levant scheme {scheme!r}; choose one of {LEVANT_SCHEMES}')
        require(len(lambdas) == 3, f'Levant lambdas must be three numbers, got {lambdas!r}')
        self.lipschitz = positive('Levant L', lipschitz)
        self.lambdas = tuple(positive(f'Levant lambda{i}', v) for i, v in enumerate(lambdas))
        self.scheme = scheme
        self.z = None
        self._initial = None

    def reset(self, initial: float = None):
        """Forget the state; the next sample (or ``initial``) starts z0, z1 = z2 = 0."""
        self._initial = initial
        self.z = None

    def update(self, sample: float, dt: float) -> tuple:
        """Take one sample ``f(t_k)`` after a step ``dt``; return (z0, z1, z2)."""
        sample, dt = finite('sample', sample), positive('dt', dt)
        if self.z is None:
            z0 = sample if self._initial is None else float(self._initial)
            self.z = (float(z0), 0.0, 0.0)
            return self.z
        if self.scheme == 'implicit':
            self.z = self._implicit(sample, dt)
        else:
            self.z = self._explicit(sample, dt)
        return self.z

    def _explicit(self, f: float, h: float) -> tuple:
        lam0, lam1, lam2 = self.lambdas
        big_l = self.lipschitz
        z0, z1, z2 = self.z
        v0 = z1 - lam2 * big_l ** (1 / 3) * _spow(z0 - f, 2 / 3)
        v1 = z2 - lam1 * big_l ** 0.5 * _spow(z1 - v0, 0.5)
        v2 = -lam0 * big_l * _sgn(z2 - v1)
        z0_next = z0 + h * v0 + (0.5 * h * h * z2 if self.scheme == 'taylor' else 0.0)
        return z0_next, z1 + h * v1, z2 + h * v2

    def _implicit(self, f: float, h: float) -> tuple:
        """Backward Euler; sigma = z0(k+1) - f(k+1) solves a cubic in |sigma|^(1/3)."""
        lam0, lam1, lam2 = self.lambdas
        big_l = self.lipschitz
        k0, k1, k2 = lam2, lam1 * lam2 ** 0.5, lam0
        z0, z1, z2 = self.z
        p = z0 + h * z1 + h * h * z2 - f
        c3 = h ** 3 * k2 * big_l
        if abs(p) <= c3:
            sigma, s = 0.0, p / c3
        else:
            s = _sgn(p)
            # x = |sigma|^(1/3): x^3 + a x^2 + b x = |p| - c3, unique positive root.
            a = h * k0 * big_l ** (1 / 3)
            b = h * h * k1 * big_l ** (2 / 3)
            sigma = s * _pow(_positive_cubic_root(a, b, abs(p) - c3), 3.0)
        z2n = z2 - h * k2 * big_l * s
        z1n = z1 + h * (z2n - k1 * big_l ** (2 / 3) * _spow(sigma, 1 / 3))
        z0n = f + sigma
        return z0n, z1n, z2n


class FiniteDifference:
    """Backward finite difference: the 'numerical derivative' of the original RISE."""

    def __init__(self):
        """Start empty."""
        self._prev = None
        self._initial = None

    def reset(self, initial: float = None):
        """Forget the previous samples."""
        self._prev = None
        self._initial = initial

    def update(self, sample: float, dt: float) -> tuple:
        """Return (sample, (y_k - y_k-1)/dt, (v_k - v_k-1)/dt)."""
        sample, dt = finite('sample', sample), positive('dt', dt)
        if self._prev is None:
            start = sample if self._initial is None else float(self._initial)
            self._prev = (start, 0.0)
            return start, 0.0, 0.0
        y_prev, v_prev = self._prev
        v = (sample - y_prev) / dt
        a = (v - v_prev) / dt
        self._prev = (sample, v)
        return sample, v, a


def make_estimator(name: str, lipschitz: float = LEVANT['lipschitz'].default,
                   lambdas=DEFAULT_LAMBDAS):
    """Build an estimator by CLI name; ``levant`` means the implicit scheme."""
    if name == 'finite-difference':
        return FiniteDifference()
    schemes = {'levant': 'implicit', 'levant-euler': 'euler',
               'levant-taylor': 'taylor', 'levant-implicit': 'implicit'}
    if name not in schemes:
        raise ValueError(f'unknown estimator {name!r}; choose one of {ESTIMATORS + ("true",)}')
    return LevantDifferentiator(lipschitz, lambdas, schemes[name])
