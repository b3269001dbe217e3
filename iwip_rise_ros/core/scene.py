"""
The class-I systems as plain shapes, from joint positions, torque and desired angle; no ROS.

The frame (the visualizer's ``frame_id``): x right, z up, the system's fixed point at the
origin, y into the picture (right-handed: the viewer looks along +y). Every angle is a
rotation about +y from +z, clockwise as seen; a point at angle a and distance r from c is
c + r (sin a, 0, cos a) (``_along``, the one map of every picture). The angles are the
ones the models count (core.equations), and a positive torque turns the actuated joint
in the same sense. :func:`system_shapes` draws a system by name, with the sizes of its
physical rows (core.systems).

The IWIP: the pivot at the origin, theta1 > 0 tilts the body towards +x, a positive
torque turns the wheel clockwise (eq. 28, core.model). The sizes are Table 1's
(``IwipParams``):

- ``body``: a cylinder from the pivot to the wheel centre, ``L`` along (sin theta1, 0,
  cos theta1);
- ``wheel``: the uniform disc of inertia ``i2`` and mass ``M`` (radius sqrt(2 i2 / M)) at
  the wheel centre, its axis along y;
- ``spoke``: from the wheel centre to the rim at the world angle theta1 + theta2. theta2
  is the wheel's angle relative to the body (core.model), so the spoke is a mark on the
  wheel: it turns in the picture as the wheel turns in the world;
- ``torque`` and ``torque_head``: the torque arc (below) around the wheel from the body's
  axis;
- ``desired``: the body at theta1d, translucent.

The TORA (docs/class-one.md 3): q1 the cart's position from the spring's rest along +x
[m], q2 the rotor angle from +z; the rotor axis is the cart centre, x = q1 and z = 0, and
the proof mass is at (q1 + e sin q2, e cos q2). The sizes are in units of the eccentricity ``e``
(TORA_PHYSICAL), so that the travel of a few cm shows on a cart of 3 e:

- ``rail`` and ``wall``: fixed lines, the rail under the cart, the wall SPRING_REST e
  left of the cart at q1 = 0;
- ``spring``: a zigzag from the wall to the cart's left face;
- ``cart``: a box centred on the rotor axis;
- ``arm``: from the rotor axis to the proof mass, in front of the cart: the mark that
  turns with q2;
- ``proof_mass``: a disc at the arm's end, its axis along y;
- ``torque`` and ``torque_head``: the torque arc around the rotor axis from the cart's
  vertical (+z);
- ``desired``: the arm at q2d (controller_state's theta1d), translucent.

The acrobot (docs/class-one.md 4): the shoulder at the origin, q1 link 1's angle from the
upward vertical, q2 the elbow (link 2's angle relative to link 1); docs/class-one.md
counts them counter-clockwise as seen from behind the picture (from +y), the same rotation.
The sizes are ACROBOT_PHYSICAL's, drawn in units of ACROBOT_UNIT l1:

- ``link1``: a cylinder from the shoulder to the elbow, ``l1`` at q1;
- ``link2``: from the elbow, 2 ``lc2`` (the uniform rod of docs/class-one.md 4.1: 2 m)
  at the world angle q1 + q2;
- ``torque`` and ``torque_head``: the torque arc around the elbow from link 1's axis
  produced (q1);
- ``desired``: link 2 at the world angle q1 + q2d, translucent.

The torque arc is swept clamp(torque / torque_limit, -1, 1) x TORQUE_SWEEP in the
torque's sense from the axis of the part the motor is fixed to, and ends in an arrowhead.
A part whose inputs are not finite is left out, and so is the torque when it is zero:
``SYSTEM_PARTS`` names every part of each system (``PARTS`` the IWIP's), so that a display
can delete the ones missing.
"""
from dataclasses import dataclass
import math

from .model import IwipParams
from .systems import ClassOneSystem, SYSTEMS
from ..contract.parameters import SYSTEM

TABLE1 = IwipParams()
PARTS = ('body', 'wheel', 'spoke', 'torque', 'torque_head', 'desired')
TORA_PARTS = ('rail', 'wall', 'spring', 'cart', 'arm', 'proof_mass', 'torque', 'torque_head',
              'desired')
