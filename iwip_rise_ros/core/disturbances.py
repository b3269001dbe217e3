"""
Disturbances of the paper's scenarios (simulation scenario 2, experiment scenario 2); no ROS.

Each torque disturbance is a callable of time returning N m on the pendulum joint.
They compose by summation with :class:`Sum`. Each has ``terms``, its public description
as rows of core.equations (what the plant and the batch engine integrate); the equations
themselves are core.equations.sawtooth, biased_sine and disturbance.
"""
from dataclasses import dataclass
import math

from . import equations
from .checks import at_least, finite, positive, require
from ..contract.parameters import PLANT


@dataclass(frozen=True)
class NoDisturbance:
    """Zero torque."""

    def __call__(self, t: float) -> float:
        """Return 0 N m."""
        return 0.0

    @property
    def terms(self) -> tuple:
        """No term."""
        return ()


@dataclass(frozen=True)
class Sawtooth:
    """
    Rising sawtooth 0..amplitude with ``period``, active on [start, start + duration).

    Simulation scenario 2: 0.3 N m from t = 4 s for 3 s; the paper gives no period.
    """

    amplitude: float = PLANT['sawtooth_amplitude'].default
    start: float = PLANT['sawtooth_start'].default
    duration: float = PLANT['sawtooth_duration'].default
    period: float = PLANT['sawtooth_period'].default

    def __post_init__(self):
        """Validate the shape."""
        at_least('sawtooth duration', self.duration)
        at_least('sawtooth start', self.start)
        finite('sawtooth amplitude', self.amplitude)
        positive('sawtooth period', self.period)

    def __call__(self, t: float) -> float:
        """Torque at time ``t``."""
        return equations.sawtooth(t, self.amplitude, self.start, self.duration, self.period)

    @property
    def terms(self) -> tuple:
        """One sawtooth row of core.equations."""
        return ((equations.SAWTOOTH, float(self.amplitude), float(self.start),
                 float(self.duration), float(self.period), 0.0),)


@dataclass(frozen=True)
class BiasedSine:
    """D = offset + amplitude sin(omega t) on [start, end); scenario 2: 0.1 sin(15 t) + 0.15."""

    offset: float = PLANT['sine_offset'].default
    amplitude: float = PLANT['sine_amplitude'].default
    omega: float = PLANT['sine_omega'].default
    start: float = PLANT['sine_start'].default
    end: float = PLANT['sine_end'].default

    def __post_init__(self):
        """Validate the interval."""
        for name in ('offset', 'amplitude', 'omega', 'start', 'end'):
            finite(f'sine {name}', getattr(self, name))
        require(self.end >= self.start, 'sine end must not precede its start')

    def __call__(self, t: float) -> float:
        """Torque at time ``t``."""
        return equations.biased_sine(t, self.offset, self.amplitude, self.omega, self.start,
                                     self.end)

    @property
    def terms(self) -> tuple:
        """One biased-sine row of core.equations."""
        return ((equations.BIASED_SINE, float(self.offset), float(self.amplitude),
                 float(self.omega), float(self.start), float(self.end)),)


@dataclass(frozen=True)
class Sum:
    """The sum of several disturbances."""

    parts: tuple = ()

    def __call__(self, t: float) -> float:
        """Sum of the parts at time ``t``."""
        return equations.disturbance(t, self.terms)

    @property
    def terms(self) -> tuple:
        """Return the rows of every part, in order."""
        return tuple(row for part in self.parts for row in terms_of(part))


@dataclass(frozen=True)
class AddedMass:
    """
    A mass ``mass`` at distance ``arm`` on the body during ``intervals`` (experiment scenario 2).

    The paper adds it during [10.5, 16.5] s and [21, 26] s and gives neither value nor position.
    """

    mass: float = 0.0
    arm: float = 0.0
    intervals: tuple = ()

    def __post_init__(self):
        """Validate mass, arm and intervals."""
        at_least('added mass', self.mass)
        at_least('added mass arm', self.arm)
        for start, end in self.intervals:
            require(math.isfinite(start) and math.isfinite(end) and end >= start,
                    f'bad added-mass interval {(start, end)!r}')

    def active(self, t: float) -> bool:
        """Whether the mass is on the body at time ``t``."""
        return equations.mass_on(t, self.mass, self.intervals)


def terms_of(disturbance) -> tuple:
    """Return the rows of core.equations describing ``disturbance``; ValueError if none."""
    terms = getattr(disturbance, 'terms', None)
    if terms is None:
        raise ValueError(f'disturbance {type(disturbance).__name__} has no description '
                         '(terms) the plant and the batch engine can integrate')
    return terms
