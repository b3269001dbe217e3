"""
The controller node's wiring, in-process: messages handed to its callbacks, no DDS round trip.

The rules are tested on the pure machines (test_handover, test_estimate_source,
test_managed); here the node must carry the core's decisions into rcl: a refused
transition over ``~/change_state`` (not a crash), a failover and a yield followed by the
lifecycle state, answers published on ``effort``, the state on ``controller_state``.
"""
from iwip_rise_ros.contract.handover import FAILOVER_ARMING
from iwip_rise_ros.contract.joint_state_cdr import decode, encode
from iwip_rise_ros.contract.topics import JOINTS, SYSTEM_JOINTS
from iwip_rise_ros.core import equations
from iwip_rise_ros.core.controllers import RiseController, RouteA
from iwip_rise_ros.core.managed import LABELS
from iwip_rise_ros.core.presets import controller_preset
from iwip_rise_ros.core.systems import SYSTEMS
from iwip_rise_ros.nodes.controller import ControllerNode
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, Float64MultiArray

MS = 1_000_000


def _service(node, srv_type):
    return next(s for s in node.services if s.srv_type is srv_type)


def _state(node) -> str:
    return _service(node, GetState).callback(GetState.Request(),
                                             GetState.Response()).current_state.label


def _change(node, transition_id=0, label='') -> bool:
    request = ChangeState.Request(transition=Transition(id=transition_id, label=label))
    return _service(node, ChangeState).callback(request, ChangeState.Response()).success


def _sample(k: int, applied=0.2) -> bytes:
    """Sample ``k`` as the node's raw subscriptions deliver it: CDR bytes."""
    return encode(k * MS, JOINTS, (0.05, 0.0), (0.0, 0.0), (0.0, applied))


def _capture(node) -> tuple:
    """Record what the node publishes on effort and controller_state."""
    efforts, states = [], []
    node.input.publisher.publish = efforts.append
    node.state_pub.publish = lambda raw: states.append(decode(raw))
    return efforts, states


def _node(context, **parameters):
    return ControllerNode('rise', context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in parameters.items()])


def test_an_unavailable_transition_is_refused_not_a_crash(context):
    node = _node(context, autostart=False)
    try:
        assert _state(node) == 'inactive'
        assert _change(node, Transition.TRANSITION_CLEANUP) and _state(node) == 'unconfigured'
        assert not _change(node, Transition.TRANSITION_ACTIVATE)
        assert not _change(node, label='deactivate')
        assert _state(node) == 'unconfigured' == node.core.lifecycle
        assert _change(node, label='configure') and _change(node, Transition.TRANSITION_ACTIVATE)
        assert _state(node) == 'active' == node.core.lifecycle
    finally:
        node.destroy_node()


def test_a_failover_is_followed_by_the_lifecycle_state(context):
    node = _node(context, autostart=False, failover=True, failover_timeout=0.003)
    try:
        efforts, states = _capture(node)
        node._on_sample(_sample(0))
        for _ in range(FAILOVER_ARMING):
            node._effort_sub.callback(Float64(data=0.1))
        for k in (1, 2, 3):
            node._on_sample(_sample(k))
        assert efforts == [] and _state(node) == 'inactive'
        node._on_sample(_sample(4))           # 4 ms after the last effort: > 3 ms
        assert _state(node) == 'active' and len(efforts) == 1
        assert efforts[0].data == 0.2           # bumpless: the applied torque
        last = dict(zip(states[-1].name, states[-1].position))
        assert list(states[-1].name) == list(LABELS['rise'])
        assert last['active'] == 1.0 and last['since'] == 0.004
        assert states[-1].frame_id == '/rise_controller'
    finally:
        node.destroy_node()


def test_a_yield_is_followed_by_the_lifecycle_state(context):
    node = _node(context)
    try:
        efforts, _ = _capture(node)
        node._on_sample(_sample(0))
        node._on_peer(encode(5 * MS, ('active', 'since'), (1.0, 0.005), (), (),
                             frame_id='/smc_controller'))
        node._on_sample(_sample(6))
        assert len(efforts) == 1 and _state(node) == 'inactive'
        assert _change(node, Transition.TRANSITION_ACTIVATE)    # activatable again
    finally:
        node.destroy_node()


def test_a_fallback_take_over_and_hand_back_are_logged_not_a_crash(context):
    """
    The estimates stop, the fallback takes over (a warning), they resume and agree (an info).

    The two logs come out of one place in the node; rclpy refused a second severity there
    (ValueError in the subscription callback), which killed the controller after a
    differentiator restart (test_reliability).
    """
    node = _node(context)
    try:
        efforts, _ = _capture(node)
        node._on_sample(_sample(0))
        for k in range(1, 400):
            node._on_joint_states(_sample(k))
            if k > 100:         # the differentiator is back, with the fallback's estimate
                node._on_sample(_sample(k))
        assert node.core.source.takeovers == 1 and not node.core.source.fallback
        # samples 1-30 unanswered (a lag up to estimate_timeout 30 ms), then every one
        assert len(efforts) == 400 - 30 and _state(node) == 'active'
    finally:
        node.destroy_node()


