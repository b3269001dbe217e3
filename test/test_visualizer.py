"""
The class-I systems drawn (core.scene, nodes.visualizer) and the viewer layouts, no ROS context.

Tables of joint positions, torques and desired angles with where each part must be, in the
frame of core.scene (x right, z up, the fixed point at the origin, angles about +y), for
the IWIP, the TORA and the acrobot; each table catches a deliberately broken drawing (a
sign flipped, theta2 read as a world angle, the torque unclamped, NaN drawn). The node's
messages are built from the message classes alone, and the Foxglove and RViz2 files name
only topics of the contract.
"""
from dataclasses import replace
import json
import math
from pathlib import Path

from builtin_interfaces.msg import Time
from iwip_rise_ros.contract.parameters import ACROBOT_PHYSICAL, TORA_PHYSICAL, VISUALIZER
from iwip_rise_ros.contract.topics import (CONTROLLER_NODES, CONTROLLER_STATE, DIAGNOSTICS,
                                           EFFORT, GROUND_TRUTH, JOINTS, MARKERS, RECORDED,
                                           SYSTEM_JOINTS)
from iwip_rise_ros.core import scene
from iwip_rise_ros.core.managed import LABELS
from iwip_rise_ros.core.model import IwipParams
from iwip_rise_ros.core.scene import (ACROBOT_PARTS, ACROBOT_UNIT, answering_signals,
                                      ARC_RADIUS, ARROW, BOX, COLORS, CYLINDER, LINE, PARTS,
                                      pendulum_shapes, SOLIDS, SYSTEM_PARTS, system_shapes,
                                      TORA_PARTS, TORQUE_SWEEP)
from iwip_rise_ros.core.systems import node_table, SYSTEMS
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


# --- The TORA and the acrobot (core.scene.system_shapes) ----------------------------------

TORA = {spec.name: spec.default for spec in TORA_PHYSICAL}
ACROBOT = {spec.name: spec.default for spec in ACROBOT_PHYSICAL}
E = TORA['e']                                   # the rotor arm
L1, L2 = ACROBOT['l1'], 2.0 * ACROBOT['lc2']    # link 2: the uniform rod of lc2, 2 m
LIMITS = {'tora': 0.1, 'acrobot': 20.0}         # their presets' torque limits [N m]
# Where the arc is centred and starts, and its unit: the TORA's from the cart's vertical
# around the rotor axis, the acrobot's from link 1 produced around the elbow.
ARCS = {'tora': (lambda parts: parts['arm'].points[0], lambda q1: 0.0, E),
        'acrobot': (lambda parts: parts['link1'].points[1], lambda q1: q1,
                    ACROBOT_UNIT * L1)}
STATES = {'tora': (0.02, 0.7, 0.05, -0.3), 'acrobot': (0.3, 0.7, 5.0, -0.2)}   # q1, q2, tau, q2d

# q1 [m] -> the cart centre at (q1, 0, 0); the spring from the fixed wall to its left face
CART = [0.0, 0.02, -0.05, 0.1]
# (q1, q2) -> the proof mass minus the rotor axis (x, z) in units of e
ROTOR = [((0.0, 0.0), (0.0, 1.0)), ((0.02, math.pi / 2), (1.0, 0.0)),
         ((-0.03, -0.3), (-S3, C3)), ((0.05, math.pi), (0.0, -1.0)),
         ((0.0, 2 * math.pi + 0.3), (S3, C3))]
# (q1, q2) -> link 1 along u1 (elbow = l1 u1), link 2 along u2 (tip = elbow + l2 u2)
LINKS = [((0.0, 0.0), (0.0, 1.0), (0.0, 1.0)),
         ((math.pi / 2, 0.0), (1.0, 0.0), (1.0, 0.0)),
         ((0.0, math.pi / 2), (0.0, 1.0), (1.0, 0.0)),
         ((0.3, -0.3), (S3, C3), (0.0, 1.0)),
         ((-0.3, math.pi), (-S3, C3), (S3, -C3)),
         ((0.5, 1.0), (math.sin(0.5), math.cos(0.5)), (math.sin(1.5), math.cos(1.5)))]
