"""
Start the IWIP loop: plant, levant_differentiator and a controller (``ros2 launch``).

    ros2 launch iwip_rise_ros loop.launch.py controller:=rise preset:=table2-theta0 \
        scenario:=nominal mode:=realtime record:=false standby:=false duration:=0 \
        system:=iwip

Every node loads its defaults from ``config/<node>.yaml``; ``preset:=NAME`` adds
``config/preset-NAME.yaml`` to the controller (a preset is for one kind: give the
matching ``controller:=``), ``scenario:=NAME`` adds ``config/scenario-NAME.yaml`` to the
plant, ``mode:=`` sets the plant's mode and ``duration:=`` its length in s of sim time (the
default 0 runs until Ctrl-C; a scenario file's own length is not used). ``record:=true``
starts ``bag_recorder`` (default topics, bag ``rosbag2_<date>`` in the working directory).
``standby:=true`` starts another controller (``STANDBY``: SMC for RISE, RISE for SMC and
adaptive RISE) as a hot standby: it computes on the same estimates, its output remapped to
``standby/effort`` so it does not drive the plant. ``system:=tora`` or ``system:=acrobot``
loads ``config/system-NAME.yaml`` instead of the IWIP's node files (docs/class-one.md): RISE
or SMC, the scenario nominal, a preset of that system (``preset:=tora-smc``).
"""
import os

from ament_index_python.packages import get_package_share_directory
from iwip_rise_ros.contract.parameters import PLANT
from iwip_rise_ros.core.presets import CONTROLLER_PRESETS
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'iwip_rise_ros'
ARGUMENTS = {
    'controller': ('rise', 'rise, smc or adaptive_rise'),
    'preset': ('', 'controller preset: config/preset-NAME.yaml (empty: the node defaults)'),
    'scenario': ('nominal', 'plant scenario: config/scenario-NAME.yaml'),
    'mode': ('realtime', 'plant mode: realtime or lockstep'),
    'record': ('false', 'true: also start bag_recorder'),
    'standby': ('false', 'true: also start the standby controller (STANDBY), output on '
                'standby/effort'),
    'duration': ('0', 'plant: stop after this many s of sim time (0: run until Ctrl-C)'),
    'system': ('iwip', 'the class-I plant: iwip, tora or acrobot (config/system-NAME.yaml)'),
}
CHOICES = {'controller': ('rise', 'smc', 'adaptive_rise'), 'mode': ('realtime', 'lockstep'),
           'record': ('true', 'false'), 'standby': ('true', 'false'),
           'system': ('iwip', 'tora', 'acrobot')}
STANDBY = {'rise': 'smc', 'smc': 'rise', 'adaptive_rise': 'rise'}   # the standby of each


def config(name: str) -> str:
    """Return the installed path of ``config/<name>``."""
    return os.path.join(get_package_share_directory(PACKAGE), 'config', name)


def duration(text: str) -> float:
    """Return the plant's ``duration`` [s] of ``duration:=text``, checked by its parameter row."""
    spec = PLANT['duration']
    try:
        return spec.check(float(text))
    except ValueError:
        raise RuntimeError(f'duration:={text}: give a number of seconds in '
                           f'{spec.range_text()} (0: until Ctrl-C)') from None


def _nodes(context):
    values = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    for name, allowed in CHOICES.items():
        if values[name] not in allowed:
            raise RuntimeError(f'{name}:={values[name]}: choose one of {", ".join(allowed)}')
    length = duration(values['duration'])
    kind, system = values['controller'], values['system']
    other = STANDBY[kind]
    if system == 'iwip':
        def base(node):
            return config(f'{node}.yaml')
        plant_files = [base('plant'), config(f'scenario-{values["scenario"]}.yaml')]
    else:
        if kind == 'adaptive_rise':         # and no standby is: STANDBY
            raise RuntimeError(f'system:={system}: controller rise or smc (the adaptive RISE '
                               "is the IWIP's)")
        if values['scenario'] != 'nominal':
            raise RuntimeError(f"scenario:={values['scenario']}: the IWIP's; not with "
                               f'system:={system}')

        def base(node):
            return config(f'system-{system}.yaml')
        plant_files = [base('plant')]
    controller_files = [base(f'{kind}_controller')]
    if values['preset']:
        preset = CONTROLLER_PRESETS.get(values['preset'])
        if preset is None or (preset.system, preset.kind) != (system, kind):
            what = 'no preset' if preset is None else f'for the {preset.system} {preset.kind}'
            raise RuntimeError(f'preset:={values["preset"]}: {what}; system:={system} '
                               f'controller:={kind} takes one of '
                               + ', '.join(n for n, p in CONTROLLER_PRESETS.items()
                                           if (p.system, p.kind) == (system, kind)))
        controller_files.append(config(f'preset-{values["preset"]}.yaml'))
    nodes = [
        Node(package=PACKAGE, executable='plant', name='plant', output='screen',
             parameters=[*plant_files, {'mode': values['mode'], 'duration': length}]),
        Node(package=PACKAGE, executable='levant_differentiator',
             name='levant_differentiator', output='screen',
             parameters=[base('levant_differentiator')]),
        Node(package=PACKAGE, executable=f'{kind}_controller', name=f'{kind}_controller',
             output='screen', parameters=controller_files),
    ]
    if values['standby'] == 'true':
        nodes.append(Node(package=PACKAGE, executable=f'{other}_controller',
                          name=f'{other}_controller', output='screen',
                          parameters=[base(f'{other}_controller')],
                          remappings=[('effort', 'standby/effort')]))
    if values['record'] == 'true':
        nodes.append(Node(package=PACKAGE, executable='bag_recorder', name='bag_recorder',
                          output='screen', parameters=[{'use_sim_time': True}]))
    return nodes


def generate_launch_description():
    """Declare the arguments; the nodes follow from their values."""
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in ARGUMENTS.items()]
        + [OpaqueFunction(function=_nodes)])
