"""
The ``visualizer`` node: the class-I system drawn live for RViz2 or Foxglove (core.scene).

Subscribes ``ground_truth/joint_states`` and ``controller_state``, keeping only the latest
message of each (of each controller for ``controller_state``); at ``rate`` (wall time)
publishes a ``visualization_msgs/MarkerArray`` on ``markers`` in ``frame_id``: the
``system`` (the IWIP's body and wheel with a spoke, the TORA's cart and rotor, the
acrobot's links), the answering controller's torque as an arc and its theta1d (the
TORA's and the acrobot's q2d) as a ghost::

    ros2 run iwip_rise_ros visualizer    # then rviz2 -d config/iwip.rviz, or Foxglove
    ros2 run iwip_rise_ros visualizer --ros-args -p system:=tora

The ground truth rather than ``joint_states``: the plant publishes it after the answer to
the sample, off the loop's critical path, and it is the true state, not the measured one
(a real pendulum has none: ``-r ground_truth/joint_states:=joint_states``). Both inputs are
read best-effort, keep-last 1, so that no publisher of the loop keeps or resends a sample
for this node. The plant's ``ground_truth_subscribers`` counts it as a reader: start it
after the recorder, or count it.
"""
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Vector3
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .parameters import for_system, ParameterTable
from .runtime import run_nodes
from ..contract.parameters import check_joint_names, VISUALIZER
from ..contract.stamps import from_seconds, stamp_ns
from ..contract.topics import CONTROLLER_STATE, GROUND_TRUTH, MARKERS, SYSTEM_JOINTS
from ..core.scene import (answering_signals, ARROW, BOX, CYLINDER, LINE, PARTS, SOLIDS,
                          SYSTEM_PARTS, system_shapes)

LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
CONTROLLERS_KEPT = 8    # controller_state senders remembered (the newest), so memory is bounded
MARKER_TYPES = {CYLINDER: Marker.CYLINDER, BOX: Marker.CUBE, LINE: Marker.LINE_STRIP,
                ARROW: Marker.ARROW}


def shapes_of(joints, states, view) -> tuple:
    """
    Return (shapes, stamp) of the latest ``joints`` (a JointState or None) and ``states``.

    ``states``: the latest ``controller_state`` of each controller; ``view``: the node's
    parameters. The stamp is the joint sample's (zero before the first).
    """
    positions = dict(zip(joints.name, joints.position)) if joints is not None else {}
    signals = [(stamp_ns(msg.header.stamp), dict(zip(msg.name, msg.position)))
               for msg in states]
    stamp = joints.header.stamp if joints is not None else Time()
    newest = max([stamp_ns(stamp)] + [ns for ns, _ in signals])
    torque, desired = answering_signals(signals, from_seconds(view.state_timeout), newest)
    # The hardware's names (a remap to joint_states) or the system's (ground truth).
    names = (view.unactuated_joint, view.actuated_joint)
    q1, q2 = (positions.get(name, positions.get(joint, math.nan))
              for name, joint in zip(names, SYSTEM_JOINTS[view.system]))
    return system_shapes(view.system, q1, q2, torque, desired, view.torque_limit), stamp


def _checked(view):
    check_joint_names(view.unactuated_joint, view.actuated_joint)
    return view


def remember_state(states: dict, msg: JointState):
    """Keep ``msg`` as its controller's (header.frame_id) latest; forget the oldest past 8."""
    states[msg.header.frame_id] = msg
    if len(states) > CONTROLLERS_KEPT:     # a sender with a new frame_id each time
        del states[min(states, key=lambda name: stamp_ns(states[name].header.stamp))]


def marker_array(shapes, frame_id: str, stamp: Time, parts: tuple = PARTS) -> MarkerArray:
    """Return the MarkerArray of ``shapes``: each of ``parts`` drawn, or deleted if missing."""
    markers = []
    drawn = {shape.part: shape for shape in shapes}
    for part in parts:
        marker = Marker(ns=part, id=0)
        marker.header.frame_id = frame_id
        marker.header.stamp = stamp
        shape = drawn.get(part)
        if shape is None:
            marker.action = Marker.DELETE
        else:
            position, orientation, scale = shape.placement()
            marker.type = MARKER_TYPES[shape.kind]
            marker.pose.position = Point(**dict(zip('xyz', position)))
            marker.pose.orientation = Quaternion(**dict(zip('xyzw', orientation)))
            marker.scale = Vector3(**dict(zip('xyz', scale)))
            marker.color = ColorRGBA(**dict(zip('rgba', shape.color)))
            if shape.kind not in SOLIDS:
                marker.points = [Point(**dict(zip('xyz', point))) for point in shape.points]
        markers.append(marker)
    return MarkerArray(markers=markers)


class VisualizerNode(Node):
    """Draws the latest ground truth and answering controller on ``markers``."""

    def __init__(self, name: str = 'visualizer', **kwargs):
        """Declare the parameters, subscribe the inputs, publish on a steady-clock timer."""
        super().__init__(name, **kwargs)
        # Nothing to apply: each frame reads params.view.
        self.params = ParameterTable(self, for_system(self, VISUALIZER), _checked,
                                     lambda view: None, typed=True)
        view = self.params.view
        self.joints = None      # the latest ground_truth/joint_states
        self.states = {}        # controller (header.frame_id) -> its latest controller_state
        self.pub = self.create_publisher(MarkerArray, MARKERS.name, MARKERS.depth)
        self.create_subscription(JointState, GROUND_TRUTH.name, self._on_joints, LATEST)
        self.create_subscription(JointState, CONTROLLER_STATE.name, self._on_state, LATEST)
        self.create_timer(1.0 / view.rate, self._draw,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'drawing the {view.system} of {GROUND_TRUTH.name} on '
                               f'{self.pub.topic_name} at {view.rate:g} Hz in frame '
                               f'{view.frame_id}')

    def _on_joints(self, msg: JointState):
        self.joints = msg

    def _on_state(self, msg: JointState):
        remember_state(self.states, msg)

    def _draw(self):
        view = self.params.view
        shapes, stamp = shapes_of(self.joints, self.states.values(), view)
        self.pub.publish(marker_array(shapes, view.frame_id, stamp, SYSTEM_PARTS[view.system]))


def main(args=None) -> int:
    """Run the visualizer node (``ros2 run iwip_rise_ros visualizer``)."""
    return run_nodes([VisualizerNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
