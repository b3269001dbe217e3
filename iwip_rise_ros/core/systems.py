"""
The class-I systems of eq. 2, described once: the IWIP, the TORA and the acrobot; no ROS.

A :class:`ClassOneSystem` names its joints and coordinates, its physical parameters (rows
of contract.parameters, with their published sources) and the initial state of its drop
test, and builds the ``params`` of core.equations' class-I functions (eqs. 2, 7, 12-14).
:func:`unforced_run` integrates a plant with no torque: ``iwip sim --controller none``, a
check anyone can make of a model (docs/class-one.md).
"""
from dataclasses import asdict, dataclass, replace
import functools
import math

import numpy as np

from . import equations
from .checks import positive, require
from .controllers import RouteA
from .metrics import compute_metrics
from .model import IwipParams, LumpedParams
from .plant import Plant
from .presets import controller_preset, KINDS
from ..contract.parameters import (ACROBOT_PHYSICAL, CONTROLLER_MODEL, CONTROLLER_TABLES,
                                   LEVANT, NODE_TABLES, PHYSICAL, PLANT, PLAUSIBILITY, Spec,
                                   SYSTEM, TORA_PHYSICAL)
from ..contract.topics import SYSTEM_JOINTS


def _iwip_params(v: dict) -> tuple:
    """Table 1 lumped with eqs. 29-30: (I0, m0, i2, g)."""
    return LumpedParams.from_physical(IwipParams(**v)).system_params


def _tora_params(v: dict) -> tuple:
    """(M, m, e, I, k)."""
    return equations.system_params(v['M'], v['m'], v['e'], v['I'], v['k'])


def _acrobot_params(v: dict) -> tuple:
    """(m1, m2, l1, lc1, lc2, I1, I2, g)."""
    return equations.system_params(*(v[name] for name in ('m1', 'm2', 'l1', 'lc1', 'lc2', 'I1',
                                                          'I2', 'g')))


@dataclass(frozen=True)
class Regulation:
    """
    The stated closed loop of a route-A system (docs/class-one.md): RISE or SMC + Levant.

    ``outer_gains``: (gain1, gain2) of equations.class_one_reference, ``outer_text`` what
    each is; ``start``: x(0); ``lipschitz``: the Levant L on q1; ``presets``: controller
    kind -> its preset (core.presets); ``noise_std``: the sensor noise it is stated with
    [q1's, q2's units]; ``plausible``: the nodes' max_angle, max_velocity and
    max_wheel_speed, the |q1|, |q1'| and |q2'| of an input sample beyond which it is dropped;
    ``settling_band``: |q1| within which a run has settled (the metrics' settling time).
    """

    outer_gains: tuple
    outer_text: tuple
    start: tuple
    lipschitz: float
    presets: dict
    noise_std: float
    plausible: tuple
    settling_band: float


