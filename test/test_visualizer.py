"""
The pendulum drawn (core.scene, nodes.visualizer) and its viewer layouts, no ROS context.

Tables of joint angles, torques and desired angles with where each part must be, in the
frame of core.scene (x right, z up, pivot at the origin, angles about +y); each table
catches a deliberately broken drawing (a sign flipped, theta2 read as a world angle, the
torque unclamped, NaN drawn). The node's messages are built from the message classes
alone, and the Foxglove and RViz2 files name only topics of the contract.
"""
import json
import math
from pathlib import Path

from builtin_interfaces.msg import Time
from iwip_rise_ros.contract.parameters import VISUALIZER
from iwip_rise_ros.contract.topics import (CONTROLLER_NODES, CONTROLLER_STATE, DIAGNOSTICS,
                                           EFFORT, GROUND_TRUTH, JOINTS, MARKERS, RECORDED)
from iwip_rise_ros.core import scene
from iwip_rise_ros.core.managed import LABELS
from iwip_rise_ros.core.model import IwipParams
from iwip_rise_ros.core.scene import (answering_signals, ARC_RADIUS, ARROW, COLORS, CYLINDER,
                                      LINE, PARTS, pendulum_shapes, TORQUE_SWEEP)
from iwip_rise_ros.nodes.visualizer import (CONTROLLERS_KEPT, marker_array, remember_state,
                                            shapes_of)
import pytest
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker
import yaml

REPO = Path(__file__).resolve().parent.parent
TABLE1 = IwipParams()
RADIUS = math.sqrt(2.0 * TABLE1.i2 / TABLE1.M)   # the uniform disc of i2 and M
LIMIT = 5.0
S3, C3 = math.sin(0.3), math.cos(0.3)

# theta1 -> the wheel centre (x, z) in units of L
BODY = [(0.0, (0.0, 1.0)), (0.3, (S3, C3)), (-0.3, (-S3, C3)), (math.pi / 2, (1.0, 0.0))]
# (theta1, theta2) -> the spoke's end minus the wheel centre (x, z) in wheel radii
SPOKE = [((0.0, 0.0), (0.0, 1.0)), ((0.0, math.pi / 2), (1.0, 0.0)),
         ((0.3, -0.3), (0.0, 1.0)), ((0.0, math.pi), (0.0, -1.0)),
         ((0.5, 1.0), (math.sin(1.5), math.cos(1.5))), ((-0.3, 2 * math.pi), (-S3, C3))]
# torque [N m] -> the arc's sweep, a fraction of TORQUE_SWEEP (the limit: LIMIT)
TORQUE = [(2.5, 0.5), (-2.5, -0.5), (5.0, 1.0), (10.0, 1.0), (-7.0, -1.0), (0.05, 0.01),
          (0.0, None)]
# (theta1, theta2, torque, theta1d) -> the parts drawn
NAN = math.nan
DRAWN = [((0.1, 0.2, 1.0, 0.05), set(PARTS)),
         ((NAN, 0.2, 1.0, 0.05), {'desired'}),
         ((0.1, NAN, 1.0, 0.05), set(PARTS) - {'spoke'}),
         ((0.1, 0.2, NAN, 0.05), {'body', 'wheel', 'spoke', 'desired'}),
         ((0.1, 0.2, 1.0, NAN), set(PARTS) - {'desired'}),
         ((0.1, 0.2, 1.0, None), set(PARTS) - {'desired'}),
         ((math.inf, -math.inf, math.inf, math.inf), set()),
         ((NAN, NAN, NAN, NAN), set())]


def _parts(draw, theta1=0.1, theta2=0.2, torque=1.0, theta1d=0.05) -> dict:
    return {shape.part: shape for shape in draw(theta1, theta2, torque, theta1d, LIMIT)}


def _close(a, b, tol=1e-12) -> bool:
    return all(abs(x - y) <= tol for x, y in zip(a, b))


