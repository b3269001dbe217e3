"""
The simulated IWIP plant: eq. 28 with uncertainty, disturbances, added mass, sensor; no ROS.

Used alike by the offline simulator and the ROS ``plant`` node.
"""
import numpy as np

from . import equations
from .checks import finite_floats, positive, require
from .disturbances import AddedMass, BiasedSine, NoDisturbance, Sawtooth, Sum, terms_of
from .model import IwipParams, LumpedParams, NOMINAL
from .sensor import SensorModel
from ..contract.parameters import PLANT


class Plant:
    """
    Integrates eq. 28 over each control period with the torque held (zero-order hold).

    ``uncertainty`` = (dI0, dm0) scales the plant's own I0 and m0 (scenario 1); controllers
    keep the nominal values. The torque is clamped to ``torque_limit``; a fall
    (|theta1| > ``fall_limit``) freezes the state and sets ``fallen``. With
    ``actuation_delay`` = d periods, the torque given to step k is applied over period
    k + d (zero before): a transport delay in sim time, exact and deterministic.
    Every equation is core.equations' (rk4_period, clamp_torque, delay_line, has_fallen,
    mass_on, with_added_mass); ``disturbance`` must have ``terms`` (core.disturbances).
    Another class-I system (core.systems): its equations' ``code`` and ``params``, its
    ``initial`` state (q1, q1', q2, q2'), the added mass on its unactuated body
    (equations.class_one_with_added_mass); the lumped ``uncertainty`` is the IWIP's only.
    """

    def __init__(self, theta0: float = PLANT['theta0'].default, nominal: LumpedParams = NOMINAL,
                 uncertainty=(0.0, 0.0), disturbance=NoDisturbance(),
                 added_mass: AddedMass = AddedMass(), sensor: SensorModel = None,
                 torque_limit: float = PLANT['torque_limit'].default,
                 fall_limit: float = PLANT['fall_limit'].default,
                 substeps: int = PLANT['substeps'].default,
                 actuation_delay: int = PLANT['actuation_delay'].default,
                 theta1_dot0: float = PLANT['theta1_dot0'].default, code: int = equations.IWIP,
                 params: tuple = None, initial: tuple = None):
        """
        Build the plant at ``theta0`` rad, ``theta1_dot0`` rad/s, the wheel at rest.

        Ranges are those of the plant node's parameters (contract.parameters.PLANT).
        """
        theta0 = PLANT['theta0'].check(theta0)
        theta1_dot0 = PLANT['theta1_dot0'].check(theta1_dot0)
        actuation_delay = PLANT['actuation_delay'].check(actuation_delay)
        for value in uncertainty:
            PLANT['uncertainty'].check(value)
        self.params = nominal.scaled(*uncertainty)
        self.disturbance = disturbance
        self.disturbance_terms = terms_of(disturbance)
        self.added_mass = added_mass
        self.sensor = sensor if sensor is not None else SensorModel()
        self.torque_limit = PLANT['torque_limit'].check(torque_limit)
        self.fall_limit = PLANT['fall_limit'].check(fall_limit)
        self.substeps = PLANT['substeps'].check(substeps)
        self.t = 0.0
        require(code in (equations.IWIP, equations.TORA, equations.ACROBOT),
                f'unknown system code {code!r}')
        self.code = code
        self.system_params = None
        if code == equations.IWIP:
            require(params is None, "the IWIP's model is ``nominal``, not ``params``")
        else:
            self.system_params = finite_floats('params', params, equations.PARAMS_WIDTH)
            require(tuple(uncertainty) == (0.0, 0.0) and initial is not None,
                    'a plant other than the IWIP takes its initial state, and no lumped '
                    'uncertainty (its own rows are its model error)')
            self.params = None
        self.x = np.array(finite_floats('initial state', (theta0, theta1_dot0, 0.0, 0.0)
                                        if initial is None else initial, 4))
        self.fallen = False
        self.applied_torque = 0.0
        self.actuation_delay = int(actuation_delay)
        self._ring = [0.0] * (self.actuation_delay + 1)
        self._steps = 0

    def params_at(self, t: float) -> tuple:
        """Return core.equations' ``params`` at time ``t``, with the added mass when it is on."""
        mass = self.added_mass
        if self.code != equations.IWIP:
            if mass.active(t):
                return equations.class_one_with_added_mass(self.code, self.system_params,
                                                           mass.mass, mass.arm)
            return self.system_params
        if mass.active(t):
            return self.params.with_added_mass(mass.mass, mass.arm).system_params
        return self.params.system_params

    def clamp(self, torque: float) -> float:
        """Return the torque applied: 0 for a non-finite command, else clamped to the limit."""
        return float(equations.clamp_torque(float(torque), self.torque_limit))

    def step(self, torque: float, h: float) -> np.ndarray:
        """Apply ``torque`` (clamped) for ``h`` seconds and return the new true state."""
        h = positive('step', h)
        torque = equations.delay_line(self._ring, self._steps, torque)
        self._steps += 1
        self.applied_torque = self.clamp(torque)
        if not self.fallen:
            params = self.params_at(self.t)
            x0, x1, x2, x3 = (float(v) for v in self.x)
            x = equations.rk4_period(x0, x1, x2, x3, self.applied_torque, self.t, h,
                                     self.substeps, self.code, params, self.disturbance_terms)
            if equations.has_fallen(*x, self.fall_limit):
                self.fallen = True
            else:
                self.x = np.array(x)
        self.t += h
        return self.x

    def measure(self) -> tuple:
        """Measured (theta1, theta2, wheel_speed) through the sensor model."""
        return self.sensor.measure(self.x)


