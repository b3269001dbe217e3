"""
The topic contract of the iwip_rise_ros nodes: names, types, QoS, joints; no ROS import.

Every node, the recorder and the tools take topic names, types and QoS from here. Topics
are relative, so a namespace or remapping moves a whole loop::

    +-------+ joint_states  +-----------------------+ estimated_joint_states +------------+
    | plant |-------------->| levant_differentiator |----------------------->| rise_ or   |
    |       |<--------------------------------------------------------------| smc_       |
    +-------+                        effort (std_msgs/Float64)               | controller |
        |-- ground_truth/joint_states, disturbance, fallen, /clock           +------------+

The rules (what each message holds, lifecycle, hand-over, conflicts, failover, fallback,
stamps and lockstep, diagnostics, bad input) are in ``docs/contract.md``; their code is
:class:`~iwip_rise_ros.contract.handover.Handover`,
:class:`~iwip_rise_ros.contract.estimate_source.EstimateSource`,
:class:`~iwip_rise_ros.contract.lockstep.Handshake`, ``core.admission`` and
``core.managed.ManagedController``.
"""
from dataclasses import dataclass

JOINTS = ('pendulum_joint', 'wheel_joint')
SYSTEM_JOINTS = {'iwip': JOINTS, 'tora': ('cart_joint', 'rotor_joint'),
                 'acrobot': ('shoulder_joint', 'elbow_joint')}
"""(unactuated, actuated) joint names of each class-I system (core.systems)."""


def system_of_joints(names) -> str:
    """
    Return the system whose SYSTEM_JOINTS are both among ``names``; 'iwip' if none is.

    ``ground_truth/joint_states`` carries its system's names, so a recording tells its
    system (a message without names is read in the IWIP's ``JOINTS`` order).
    """
    names = set(names)
    found = [system for system, joints in SYSTEM_JOINTS.items() if names >= set(joints)]
    return found[0] if found else 'iwip'


# Reliable history depth of the data topics: a recorder lagging up to 1 s at 1 kHz loses nothing.
DATA_DEPTH = 1000
# Queue depth of the nodes' own subscriptions: a node that falls behind loses samples
# rather than answering old ones late (with 100, the answers of a controller that lagged
# tens of ms kept the loop's delay that long and the SMC oscillated; with 10 a busy 2-core
# machine loses a few % of the samples instead); a flood is bounded by it.
SUBSCRIPTION_DEPTH = 10


@dataclass(frozen=True)
class Topic:
    """One topic of the contract: name, ROS type name, publisher QoS and what it holds."""

    name: str
    msg_type: str
    depth: int = DATA_DEPTH
    transient_local: bool = False
    doc: str = ''


JOINT_STATES = Topic('joint_states', 'sensor_msgs/msg/JointState',
                     doc='measured joint states (plant)')
ESTIMATED_JOINT_STATES = Topic('estimated_joint_states', 'sensor_msgs/msg/JointState',
                               doc='estimated joint states (differentiator)')
EFFORT = Topic('effort', 'std_msgs/msg/Float64', doc='wheel torque command [N m] (controller)')
COMMAND = Topic('command', 'std_msgs/msg/Float64',
                doc='wheel torque command past the watchdog [N m] (command_watchdog; '
                'Float64MultiArray with output float64_multi_array)')
GROUND_TRUTH = Topic('ground_truth/joint_states', 'sensor_msgs/msg/JointState',
                     doc='true state, for evaluation only (plant)')
DISTURBANCE = Topic('disturbance', 'std_msgs/msg/Float64',
                    doc='pendulum disturbance torque [N m] (plant)')
FALLEN = Topic('fallen', 'std_msgs/msg/Bool', depth=1, transient_local=True,
               doc='latched: true once the pendulum fell (plant)')
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock', depth=10, doc='sim time (plant)')

DIAGNOSTICS = Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', depth=10,
                    doc='every node at 1 Hz: state, sample rate, drops, input age, watchdog')
CONTROLLER_STATE = Topic('controller_state', 'sensor_msgs/msg/JointState',
                         doc="controllers' internal signals per sample, a named vector "
                         '(frame_id: the controller)')
MARKERS = Topic('markers', 'visualization_msgs/msg/MarkerArray', depth=1,
                doc='the pendulum drawn: body, wheel, spoke, torque, desired angle (visualizer)')
# One node a controller kind of core.presets.KINDS, in its order (the contract imports no
# core; test_registries checks the two agree).
CONTROLLER_NODES = ('rise_controller', 'smc_controller', 'adaptive_rise_controller')
TRANSITION_EVENTS = tuple(Topic(f'{node}/transition_event', 'lifecycle_msgs/msg/TransitionEvent',
                                doc=f'lifecycle transitions of {node}')
                          for node in CONTROLLER_NODES)
# Hand-over: the claim lead and the window in which a peer's state counts as current
# (periods).
HANDOVER_LEAD = 100
PEER_WINDOW = 150
# Failover: a standby's no-effort time [s of sample stamps], the default of failover_timeout.
# Above the stalls of an active controller on a busy 2-core machine (10-15 ms; 3 ms turned
# them into false failovers), and what a SIGKILL costs: 20 samples unanswered at 1 kHz.
FAILOVER_TIMEOUT = 0.02

# What a run's bag holds (the recorder's default topics).
RECORDED = (JOINT_STATES, ESTIMATED_JOINT_STATES, EFFORT, GROUND_TRUTH, DISTURBANCE,
            CONTROLLER_STATE) + TRANSITION_EVENTS
