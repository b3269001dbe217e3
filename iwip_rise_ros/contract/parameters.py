"""
Every node parameter, declared once: name, type, default, range, description, read_only.

One :class:`Table` per node (``NODE_TABLES``). From these rows come the rclpy descriptors
and the validation of the nodes (``nodes.parameters``), the defaults and checks of the
core's dataclasses (``RiseGains``, ``SmcGains``, ``IwipParams``, the Levant defaults,
``Plant``), the ``config/*.yaml`` files, ``docs/parameters.md`` and what
``ros2 param describe`` shows (``python -m iwip_rise_ros.tools.helpers.config_files`` writes the
files; a test fails when they are stale), and the typed, frozen view of a node's values
(``Table.view``: ``RISE_CONTROLLER.view(values).ks``). No ROS import.

The defaults are the package's default reading of the paper: Table 1 plant, Table 2 RISE
gains with tau = Theta0 u and the e2(0) term (preset ``table2-theta0``), the paper-like SMC
(``smc-paper-like``) and the standard Levant gains (``standard``).
"""
from dataclasses import dataclass, field, make_dataclass, replace
import math

from .lockstep import RECORDER_TIMEOUT
from .topics import FAILOVER_TIMEOUT, JOINTS, RECORDED, SYSTEM_JOINTS

_KIND_NAMES = {bool: 'a bool', int: 'an integer', float: 'a double', str: 'a string'}


@dataclass(frozen=True)
class Spec:
    """
    One parameter: name, default (its type is the parameter's), description, range.

    ``low``/``high`` bound the value inclusively (doubles and integers); ``choices`` lists
    the allowed strings; a tuple default declares a double array, or a string array when
    it holds strings.
    """

    name: str
    default: object
    description: str
    low: float = None
    high: float = None
    read_only: bool = False
    choices: tuple = ()

    @property
    def kind(self) -> type:
        """Python type of the parameter's values."""
        return type(self.default)

    @property
    def strings(self) -> bool:
        """Whether this is a string array parameter."""
        return self.kind is tuple and all(isinstance(v, str) for v in self.default) \
            and bool(self.default)

    @property
    def kind_name(self) -> str:
        """Return the type in words: 'a double', 'an integer', 'a string array', ..."""
        if self.kind is tuple:
            return 'a string array' if self.strings else 'a double array'
        return _KIND_NAMES[self.kind]

    def range_text(self) -> str:
        """Return the allowed values in words ('' if any value of the type is allowed)."""
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if self.low is not None:
            return f'[{self.low:g}, {self.high:g}]'
        return ''

    def check(self, value):
        """Return ``value`` if it is valid for this parameter, else raise ValueError why."""
        kind = self.kind
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if kind is tuple and isinstance(value, list):
            value = tuple(value)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise ValueError(f'{self.name} must be {self.kind_name}; got {value!r}')
        if kind is float and not math.isfinite(value):
            raise ValueError(f'{self.name} must be finite; got {value!r}')
        if kind is tuple and self.strings and not all(isinstance(v, str) for v in value):
            raise ValueError(f'{self.name} must hold strings; got {list(value)!r}')
        if kind is tuple and not self.strings and not all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in value):
            raise ValueError(f'{self.name} must hold finite numbers; got {list(value)!r}')
        if self.choices and value not in self.choices:
            raise ValueError(f'{self.name} must be {self.range_text()}; got {value!r}')
        if self.low is not None and not self.low <= value <= self.high:
            raise ValueError(f'{self.name} must be in {self.range_text()}; got {value!r}')
        return value