def plant_from_parameters(v: dict, initial=None) -> Plant:
    """
    Build a Plant from a full set of the plant node's parameters.

    The table is core.systems.node_table('plant', system): contract.parameters.PLANT for the
    IWIP; the TORA's or the acrobot's physical rows and start for those. ``initial``: such
    a plant's whole x(0) instead of (theta0, theta1_dot0, 0, 0) (an offline run).
    """
    flat = v.get('added_mass_intervals', ())
    if len(flat) % 2:
        raise ValueError('added_mass_intervals needs [start, end] pairs')
    disturbance = Sum((
        Sawtooth(v['sawtooth_amplitude'], v['sawtooth_start'], v['sawtooth_duration'],
                 v['sawtooth_period']),
        BiasedSine(v['sine_offset'], v['sine_amplitude'], v['sine_omega'], v['sine_start'],
                   v['sine_end'])))
    common = {'disturbance': disturbance,
              'added_mass': AddedMass(v['added_mass'], v['added_mass_arm'],
                                      tuple(zip(flat[0::2], flat[1::2]))),
              'sensor': SensorModel(v['noise_std'], v['encoder_cpr'], v['seed']),
              **{name: v[name] for name in ('torque_limit', 'fall_limit', 'substeps',
                                            'actuation_delay')}}
    if v.get('system', 'iwip') != 'iwip':
        from .systems import SYSTEMS      # core.systems builds on this module
        system = SYSTEMS[v['system']]
        params = system.params({spec.name: v[spec.name] for spec in system.physical})
        if system.code == equations.ACROBOT and v['added_mass'] > 0.0:
            require(v['added_mass_arm'] <= v['l1'], f"added_mass_arm {v['added_mass_arm']:g} "
                    f"m is beyond the acrobot's link 1 (l1 = {v['l1']:g} m)")
        return Plant(code=system.code, params=params, **common,
                     initial=(v['theta0'], v['theta1_dot0'], 0.0, 0.0) if initial is None
                     else initial)
    physical = IwipParams(**{name: v[name] for name in ('i1', 'i2', 'l', 'L', 'm', 'M', 'g')})
    return Plant(
        theta0=v['theta0'], nominal=LumpedParams.from_physical(physical),
        uncertainty=(v['uncertainty'] + v['uncertainty_I0'],
                     v['uncertainty'] + v['uncertainty_m0']),
        theta1_dot0=v['theta1_dot0'], **common)