@dataclass(frozen=True)
class ClassOneSystem:
    """
    One class-I system: q1 unactuated, q2 actuated, M = M(q2) (docs/class-one.md).

    ``physical``: its parameter rows; ``to_params``: their values -> core.equations'
    ``params``; ``initial``: x(0) = (q1, q1', q2, q2') of its drop
    test; ``fall_limit``: |q1| beyond which a run stops (core.equations.has_fallen);
    ``regulation``: its route-A loop (None for the IWIP, whose runs are run_description's);
    ``added_mass_at``: what carries the plant's added mass, and what its arm is
    (core.equations.class_one_with_added_mass).
    """

    name: str
    code: int
    coordinates: tuple
    physical: tuple
    to_params: object
    initial: tuple
    fall_limit: float
    regulation: Regulation = None
    added_mass_at: tuple = ('the body', 'distance of the added mass from the pivot [m].')

    @property
    def joints(self) -> tuple:
        """(unactuated, actuated) joint names on joint_states (contract.topics)."""
        return SYSTEM_JOINTS[self.name]

    @property
    def units(self) -> tuple:
        """(q1's, q2's) units, as ``coordinates`` end: ('m', 'rad') for the TORA."""
        return tuple(text.rsplit('[', 1)[1].rstrip(']') for text in self.coordinates)

    def values(self, overrides: dict = None) -> dict:
        """Return the rows' defaults with ``overrides`` (name -> value), each checked."""
        overrides = overrides or {}
        rows = {spec.name: spec for spec in self.physical}
        unknown = sorted(set(overrides) - set(rows))
        if unknown:
            raise ValueError(f'the {self.name} has no parameter {", ".join(unknown)}; known: '
                             f'{", ".join(rows)}')
        return {name: spec.check(overrides.get(name, spec.default))
                for name, spec in rows.items()}

    def params(self, overrides: dict = None) -> tuple:
        """
        Return core.equations' ``params`` of :meth:`values`.

        Rows valid one by one can still make M(q2) singular (the acrobot with I2 = lc2 = 0):
        refused where it is least positive, cos q2 = +-1 (and at pi/2).
        """
        params = self.to_params(self.values(overrides))
        for q2 in (0.0, 0.5 * math.pi, math.pi):
            m11, m12, m22, _, _ = equations.inertia(self.code, q2, params)
            theta = equations.collocated_terms(m11, m12, m22, 0.0, 0.0)[0] if m11 > 0.0 \
                else math.nan                                     # det M / m11, eq. 13
            require(theta > 0.0, f"these parameters make the {self.name}'s inertia matrix "
                    f'singular at q2 = {q2:.3g} rad (m11 = {m11:.3g}, det M / m11 = '
                    f'{theta:.3g})')
        return params

    def derivatives(self, x, tau: float, d: float, params: tuple) -> tuple:
        """Right-hand side of eq. 2 at ``x`` with torque ``tau`` and disturbance ``d``."""
        return equations.system_derivatives(self.code, *_floats(x), float(tau), float(d),
                                            params)

    def energy(self, x, params: tuple) -> float:
        """Total energy T + V at ``x``."""
        return equations.energy(self.code, *_floats(x), params)

    def normal_form(self, x, params: tuple) -> tuple:
        """(z1, z2, xi1, xi2) of eq. 7 at ``x``."""
        return equations.normal_form(self.code, *_floats(x), params)

    def from_normal_form(self, z, params: tuple) -> tuple:
        """Return the state of the normal-form coordinates ``z`` (eq. 7 inverted)."""
        return equations.from_normal_form(self.code, *_floats(z), params)

    def collocated_terms(self, x, d: float, params: tuple) -> tuple:
        """Theta and Upsilon of eqs. 13-14 at ``x``: tau = Theta q2'' + Upsilon (eq. 12)."""
        terms = equations.class_one_terms(self.code, *_floats(x), float(d), params)
        return equations.collocated_terms(*terms)


def _floats(x) -> tuple:
    """Return the four floats of a state."""
    require(len(x) == 4, f"a state has 4 values (q1, q1', q2, q2'); got {len(x)}")
    return tuple(float(v) for v in x)