class Table:
    """The parameters of one node, in declaration order, looked up by name."""

    def __init__(self, node: str, *groups):
        """Collect the rows of ``groups`` (sequences of Spec) for ``node``."""
        self.node = node
        self.specs = {}
        for group in groups:
            for spec in group:
                if spec.name in self.specs:
                    raise ValueError(f'{node}: parameter {spec.name} declared twice')
                self.specs[spec.name] = spec
        words = node.replace('_', ' ').split()
        self.view_type = make_dataclass(
            ''.join(word.capitalize() for word in words) + 'Parameters',
            [(spec.name, spec.kind, field(default=spec.default)) for spec in self],
            frozen=True)
        self.view_type.__doc__ = f'The parameter values of {node} (contract.parameters).'

    def view(self, values: dict = None):
        """Return the frozen view of ``values`` checked (missing ones: the defaults)."""
        return self.view_type(**self.check(values or {}))

    def __getitem__(self, name: str) -> Spec:
        """Return the row of ``name``."""
        return self.specs[name]

    def __iter__(self):
        """Iterate over the rows."""
        return iter(self.specs.values())

    def __contains__(self, name: str) -> bool:
        """Whether ``name`` is a parameter of this node."""
        return name in self.specs

    def defaults(self) -> dict:
        """Return {name: default} of every row."""
        return {spec.name: spec.default for spec in self}

    def derive(self, changes: dict = None, removed=(), added=(), after: str = None) -> 'Table':
        """
        Return this node's table with rows changed, removed and added (another system's).

        ``changes``: name -> {Spec field: value}; ``removed``: names; ``added``: Specs put
        after the row ``after`` (default: at the end).
        """
        changes = changes or {}
        unknown = sorted((set(changes) | set(removed) | ({after} if after else set()))
                         - set(self.specs))
        if unknown:
            raise ValueError(f'{self.node}: no row {", ".join(unknown)} to derive from')
        rows = []
        for spec in self:
            if spec.name not in removed:
                rows.append(replace(spec, **changes.get(spec.name, {})))
            if spec.name == after:
                rows.extend(added)
        return Table(self.node, rows if after else (*rows, *added))

    def check(self, values: dict) -> dict:
        """Return ``values`` checked row by row; ValueError on an unknown or invalid one."""
        unknown = sorted(set(values) - set(self.specs))
        if unknown:
            raise ValueError(f'{self.node} has no parameter {", ".join(unknown)}')
        return {name: self.specs[name].check(value) for name, value in values.items()}


def check_fields(obj, table: Table):
    """Check every dataclass field of ``obj`` against its row of ``table`` (ValueError)."""
    for name in obj.__dataclass_fields__:
        table[name].check(getattr(obj, name))


# --- Controllers -------------------------------------------------------------------------

RISE_GAINS = Table('rise gains', (
    Spec('alpha1', 15.3, "alpha1 of e2 = e1' + alpha1 e1 (eq. 46) [1/s]; > 0 (paper's "
         'stability condition).', 1e-6, 1e6),
    Spec('alpha2', 1.5, "alpha2 of v_f' = (ks+1) alpha2 e2 + beta sgn(e2) (eq. 48) [1/s]; > 0 "
         "(paper's stability condition).", 1e-6, 1e6),
    Spec('beta', 14.05, "beta, the sign gain of eq. 48; >= 0. The paper's sufficient "
         "condition beta > sup|N_d| + sup|N_d'| / alpha2 bounds the disturbance it rejects; "
         'without a disturbance bound it gives no fixed floor (our simulations: beta = 0 '
         'still settles the nominal loop).', 0.0, 1e6),
    Spec('ks', 125.0, "ks of u = (ks+1)(e2 - e2(0)) + v_f (eq. 47); > 0 (paper's stability "
         'condition). The node refuses a live change to a set the nominal loop cannot '
         'survive (and warns at start-up; our simulations, 0.2 rad, Levant, 1 kHz, default '
         'gains: ks <= 30 falls or never '
         'settles, 60 settles, 10000 saturates): torque_scale (ks+1) alpha1 >= 2 m0 g and '
         'torque_scale (ks+1) / rate <= I0. A live change is bumpless (v_f and e2(0) '
         're-initialised so that the torque is continuous).', 1e-6, 1e6),
    Spec('torque_scale', 0.0092, 'tau = torque_scale u (1: u is a torque; 0.0092: Theta0 of '
         'Table 2).', 1e-9, 1e6),
    Spec('use_initial_e2', True, 'keep the -(ks+1) e2(0) term of eq. 47.'),
    Spec('torque_limit', 5.0, 'saturation of the commanded torque [N m].', 1e-6, 1e4),
    Spec('anti_windup', False, 'stop integrating v_f while saturated and e2 drives it further.'),
))

