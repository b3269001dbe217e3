"""
One run, described once: controller kind, preset, estimator, Levant set, scenario, overrides.

:func:`describe_run` checks the settings of a run once and returns a frozen
:class:`RunDescription`; a bad name or value raises ValueError naming the setting and the
values it may take. ``iwip sim``, the batch engine (``iwip sweep``, ``iwip robustness``,
``iwip tune --robust``), ``iwip experiment`` and ``iwip replay`` all start from one. Its
:meth:`~RunDescription.values` are node parameters, named as the nodes name theirs
(``plant.noise_std``, ``rise_controller.ks``): the offline loop is built from them
(:func:`build_loop`), the batch engine sweeps around them and the experiment writes them
into its params file. ``-p [NODE.]NAME:=VALUE`` overrides have one grammar in every
command (:func:`parse_override`); NODE may be left out when one node of the run has NAME.
No ROS.
"""
from dataclasses import asdict, dataclass, fields
import re

from .checks import positive, require
from .controllers import gains_from_dict
from .differentiators import ESTIMATORS, make_estimator
from .disturbances import BiasedSine, NoDisturbance, Sawtooth, Sum
from .model import LumpedParams, NOMINAL
from .plant import plant_from_parameters
from .presets import controller_preset, KINDS, levant_preset
from .scenarios import Scenario, scenario, scenario_parameters
from .systems import loop_parameters, node_table, route_a_of, SYSTEMS
from ..contract.parameters import GAINS, LEVANT, NODE_TABLES, PLANT

PLANT_NODE = 'plant'
LEVANT_NODE = 'levant_differentiator'
ESTIMATOR_CHOICES = ESTIMATORS + ('true',)
"""The estimators of a run; "true" feeds the controller the true state."""
MODEL = ('I0', 'm0', 'i2', 'g')
SCENARIO_FIELDS = ('theta0', 'uncertainty', 'uncertainty_I0', 'uncertainty_m0',
                   'actuation_delay', 'noise_std', 'encoder_cpr', 'duration')
"""Scenario fields the command line overrides (``iwip sim --theta0``, ...)."""
SCENARIO_SETTINGS = tuple(f.name for f in fields(Scenario) if f.name != 'doc')
"""Scenario fields a run may override in Python (the disturbance and added mass too)."""

PLANT_DEFAULTS = {name: PLANT[name].default for name in (
    'i1', 'i2', 'l', 'L', 'm', 'M', 'g', 'theta0', 'theta1_dot0', 'uncertainty',
    'uncertainty_I0', 'uncertainty_m0', 'actuation_delay', 'noise_std', 'encoder_cpr', 'seed',
    'sawtooth_amplitude', 'sawtooth_start', 'sawtooth_duration', 'sawtooth_period',
    'sine_offset', 'sine_amplitude', 'sine_omega', 'sine_start', 'sine_end', 'added_mass',
    'added_mass_arm', 'added_mass_intervals', 'torque_limit', 'fall_limit', 'substeps', 'rate',
    'duration')}
"""Plant node parameters the offline loop uses, with the node's defaults (checked by a test)."""

_OVERRIDE = re.compile(r'^(?:([A-Za-z_]\w*)\.)?([A-Za-z_]\w*):=(.*)$', re.DOTALL)


def parse_override(text: str) -> tuple:
    """Split ``[NODE.]NAME:=VALUE`` into (node or '', name, value typed as YAML)."""
    import yaml
    match = _OVERRIDE.match(text)
    if not match:
        raise ValueError(f'override {text!r} is not [NODE.]NAME:=VALUE')
    try:
        value = yaml.safe_load(match[3])
    except yaml.YAMLError:
        raise ValueError(f'override {text!r}: the value is not YAML') from None
    return match[1] or '', match[2], value