SYSTEMS = {system.name: system for system in (
    ClassOneSystem('iwip', equations.IWIP,
                   ('pendulum angle from upright [rad]', 'wheel angle relative to the body '
                    '[rad]'), PHYSICAL, _iwip_params,
                   (PLANT['theta0'].default, 0.0, 0.0, 0.0), PLANT['fall_limit'].default),
    ClassOneSystem('tora', equations.TORA,
                   ("cart position from the spring's rest [m]", 'rotor angle [rad]'),
                   TORA_PHYSICAL, _tora_params, (0.02, 0.0, 0.0, 0.0), 0.1,   # m of travel
                   Regulation((4.0, 0.0), (
                       'c of theta_d = -atan(c z2) (docs/class-one.md 3.3) [s/(kg m)]',
                       'unused by the TORA (0)'), (0.02, 0.0, 0.0, 0.0), 100.0,
                       {'rise': 'tora-rise', 'smc': 'tora-smc'}, 1e-5,
                       # 2 x the travel; 10 x a 0.1 m swing at the cart's 11.3 rad/s; about
                       # what 0.1 N m gives the rotor (I + m e^2) in 1 s.
                       (0.2, 10.0, 200.0), 1e-3),       # 5 % of the start
                   ('the cart', 'unused by the TORA: the cart carries the added mass.')),
    ClassOneSystem('acrobot', equations.ACROBOT,
                   ('shoulder angle from the upward vertical [rad]', 'elbow angle [rad]'),
                   ACROBOT_PHYSICAL, _acrobot_params, (0.05, 0.0, 0.0, 0.0), 1.0,
                   Regulation((27.22, 2.457), (
                       'K1 of q2d = K1 z1 + K2 z2 (docs/class-one.md 4.3) [1/rad]',
                       'K2 of q2d = K1 z1 + K2 z2 [s/(kg m^2)]'), (0.02, 0.0, 0.0, 0.0), 1e5,
                       {'rise': 'acrobot-rise', 'smc': 'acrobot-smc'}, 1e-6,
                       # the links horizontal; 10 x a fall's speed; 10 x what 20 N m gives the
                       # elbow (m22 = 1.33 kg m^2) in 1 s.
                       (math.pi / 2, 50.0, 150.0), 1e-3),
                   ('link 1', 'distance of the added mass from the shoulder, along link 1 '
                    '[m].')),
)}
"""The systems by name, in core.equations' code order (iwip, tora, acrobot)."""


def settling_band(code: int) -> float:
    """Return |q1| within which a run of system ``code`` has settled: 1e-2 rad on the IWIP."""
    system_ = next(s for s in SYSTEMS.values() if s.code == code)
    return 1e-2 if system_.regulation is None else system_.regulation.settling_band


STATE = {'q1': 'theta1', 'q1_dot': 'theta1_dot', 'q2': 'theta2', 'q2_dot': 'theta2_dot'}
"""The class-I state in the columns of core.simulation (named for the IWIP)."""
UNFORCED_COLUMNS = ('t', 'q1', 'q1_dot', 'q2', 'q2_dot', 'energy')


def unforced_run(system_: ClassOneSystem, params: tuple, initial, duration: float,
                 period: float, substeps: int = PLANT['substeps'].default,
                 fall_limit: float = None) -> dict:
    """
    Run core.plant.Plant with no torque and no disturbance for ``duration`` (a drop test).

    Returns the columns of :data:`UNFORCED_COLUMNS` (the initial state, then one row per
    period up to the fall, which freezes the state, or the end), ``fell`` and the largest
    relative energy drift.
    """
    duration = positive('duration', duration)
    require(math.isfinite(period) and 0.0 < period <= duration,
            f'period must be in (0, duration], got {period!r}')
    limit = system_.fall_limit if fall_limit is None else fall_limit
    if system_.code == equations.IWIP:
        plant = Plant(nominal=LumpedParams(*params[:4]), initial=initial, fall_limit=limit,
                      substeps=substeps)
    else:
        plant = Plant(code=system_.code, params=params, initial=initial, fall_limit=limit,
                      substeps=substeps)
    n = int(round(duration / period))
    rows = [(0.0, *plant.x, system_.energy(plant.x, params))]
    while len(rows) <= n and not plant.fallen:
        plant.step(0.0, period)
        rows.append((plant.t, *plant.x, system_.energy(plant.x, params)))
    rows = np.array(rows)
    e0 = rows[0, -1]
    drift = float(np.max(np.abs(rows[:, -1] - e0)) / max(abs(e0), 1e-300))
    return {'columns': {name: rows[:, i] for i, name in enumerate(UNFORCED_COLUMNS)},
            'fell': plant.fallen, 'energy_drift': drift}


_IWIP_ONLY_PLANT = ('uncertainty', 'uncertainty_I0', 'uncertainty_m0')
"""Plant rows of the IWIP's lumped model (eqs. 29-30) only: another system's plant rows
against the controller's model_* rows give its model error."""