def test_a_tora_controller_runs_route_a_and_names_the_overrides_it_ignores(context):
    """
    ``system:=tora``: the TORA's model and preset; its IWIP row given to it is named.

    Its first answer is RouteA's on the same estimate: q2d = -atan(4 z2), the tora-rise
    gains, e1 = q2d - q2 (controller_state's theta1d is q2d).
    """
    node = _node(context, system='tora', model_I0=0.1, i1=0.03, typo=1.0)
    try:
        assert node.params.ignored == ('model_I0',)     # the IWIP's; not the plant's i1
        assert node.params.view.ks == 19.0 and node.params.view.model_k == 186.3
        efforts, states = _capture(node)
        node._on_sample(encode(0, SYSTEM_JOINTS['tora'], (0.05, 0.0), (0.0, 0.0), (0.0, 0.0)))
        law = RiseController(controller_preset('tora-rise').gains,
                             outer=RouteA(equations.TORA, SYSTEMS['tora'].params(), (4.0, 0.0)))
        assert efforts[0].data == law.step((0.05, 0.0, 0.0, 0.0), 1e-3)
        values = dict(zip(states[0].name, states[0].position))
        assert values['theta1d'] == law.last['q2d'] and values['e1'] == law.last['e1']
    finally:
        node.destroy_node()


def test_the_adaptive_rise_node_publishes_its_adapted_gains_and_takes_a_new_rate(context):
    """
    beta_hat and ks_hat on controller_state; a live rate applies, the gains are kept.

    theta1 0.05 rad at rest: e2 = alpha1 e1 = 0.77 rad/s, outside the 0.5 rad/s dead zone,
    so both gains grow from 1 and 60 at each sample.
    """
    node = ControllerNode('adaptive_rise', context=context)
    try:
        efforts, states = _capture(node)
        for k in range(20):
            node._on_sample(_sample(k))
        values = [dict(zip(s.name, s.position)) for s in states]
        assert list(states[-1].name) == list(LABELS['adaptive_rise'])
        assert states[-1].frame_id == '/adaptive_rise_controller'
        assert [e.data for e in efforts] == [v['torque'] for v in values]
        assert 1.0 < values[-1]['beta_hat'] < 60.0 and 60.0 < values[-1]['ks_hat'] < 400.0
        growth = values[-1]['beta_hat'] - values[-2]['beta_hat']
        result, = node.set_parameters([Parameter('beta_rate', value=-1.0)])
        assert not result.successful and 'beta_rate' in result.reason
        adapted = node.core.controller.beta_hat
        result, = node.set_parameters([Parameter('beta_rate', value=200.0)])
        assert result.successful, result.reason
        assert node.core.controller.beta_hat == adapted == values[-1]['beta_hat']
        node._on_sample(_sample(20))        # no hold: a rate acts through beta_hat only
        after = dict(zip(states[-1].name, states[-1].position))
        assert after['beta_hat'] - adapted > 5.0 * growth       # ten times the rate
    finally:
        node.destroy_node()


def test_without_sim_time_it_sends_its_own_zero_c1_and_c2(context):
    """Wall time (hardware): one zero after input_timeout, at a deactivation, at a stop."""
    node = _node(context)
    try:
        efforts, _ = _capture(node)
        node._on_sample(_sample(0))
        assert len(efforts) == 1 and efforts[0].data != 0.0
        node.on_deadline(node.deadline_ns() - 1)            # not yet
        node.on_deadline(node.deadline_ns())                 # C1: input_timeout passed
        assert [e.data for e in efforts[1:]] == [0.0] and node.deadline_ns() is None
        node._on_sample(_sample(1))
        assert _change(node, label='deactivate') and _state(node) == 'inactive'
        assert [e.data for e in efforts[2:]] == [efforts[2].data, 0.0]     # C2
        assert _change(node, label='activate')
        node._on_sample(_sample(2))
        node.on_stop()                                       # C2 at SIGINT or SIGTERM
        assert len(efforts) == 6 and efforts[-1].data == 0.0
    finally:
        node.destroy_node()


def test_with_sim_time_the_plant_zeroes_a_stale_effort_not_the_controller(context):
    node = _node(context, use_sim_time=True)
    try:
        efforts, _ = _capture(node)
        node._on_sample(_sample(0))
        assert node.deadline_ns() is None
        assert _change(node, label='deactivate')
        node.on_stop()
        assert len(efforts) == 1
    finally:
        node.destroy_node()


def test_effort_as_a_float64_multi_array_for_a_joint_group_effort_controller(context):
    node = _node(context, effort_output='float64_multi_array')
    try:
        efforts, _ = _capture(node)
        node._on_sample(_sample(0))
        assert node.effort_pub.msg_type is Float64MultiArray
        assert [type(e) for e in efforts] == [Float64MultiArray] and len(efforts[0].data) == 1
        node.on_deadline(node.deadline_ns())
        assert list(efforts[-1].data) == [0.0]
    finally:
        node.destroy_node()