# (system, torque [N m]) -> the arc's sweep, a fraction of TORQUE_SWEEP (limit: LIMITS)
CLASS_ONE_TORQUE = [('tora', 0.05, 0.5), ('tora', -0.05, -0.5), ('tora', 0.1, 1.0),
                    ('tora', 0.3, 1.0), ('tora', -1.0, -1.0), ('tora', 0.0, None),
                    ('acrobot', 10.0, 0.5), ('acrobot', -20.0, -1.0), ('acrobot', 45.0, 1.0),
                    ('acrobot', 0.2, 0.01), ('acrobot', 0.0, None)]
# (system, (q1, q2, torque, q2d)) -> the parts drawn
ARC = {'torque', 'torque_head'}
CLASS_ONE_DRAWN = [
    ('tora', (0.02, 0.5, 0.05, 0.3), set(TORA_PARTS)),
    ('tora', (NAN, 0.5, 0.05, 0.3), {'rail', 'wall'}),
    ('tora', (0.02, NAN, 0.05, 0.3), set(TORA_PARTS) - {'arm', 'proof_mass'}),
    ('tora', (0.02, 0.5, NAN, 0.3), set(TORA_PARTS) - ARC),
    ('tora', (0.02, 0.5, 0.05, None), set(TORA_PARTS) - {'desired'}),
    ('tora', (math.inf, -math.inf, math.inf, math.inf), {'rail', 'wall'}),
    ('tora', (NAN, NAN, NAN, NAN), {'rail', 'wall'}),
    ('acrobot', (0.3, -0.2, 5.0, -0.1), set(ACROBOT_PARTS)),
    ('acrobot', (NAN, -0.2, 5.0, -0.1), set()),
    ('acrobot', (0.3, NAN, 5.0, -0.1), set(ACROBOT_PARTS) - {'link2'}),
    ('acrobot', (0.3, -0.2, -math.inf, -0.1), set(ACROBOT_PARTS) - ARC),
    ('acrobot', (0.3, -0.2, 5.0, NAN), set(ACROBOT_PARTS) - {'desired'}),
    ('acrobot', (math.inf, NAN, NAN, NAN), set())]


def _system_parts(draw, system, *state) -> dict:
    q1, q2, torque, desired = (*state, *STATES[system][len(state):])
    return {shape.part: shape for shape in draw(system, q1, q2, torque, desired,
                                                LIMITS[system])}


def _middle(shape) -> tuple:
    return tuple((a + b) / 2 for a, b in zip(*shape.points))


def _cart_error(draw, q1) -> str:
    parts, rest = _system_parts(draw, 'tora', q1), _system_parts(draw, 'tora', 0.0)
    cart, spring, wall = parts['cart'], parts['spring'], parts['wall']
    if cart.kind != BOX or not _close(_middle(cart), (q1, 0.0, 0.0)) \
            or cart.points[0][1:] != cart.points[1][1:]:
        return f'q1 {q1}: cart {cart.kind} on {cart.points}, want a box along x about {q1}'
    stretch = (spring.points[-1][0] - spring.points[0][0]) \
        - (rest['spring'].points[-1][0] - rest['spring'].points[0][0])
    if not (spring.points[0][0] == wall.points[0][0] == rest['wall'].points[0][0]
            and abs(spring.points[-1][0] - cart.points[0][0]) < 1e-12
            and abs(stretch - q1) < 1e-12
            and (parts['rail'], wall) == (rest['rail'], rest['wall'])):
        return f'q1 {q1}: spring {spring.points[0]} to {spring.points[-1]}, cart {cart.points}'
    return ''


def _rotor_error(draw, angles, unit) -> str:
    parts = _system_parts(draw, 'tora', *angles)
    (axis, end), mass = parts['arm'].points, parts['proof_mass']
    got = ((end[0] - axis[0]) / E, (end[2] - axis[2]) / E)
    if not (_close((axis[0], axis[2]), (angles[0], 0.0)) and _close(got, unit, 1e-9)):
        return f'{angles}: arm from {axis} towards {got}, want from x = {angles[0]} to {unit}'
    centre = _middle(mass)
    if not (_close((centre[0], centre[2]), (end[0], end[2]))
            and mass.points[0][::2] == mass.points[1][::2]
            and axis[1] + parts['arm'].width / 2 < -parts['cart'].width / 2):
        return f'{angles}: proof mass {mass.points}, not a disc at the arm end {end}'
    return ''