@functools.lru_cache(maxsize=None)
def node_table(node: str, system: str):
    """
    Return the parameter table of ``node`` on ``system`` (contract.parameters.NODE_TABLES).

    The IWIP's are the contract's tables. The TORA's and the acrobot's: the plant has the
    system's physical rows instead of Table 1's (no lumped uncertainty rows; the added mass
    on its unactuated body: ``ClassOneSystem.added_mass_at``), starts
    at its stated q1 (theta0) and falls at its fall_limit; the controllers have the
    ``model_*`` rows of those physical rows, the route-A gains ``outer_gain1`` and
    ``outer_gain2`` and their system's presets as gain defaults; every node has the
    system's joint names, torque limit, Levant L and plausibility bounds (the visualizer
    has the joint names and the torque limit).
    """
    table = NODE_TABLES[node]
    SYSTEM.check(system)
    if system == 'iwip' or 'system' not in table:
        return table
    table['system'].check(system)      # the adaptive RISE: the IWIP only
    system_ = SYSTEMS[system]
    regulation = system_.regulation
    limit = controller_preset(regulation.presets['rise']).gains.torque_limit
    changes = {'system': {'default': system},
               'unactuated_joint': {'default': system_.joints[0]},
               'actuated_joint': {'default': system_.joints[1]},
               'max_torque': {'default': 2.0 * limit}, 'torque_limit': {'default': limit}}
    changes.update((spec.name, {'default': value, 'description': f'plausible {what} of an '
                                'input sample; beyond it the sample is dropped, counted and '
                                'logged (core.systems.Regulation).'})
                   for spec, value, what in zip(PLAUSIBILITY, regulation.plausible,
                                                ('|q1|', "|q1'|", "|q2'|")))
    changes['max_torque']['description'] = ('plausible |torque| of an input effort [N m] (2 x '
                                            'the torque limit).')
    changes = {name: change for name, change in changes.items() if name in table}  # each has
    removed, added = (), ()                                # its own of these common rows
    if node == PLANT.node:
        changes.update(theta0={'default': regulation.start[0], 'description':
                               f'initial q1, the {system_.coordinates[0]}.'},
                       theta1_dot0={'default': regulation.start[1],
                                    'description': 'initial rate of q1 [its unit/s].'},
                       fall_limit={'default': system_.fall_limit,
                                   'description': '|q1| beyond which the run has fallen.'},
                       added_mass={'description': f'mass added on {system_.added_mass_at[0]} '
                                   'during added_mass_intervals [kg] (0: none).'},
                       added_mass_arm={'description': system_.added_mass_at[1]})
        removed = tuple(spec.name for spec in PHYSICAL) + _IWIP_ONLY_PLANT
        added = system_.physical
    elif node == LEVANT.node:
        changes['lipschitz'] = {'default': regulation.lipschitz}
    elif table in CONTROLLER_TABLES.values():        # not the visualizer
        kind = next(name for name, t in CONTROLLER_TABLES.items() if t is table)
        gains = asdict(controller_preset(regulation.presets[kind]).gains)
        changes.update((name, {'default': value}) for name, value in gains.items())
        removed = tuple(spec.name for spec in CONTROLLER_MODEL)
        added = (*(replace(spec, name=f'model_{spec.name}', description="the controller's "
                           f'model (eq. 2): {spec.description}') for spec in system_.physical),
                 *(Spec(f'outer_gain{i + 1}', value, text, -1e6, 1e6, read_only=True)
                   for i, (value, text) in enumerate(zip(regulation.outer_gains,
                                                         regulation.outer_text))))
    return table.derive(changes, removed, added, after='system')


def route_a_of(values: dict) -> RouteA:
    """Return the route-A outer loop of a TORA or acrobot controller's parameter values."""
    system_ = SYSTEMS[values['system']]
    model = system_.params({spec.name: values[f'model_{spec.name}']
                            for spec in system_.physical})
    return RouteA(system_.code, model, (values['outer_gain1'], values['outer_gain2']))