ADAPTIVE_RISE_GAINS = Table('adaptive rise gains', (
    *(RISE_GAINS[name] for name in ('alpha1', 'alpha2')),
    Spec('beta', 1.0, 'beta_hat(0), the initial sign gain of eq. 48, adapted online within '
         '[beta_min, beta_max] (docs/adaptive-rise.md).', 0.0, 1e6),
    Spec('ks', 60.0, 'ks_hat(0), the initial ks of eq. 47, adapted online within [ks_min, '
         'ks_max] (docs/adaptive-rise.md).', 1e-6, 1e6),
    *(RISE_GAINS[name]
      for name in ('torque_scale', 'use_initial_e2', 'torque_limit', 'anti_windup')),
    Spec('beta_min', 0.0, 'lower bound of the projection of beta_hat; the leakage pulls '
         'beta_hat back to it.', 0.0, 1e6),
    Spec('beta_max', 60.0, 'upper bound of the projection of beta_hat.', 0.0, 1e6),
    Spec('beta_rate', 20.0, "gamma_beta of beta_hat' = gamma_beta max(|e2| - dead_zone, 0) "
         '- beta_leakage (beta_hat - beta_min) [1/rad] (0: beta fixed).', 0.0, 1e6),
    Spec('beta_leakage', 0.5, 'sigma_beta, the leakage (sigma-modification) of beta_hat '
         'towards beta_min [1/s] (0: none).', 0.0, 1e3),
    Spec('ks_min', 60.0, 'lower bound of the projection of ks_hat; the leakage pulls ks_hat '
         'back to it. The node survival check holds it to torque_scale (ks_min+1) alpha1 '
         '>= 2 m0 g.', 1e-6, 1e6),
    Spec('ks_max', 400.0, 'upper bound of the projection of ks_hat. The node survival check '
         'holds it to torque_scale (ks_max+1) / rate <= I0.', 1e-6, 1e6),
    Spec('ks_rate', 100.0, "gamma_k of ks_hat' = gamma_k max(|e2| - dead_zone, 0) - "
         'ks_leakage (ks_hat - ks_min) [1/rad] (0: ks fixed).', 0.0, 1e7),
    Spec('ks_leakage', 0.5, 'sigma_k, the leakage (sigma-modification) of ks_hat towards '
         'ks_min [1/s] (0: none).', 0.0, 1e3),
    Spec('dead_zone', 0.5, 'mu: no gain grows while |e2| <= mu [rad/s] (about twice the '
         'e2 noise of the Levant estimate at 1e-3 rad noise; 0: none).', 0.0, 1e6),
))

SMC_GAINS = Table('smc gains', (
    Spec('surface_slope', 2.0, "lambda of the surface s = e1' + lambda e1 [1/s].", 1e-6, 1e6),
    Spec('switching_gain', 1.2, 'K of K sat(s / phi) [N m].', 1e-6, 1e4),
    Spec('boundary_layer', 0.2, 'phi, the boundary layer width of sat(s / phi) [rad/s].',
         1e-6, 1e6),
    Spec('equivalent_control', True, "add m0 g sin(theta1) + I0 (lambda e1' - theta1d'') "
         '(nominal equivalent control).'),
    Spec('torque_limit', 5.0, 'saturation of the commanded torque [N m].', 1e-6, 1e4),
    Spec('blend_time', 0.02, 'after an activation or a gain change, blend linearly from the '
         'torque held to the law over this time [s] (0: no blend; the SMC has no integral '
         'state to re-initialise).', 0.0, 10.0),
))

# --- Scheduling (every loop node; nodes/runtime.py applies them to the whole process) -----

SCHEDULING = (
    Spec('realtime_priority', 0, 'run the process SCHED_FIFO at this priority (1-99; 0: the '
         'normal scheduler); a refusal (no permission) is logged and the run goes on.',
         0, 99, read_only=True),
    Spec('cpu', -1, 'pin the process to this CPU (-1: any); a refusal is logged.', -1, 1023,
         read_only=True),
)

# --- Plant ---------------------------------------------------------------------------------

SYSTEM = Spec('system', 'iwip', 'the class-I plant (docs/class-one.md): iwip, tora or acrobot. '
              "It sets the model, the joint names and the defaults of this node's other "
              'parameters (core.systems.node_table); the same on every node of a loop.',
              read_only=True, choices=tuple(SYSTEM_JOINTS))