def _angle(point, centre) -> float:
    """Angle of ``point`` about +y from +z around ``centre`` (core.scene's sense)."""
    return math.atan2(point[0] - centre[0], point[2] - centre[2])


def _body_error(draw, theta1, unit) -> str:
    body = _parts(draw, theta1=theta1)['body']
    want = (TABLE1.L * unit[0], 0.0, TABLE1.L * unit[1])
    if body.kind != CYLINDER or body.points[0] != (0.0, 0.0, 0.0) \
            or not _close(body.points[1], want):
        return f'theta1 {theta1}: body {body.points}, want the pivot to {want}'
    return ''


def _spoke_error(draw, angles, unit) -> str:
    parts = _parts(draw, *angles)
    centre, end = parts['spoke'].points
    if not _close(centre, (parts['body'].points[1][0], centre[1], parts['body'].points[1][2])):
        return f'{angles}: spoke from {centre}, not the wheel centre'
    got = ((end[0] - centre[0]) / RADIUS, (end[2] - centre[2]) / RADIUS)
    return '' if _close(got, unit, 1e-9) else f'{angles}: spoke towards {got}, want {unit}'


def _torque_error(draw, torque, fraction) -> str:
    parts = _parts(draw, theta1=0.3, torque=torque)
    if fraction is None:
        drawn = {'torque', 'torque_head'} & set(parts)
        return f'torque {torque}: {drawn} drawn' if drawn else ''
    arc, head = parts['torque'], parts['torque_head']
    centre = parts['body'].points[1]
    angles = [_angle(p, centre) for p in arc.points]
    sweep = sum(math.remainder(b - a, 2 * math.pi) for a, b in zip(angles, angles[1:]))
    radii = [math.dist(p, centre) for p in arc.points]
    turn = math.remainder(_angle(head.points[1], centre) - angles[-1], 2 * math.pi)
    sense = 'positive' if fraction > 0 else 'negative'
    if not (abs(angles[0] - 0.3) < 1e-12 and abs(sweep - fraction * TORQUE_SWEEP) < 1e-9
            and _close(radii, [ARC_RADIUS * RADIUS] * len(radii), 1e-12)
            and head.kind == ARROW and head.points[0] == arc.points[-1]
            and turn * fraction > 0 and arc.color == head.color == COLORS[sense]):
        return (f'torque {torque}: arc from {angles[0]:.3f} sweeping {sweep:.3f} rad, '
                f'head turning {turn:.3f}, {arc.color}; want {fraction} x {TORQUE_SWEEP:.3f}')
    return ''


def _numbers(shape) -> list:
    position, orientation, scale = shape.placement()
    return [*sum(shape.points, ()), *position, *orientation, *scale, shape.width, *shape.color]


def _drawn_error(draw, inputs, parts) -> str:
    shapes = draw(*inputs, LIMIT)
    if not all(math.isfinite(v) for shape in shapes for v in _numbers(shape)):
        return f'{inputs}: a shape holds a non-finite number'
    got = {shape.part for shape in shapes}
    return f'{inputs}: drew {sorted(got)}, want {sorted(parts)}' if got != parts else ''


def _errors(draw) -> list:
    """Return what ``draw`` gets wrong over every table."""
    return [error for error in (
        [_body_error(draw, *case) for case in BODY]
        + [_spoke_error(draw, *case) for case in SPOKE]
        + [_torque_error(draw, *case) for case in TORQUE]
        + [_drawn_error(draw, *case) for case in DRAWN]) if error]


@pytest.mark.parametrize('theta1, unit', BODY)
def test_the_body_reaches_the_wheel_centre_at_l_along_theta1(theta1, unit):
    assert not _body_error(pendulum_shapes, theta1, unit)


@pytest.mark.parametrize('angles, unit', SPOKE)
def test_the_spoke_ends_on_the_rim_at_theta1_plus_theta2(angles, unit):
    assert not _spoke_error(pendulum_shapes, angles, unit)