def _links_error(draw, angles, u1, u2) -> str:
    parts = _system_parts(draw, 'acrobot', *angles)
    elbow = (L1 * u1[0], 0.0, L1 * u1[1])
    tip = (elbow[0] + L2 * u2[0], 0.0, elbow[2] + L2 * u2[1])
    link1, link2 = parts['link1'].points, parts['link2'].points
    if not (_close(link1[0], (0.0, 0.0, 0.0)) and _close(link1[1], elbow)
            and _close(link2[0], elbow) and _close(link2[1], tip, 1e-12)):
        return f'{angles}: links {link1}, {link2}, want the elbow at {elbow}, the tip at {tip}'
    return ''


def _class_one_torque_error(draw, system, torque, fraction) -> str:
    parts = _system_parts(draw, system, STATES[system][0], 0.7, torque)
    if fraction is None:
        return f'{system} torque {torque}: {ARC & set(parts)} drawn' if ARC & set(parts) else ''
    centre_of, start_of, unit = ARCS[system]
    arc, head, centre = parts['torque'], parts['torque_head'], centre_of(parts)
    start = start_of(STATES[system][0])
    angles = [_angle(p, centre) for p in arc.points]
    sweep = sum(math.remainder(b - a, 2 * math.pi) for a, b in zip(angles, angles[1:]))
    radii = [math.dist(p, centre) for p in arc.points]
    turn = math.remainder(_angle(head.points[1], centre) - angles[-1], 2 * math.pi)
    sense = 'positive' if fraction > 0 else 'negative'
    if not (abs(angles[0] - start) < 1e-12 and abs(sweep - fraction * TORQUE_SWEEP) < 1e-9
            and _close(radii, [ARC_RADIUS * unit] * len(radii), 1e-12)
            and head.kind == ARROW and head.points[0] == arc.points[-1]
            and turn * fraction > 0 and arc.color == head.color == COLORS[sense]):
        return (f'{system} torque {torque}: arc from {angles[0]:.3f} sweeping {sweep:.3f} rad '
                f'at {radii[0]:.4f} m, head turning {turn:.3f}, {arc.color}; want from '
                f'{start:.3f}, {fraction} x {TORQUE_SWEEP:.3f}')
    return ''


def _class_one_drawn_error(draw, system, inputs, parts) -> str:
    shapes = draw(system, *inputs, LIMITS[system])
    if not all(math.isfinite(v) for shape in shapes for v in _numbers(shape)):
        return f'{system} {inputs}: a shape holds a non-finite number'
    got = {shape.part for shape in shapes}
    return f'{system} {inputs}: drew {sorted(got)}, want {sorted(parts)}' if got != parts else ''


def _class_one_errors(draw, system) -> list:
    """Return what ``draw`` gets wrong over every table of ``system``."""
    cases = ([_cart_error(draw, q1) for q1 in CART]
             + [_rotor_error(draw, *case) for case in ROTOR]) if system == 'tora' \
        else [_links_error(draw, *case) for case in LINKS]
    return [error for error in (
        cases + [_class_one_torque_error(draw, *case) for case in CLASS_ONE_TORQUE
                 if case[0] == system]
        + [_class_one_drawn_error(draw, *case) for case in CLASS_ONE_DRAWN
           if case[0] == system]) if error]


@pytest.mark.parametrize('q1', CART)
def test_the_tora_cart_is_centred_at_q1_on_a_spring_from_the_fixed_wall(q1):
    assert not _cart_error(system_shapes, q1)


@pytest.mark.parametrize('angles, unit', ROTOR)
def test_the_tora_rotor_arm_reaches_the_proof_mass_at_e_along_q2(angles, unit):
    assert not _rotor_error(system_shapes, angles, unit)


@pytest.mark.parametrize('angles, u1, u2', LINKS)
def test_the_acrobot_links_end_at_l1_along_q1_and_l2_along_q1_plus_q2(angles, u1, u2):
    assert not _links_error(system_shapes, angles, u1, u2)


@pytest.mark.parametrize('system, torque, fraction', CLASS_ONE_TORQUE)
def test_the_class_one_torque_arc_sweeps_with_its_sign_and_size(system, torque, fraction):
    assert not _class_one_torque_error(system_shapes, system, torque, fraction)


@pytest.mark.parametrize('system, inputs, parts', CLASS_ONE_DRAWN)
def test_a_non_finite_class_one_input_leaves_its_parts_out(system, inputs, parts):
    assert not _class_one_drawn_error(system_shapes, system, inputs, parts)


