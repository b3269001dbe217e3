"""
On a real pendulum: levant_differentiator, a controller and command_watchdog (``ros2 launch``).

    ros2 launch iwip_rise_ros hardware.launch.py controller:=rise preset:= \
        unactuated_joint:=pendulum_joint actuated_joint:=wheel_joint \
        pendulum_velocity:=estimate command_topic:=/effort_controller/commands

ros2_control's ``joint_state_broadcaster`` publishes ``/joint_states``, with the URDF's joint
names (``unactuated_joint``, ``actuated_joint``, given to both readers); the controller's
``effort`` goes to ``command_watchdog`` (remapped to ``controller/effort``), which sends it
on as a ``Float64MultiArray`` to ``command_topic`` (a ``JointGroupEffortController``'s
commands) and sends one zero when no command came for its ``command_timeout`` or when it
stops. ``pendulum_velocity:=measured`` passes a rate sensor's theta1_dot on as given. The
nodes run on wall time against the hardware's stamps (``config/hardware.yaml``); every node
loads its defaults from ``config/<node>.yaml`` first, ``preset:=NAME`` adds
``config/preset-NAME.yaml`` to the controller (a preset is for one kind).
"""
import os

from ament_index_python.packages import get_package_share_directory
from iwip_rise_ros.contract.parameters import check_joint_names, JOINT_NAMES
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'iwip_rise_ros'
ARGUMENTS = {
    'controller': ('rise', 'rise, smc or adaptive_rise'),
    'preset': ('', 'controller preset: config/preset-NAME.yaml (empty: the node defaults)'),
    **{spec.name: (spec.default, spec.description) for spec in JOINT_NAMES},
    'pendulum_velocity': ('estimate', 'estimate theta1_dot, or take it as measured'),
    'command_topic': ('/effort_controller/commands',
                      "the effort controller's commands (std_msgs/Float64MultiArray)"),
}
CHOICES = {'controller': ('rise', 'smc', 'adaptive_rise'),
           'pendulum_velocity': ('estimate', 'measured')}
CONTROLLER_EFFORT = 'controller/effort'     # between the controller and the watchdog


def config(name: str) -> str:
    """Return the installed path of ``config/<name>``."""
    return os.path.join(get_package_share_directory(PACKAGE), 'config', name)


def _nodes(context):
    values = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    for name, allowed in CHOICES.items():
        if values[name] not in allowed:
            raise RuntimeError(f'{name}:={values[name]}: choose one of {", ".join(allowed)}')
    try:
        joints = dict(zip(('unactuated_joint', 'actuated_joint'), check_joint_names(
            values['unactuated_joint'], values['actuated_joint'])))
    except ValueError as exc:
        raise RuntimeError(str(exc)) from None
    kind = values['controller']
    controller_files = [config(f'{kind}_controller.yaml')]
    if values['preset']:
        controller_files.append(config(f'preset-{values["preset"]}.yaml'))
    return [
        Node(package=PACKAGE, executable='levant_differentiator',
             name='levant_differentiator', output='screen',
             parameters=[config('levant_differentiator.yaml'), config('hardware.yaml'),
                         {**joints, 'pendulum_velocity': values['pendulum_velocity']}]),
        Node(package=PACKAGE, executable=f'{kind}_controller', name=f'{kind}_controller',
             output='screen', parameters=[*controller_files, config('hardware.yaml'), joints],
             remappings=[('effort', CONTROLLER_EFFORT)]),
        Node(package=PACKAGE, executable='command_watchdog', name='command_watchdog',
             output='screen',
             parameters=[config('command_watchdog.yaml'), config('hardware.yaml')],
             remappings=[('effort', CONTROLLER_EFFORT), ('command', values['command_topic'])]),
    ]


def generate_launch_description():
    """Declare the arguments; the nodes follow from their values."""
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()]
        + [OpaqueFunction(function=_nodes)])