ACROBOT_PARTS = ('link1', 'link2', 'torque', 'torque_head', 'desired')
SYSTEM_PARTS = {'iwip': PARTS, 'tora': TORA_PARTS, 'acrobot': ACROBOT_PARTS}
CYLINDER, BOX, LINE, ARROW = 'cylinder', 'box', 'line', 'arrow'
SOLIDS = (CYLINDER, BOX)       # placed by their axis
TORQUE_SWEEP = 1.5 * math.pi   # rad of arc at the torque limit
ARC_STEP = math.pi / 36        # rad between the points of the arc
# Drawing sizes, in the system's unit: the IWIP's wheel radius, the TORA's e, the
# acrobot's ACROBOT_UNIT l1.
BODY_WIDTH = 0.3
WHEEL_THICKNESS = 0.4
LINE_WIDTH = 0.08
ARC_RADIUS = 1.35
HEAD_LENGTH = 0.35
CART_LENGTH = 3.0
CART_SECTION = 1.2             # the cart's height and depth
SPRING_REST = 3.0              # the spring's length at q1 = 0
SPRING_COILS = 8
SPRING_AMPLITUDE = 0.2
ARM_WIDTH = 0.15
MASS_RADIUS = 0.3              # the proof mass's disc: the arc (1.35) clears it
ACROBOT_UNIT = 0.15
# The wheel translucent: it covers most of the body (Table 1: radius 0.031 m, L = 0.044 m).
COLORS = {'body': (0.55, 0.6, 0.7, 1.0), 'wheel': (0.25, 0.25, 0.3, 0.6),
          'spoke': (1.0, 0.85, 0.2, 1.0), 'positive': (0.9, 0.3, 0.2, 1.0),
          'negative': (0.2, 0.5, 0.9, 1.0), 'desired': (0.3, 0.85, 0.4, 0.35),
          'fixed': (0.4, 0.4, 0.4, 1.0), 'spring': (0.75, 0.75, 0.8, 1.0),
          'link': (0.4, 0.45, 0.6, 1.0)}
IDENTITY = (0.0, 0.0, 0.0, 1.0)
ORIGIN = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Shape:
    """
    One part of the picture, one marker: a cylinder, a box, a line or an arrow.

    ``points`` [m]: a cylinder's or a box's axis from end to end, a line's vertices, an
    arrow's tail and tip; ``width`` [m]: a cylinder's diameter, a box's side across its
    axis, a line's width, an arrowhead's diameter; ``color``: (r, g, b, a) in [0, 1].
    """

    part: str
    kind: str
    points: tuple
    width: float
    color: tuple

    def placement(self) -> tuple:
        """Return the marker's (position, orientation quaternion (x, y, z, w), scale)."""
        if self.kind not in SOLIDS:
            head = math.dist(*self.points) if self.kind == ARROW else 0.0
            return (0.0, 0.0, 0.0), IDENTITY, (self.width, self.width, head)
        start, end = self.points
        length = math.dist(start, end)
        centre = tuple((a + b) / 2.0 for a, b in zip(start, end))
        axis = _z_to(tuple((b - a) / length for a, b in zip(start, end))) if length else IDENTITY
        return centre, axis, (self.width, self.width, length)


def _z_to(u: tuple) -> tuple:
    """Return the quaternion (x, y, z, w) of the shortest rotation of +z onto unit ``u``."""
    x, y, z, w = -u[1], u[0], 0.0, 1.0 + u[2]
    norm = math.sqrt(x * x + y * y + w * w)
    if norm < 1e-12:                 # u = -z: half a turn about x
        return 1.0, 0.0, 0.0, 0.0
    return x / norm, y / norm, z, w / norm


def _finite(*values) -> bool:
    return all(v is not None and math.isfinite(v) for v in values)


def _along(angle: float, length: float, origin: tuple = ORIGIN) -> tuple:
    """Return the point ``length`` from ``origin`` at ``angle`` about +y from +z."""
    return origin[0] + length * math.sin(angle), origin[1], origin[2] + length * math.cos(angle)


