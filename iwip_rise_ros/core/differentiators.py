"""
Position/velocity/acceleration estimators from sampled angles (paper eqs. 22-26); no ROS.

Every estimator has ``reset(initial=None)`` and ``update(sample, dt)`` returning
``(position, velocity, acceleration)`` estimates. Non-finite samples and non-positive
``dt`` raise ``ValueError`` and leave the state untouched.
"""
from . import equations
from .checks import finite, positive, require
from ..contract.parameters import ESTIMATORS, LEVANT

LEVANT_SCHEMES = ('euler', 'taylor', 'implicit')
"""Discretisations, in the order of the codes core.equations.EULER, TAYLOR, IMPLICIT."""
DEFAULT_LAMBDAS = tuple(LEVANT[f'lambda{i}'].default for i in range(3))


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
        self._code = self.scheme_code
        self._key = None
        self._constants = None
        self.z = None
        self._initial = None

    def reset(self, initial: float = None):
        """Forget the state; the next sample (or ``initial``) starts z0, z1 = z2 = 0."""
        self._initial = None if initial is None else float(initial)
        self.z = None

    @property
    def initial(self):
        """Return the first z0 set by ``reset`` (None: the first sample)."""
        return self._initial

    @property
    def scheme_code(self) -> int:
        """Return the scheme as core.equations' code (EULER, TAYLOR or IMPLICIT)."""
        return LEVANT_SCHEMES.index(self.scheme)

    def update(self, sample: float, dt: float) -> tuple:
        """Take one sample ``f(t_k)`` after a step ``dt``; return (z0, z1, z2)."""
        sample, dt = finite('sample', sample), positive('dt', dt)
        if self.z is None:
            z0 = equations.first_estimate(sample, self._initial, self._initial is not None)
            self.z = (z0, 0.0, 0.0)
            return self.z
        key = (dt, self.lipschitz, self.lambdas)
        if key != self._key:  # L and lambdas may be set live (the differentiator node)
            self._constants = equations.levant_constants(self.lipschitz, *self.lambdas, dt)
            self._key = key
        self.z = equations.levant_step(*self.z, sample, dt, self._code, self._constants)
        return self.z


class FiniteDifference:
    """Backward finite difference: the 'numerical derivative' of the original RISE."""

    def __init__(self):
        """Start empty."""
        self._prev = None
        self._initial = None

    def reset(self, initial: float = None):
        """Forget the previous samples."""
        self._prev = None
        self._initial = None if initial is None else float(initial)

    @property
    def initial(self):
        """Return the first estimate set by ``reset`` (None: the first sample)."""
        return self._initial

    def update(self, sample: float, dt: float) -> tuple:
        """Return (sample, (y_k - y_k-1)/dt, (v_k - v_k-1)/dt) (core.equations)."""
        sample, dt = finite('sample', sample), positive('dt', dt)
        if self._prev is None:
            start = equations.first_estimate(sample, self._initial, self._initial is not None)
            self._prev = (start, 0.0)
            return start, 0.0, 0.0
        out = equations.finite_difference(sample, *self._prev, dt)
        self._prev = out[:2]
        return out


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