@pytest.mark.parametrize('torque, fraction', TORQUE)
def test_the_torque_arc_sweeps_with_the_torque_sign_and_size(torque, fraction):
    assert not _torque_error(pendulum_shapes, torque, fraction)


@pytest.mark.parametrize('inputs, parts', DRAWN)
def test_a_non_finite_input_leaves_its_parts_out_and_no_nan_in(inputs, parts):
    assert not _drawn_error(pendulum_shapes, inputs, parts)


def test_the_wheel_is_the_disc_of_i2_and_m_and_the_ghost_is_the_body_at_theta1d():
    parts = _parts(pendulum_shapes, theta1=0.3, theta1d=-0.3)
    wheel, desired = parts['wheel'], parts['desired']
    centre = parts['body'].points[1]
    assert wheel.width == pytest.approx(2.0 * RADIUS, rel=1e-15)
    assert _close([(a + b) / 2 for a, b in zip(*wheel.points)], centre)
    assert wheel.points[0][1] < 0.0 < wheel.points[1][1]          # its axis along y
    assert _close(desired.points[1], (-TABLE1.L * S3, 0.0, TABLE1.L * C3))
    assert desired.color[3] < 1.0 == parts['body'].color[3]


def _cross(a, b) -> tuple:
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _rotate(q, v) -> tuple:
    """Rotate ``v`` by the unit quaternion ``q`` (x, y, z, w)."""
    u, w = q[:3], q[3]
    t = tuple(2.0 * c for c in _cross(u, v))
    return tuple(vi + w * ti + ci for vi, ti, ci in zip(v, t, _cross(u, t)))


@pytest.mark.parametrize('theta1', [0.0, 0.3, -2.0, math.pi])
def test_a_cylinder_marker_spans_its_axis_points(theta1):
    """The placement (centre, orientation, length along its z) puts a cylinder on its points."""
    for shape in pendulum_shapes(theta1, 0.0, 0.0, theta1, LIMIT):
        if shape.kind == CYLINDER:
            centre, orientation, scale = shape.placement()
            assert sum(c * c for c in orientation) == pytest.approx(1.0)
            half = _rotate(orientation, (0.0, 0.0, scale[2] / 2))
            assert _close([c - h for c, h in zip(centre, half)], shape.points[0], 1e-12)
            assert _close([c + h for c, h in zip(centre, half)], shape.points[1], 1e-12)


BROKEN = {
    'theta1 sign flipped': lambda t1, t2, tau, t1d, lim: pendulum_shapes(
        -t1, t2, tau, t1d, lim),
    'theta2 read as a world angle': lambda t1, t2, tau, t1d, lim: pendulum_shapes(
        t1, t2 - t1, tau, t1d, lim),
    'torque sign flipped': lambda t1, t2, tau, t1d, lim: pendulum_shapes(
        t1, t2, -tau, t1d, lim),
    'torque at half scale': lambda t1, t2, tau, t1d, lim: pendulum_shapes(
        t1, t2, tau, t1d, 2 * lim),
    'absent theta1d drawn at 0': lambda t1, t2, tau, t1d, lim: pendulum_shapes(
        t1, t2, tau, 0.0 if t1d is None or math.isnan(t1d) else t1d, lim),
}


@pytest.mark.parametrize('broken', sorted(BROKEN))
def test_each_broken_drawing_fails_a_table(broken):
    assert _errors(BROKEN[broken])


def test_a_drawing_that_lets_nan_through_fails_a_table(monkeypatch):
    monkeypatch.setattr(scene, '_finite', lambda *values: all(
        v is not None and not math.isinf(v) for v in values))
    assert any('non-finite' in error for error in _errors(pendulum_shapes))


