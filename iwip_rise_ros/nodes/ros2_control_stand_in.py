"""
ros2_control in front of the simulated plant, as a real pendulum has it (issue 21).

It plays ``joint_state_broadcaster`` and an ``effort_controllers/JointGroupEffortController``
of the wheel, for the tests and for trying ``launch/hardware.launch.py`` without hardware:

- it republishes the plant's measured joint states (the plant's ``joint_states`` remapped
  to ``plant/joint_states``) on ``/joint_states``, with SystemDefaultsQoS as the
  broadcaster does;
- it takes ``std_msgs/Float64MultiArray`` commands on ``/effort_controller/commands``,
  drops one that is not one finite value and holds the last one for ever, as the forward
  controller does, writing it to the plant (``plant/effort``) after every sample; before
  the first command it writes nothing.

    python -m iwip_rise_ros.nodes.ros2_control_stand_in
    ros2 run iwip_rise_ros plant --ros-args -r joint_states:=plant/joint_states \
        -r effort:=plant/effort -p unactuated_joint:=... -p actuated_joint:=...
"""
import math

from rclpy.node import Node
from rclpy.qos import qos_profile_system_default
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from .runtime import run_nodes
from ..contract.topics import DATA_DEPTH, SUBSCRIPTION_DEPTH

BROADCAST = '/joint_states'
COMMANDS = '/effort_controller/commands'
PLANT_STATES, PLANT_EFFORT = 'plant/joint_states', 'plant/effort'


class Ros2ControlStandIn(Node):
    """joint_state_broadcaster plus a JointGroupEffortController of one joint."""

    def __init__(self, name: str = 'ros2_control_stand_in', **kwargs):
        """Subscribe the plant's samples and the commands; publish as ros2_control does."""
        super().__init__(name, **kwargs)
        self.held = None        # the last command: the torque written to the plant
        self.broadcast = self.create_publisher(JointState, BROADCAST,
                                               qos_profile_system_default)
        self.write = self.create_publisher(Float64, PLANT_EFFORT, DATA_DEPTH)
        self.create_subscription(JointState, PLANT_STATES, self._on_sample, SUBSCRIPTION_DEPTH,
                                 raw=True)     # passed on as it came: CDR bytes
        self.create_subscription(Float64MultiArray, COMMANDS, self._on_command,
                                 qos_profile_system_default)
        self.get_logger().info(f'{PLANT_STATES} -> {BROADCAST}; {COMMANDS} -> {PLANT_EFFORT}, '
                               'holding the last command')

    def _on_sample(self, raw: bytes):
        self.broadcast.publish(raw)
        if self.held is not None:
            self.write.publish(Float64(data=self.held))

    def _on_command(self, msg: Float64MultiArray):
        if len(msg.data) != 1 or not math.isfinite(msg.data[0]):
            self.get_logger().error(f'dropped command {list(msg.data)!r}: expected one finite '
                                    'value', throttle_duration_sec=1.0)
            return
        self.held = float(msg.data[0])


def main(args=None) -> int:
    """Run the stand-in (``python -m iwip_rise_ros.nodes.ros2_control_stand_in``)."""
    return run_nodes([Ros2ControlStandIn], args)


if __name__ == '__main__':
    raise SystemExit(main())