def resolve_controller(kind, preset_name) -> tuple:
    """Return (kind, preset name, ControllerPreset) of the --controller and --preset flags."""
    if kind is not None and kind not in KINDS:
        raise ValueError(f'controller {kind!r} is not one of {", ".join(KINDS)}')
    if preset_name is None:
        kind = kind or 'rise'
        preset_name = KINDS[kind].default_preset
    preset = controller_preset(preset_name)
    if preset.system != 'iwip':
        raise ValueError(f'preset {preset_name!r} is for the {preset.system}: use it with '
                         f'iwip sim --system {preset.system}')
    if kind is not None and kind != preset.kind:
        raise ValueError(f'preset {preset_name!r} is for the {preset.kind} controller, '
                         f'not {kind}')
    return preset.kind, preset_name, preset


@dataclass(frozen=True)
class RunDescription:
    """
    A checked run: what every command runs (build it with :func:`describe_run`).

    ``scene`` is the scenario with its overrides; ``period`` and ``duration`` [s] are the
    run's; ``overrides`` are the ``-p`` values, (node, name, value) with the node resolved.
    """

    kind: str
    preset: str
    estimator: str
    levant: str
    scenario: str
    scene: Scenario
    seed: int
    period: float
    overrides: tuple = ()

    @property
    def duration(self) -> float:
        """Return the length of the run [s]."""
        return self.scene.duration

    @property
    def controller_node(self) -> str:
        """Return the node name of the controller: ``<kind>_controller`` (presets.KINDS)."""
        return KINDS[self.kind].node

    @property
    def controller_preset(self):
        """Return the ControllerPreset of ``preset``."""
        return controller_preset(self.preset)

    def values(self, overrides: bool = True) -> dict:
        """
        Return {node: {name: value}}: what the offline loop reads, checked by the tables.

        With ``overrides``, the ``-p`` values are applied; one the offline loop does not
        read raises ValueError naming it.
        """
        preset = self.controller_preset
        plant = dict(PLANT_DEFAULTS)
        plant.update(scenario_parameters(self.scene))
        plant.update(seed=self.seed, torque_limit=float(preset.gains.torque_limit),
                     rate=1.0 / self.period)
        out = {PLANT_NODE: plant}
        if self.estimator != 'true':
            lev = levant_preset(self.levant)
            out[LEVANT_NODE] = {
                'lipschitz': float(lev.lipschitz),
                **{f'lambda{i}': float(v) for i, v in enumerate(lev.lambdas)},
                'use_initial_estimate': self.scene.theta1_hat0 is not None,
                'initial_estimate': LEVANT['initial_estimate'].default
                if self.scene.theta1_hat0 is None else float(self.scene.theta1_hat0)}
        out[self.controller_node] = {
            **asdict(preset.gains), **{f'model_{n}': float(getattr(NOMINAL, n)) for n in MODEL}}
        if overrides:
            out = self.apply_overrides(out, only_known=True)
        return {node: NODE_TABLES[node].check(values) for node, values in out.items()}

    def apply_overrides(self, params: dict, only_known: bool = False) -> dict:
        """
        Return a copy of ``params`` ({node: {name: value}}) with the ``-p`` values set.

        A node not in ``params`` raises ValueError; so does, with ``only_known``, a name
        its values do not hold (a parameter that this command does not use).
        """
        out = {node: dict(values) for node, values in params.items()}
        for node, name, value in self.overrides:
            if node not in out:
                raise ValueError(f'override {node}.{name}: no node {node} in this run; '
                                 f'it has {", ".join(out)}')
            if only_known and name not in out[node]:
                raise ValueError(f'override {node}.{name}: not used by this command; '
                                 f'{node} takes {", ".join(out[node])}')
            out[node][name] = value
        return out

    def build(self) -> tuple:
        """Build the offline loop: (plant, estimator or None, controller)."""
        return build_loop(self.kind, self.estimator, self.values())


def loop_nodes(kind: str, estimator: str) -> tuple:
    """Return the nodes of a loop: plant, the differentiator unless "true", the controller."""
    levant = () if estimator == 'true' else (LEVANT_NODE,)
    return (PLANT_NODE, *levant, KINDS[kind].node)