@pytest.mark.parametrize('states, want', [
    ([(10, {'active': 1.0, 'torque': 0.4, 'theta1d': 0.02}),
      (10, {'active': 0.0, 'torque': 0.1, 'theta1d': 0.01})], (0.4, 0.02)),
    ([(10, {'active': 0.0, 'torque': 0.4, 'theta1d': 0.02})], (NAN, NAN)),
    ([], (NAN, NAN)),
    ([(4, {'active': 1.0, 'torque': 0.4, 'theta1d': 0.02})], (NAN, NAN)),   # stale
    ([(5, {'active': 1.0, 'torque': 0.4, 'theta1d': 0.02})], (0.4, 0.02)),  # just in time
    ([(9, {'active': 1.0, 'torque': 0.4, 'theta1d': 0.02}),
      (10, {'active': 1.0, 'torque': -0.3, 'theta1d': 0.03})], (-0.3, 0.03)),  # newest
    ([(10, {'active': 1.0})], (NAN, NAN)),
])
def test_the_answering_controller_gives_the_torque_and_theta1d(states, want):
    """Timeout 5 ns, the newest sample at 10 ns."""
    assert answering_signals(states, 5, 10) == pytest.approx(want, nan_ok=True)


def test_every_controller_kind_states_the_labels_read():
    for labels in LABELS.values():
        assert {'active', 'torque', 'theta1d'} <= set(labels)


def _joints(theta1, theta2, sec=2) -> JointState:
    msg = JointState(name=list(reversed(JOINTS)), position=[theta2, theta1])
    msg.header.stamp = Time(sec=sec)
    return msg


def _state(node, kind, sec, **values) -> JointState:
    labels = LABELS[kind]
    msg = JointState(name=list(labels), position=[values.get(label, 0.0) for label in labels])
    msg.header.stamp, msg.header.frame_id = Time(sec=sec), node
    return msg


def test_the_node_draws_the_joints_by_name_and_the_answering_controller():
    view = VISUALIZER.view()
    states = [_state('/rise_controller', 'rise', 2, active=1.0, torque=1.0, theta1d=0.05),
              _state('/smc_controller', 'smc', 2, torque=-4.0, theta1d=-0.2)]
    shapes, stamp = shapes_of(_joints(0.3, -0.3), states, view)
    parts = {shape.part: shape for shape in shapes}
    assert stamp == Time(sec=2) and set(parts) == set(PARTS)
    assert _close(parts['body'].points[1], (TABLE1.L * S3, 0.0, TABLE1.L * C3))
    spoke = parts['spoke'].points
    assert _close(((spoke[1][0] - spoke[0][0]) / RADIUS, (spoke[1][2] - spoke[0][2]) / RADIUS),
                  (0.0, 1.0), 1e-9)
    assert parts['torque'].color == COLORS['positive']
    assert _close(parts['desired'].points[1], (TABLE1.L * math.sin(0.05), 0.0,
                                               TABLE1.L * math.cos(0.05)))
    late = [_state('/rise_controller', 'rise', 1, active=1.0, torque=1.0, theta1d=0.05)]
    shapes, _ = shapes_of(_joints(0.3, -0.3), late, view)      # 1 s behind: its controller stopped
    assert {shape.part for shape in shapes} == {'body', 'wheel', 'spoke'}
    shapes, stamp = shapes_of(None, [], view)
    assert shapes == () and stamp == Time()


def test_the_node_remembers_the_latest_state_of_the_newest_eight_controllers():
    states = {}
    for sec in range(20):        # a sender naming itself anew each time, and the RISE one
        remember_state(states, _state(f'/renamed_{sec}', 'smc', sec))
        remember_state(states, _state('/rise_controller', 'rise', sec, torque=float(sec)))
    assert len(states) == CONTROLLERS_KEPT
    assert set(states) == {'/rise_controller'} | {f'/renamed_{sec}' for sec in range(13, 20)}
    rise = states['/rise_controller']
    assert dict(zip(rise.name, rise.position))['torque'] == 19.0


def _floats(msg) -> list:
    """Every float of a message, recursively."""
    if isinstance(msg, float):
        return [msg]
    if isinstance(msg, (list, tuple)):
        return [v for item in msg for v in _floats(item)]
    if hasattr(msg, 'get_fields_and_field_types'):
        return [v for name in msg.get_fields_and_field_types() for v in _floats(
            getattr(msg, name))]
    return []