def wheel_radius(params: IwipParams = TABLE1) -> float:
    """Return the radius of the uniform disc of the wheel's inertia and mass [m]."""
    return math.sqrt(2.0 * params.i2 / params.M)


def system_shapes(system, q1: float, q2: float, torque: float, desired: float,
                  torque_limit: float) -> tuple:
    """
    Return the Shapes of ``system`` at joint positions ``q1``, ``q2``.

    ``system``: a name of core.systems.SYSTEMS or a ClassOneSystem (its physical rows'
    values give the sizes); the ``torque`` [N m] as an arc (full at ``torque_limit``) and
    ``desired`` (controller_state's theta1d: the IWIP's theta1d, the others' q2d) as a
    ghost; None or a non-finite value leaves its parts out. ValueError for another system.
    """
    system_ = system if isinstance(system, ClassOneSystem) else SYSTEMS[SYSTEM.check(system)]
    draw = DRAWINGS[SYSTEM.check(system_.name)]
    return tuple(draw(system_.values(), q1, q2, torque, desired, torque_limit))


def pendulum_shapes(theta1: float, theta2: float, torque: float, theta1d: float,
                    torque_limit: float, params: IwipParams = TABLE1) -> tuple:
    """
    Return the Shapes of the pendulum at ``theta1``, ``theta2`` [rad].

    With the ``torque`` [N m] as an arc (full at ``torque_limit``) and ``theta1d`` [rad]
    as a ghost body; None or a non-finite value leaves its parts out.
    """
    radius = wheel_radius(params)
    shapes = []
    if _finite(theta1):
        centre = _along(theta1, params.L)
        shapes.append(Shape('body', CYLINDER, (ORIGIN, centre), BODY_WIDTH * radius,
                            COLORS['body']))
        half = WHEEL_THICKNESS * radius / 2.0
        shapes.append(Shape('wheel', CYLINDER, ((centre[0], -half, centre[2]),
                                                (centre[0], half, centre[2])),
                            2.0 * radius, COLORS['wheel']))
        front = (centre[0], -half - LINE_WIDTH * radius, centre[2])   # the face to the viewer
        if _finite(theta2):
            shapes.append(Shape('spoke', LINE, (front, _along(theta1 + theta2, radius, front)),
                                LINE_WIDTH * radius, COLORS['spoke']))
        shapes += _torque_arc(theta1, centre, torque, torque_limit, radius)
    if _finite(theta1d):
        shapes.append(Shape('desired', CYLINDER, (ORIGIN, _along(theta1d, params.L)),
                            BODY_WIDTH * radius, COLORS['desired']))
    return tuple(shapes)


def _tora(v: dict, q1: float, q2: float, torque: float, q2d: float,
          torque_limit: float) -> list:
    """Return the TORA's Shapes (the module's docstring), in units of its ``e``."""
    e = v['e']
    half, side, line = CART_LENGTH * e / 2.0, CART_SECTION * e, LINE_WIDTH * e
    wall, floor = -half - SPRING_REST * e, -(side + line) / 2.0
    shapes = [Shape('rail', LINE, ((wall, 0.0, floor), (-wall, 0.0, floor)), line,
                    COLORS['fixed']),
              Shape('wall', LINE, ((wall, 0.0, floor), (wall, 0.0, side)), line,
                    COLORS['fixed'])]
    if not _finite(q1):
        return shapes
    left, n = q1 - half, 2 * SPRING_COILS
    coils = tuple(((wall * (n - i) + left * i) / n, 0.0,
                   SPRING_AMPLITUDE * e * (-1) ** i if 0 < i < n else 0.0) for i in range(n + 1))
    shapes += [Shape('spring', LINE, coils, line, COLORS['spring']),
               Shape('cart', BOX, ((left, 0.0, 0.0), (q1 + half, 0.0, 0.0)), side,
                     COLORS['body'])]
    axis = (q1, -side / 2.0 - ARM_WIDTH * e, 0.0)        # the rotor axis, before the cart
    if _finite(q2):
        mass = _along(q2, e, axis)
        depth = ARM_WIDTH * e / 2.0
        shapes += [Shape('arm', CYLINDER, (axis, mass), ARM_WIDTH * e, COLORS['spoke']),
                   Shape('proof_mass', CYLINDER, ((mass[0], mass[1] - depth, mass[2]),
                                                  (mass[0], mass[1] + depth, mass[2])),
                         2.0 * MASS_RADIUS * e, COLORS['wheel'])]
    shapes += _torque_arc(0.0, axis, torque, torque_limit, e)
    if _finite(q2d):
        shapes.append(Shape('desired', CYLINDER, (axis, _along(q2d, e, axis)), ARM_WIDTH * e,
                            COLORS['desired']))
    return shapes


