"""
The simulated IWIP plant: eq. 28 with uncertainty, disturbances, added mass, sensor; no ROS.

Used alike by the offline simulator and the ROS ``plant`` node.
"""
from collections import deque
import math

import numpy as np

from .disturbances import AddedMass, BiasedSine, NoDisturbance, Sawtooth, Sum
from .model import IwipParams, LumpedParams, NOMINAL, rk4_step
from .sensor import SensorModel


class Plant:
    """
    Integrates eq. 28 over each control period with the torque held (zero-order hold).

    ``uncertainty`` = (dI0, dm0) scales the plant's own I0 and m0 (scenario 1); controllers
    keep the nominal values. The torque is clamped to ``torque_limit``; a fall
    (|theta1| > ``fall_limit``) freezes the state and sets ``fallen``. With
    ``actuation_delay`` = d periods, the torque given to step k is applied over period
    k + d (zero before): a transport delay in sim time, exact and deterministic.
    """

    def __init__(self, theta0: float = 0.2, nominal: LumpedParams = NOMINAL,
                 uncertainty=(0.0, 0.0), disturbance=NoDisturbance(),
                 added_mass: AddedMass = AddedMass(), sensor: SensorModel = None,
                 torque_limit: float = 5.0, fall_limit: float = 1.0, substeps: int = 4,
                 actuation_delay: int = 0, theta1_dot0: float = 0.0):
        """Build the plant at ``theta0`` rad, ``theta1_dot0`` rad/s, the wheel at rest."""
        if not (math.isfinite(torque_limit) and torque_limit > 0.0):
            raise ValueError(f'torque_limit must be > 0, got {torque_limit!r}')
        if not (math.isfinite(fall_limit) and 0.0 < fall_limit <= math.pi):
            raise ValueError(f'fall_limit must be in (0, pi], got {fall_limit!r}')
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f'substeps must be a positive integer, got {substeps!r}')
        if int(actuation_delay) != actuation_delay or actuation_delay < 0:
            raise ValueError('actuation_delay must be a non-negative integer (periods), '
                             f'got {actuation_delay!r}')
        if not (math.isfinite(theta0) and math.isfinite(theta1_dot0)):
            raise ValueError(f'theta0 and theta1_dot0 must be finite, got {theta0!r}, '
                             f'{theta1_dot0!r}')
        self.params = nominal.scaled(*uncertainty)
        self.disturbance = disturbance
        self.added_mass = added_mass
        self.sensor = sensor if sensor is not None else SensorModel()
        self.torque_limit = float(torque_limit)
        self.fall_limit = float(fall_limit)
        self.substeps = int(substeps)
        self.t = 0.0
        self.x = np.array([float(theta0), float(theta1_dot0), 0.0, 0.0])
        self.fallen = False
        self.applied_torque = 0.0
        self.actuation_delay = int(actuation_delay)
        self._queue = deque([0.0] * self.actuation_delay)

    def params_at(self, t: float) -> LumpedParams:
        """Return the plant's I0, m0 at time ``t`` (with the added mass when it is on)."""
        if self.added_mass.active(t):
            return self.params.with_added_mass(self.added_mass.mass, self.added_mass.arm)
        return self.params

    def clamp(self, torque: float) -> float:
        """Return the torque applied: 0 for a non-finite command, else clamped to the limit."""
        if not math.isfinite(torque):
            return 0.0
        return max(-self.torque_limit, min(self.torque_limit, float(torque)))

    def step(self, torque: float, h: float) -> np.ndarray:
        """Apply ``torque`` (clamped, after the delay) for ``h`` s; return the new true state."""
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f'step must be finite and > 0, got {h!r}')
        if self.actuation_delay:
            self._queue.append(torque)
            torque = self._queue.popleft()
        self.applied_torque = self.clamp(torque)
        if not self.fallen:
            x = rk4_step(self.x, self.applied_torque, self.disturbance, self.t, h,
                         self.params_at(self.t), self.substeps)
            if abs(x[0]) > self.fall_limit or not np.all(np.isfinite(x)):
                self.fallen = True
            else:
                self.x = x
        self.t += h
        return self.x

    def measure(self) -> tuple:
        """Measured (theta1, theta2, wheel_speed) through the sensor model."""
        return self.sensor.measure(self.x)


def build_plant(v: dict) -> Plant:
    """Build a Plant from a full set of plant node parameter values (ValueError if invalid)."""
    flat = v['added_mass_intervals']
    if len(flat) % 2:
        raise ValueError('added_mass_intervals needs [start, end] pairs')
    disturbance = Sum((
        Sawtooth(v['sawtooth_amplitude'], v['sawtooth_start'], v['sawtooth_duration'],
                 v['sawtooth_period']),
        BiasedSine(v['sine_offset'], v['sine_amplitude'], v['sine_omega'], v['sine_start'],
                   v['sine_end'])))
    physical = IwipParams(**{name: v[name] for name in ('i1', 'i2', 'l', 'L', 'm', 'M', 'g')})
    return Plant(
        theta0=v['theta0'], nominal=LumpedParams.from_physical(physical),
        uncertainty=(v['uncertainty'] + v['uncertainty_I0'],
                     v['uncertainty'] + v['uncertainty_m0']), disturbance=disturbance,
        added_mass=AddedMass(v['added_mass'], v['added_mass_arm'],
                             tuple(zip(flat[0::2], flat[1::2]))),
        sensor=SensorModel(v['noise_std'], v['encoder_cpr'], v['seed']),
        torque_limit=v['torque_limit'], fall_limit=v['fall_limit'], substeps=v['substeps'],
        actuation_delay=v['actuation_delay'], theta1_dot0=v['theta1_dot0'])