@pytest.mark.parametrize('inputs, parts', DRAWN)
def test_the_marker_array_draws_each_part_and_deletes_the_others(inputs, parts):
    shapes = pendulum_shapes(*inputs, LIMIT)
    msg = marker_array(shapes, 'iwip', Time(sec=3))
    assert [m.ns for m in msg.markers] == list(PARTS)
    assert all(m.header.frame_id == 'iwip' and m.header.stamp == Time(sec=3)
               for m in msg.markers)
    types = {CYLINDER: Marker.CYLINDER, LINE: Marker.LINE_STRIP, ARROW: Marker.ARROW}
    for marker in msg.markers:
        shape = next((s for s in shapes if s.part == marker.ns), None)
        assert marker.action == (Marker.ADD if marker.ns in parts else Marker.DELETE)
        if shape is not None:
            position, _, scale = shape.placement()
            assert marker.type == types[shape.kind]
            pose = marker.pose.position
            assert (pose.x, pose.y, pose.z) == position
            assert (marker.scale.x, marker.scale.z) == (scale[0], scale[2])
            assert marker.color.a == shape.color[3]
            assert len(marker.points) == (0 if shape.kind == CYLINDER else len(shape.points))
    assert all(math.isfinite(v) for v in _floats(msg))


TOPICS = {'/' + topic.name.lstrip('/') for topic in
          (*RECORDED, DIAGNOSTICS, MARKERS, EFFORT, GROUND_TRUTH, CONTROLLER_STATE)}


def _layout_panels(node) -> list:
    if isinstance(node, str):
        return [node]
    return _layout_panels(node['first']) + _layout_panels(node['second'])


def test_the_foxglove_layout_shows_only_topics_of_the_contract():
    """config/foxglove/iwip.json: the markers in frame iwip, theta1, theta1d, torque, ..."""
    layout = json.loads((REPO / 'config' / 'foxglove' / 'iwip.json').read_text())
    panels = layout['configById']
    assert sorted(_layout_panels(layout['layout'])) == sorted(panels)
    three_d = panels['3D!iwip']
    assert three_d['followTf'] == VISUALIZER['frame_id'].default
    assert set(three_d['topics']) == {'/' + MARKERS.name}
    paths = [p['value'] for config in panels.values() for p in config.get('paths', ())]
    named = set(three_d['topics']) | {p.split('.')[0].split('{')[0] for p in paths} | {
        config['topicToRender'] for config in panels.values() if 'topicToRender' in config}
    assert named <= TOPICS, named - TOPICS
    assert {'/' + MARKERS.name, '/' + GROUND_TRUTH.name, '/' + EFFORT.name,
            '/' + CONTROLLER_STATE.name, DIAGNOSTICS.name} == named
    assert f'/{GROUND_TRUTH.name}.position[{JOINTS.index("pendulum_joint")}]' in paths
    watched = {}
    for path in paths:        # /controller_state{header.frame_id=="/NODE"}.position[i]
        if path.startswith('/' + CONTROLLER_STATE.name):
            node = path.split('"')[1].lstrip('/')
            kind = node.removesuffix('_controller')
            index = int(path.rsplit('[', 1)[1].rstrip(']'))
            watched.setdefault(LABELS[kind][index], set()).add(node)
    assert watched == {'theta1d': set(CONTROLLER_NODES), 'active': set(CONTROLLER_NODES)}


def test_the_rviz_config_shows_the_markers_in_frame_iwip():
    config = yaml.safe_load((REPO / 'config' / 'iwip.rviz').read_text())
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == VISUALIZER['frame_id'].default
    arrays = [d for d in manager['Displays'] if d['Class'] == 'rviz_default_plugins/MarkerArray']
    assert [d['Topic']['Value'] for d in arrays] == ['/' + MARKERS.name]
    assert set(arrays[0]['Namespaces']) == set(PARTS)