PHYSICAL = (
    Spec('i1', 0.031468, 'body inertia [kg m^2], Table 1.', 0.0, 100.0, read_only=True),
    Spec('i2', 4.176e-4, 'wheel inertia [kg m^2], Table 1.', 1e-9, 100.0, read_only=True),
    Spec('l', 0.06, 'body centre of mass position [m], Table 1.', 0.0, 100.0, read_only=True),
    Spec('L', 0.044, 'wheel centre of mass position [m], Table 1.', 0.0, 100.0,
         read_only=True),
    Spec('m', 3.228, 'body mass [kg], Table 1.', 0.0, 100.0, read_only=True),
    Spec('M', 0.86422, 'wheel mass [kg], Table 1.', 0.0, 100.0, read_only=True),
    Spec('g', 9.8, 'gravity [m/s^2], Table 1.', 0.0, 100.0, read_only=True),
)

TORA_PHYSICAL = (
    Spec('M', 1.3608, 'cart mass [kg], the RTAC testbed of Bupp, Bernstein and Coppola (1998).',
         1e-3, 100.0, read_only=True),
    Spec('m', 0.096, 'proof (rotor arm) mass [kg], idem.', 1e-6, 100.0, read_only=True),
    Spec('e', 0.0592, 'eccentricity: rotor axis to proof-mass centre [m], idem.', 1e-6, 10.0,
         read_only=True),
    Spec('I', 2.175e-4, 'rotor inertia about its centre of mass [kg m^2], idem.', 0.0, 10.0,
         read_only=True),
    Spec('k', 186.3, 'spring stiffness [N/m], idem.', 1e-6, 1e5, read_only=True),
)
"""The TORA's rows (docs/class-one.md): q1 the cart [m], q2 the rotor angle [rad]."""

ACROBOT_PHYSICAL = (
    Spec('m1', 1.0, 'link 1 mass [kg], Spong (1995).', 1e-3, 100.0, read_only=True),
    Spec('m2', 1.0, 'link 2 mass [kg], idem.', 1e-3, 100.0, read_only=True),
    Spec('l1', 1.0, 'link 1 length [m], idem (link 2: 2 m, in I2).', 1e-3, 10.0,
         read_only=True),
    Spec('lc1', 0.5, 'shoulder to link 1 centre of mass [m], idem.', 0.0, 10.0,
         read_only=True),
    Spec('lc2', 1.0, 'elbow to link 2 centre of mass [m], idem.', 0.0, 10.0, read_only=True),
    Spec('I1', 0.083, 'link 1 inertia about its centre of mass [kg m^2], idem.', 0.0, 100.0,
         read_only=True),
    Spec('I2', 0.33, 'link 2 inertia about its centre of mass [kg m^2], idem.', 0.0, 100.0,
         read_only=True),
    Spec('g', 9.8, 'gravity [m/s^2], idem.', 0.0, 100.0, read_only=True),
)
"""The acrobot's rows: q1 the shoulder from the upward vertical, q2 the elbow [rad]."""

_P = {spec.name: spec.default for spec in PHYSICAL}
# Eqs. 29-30 on the Table 1 values: the nominal model the controllers believe in
# (test_parameters checks these against core.model.NOMINAL).
NOMINAL_LUMPED = {'I0': _P['m'] * _P['l'] ** 2 + _P['M'] * _P['L'] ** 2 + _P['i1'],
                  'm0': _P['m'] * _P['l'] + _P['M'] * _P['L'], 'i2': _P['i2'], 'g': _P['g']}

# --- Input admission (every node reading joint states; contract.topics) --------------------

# Free-fall speed of the body from upright to horizontal, sqrt(2 m0 g / I0) (eqs. 29-30).
_FREE_FALL_SPEED = math.sqrt(2.0 * NOMINAL_LUMPED['m0'] * NOMINAL_LUMPED['g']
                             / NOMINAL_LUMPED['I0'])
_TORQUE_LIMIT = 5.0      # N m, the default actuator limit (plant and controllers)

PLAUSIBILITY = (
    Spec('max_angle', math.pi / 2, 'plausible |theta1| of an input sample [rad] (pi/2: the '
         'body on the floor); a sample beyond it is dropped, counted and logged.', 1e-3, 10.0),
    Spec('max_velocity', round(10.0 * _FREE_FALL_SPEED, 1), 'plausible |theta1_dot| of an '
         'input sample [rad/s] (10 x the free-fall speed sqrt(2 m0 g / I0) of eqs. 29-30).',
         1e-3, 1e6),
    Spec('max_wheel_speed', round(_TORQUE_LIMIT / _P['i2'], -1), 'plausible |theta2_dot| of '
         'an input sample [rad/s] (what the 5 N m torque limit gives the wheel in 1 s, '
         'torque_limit / i2).', 1e-3, 1e7),
    Spec('max_torque', 2.0 * _TORQUE_LIMIT, 'plausible |torque| of an input effort [N m] (2 x '
         'the 5 N m torque limit; efforts in between are clamped by the plant).', 1e-6, 1e5),
)