@pytest.mark.parametrize('system, q2d, tracked', [
    ('tora', -0.3, lambda parts: parts['arm']), ('tora', math.pi / 2, lambda parts: parts['arm']),
    ('acrobot', -0.2, lambda parts: parts['link2']),
    ('acrobot', 1.0, lambda parts: parts['link2'])])
def test_the_ghost_is_the_tracked_part_at_q2d_translucent(system, q2d, tracked):
    """controller_state's theta1d is the q2d route A tracks: the TORA's arm, the elbow."""
    parts = _system_parts(system_shapes, system, STATES[system][0], 0.5, 1e-3, q2d)
    desired, ghost_of = parts['desired'], tracked(parts)
    start, end = ghost_of.points
    angle = q2d + (STATES[system][0] if system == 'acrobot' else 0.0)   # link 2: q1 + q2d
    length = math.dist(start, end)
    want = (start[0] + length * math.sin(angle), start[1], start[2] + length * math.cos(angle))
    assert desired.points[0] == start and _close(desired.points[1], want)
    assert desired.kind == CYLINDER and desired.color[3] < 1.0 == ghost_of.color[3]


def _rows(rows, **values) -> tuple:
    return tuple(replace(spec, default=values.get(spec.name, spec.default)) for spec in rows)


def test_the_sizes_are_the_systems_physical_rows():
    """A ClassOneSystem with other rows: the acrobot's links l1 and 2 lc2, the TORA's arm e."""
    acrobot = replace(SYSTEMS['acrobot'], physical=_rows(ACROBOT_PHYSICAL, l1=0.5, lc2=0.75))
    parts = {s.part: s for s in system_shapes(acrobot, 0.0, math.pi / 2, 0.0, None, 20.0)}
    assert _close(parts['link1'].points[1], (0.0, 0.0, 0.5))
    assert _close(parts['link2'].points[1], (1.5, 0.0, 0.5))
    tora = replace(SYSTEMS['tora'], physical=_rows(TORA_PHYSICAL, e=0.1))
    arm = {s.part: s for s in system_shapes(tora, 0.01, 0.0, 0.0, None, 0.1)}['arm']
    assert _close((arm.points[1][0], arm.points[1][2]), (0.01, 0.1))


def test_the_iwip_by_name_is_the_pendulum():
    for inputs, _ in DRAWN:
        assert system_shapes('iwip', *inputs, LIMIT) == pendulum_shapes(*inputs, LIMIT)


@pytest.mark.parametrize('system, message', [
    ('cartpole', 'system must be one of iwip, tora, acrobot'),
    (None, 'system must be a string'),
    (replace(SYSTEMS['tora'], name='cartpole'), 'system must be one of iwip, tora, acrobot')])
def test_an_unknown_system_is_refused(system, message):
    with pytest.raises(ValueError, match=message):
        system_shapes(system, 0.0, 0.0, 0.0, 0.0, 1.0)


@pytest.mark.parametrize('system', ['tora', 'acrobot'])
def test_a_box_or_cylinder_marker_of_a_class_one_system_spans_its_axis_points(system):
    for shape in system_shapes(system, *STATES[system], LIMITS[system]):
        if shape.kind in SOLIDS:
            centre, orientation, scale = shape.placement()
            assert sum(c * c for c in orientation) == pytest.approx(1.0)
            half = _rotate(orientation, (0.0, 0.0, scale[2] / 2))
            assert _close([c - h for c, h in zip(centre, half)], shape.points[0], 1e-12)
            assert _close([c + h for c, h in zip(centre, half)], shape.points[1], 1e-12)


def _shifted(system, index, change):
    """Return system_shapes with input ``index`` (q1, q2, torque, desired, limit) changed."""
    def draw(name, *inputs):
        inputs = list(inputs)
        inputs[index] = change(inputs[index], inputs)
        return system_shapes(name, *inputs)
    return system, draw


CLASS_ONE_BROKEN = {
    'tora: the cart left at 0': _shifted('tora', 0, lambda q1, _: 0.0 * q1),
    'tora: q2 sign flipped': _shifted('tora', 1, lambda q2, _: -q2),
    'tora: torque sign flipped': _shifted('tora', 2, lambda tau, _: -tau),
    'tora: torque at half scale': _shifted('tora', 4, lambda limit, _: 2 * limit),
    'acrobot: q1 sign flipped': _shifted('acrobot', 0, lambda q1, _: -q1),
    'acrobot: q2 read as a world angle': _shifted('acrobot', 1, lambda q2, v: q2 - v[0]),
    'acrobot: torque sign flipped': _shifted('acrobot', 2, lambda tau, _: -tau),
    'acrobot: absent q2d drawn at 0': _shifted(
        'acrobot', 3, lambda q2d, _: 0.0 if q2d is None or math.isnan(q2d) else q2d),
}