def _resolve_override(text: str, nodes: tuple) -> tuple:
    node, name, value = parse_override(text)
    if name == 'system':
        raise ValueError(f"override {text!r}: the run is the IWIP's; another system is "
                         '--system')
    if not node:
        owners = [n for n in nodes if name in NODE_TABLES[n]]
        if len(owners) != 1:
            which = 'none' if not owners else 'several: ' + ', '.join(owners)
            raise ValueError(f'override {text!r}: give the node; {which} of '
                             f'{", ".join(nodes)} has {name!r}')
        node = owners[0]
    table = NODE_TABLES.get(node)
    if table is None:
        raise ValueError(f'override {text!r}: unknown node {node!r}; choose one of '
                         f'{", ".join(NODE_TABLES)}')
    if name not in table:
        raise ValueError(f'override {text!r}: {node} has no parameter {name!r}')
    spec = table[name]
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return node, name, value


def _check_disturbance(disturbance):
    """Refuse a disturbance the plant's parameters cannot hold (one of each kind at most)."""
    parts = disturbance.parts if isinstance(disturbance, Sum) else (disturbance,)
    kinds = [type(part) for part in parts if not isinstance(part, NoDisturbance)]
    if any(k not in (Sawtooth, BiasedSine) for k in kinds) or len(set(kinds)) < len(kinds):
        raise ValueError(f'disturbance {disturbance!r}: a run holds at most one Sawtooth and '
                         'one BiasedSine (the plant node parameters)')


def describe_run(controller=None, preset=None, estimator='levant', levant='standard',
                 scenario_name='nominal', seed=0, period=None, overrides=(),
                 **scenario_overrides) -> RunDescription:
    """
    Check the settings of one run and return its :class:`RunDescription`.

    ``controller`` (a kind of ``presets.KINDS``) and ``preset`` (default: the kind's);
    ``estimator`` (``ESTIMATOR_CHOICES``); ``levant`` (a Levant preset); ``scenario_name``
    with ``scenario_overrides`` (``SCENARIO_SETTINGS``; None keeps the scenario's); ``seed``
    of the sensor noise; ``period`` [s] (default: the preset's); ``overrides``:
    ``[NODE.]NAME:=VALUE`` texts (``-p``). ``-p plant.duration`` and ``plant.rate`` set the
    run's duration and period.
    """
    kind, preset_name, preset_ = resolve_controller(controller, preset)
    if estimator not in ESTIMATOR_CHOICES:
        raise ValueError(f'estimator {estimator!r} is not one of {", ".join(ESTIMATOR_CHOICES)}')
    levant_preset(levant)
    unknown = sorted(set(scenario_overrides) - set(SCENARIO_SETTINGS))
    if unknown:
        raise ValueError(f'unknown scenario setting {", ".join(unknown)}; choose from '
                         f'{", ".join(SCENARIO_SETTINGS)}')
    scene = scenario(scenario_name).with_overrides(**scenario_overrides)
    _check_disturbance(scene.disturbance)
    resolved = []
    for text in overrides:
        node, name, value = _resolve_override(text, loop_nodes(kind, estimator))
        if (node, name) == (PLANT_NODE, 'duration'):
            scene = scene.with_overrides(duration=value)
        elif (node, name) == (PLANT_NODE, 'rate'):
            period = 1.0 / positive('plant.rate', value)
        else:
            resolved.append((node, name, value))
    duration = positive('--duration', scene.duration)
    period = positive('--period', preset_.period if period is None else period)
    require(period <= duration, f'--period must be at most the duration {duration!r} s, '
                                f'got {period!r}')
    require(isinstance(seed, int) and not isinstance(seed, bool),
            f'--seed must be an integer, got {seed!r}')
    run = RunDescription(kind, preset_name, estimator, levant, scenario_name, scene, seed,
                         period, tuple(resolved))
    run.values(overrides=False)   # the flags' values, checked against the nodes' tables
    return run