# --- Joint names (every node reading or publishing joint_states; a URDF's names) ----------

JOINT_NAMES = (
    Spec('unactuated_joint', JOINTS[0], "name of the pendulum's (unactuated) joint in "
         'joint_states and estimated_joint_states, as the hardware (joint_state_broadcaster: '
         "the URDF's) names it; ground_truth/joint_states keeps the system's own name "
         '(pendulum_joint for the IWIP, contract.topics.SYSTEM_JOINTS).',
         read_only=True),
    Spec('actuated_joint', JOINTS[1], "name of the wheel's (actuated) joint, likewise; "
         "ground_truth/joint_states keeps the system's own name (wheel_joint).",
         read_only=True),
)


def check_joint_names(unactuated: str, actuated: str) -> tuple:
    """Return (unactuated, actuated) joint names; ValueError if one is empty or both agree."""
    if not unactuated.strip() or not actuated.strip() or unactuated == actuated:
        raise ValueError('unactuated_joint and actuated_joint must be two different names; '
                         f'got {unactuated!r} and {actuated!r}')
    return unactuated, actuated


def plausibility_for(torque_limit: float) -> dict:
    """Return max_torque and max_wheel_speed for an actuator limit other than 5 N m."""
    return {'max_torque': 2.0 * torque_limit,
            'max_wheel_speed': float(round(torque_limit / _P['i2'], -1))}


STAMP_RULES = (
    Spec('future_tolerance', 1.0, 'with use_sim_time: drop a sample stamped more than this '
         'ahead of the clock [s] (a node that stalled handles queued samples before the '
         'queued /clock: 0.6 s behind seen on a loaded 2-core machine).', 0.0, 3600.0),
    Spec('max_stamp_jump', 50, 'drop a sample stamped more than this many periods after the '
         'last one; 10 consistent such samples in a row start the stamps over.', 1, 1 << 30),
)

SAMPLE_RATE = Spec('rate', 1000.0, 'nominal sample rate [Hz]; gives dt of the first sample '
                   'and the period of max_stamp_jump.', 1.0, 1e5, read_only=True)

