"""
The pendulum as plain shapes, from its joint angles, torque and desired angle; no ROS.

The frame (the visualizer's ``frame_id``): x right, z up, the pivot at the origin, y into
the picture (right-handed: the viewer looks along +y). Every angle is a rotation about +y,
the one sense in which eq. 28 counts theta1, theta2 and the torque (core.model): theta1 > 0
tilts the body towards +x, clockwise as seen; a positive torque turns the wheel clockwise.
The sizes are Table 1's (``IwipParams``):

- ``body``: a cylinder from the pivot to the wheel centre, ``L`` along (sin theta1, 0,
  cos theta1);
- ``wheel``: the uniform disc of inertia ``i2`` and mass ``M`` (radius sqrt(2 i2 / M)) at
  the wheel centre, its axis along y;
- ``spoke``: from the wheel centre to the rim at the world angle theta1 + theta2. theta2
  is the wheel's angle relative to the body (core.model), so the spoke is a mark on the
  wheel: it turns in the picture as the wheel turns in the world;
- ``torque`` and ``torque_head``: an arc around the wheel from the body's axis, swept
  clamp(torque / torque_limit, -1, 1) x TORQUE_SWEEP in the torque's sense, and its
  arrowhead;
- ``desired``: the body at theta1d, translucent.

A part whose inputs are not finite is left out, and so is the torque when it is zero:
``PARTS`` names every part, so that a display can delete the ones missing.
"""
from dataclasses import dataclass
import math

from .model import IwipParams

TABLE1 = IwipParams()
PARTS = ('body', 'wheel', 'spoke', 'torque', 'torque_head', 'desired')
CYLINDER, LINE, ARROW = 'cylinder', 'line', 'arrow'
TORQUE_SWEEP = 1.5 * math.pi   # rad of arc at the torque limit
ARC_STEP = math.pi / 36        # rad between the points of the arc
# Drawing sizes, in wheel radii.
BODY_WIDTH = 0.3
WHEEL_THICKNESS = 0.4
LINE_WIDTH = 0.08
ARC_RADIUS = 1.35
HEAD_LENGTH = 0.35
# The wheel translucent: it covers most of the body (Table 1: radius 0.031 m, L = 0.044 m).
COLORS = {'body': (0.55, 0.6, 0.7, 1.0), 'wheel': (0.25, 0.25, 0.3, 0.6),
          'spoke': (1.0, 0.85, 0.2, 1.0), 'positive': (0.9, 0.3, 0.2, 1.0),
          'negative': (0.2, 0.5, 0.9, 1.0), 'desired': (0.3, 0.85, 0.4, 0.35)}
IDENTITY = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Shape:
    """
    One part of the picture, one marker: a cylinder, a line or an arrow.

    ``points`` [m]: a cylinder's axis from end to end, a line's vertices, an arrow's tail
    and tip; ``width`` [m]: a cylinder's diameter, a line's width, an arrowhead's
    diameter; ``color``: (r, g, b, a) in [0, 1].
    """

    part: str
    kind: str
    points: tuple
    width: float
    color: tuple

    def placement(self) -> tuple:
        """Return the marker's (position, orientation quaternion (x, y, z, w), scale)."""
        if self.kind != CYLINDER:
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


def _along(angle: float, length: float, origin=(0.0, 0.0, 0.0), y: float = 0.0) -> tuple:
    """Return the point ``length`` from ``origin`` at ``angle`` about +y from +z, at ``y``."""
    return origin[0] + length * math.sin(angle), y, origin[2] + length * math.cos(angle)


def wheel_radius(params: IwipParams = TABLE1) -> float:
    """Return the radius of the uniform disc of the wheel's inertia and mass [m]."""
    return math.sqrt(2.0 * params.i2 / params.M)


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
        shapes.append(Shape('body', CYLINDER, ((0.0, 0.0, 0.0), centre), BODY_WIDTH * radius,
                            COLORS['body']))
        half = WHEEL_THICKNESS * radius / 2.0
        shapes.append(Shape('wheel', CYLINDER, ((centre[0], -half, centre[2]),
                                                (centre[0], half, centre[2])),
                            2.0 * radius, COLORS['wheel']))
        front = -half - LINE_WIDTH * radius      # on the face towards the viewer
        if _finite(theta2):
            shapes.append(Shape('spoke', LINE, ((centre[0], front, centre[2]),
                                                _along(theta1 + theta2, radius, centre, front)),
                                LINE_WIDTH * radius, COLORS['spoke']))
        if _finite(torque) and torque != 0.0:
            shapes += _torque_arc(theta1, centre, torque / torque_limit, radius)
    if _finite(theta1d):
        shapes.append(Shape('desired', CYLINDER, ((0.0, 0.0, 0.0), _along(theta1d, params.L)),
                            BODY_WIDTH * radius, COLORS['desired']))
    return tuple(shapes)


def _torque_arc(theta1: float, centre: tuple, fraction: float, radius: float) -> list:
    """Return the arc of ``fraction`` of the limit (clamped) from the body axis, and its head."""
    sweep = max(-1.0, min(1.0, fraction)) * TORQUE_SWEEP
    steps = max(1, math.ceil(abs(sweep) / ARC_STEP))
    arc = ARC_RADIUS * radius
    points = tuple(_along(theta1 + sweep * i / steps, arc, centre) for i in range(steps + 1))
    end = theta1 + sweep
    sense = math.copysign(1.0, sweep)
    tip = tuple(p + HEAD_LENGTH * radius * sense * t
                for p, t in zip(points[-1], (math.cos(end), 0.0, -math.sin(end))))
    color = COLORS['positive' if sweep > 0 else 'negative']
    return [Shape('torque', LINE, points, LINE_WIDTH * radius, color),
            Shape('torque_head', ARROW, (points[-1], tip), 3.0 * LINE_WIDTH * radius, color)]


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
