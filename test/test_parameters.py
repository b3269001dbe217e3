"""
Every parameter declared once (contract.parameters), checked in-process.

The core's dataclasses take their defaults and bounds from the tables; the nodes declare
exactly the tables' rows with their descriptions and ranges (tested with
``parameter_overrides`` on an in-process rclpy context, no DDS round trip); the generated
docs/parameters.md is fresh.
"""
from dataclasses import asdict, fields
import math
from pathlib import Path

from iwip_rise_ros.contract.parameters import (
    LEVANT, NODE_TABLES, NOMINAL_LUMPED, PLANT, RISE_GAINS, SMC_GAINS, Spec)
from iwip_rise_ros.core.controllers import RiseGains, SmcGains
from iwip_rise_ros.core.differentiators import LevantDifferentiator
from iwip_rise_ros.core.model import IwipParams, NOMINAL
from iwip_rise_ros.core.plant import Plant, plant_from_parameters
from iwip_rise_ros.core.presets import controller_preset, KINDS, levant_preset
from iwip_rise_ros.nodes.bag_recorder import BagRecorder
from iwip_rise_ros.nodes.command_watchdog import CommandWatchdogNode
from iwip_rise_ros.nodes.controller import ControllerNode
from iwip_rise_ros.nodes.differentiator import DifferentiatorNode
from iwip_rise_ros.nodes.plant import PlantNode
from iwip_rise_ros.nodes.visualizer import VisualizerNode
from iwip_rise_ros.tools.helpers.config_files import PARAMETERS_DOC, parameters_doc
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

REPO = Path(__file__).resolve().parent.parent
NODES = {'plant': PlantNode, 'levant_differentiator': DifferentiatorNode,
         **{kind.node: (lambda name: lambda **kw: ControllerNode(name, **kw))(name)
            for name, kind in KINDS.items()},
         'bag_recorder': BagRecorder, 'command_watchdog': CommandWatchdogNode,
         'visualizer': VisualizerNode}


def test_every_node_table_is_declared_by_a_node():
    assert sorted(NODES) == sorted(NODE_TABLES)


def test_every_row_has_a_description_a_range_and_a_valid_default():
    for table in NODE_TABLES.values():
        for spec in table:
            assert spec.description.endswith('.'), (table.node, spec.name)
            if spec.kind in (int, float):
                assert spec.low is not None and spec.low <= spec.high, (table.node, spec.name)
            assert spec.check(spec.default) == spec.default


def test_spec_check_gives_the_reason():
    spec = Spec('ks', 1.0, 'a gain.', 0.0, 10.0)
    assert spec.check(3) == 3.0 and isinstance(spec.check(3), float)
    for bad, reason in ((11.0, r'ks must be in \[0, 10\]; got 11.0'),
                        (math.nan, 'ks must be finite'), ('x', 'ks must be a double'),
                        (True, 'ks must be a double')):
        with pytest.raises(ValueError, match=reason):
            spec.check(bad)
    with pytest.raises(ValueError, match='must be one of a, b'):
        Spec('mode', 'a', 'm.', choices=('a', 'b')).check('c')


def test_core_dataclasses_take_defaults_and_bounds_from_the_tables():
    for cls, table in ((RiseGains, RISE_GAINS), (SmcGains, SMC_GAINS)):
        assert [f.name for f in fields(cls)] == list(table.specs)
        assert asdict(cls()) == table.defaults()
    assert RiseGains() == controller_preset(KINDS['rise'].default_preset).gains
    assert SmcGains() == controller_preset(KINDS['smc'].default_preset).gains
    assert asdict(IwipParams()) == {n: PLANT[n].default for n in asdict(IwipParams())}
    for name, value in NOMINAL_LUMPED.items():
        assert value == pytest.approx(getattr(NOMINAL, name), rel=1e-15)
    standard = levant_preset('standard')
    levant = LevantDifferentiator()
    assert (levant.lipschitz, levant.lambdas) == (standard.lipschitz, standard.lambdas)
    assert levant.lipschitz == LEVANT['lipschitz'].default
    with pytest.raises(ValueError, match=r'alpha2 must be in \['):
        RiseGains(alpha2=0.0)
    with pytest.raises(ValueError, match=r'torque_limit must be in \[1e-06, 10000\]'):
        SmcGains(torque_limit=1e5)
    with pytest.raises(ValueError, match=r'fall_limit must be in'):
        Plant(fall_limit=4.0)