PLANT = Table('plant', (SYSTEM,), PHYSICAL, (
    Spec('theta0', 0.2, 'initial pendulum angle [rad] (paper: 0.2).', -math.pi, math.pi,
         read_only=True),
    Spec('theta1_dot0', 0.0, 'initial pendulum rate [rad/s] (paper: 0).', -100.0, 100.0,
         read_only=True),
    Spec('uncertainty', 0.0, "fraction added to the plant's I0 and m0, scenario 1 "
         '(the controllers keep the nominal values).', -0.9, 10.0, read_only=True),
    Spec('uncertainty_I0', 0.0, "fraction added to uncertainty for the plant's I0 only: "
         'I0 (1 + uncertainty + uncertainty_I0).', -0.9, 10.0, read_only=True),
    Spec('uncertainty_m0', 0.0, "fraction added to uncertainty for the plant's m0 only: "
         'm0 (1 + uncertainty + uncertainty_m0).', -0.9, 10.0, read_only=True),
    Spec('actuation_delay', 0, 'whole control periods between an effort and its torque on '
         'the plant (sim time: exact, deterministic in lockstep).', 0, 1000, read_only=True),
    Spec('noise_std', 0.0, 'Gaussian noise on the measured angles [rad].', 0.0, 1.0,
         read_only=True),
    Spec('encoder_cpr', 0, 'encoder counts per revolution (0: no quantisation).', 0, 1 << 30,
         read_only=True),
    Spec('seed', 0, 'seed of the sensor noise.', 0, 2 ** 31 - 1, read_only=True),
    Spec('sawtooth_amplitude', 0.0, 'pendulum sawtooth disturbance amplitude [N m] '
         '(scenario 2: 0.3).', -100.0, 100.0, read_only=True),
    Spec('sawtooth_start', 4.0, 'sawtooth start [s].', 0.0, 1e9, read_only=True),
    Spec('sawtooth_duration', 3.0, 'sawtooth duration [s].', 0.0, 1e9, read_only=True),
    Spec('sawtooth_period', 1.0, 'sawtooth period [s] (not in the paper).', 1e-6, 1e9,
         read_only=True),
    Spec('sine_offset', 0.0, 'offset of the biased sine disturbance [N m] (scenario 2: 0.15).',
         -100.0, 100.0, read_only=True),
    Spec('sine_amplitude', 0.0, 'sine disturbance amplitude [N m] (scenario 2: 0.1).',
         -100.0, 100.0, read_only=True),
    Spec('sine_omega', 15.0, 'sine disturbance angular frequency [rad/s].', -1e6, 1e6,
         read_only=True),
    Spec('sine_start', 10.0, 'sine disturbance start [s].', 0.0, 1e9, read_only=True),
    Spec('sine_end', 13.0, 'sine disturbance end [s].', 0.0, 1e9, read_only=True),
    Spec('added_mass', 0.0, 'mass added on the body during added_mass_intervals [kg] '
         '(experiment scenario 2; 0: none).', 0.0, 100.0, read_only=True),
    Spec('added_mass_arm', 0.1, 'distance of the added mass from the pivot [m].', 0.0, 10.0,
         read_only=True),
    Spec('added_mass_intervals', (10.5, 16.5, 21.0, 26.0), 'flat [start, end, ...] times [s] '
         'when the mass is on.', read_only=True),
    Spec('torque_limit', 5.0, 'actuator limit: the applied torque is clamped to it [N m].',
         1e-6, 1e4, read_only=True),
    Spec('fall_limit', 1.0, '|theta1| beyond which the pendulum has fallen [rad].', 1e-3,
         math.pi, read_only=True),
    Spec('substeps', 4, 'RK4 substeps per control period.', 1, 1000, read_only=True),
    Spec('rate', 1000.0, 'control rate [Hz]; the period is 1/rate.', 1.0, 1e5, read_only=True),
    Spec('mode', 'realtime', 'realtime: step on absolute deadlines of the steady clock at '
         'rate; lockstep: step when the effort answering the last sample arrives.',
         read_only=True, choices=('realtime', 'lockstep')),
    Spec('timing_report_period', 1.0, 'realtime: log the lateness of the steps this often '
         '[s] (wall; 0: only in the final report).', 0.0, 3600.0, read_only=True),
    Spec('defer_outputs', True, 'realtime: publish /clock, ground truth and disturbance '
         'after the answer to the sample (off the critical path) instead of right after '
         'joint_states.', read_only=True),
    Spec('duration', 0.0, 'stop stepping at this sim time [s] (0: never).', 0.0, 1e9,
         read_only=True),
    Spec('exit_when_done', False, 'shut the process down when duration is reached.',
         read_only=True),
    Spec('clock_decimation', 1, 'publish /clock every this many samples (1: every sample; '
         'more lightens the loop, the clock then lags by up to that many periods).', 1, 1000,
         read_only=True),
    Spec('pendulum_rate_sensor', False, 'publish the true theta1_dot as the pendulum velocity '
         'of joint_states (an ideal rate sensor; the simulation scenarios feed the true '
         'state); off: NaN, the pendulum has no speed sensor.', read_only=True),
    Spec('ground_truth_subscribers', 0, 'hold sample 0 until '
         'ground_truth/joint_states has this many subscribers (a recorder: 1), so that '
         'they miss nothing of the run.', 0, 1000, read_only=True),
    Spec('lockstep_timeout', 1.0, 'lockstep: advance without an answer after this wall '
         'time [s], holding the last torque.', 1e-3, 3600.0),
    Spec('recorder_timeout', RECORDER_TIMEOUT, 'lockstep: stop waiting for a recorder that '
         'acknowledged nothing for this wall time [s] while it holds the plant (its bag then '
         'misses samples); a disk stall shorter than this is waited out '
         '(contract.lockstep).', 1e-3, 3600.0),
    Spec('command_timeout', 0.05, 'apply zero torque when the last effort is older than '
         'this (sim time) [s].', 0.0, 3600.0),
), JOINT_NAMES, PLAUSIBILITY[3:], SCHEDULING)

# --- Differentiator ------------------------------------------------------------------------

ESTIMATORS = ('levant', 'levant-euler', 'levant-taylor', 'levant-implicit', 'finite-difference')