def _acrobot(v: dict, q1: float, q2: float, torque: float, q2d: float,
             torque_limit: float) -> list:
    """Return the acrobot's Shapes (the module's docstring), in units of ACROBOT_UNIT l1."""
    if not _finite(q1):
        return []
    unit, length = ACROBOT_UNIT * v['l1'], 2.0 * v['lc2']
    elbow = _along(q1, v['l1'])
    shapes = [Shape('link1', CYLINDER, (ORIGIN, elbow), BODY_WIDTH * unit, COLORS['body'])]
    if _finite(q2):
        shapes.append(Shape('link2', CYLINDER, (elbow, _along(q1 + q2, length, elbow)),
                            BODY_WIDTH * unit, COLORS['link']))
    shapes += _torque_arc(q1, elbow, torque, torque_limit, unit)
    if _finite(q2d):
        shapes.append(Shape('desired', CYLINDER, (elbow, _along(q1 + q2d, length, elbow)),
                            BODY_WIDTH * unit, COLORS['desired']))
    return shapes


def _torque_arc(start: float, centre: tuple, torque: float, torque_limit: float,
                unit: float) -> list:
    """
    Return the arc of ``torque`` from ``start`` and its head: none for 0 or a non-finite one.

    The arc sweeps torque / torque_limit (clamped to +-1) of TORQUE_SWEEP.
    """
    if not _finite(torque) or torque == 0.0:
        return []
    sweep = max(-1.0, min(1.0, torque / torque_limit)) * TORQUE_SWEEP
    steps = max(1, math.ceil(abs(sweep) / ARC_STEP))
    arc = ARC_RADIUS * unit
    points = tuple(_along(start + sweep * i / steps, arc, centre) for i in range(steps + 1))
    end = start + sweep
    sense = math.copysign(1.0, sweep)
    tip = tuple(p + HEAD_LENGTH * unit * sense * t
                for p, t in zip(points[-1], (math.cos(end), 0.0, -math.sin(end))))
    color = COLORS['positive' if sweep > 0 else 'negative']
    return [Shape('torque', LINE, points, LINE_WIDTH * unit, color),
            Shape('torque_head', ARROW, (points[-1], tip), 3.0 * LINE_WIDTH * unit, color)]


DRAWINGS = {'iwip': lambda v, *state: pendulum_shapes(*state, IwipParams(**v)),
            'tora': _tora, 'acrobot': _acrobot}
"""Each system's drawing: (its physical values, q1, q2, torque, desired, limit) -> Shapes."""


def answering_signals(states, timeout_ns: int, newest_ns: int) -> tuple:
    """
    Return (torque, theta1d) of the controller answering, NaN for each if none is.

    ``states``: (stamp_ns, {label: value}) of the latest ``controller_state`` of each
    controller (core.managed.LABELS); the answering one has ``active`` 1, and the newest
    stamp wins. A state stamped more than ``timeout_ns`` before ``newest_ns`` (the newest
    sample seen) does not count: its controller stopped.
    """
    current = [(stamp, values) for stamp, values in states
               if values.get('active') == 1.0 and stamp >= newest_ns - timeout_ns]
    if not current:
        return math.nan, math.nan
    _, values = max(current, key=lambda state: state[0])
    return values.get('torque', math.nan), values.get('theta1d', math.nan)