@pytest.mark.parametrize('broken', sorted(CLASS_ONE_BROKEN))
def test_each_broken_class_one_drawing_fails_a_table(broken):
    system, draw = CLASS_ONE_BROKEN[broken]
    assert not _class_one_errors(system_shapes, system)
    assert _class_one_errors(draw, system)


@pytest.mark.parametrize('system', ['tora', 'acrobot'])
def test_a_class_one_drawing_that_lets_nan_through_fails_a_table(monkeypatch, system):
    monkeypatch.setattr(scene, '_finite', lambda *values: all(
        v is not None and not math.isinf(v) for v in values))
    assert any('non-finite' in error for error in _class_one_errors(system_shapes, system))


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


@pytest.mark.parametrize('system, name, default', [
    ('iwip', 'torque_limit', 5.0), ('tora', 'system', 'tora'), ('tora', 'torque_limit', 0.1),
    ('tora', 'unactuated_joint', 'cart_joint'), ('tora', 'actuated_joint', 'rotor_joint'),
    ('acrobot', 'unactuated_joint', 'shoulder_joint'),
    ('acrobot', 'actuated_joint', 'elbow_joint'), ('acrobot', 'torque_limit', 20.0)])
def test_the_visualizer_has_its_systems_joint_names_and_torque_limit(system, name, default):
    table = node_table(VISUALIZER.node, system)
    assert table[name].default == default
    assert [spec.name for spec in table] == [spec.name for spec in VISUALIZER]
    assert next(iter(table)).name == 'system' and table['system'].read_only


@pytest.mark.parametrize('system', ['tora', 'acrobot'])
def test_the_node_draws_its_system_from_the_systems_joint_names_or_the_hardwares(system):
    view = node_table(VISUALIZER.node, system).view()
    joints = SYSTEM_JOINTS[system]
    states = [_state('/smc_controller', 'smc', 2, active=1.0, torque=-0.05, theta1d=0.2)]
    want = system_shapes(system, 0.02, 0.4, -0.05, 0.2, LIMITS[system])
    assert view.torque_limit == LIMITS[system]
    msg = JointState(name=[joints[1], joints[0]], position=[0.4, 0.02])
    msg.header.stamp = Time(sec=2)
    assert shapes_of(msg, states, view) == (want, Time(sec=2))
    hardware = node_table(VISUALIZER.node, system).view(
        {'unactuated_joint': 'q1_joint', 'actuated_joint': 'q2_joint'})
    renamed = JointState(name=['q2_joint', 'q1_joint'], position=[0.4, 0.02])
    renamed.header.stamp = Time(sec=2)
    assert shapes_of(renamed, states, hardware)[0] == want
    assert shapes_of(msg, states, hardware)[0] == want       # the ground truth's names
    shapes, _ = shapes_of(_joints(0.02, 0.4), states, view)  # the IWIP's names: not its
    assert {shape.part for shape in shapes} <= {'rail', 'wall'}


@pytest.mark.parametrize('system, inputs, parts', [('iwip', i, p) for i, p in DRAWN]
                         + CLASS_ONE_DRAWN)
def test_the_marker_array_draws_each_part_and_deletes_the_others(system, inputs, parts):
    limit = LIMIT if system == 'iwip' else LIMITS[system]
    shapes = system_shapes(system, *inputs, limit)
    msg = marker_array(shapes, 'iwip', Time(sec=3), SYSTEM_PARTS[system])
    assert [m.ns for m in msg.markers] == list(SYSTEM_PARTS[system])
    assert all(m.header.frame_id == 'iwip' and m.header.stamp == Time(sec=3)
               for m in msg.markers)
    types = {CYLINDER: Marker.CYLINDER, BOX: Marker.CUBE, LINE: Marker.LINE_STRIP,
             ARROW: Marker.ARROW}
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
            assert len(marker.points) == (0 if shape.kind in SOLIDS else len(shape.points))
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