LEVANT = Table('levant_differentiator', (
    SYSTEM,
    Spec('method', 'levant', 'estimator: Levant discretisation (levant = implicit) or the '
         "finite difference of the 'original RISE'.", read_only=True, choices=ESTIMATORS),
    Spec('lipschitz', 1e4, "Levant L, the bound on |theta1'''| [rad/s^3] (eqs. 22-26).",
         1e-9, 1e12),
    Spec('lambda0', 1.1, 'Levant lambda0 (eq. 25).', 1e-9, 1e6),
    Spec('lambda1', 1.5, 'Levant lambda1 (eq. 24).', 1e-9, 1e6),
    Spec('lambda2', 2.0, 'Levant lambda2 (eq. 23).', 1e-9, 1e6),
    Spec('pendulum_velocity', 'estimate', 'estimate: theta1_dot from the estimator (the '
         "pendulum has no speed sensor); measured: the hardware's theta1 and theta1_dot "
         'as given (a sample without a finite one is dropped).', read_only=True,
         choices=('estimate', 'measured')),
    Spec('use_initial_estimate', False, 'start theta1_hat at initial_estimate instead of the '
         'first sample.', read_only=True),
    Spec('initial_estimate', 0.16, 'theta1_hat(0) [rad] (Table 5: 0.16).', -3.2, 3.2,
         read_only=True),
    SAMPLE_RATE,
), JOINT_NAMES, PLAUSIBILITY, STAMP_RULES, SCHEDULING)

# --- Controller nodes ----------------------------------------------------------------------

CONTROLLER_MODEL = tuple(
    Spec(f'model_{name}', value, f"nominal {name} of the controller's model (eq. 28) [SI].",
         1e-9, 1e3, read_only=True) for name, value in NOMINAL_LUMPED.items())

# The message of a command: std_msgs/Float64, or a Float64MultiArray of one joint (the
# commands of ros2_control's JointGroupEffortController).
COMMAND_OUTPUTS = ('float64', 'float64_multi_array')

CONTROLLER_TIMING = (
    SAMPLE_RATE,
    Spec('input_timeout', 0.05, 'with use_sim_time: stop commanding when a sample is '
         'older than this [s]; without (hardware): send one zero torque once no sample was '
         'answered for this long, steady time (contract.watchdog C1) (0: neither).',
         0.0, 3600.0),
)

# The controller's own estimator on joint_states (LEVANT defaults), for a lost differentiator.
FALLBACK = (
    Spec('estimate_timeout', 0.03, 'take over with the fallback estimator on joint_states when '
         'estimated_joint_states lags joint_states by more than this (stamps) [s] '
         '(0: never; keep it under the plant command_timeout).', 0.0, 3600.0),
    Spec('handback_time', 0.2, 'hand back to estimated_joint_states once its estimates agree '
         'with the fallback for this long [s].', 0.0, 3600.0),
    Spec('handback_tolerance', 0.01, 'agreement of the hand-back: |theta1 difference| [rad] '
         'and |theta1_dot difference| [rad/s] both below this.', 1e-9, 1e3),
)

CONTROLLER_LIFECYCLE = (
    Spec('autostart', True, 'configure and activate at start (the node balances alone); '
         'false: configure and stay inactive, a standby that tracks the loop.',
         read_only=True),
    Spec('failover', False, 'while inactive, once efforts have been seen, activate when no '
         'effort has appeared for failover_timeout (a standby taking over from a crashed '
         'controller).'),
    Spec('failover_timeout', FAILOVER_TIMEOUT, 'no-effort time that triggers the failover [s '
         'of sample stamps: sim time, whatever the /clock rate]; the default is above the '
         "active controller's stalls on a busy 2-core machine (10-15 ms) and a SIGKILL costs "
         'that many samples (docs/contract.md, rule 4).', 1e-4, 3600.0),
    Spec('handover_at', 0.0, 'on activation while another controller is active: answer '
         'from the sample stamped at this time [s, sample stamps] (0 or past: '
         'HANDOVER_LEAD periods after the activation; contract.topics).', 0.0, 1e9),
)

CONTROLLER_OUTPUT = (
    Spec('effort_output', 'float64', 'message of effort: std_msgs/Float64, or a '
         "Float64MultiArray of one joint for a JointGroupEffortController's commands (-r "
         'effort:=/effort_controller/commands); the plant and the failover watch read '
         'Float64.', read_only=True, choices=COMMAND_OUTPUTS),
)