def test_plant_from_parameters_builds_the_node_defaults():
    plant = plant_from_parameters(PLANT.defaults())
    assert plant.x[0] == PLANT['theta0'].default
    assert plant.torque_limit == PLANT['torque_limit'].default
    assert plant.disturbance(11.0) == 0.0          # no disturbance by default


def test_parameters_doc_is_fresh():
    assert PARAMETERS_DOC.read_text() == parameters_doc(), \
        'docs/parameters.md is stale: python -m iwip_rise_ros.tools.helpers.config_files'


@pytest.mark.parametrize('node', sorted(NODES))
def test_nodes_declare_exactly_their_table(node, context, tmp_path):
    overrides = [Parameter('bag_path', value=str(tmp_path / 'bag'))] \
        if node == 'bag_recorder' else []
    instance = NODES[node](context=context, parameter_overrides=overrides)
    try:
        table = NODE_TABLES[node]
        declared = set(instance._parameters) - {'use_sim_time', 'start_type_description_service'}
        assert declared == set(table.specs)
        for desc in instance.describe_parameters(list(table.specs)):
            spec = table[desc.name]
            assert desc.description.startswith(spec.description)
            assert desc.read_only == spec.read_only
            if spec.low is not None and spec.kind is float:
                assert desc.type == ParameterType.PARAMETER_DOUBLE
                rng, = desc.floating_point_range
                assert (rng.from_value, rng.to_value) == (spec.low, spec.high)
            if spec.low is not None and spec.kind is int:
                rng, = desc.integer_range
                assert (rng.from_value, rng.to_value) == (spec.low, spec.high)
    finally:
        if node == 'bag_recorder':
            instance.close()
        instance.destroy_node()


def test_controller_override_out_of_range_is_refused_with_the_reason(context):
    with pytest.raises(ValueError, match="'ks'"):
        ControllerNode('rise', context=context,
                       parameter_overrides=[Parameter('ks', value=-1.0)])


def test_controller_gain_set_applies_whole_or_not_at_all(context):
    node = ControllerNode('rise', context=context,
                          parameter_overrides=[Parameter('ks', value=50.0)])
    try:
        assert node.core.controller.gains.ks == 50.0
        result = node.set_parameters_atomically([Parameter('ks', value=80.0),
                                                 Parameter('alpha1', value=-1.0)])
        assert not result.successful and 'alpha1' in result.reason
        assert (node.core.controller.gains.ks, node.core.controller.gains.alpha1) == (50.0, 15.3)
        result = node.set_parameters_atomically([Parameter('ks', value=80.0),
                                                 Parameter('alpha1', value=10.0)])
        assert result.successful
        assert (node.core.controller.gains.ks, node.core.controller.gains.alpha1) == (80.0, 10.0)
        result, = node.set_parameters([Parameter('model_I0', value=1.0)])
        assert not result.successful and 'read-only' in result.reason
    finally:
        node.destroy_node()


def test_each_table_has_a_typed_frozen_view():
    """Table.view: one field per row, typed, with its default; checked; frozen."""
    for table in NODE_TABLES.values():
        view = table.view()
        assert [f.name for f in fields(view)] == list(table.specs)
        assert asdict(view) == table.defaults()
        assert {f.name: f.type for f in fields(view)} == {s.name: s.kind for s in table}
    rise = NODE_TABLES['rise_controller'].view({'ks': 50})
    assert rise.ks == 50.0 and isinstance(rise.ks, float)
    with pytest.raises(ValueError, match='rise_controller has no parameter kss'):
        NODE_TABLES['rise_controller'].view({'kss': 1.0})
    with pytest.raises(ValueError, match=r'ks must be in'):
        NODE_TABLES['rise_controller'].view({'ks': -1.0})
    with pytest.raises(AttributeError):
        rise.ks = 1.0