def loop_parameters(system_: ClassOneSystem, kind: str = 'rise', estimator: str = 'levant',
                    duration: float = 10.0, period: float = 1e-3, noise_std: float = None,
                    seed: int = 0, initial=None, actuation_delay: int = 0, preset: str = None,
                    overrides=()) -> dict:
    """
    Return {node: values} of the route-A loop of ``system_`` over the nodes, each checked.

    The nodes are the plant, the levant_differentiator (unless ``estimator`` is 'true')
    and the ``kind`` controller, with :func:`node_table`'s defaults for the system; the
    sensor noise defaults to the system's; ``preset`` (one of the system's) sets the
    gains; ``overrides`` are (node or '', name, value) triples (``-p``), a node left out
    when one node of the loop has the name.
    """
    regulation = system_.regulation
    require(regulation is not None, f"the {system_.name}'s runs are run_description's")
    require(kind in regulation.presets, f'the {system_.name} has the '
            f'{" and ".join(regulation.presets)} controllers so far; got {kind!r}')
    start = regulation.start if initial is None else tuple(initial)
    require(len(start) == 4 and start[2:] == (0.0, 0.0), 'a loop over the nodes starts with '
            f'q2 and its rate at 0 (the plant node has theta0 and theta1_dot0); got {start}')
    rate = 1.0 / positive('period', period)
    controller = KINDS[kind].node
    values = {PLANT.node: {'system': system_.name, 'theta0': start[0], 'theta1_dot0': start[1],
                           'noise_std': regulation.noise_std if noise_std is None
                           else noise_std, 'seed': seed, 'rate': rate,
                           'duration': positive('duration', duration),
                           'actuation_delay': actuation_delay},
              controller: {'system': system_.name, 'rate': rate}}
    if estimator != 'true':
        values[LEVANT.node] = {'system': system_.name, 'method': estimator, 'rate': rate}
    if preset is not None:
        chosen = controller_preset(preset)
        require(chosen.system == system_.name and chosen.kind == kind,
                f'preset {preset!r} is for the {chosen.system} {chosen.kind} controller')
        values[controller].update(asdict(chosen.gains))
    for node, name, value in overrides:
        require(name != 'system', f"-p {name}: the loop is the {system_.name}'s (--system)")
        owners = [n for n in values if name in node_table(n, system_.name)]
        if not node:
            require(len(owners) == 1, f'-p {name}: give the node; '
                    f'{"none" if not owners else "several: " + ", ".join(owners)} of '
                    f'{", ".join(values)} has it')
            node = owners[0]
        require(node in values, f'-p {node}.{name}: no node {node} in this loop; it has '
                f'{", ".join(values)}')
        values[node][name] = value
    return {node: node_table(node, system_.name).check(v) for node, v in values.items()}


def regulation_summary(columns: dict, period: float, fell: bool) -> dict:
    """
    Return the figures of a route-A run from its columns (core.simulation's names).

    Whether and when it fell, the initial and final state (q1, q1_dot, q2, q2_dot), the
    IAE of q1 and the peak torque (core.metrics, eqs. 74 and 76), and q1's largest
    magnitude over the last second.
    """
    t, q1 = columns['t'], columns['theta1']
    indices = compute_metrics(t, q1, np.zeros_like(q1), columns['torque'])
    last = np.abs(q1[-int(round(1.0 / period)):])   # by count: stamps' t, a sum of periods
    return {'fell': bool(fell), 'fall_time': float(t[-1]) if fell else None,
            'initial': {name: float(columns[c][0]) for name, c in STATE.items()},
            'final': {name: float(columns[c][-1]) for name, c in STATE.items()},
            'q1_iae': indices['theta1']['iae'], 'q1_max_last_second': float(last.max()),
            'peak_torque': indices['peak_torque']}