CONTROLLER_INPUT = (*CONTROLLER_TIMING, *JOINT_NAMES, *PLAUSIBILITY, *STAMP_RULES, *FALLBACK,
                    *SCHEDULING)
RISE_CONTROLLER = Table('rise_controller', (SYSTEM,), RISE_GAINS, CONTROLLER_MODEL,
                        CONTROLLER_INPUT, CONTROLLER_OUTPUT, CONTROLLER_LIFECYCLE)
SMC_CONTROLLER = Table('smc_controller', (SYSTEM,), SMC_GAINS, CONTROLLER_MODEL,
                       CONTROLLER_INPUT, CONTROLLER_OUTPUT, CONTROLLER_LIFECYCLE)
ADAPTIVE_RISE_CONTROLLER = Table(
    'adaptive_rise_controller',
    (replace(SYSTEM, choices=('iwip',), description='the class-I plant: the adaptive RISE '
             'is derived for the IWIP only (docs/adaptive-rise.md).'),),
    ADAPTIVE_RISE_GAINS, CONTROLLER_MODEL, CONTROLLER_INPUT, CONTROLLER_OUTPUT,
    CONTROLLER_LIFECYCLE)
GAINS = {'rise': RISE_GAINS, 'smc': SMC_GAINS, 'adaptive_rise': ADAPTIVE_RISE_GAINS}
CONTROLLER_TABLES = {'rise': RISE_CONTROLLER, 'smc': SMC_CONTROLLER,
                     'adaptive_rise': ADAPTIVE_RISE_CONTROLLER}

# --- Recorder ------------------------------------------------------------------------------

RECORDER = Table('bag_recorder', (
    Spec('bag_path', '', 'bag directory to create (empty: rosbag2_<date>-<time>); an existing '
         'one is never overwritten.', read_only=True),
    Spec('storage', 'mcap', 'storage plugin of the bag.', read_only=True,
         choices=('mcap', 'sqlite3')),
    Spec('topics', tuple(topic.name for topic in RECORDED),
         'topics to record: name (a topic of the contract) or name:pkg/msg/Type.',
         read_only=True),
    Spec('qos_depth', 10000, 'history depth of the reliable subscriptions.', 1, 10_000_000,
         read_only=True),
    Spec('flush_period', 1.0, 'mcap: write the open chunk out this often [s] (wall time), so '
         'a killed recorder loses at most that much (0: only at close).', 0.0, 3600.0,
         read_only=True),
))

# --- Command watchdog (contract.watchdog) -----------------------------------------------------

COMMAND_WATCHDOG = Table('command_watchdog', (
    Spec('command_timeout', 0.02, 'send one zero command once no command came for this long '
         '[s] (steady time, also under sim time).', 1e-3, 10.0),
    Spec('torque_limit', _TORQUE_LIMIT, 'a command beyond this [N m], or not finite, is sent '
         'as zero.', 1e-6, 1e4),
    Spec('output', 'float64', 'message of the command: std_msgs/Float64, or '
         "Float64MultiArray of one joint (a JointGroupEffortController's commands).",
         read_only=True, choices=COMMAND_OUTPUTS),
))

# --- Visualizer (core.scene) ------------------------------------------------------------------

VISUALIZER = Table('visualizer', (
    SYSTEM,
    Spec('rate', 30.0, 'markers published per second (wall time, also under sim time) [Hz].',
         0.1, 100.0, read_only=True),
    Spec('frame_id', 'iwip', 'frame of the markers: x right, z up, the fixed point (pivot, '
         "spring's rest, shoulder) at the origin (the fixed frame of RViz or Foxglove)."),
    Spec('torque_limit', _TORQUE_LIMIT, 'torque drawn as the full arc, three quarters of a '
         'turn [N m] (a larger one is drawn full).', 1e-6, 1e4),
    Spec('state_timeout', 0.1, 'a controller_state stamped more than this before the newest '
         'sample seen shows no torque and no desired angle (its controller stopped) [s].',
         1e-3, 3600.0),
), JOINT_NAMES)

NODE_TABLES = {table.node: table for table in (PLANT, LEVANT, RISE_CONTROLLER, SMC_CONTROLLER,
                                               ADAPTIVE_RISE_CONTROLLER, RECORDER,
                                               COMMAND_WATCHDOG, VISUALIZER)}