def build_estimator(method: str, values: dict):
    """Return the estimator of ``method`` with the differentiator's values, reset."""
    est = make_estimator(method, values['lipschitz'],
                         tuple(values[f'lambda{i}'] for i in range(3)))
    est.reset(values['initial_estimate'] if values['use_initial_estimate'] else None)
    return est


def model_of(values: dict) -> LumpedParams:
    """Return an IWIP controller's nominal model (eq. 28) from its ``model_*`` values."""
    return LumpedParams(**{n: values[f'model_{n}'] for n in MODEL})


def law_of(kind: str, gains, values: dict):
    """
    Return the law of ``kind`` with ``gains`` on the system of a controller's ``values``.

    The IWIP (no ``system``, or 'iwip'): eqs. 31-38 on its ``model_*`` rows; the TORA or
    the acrobot: route A on its ``model_*`` rows and outer gains (core.systems.node_table).
    """
    if values.get('system', 'iwip') == 'iwip':
        return KINDS[kind].controller(gains, model_of(values))
    return KINDS[kind].controller(gains, outer=route_a_of(values))


def build_controller(kind: str, values: dict, system: str = 'iwip'):
    """
    Return the controller of ``kind`` from the controller node's values on ``system``.

    Its gain rows (contract.parameters.GAINS), ``model_*`` rows and outer gains; the node's
    other rows (rate, timeouts, joint names) are not the law's. A name the node does not
    have is refused.
    """
    table = node_table(KINDS[kind].node, system)
    unknown = sorted(set(values) - set(table.specs) - {'system'})
    require(not unknown, f'{table.node} has no parameter {", ".join(unknown)}')
    gains = {name: values[name] for name in GAINS[kind].specs if name in values}
    return law_of(kind, gains_from_dict(KINDS[kind].gains, gains),
                  {**values, 'system': system})


def build_loop(kind: str, estimator: str, values: dict, system: str = 'iwip',
               initial=None) -> tuple:
    """
    Build (plant, estimator or None, controller) of node values ({node: {name: value}}).

    ``system``: the class-I plant of the values (core.systems.node_table's rows);
    ``initial``: another system's whole x(0) (plant_from_parameters).
    """
    est = None if estimator == 'true' else build_estimator(estimator, values[LEVANT_NODE])
    return (plant_from_parameters({**values[PLANT_NODE], 'system': system}, initial), est,
            build_controller(kind, values[KINDS[kind].node], system))


def class_one_loop(system: str, kind: str = 'rise', estimator: str = 'levant',
                   duration: float = 10.0, period: float = 1e-3, noise_std: float = None,
                   seed: int = 0, initial=None, actuation_delay: int = 0,
                   preset: str = None, overrides=()) -> tuple:
    """
    Build (plant, estimator or None, controller) of a TORA's or an acrobot's route-A loop.

    The nodes' objects from the nodes' values (core.systems.loop_parameters, whose
    arguments these are), offline from any ``initial`` x(0) = (q1, q1', q2, q2'): the nodes
    start with q2 at rest. q1(0) and q1'(0) are either ``initial``'s or the plant's
    ``theta0`` and ``theta1_dot0`` (``overrides``), not both.
    """
    system_ = SYSTEMS[system]
    require(system_.regulation is not None, f"the {system}'s runs are run_description's "
            '(describe_run), not route A')
    starts = [name for _, name, _ in overrides if name in ('theta0', 'theta1_dot0')]
    require(initial is None or not starts, f'--initial and -p {", ".join(starts)} both set '
            'the start; give one')
    given = loop_parameters(system_, kind, estimator, duration, period, noise_std, seed,
                            None if initial is None else (*initial[:2], 0.0, 0.0),
                            actuation_delay, preset, overrides)
    values = {node: {**node_table(node, system).defaults(), **node_values}
              for node, node_values in given.items()}
    return build_loop(kind, estimator, values, system,
                      None if initial is None else tuple(initial))
