"""
The topic contract of the iwip_rise_ros nodes: names, types, QoS, joints, stamps; no ROS import.

Every node, the recorder and the tools take topic names, types and QoS from here. Topics
are relative, so a namespace or remapping moves a whole loop::

    +-------+ joint_states  +-----------------------+ estimated_joint_states +------------+
    | plant |-------------->| levant_differentiator |----------------------->| rise_ or   |
    |       |<--------------------------------------------------------------| smc_       |
    +-------+                        effort (std_msgs/Float64)               | controller |
        |-- ground_truth/joint_states, disturbance, fallen, /clock           +------------+

``plant`` (the clock source; publishes ``/clock`` and stamps everything in sim time):

- publishes ``joint_states`` (sensor_msgs/JointState), names ``[pendulum_joint, wheel_joint]``:
  position = measured [theta1, theta2] after the sensor model (noise, encoder); velocity =
  [NaN, measured wheel speed theta2_dot] (no speed sensor on the pendulum; the true
  theta1_dot with ``pendulum_rate_sensor``, for the simulation scenarios); effort =
  [0, wheel torque applied over the period that ends at this sample] (N m);
- publishes ``ground_truth/joint_states`` (for evaluation only), same names: position =
  true [theta1, theta2], velocity = true [theta1_dot, theta2_dot] (theta2 is the wheel
  angle relative to the body), effort as above;
- publishes ``disturbance`` (std_msgs/Float64, N m): the pendulum disturbance at the sample;
- publishes ``fallen`` (std_msgs/Bool, transient-local, on change): False at start, True
  once |theta1| exceeds ``fall_limit``; the state is then frozen (samples keep coming with
  the held state), and the fall is logged as an error;
- subscribes ``effort`` (std_msgs/Float64, N m, wheel torque); non-finite values are
  dropped, the torque is clamped to ``torque_limit``, and zero is applied when the last
  effort is older than ``command_timeout`` (sim time).

``levant_differentiator`` subscribes ``joint_states`` and publishes
``estimated_joint_states``: pendulum position and velocity estimated (parameter ``method``:
levant, levant-euler, levant-taylor, levant-implicit, finite-difference), wheel position
and speed passed through, effort passed through.

``rise_controller`` and ``smc_controller`` subscribe ``estimated_joint_states`` and publish
``effort``. Swapping controllers means stopping one and starting the other. With
``use_sim_time``, a sample older than ``input_timeout`` on the controller's clock is
dropped and not answered: the controller stops commanding.

Time: the plant is the clock source and ignores ``use_sim_time`` for its own timers
(steady wall clock); the other nodes take dt from the stamps and should run with
``use_sim_time:=true`` (their config files set it). Parameters: every node's defaults
are in ``config/<node>.yaml``, the presets in ``config/preset-*.yaml`` and
``config/levant-*.yaml``, all loadable with ``--ros-args --params-file``.

Stamps and lockstep. Every JointState output carries the ``header.stamp`` of the sample it
was computed from. ``effort`` is a Float64 without a header, so in lockstep the plant
matches efforts to samples by order: the differentiator and the controller answer every
well-formed sample exactly once, in order, and the plant takes the first finite effort
after publishing sample k as the answer to k. A sample repeated with the same stamp is
answered again with the same output (no second update); the plant repeats sample 0 until
its first answer arrives (and, with ``ground_truth_subscribers`` = N, until N subscribers,
e.g. a recorder, match ``ground_truth/joint_states``), so a lockstep run starts
deterministically once the loop is connected. The true state of sample 0 is published
at that start; in realtime mode the deadline schedule starts then too. If no answer comes
within ``lockstep_timeout`` (wall time), the plant advances holding the last torque; an
answer arriving after that timeout is taken for the next sample (one period of delay
until the next timeout). In realtime mode the plant applies, at each tick, the latest
effort received (normally the answer to the previous sample: one period of delay).
The plant's side of these rules is :class:`iwip_rise_ros.contract.lockstep.Handshake`.

Malformed input (NaN or inf where a number is needed, unknown or missing joint names,
mismatched array lengths) and implausible input (beyond the node's ``max_angle``,
``max_velocity``, ``max_wheel_speed`` or ``max_torque``: physical bounds from the model
and the torque limit) is dropped, counted by kind and warned about, at most once a second
per kind, the bad input quoted truncated. The controller never turns such a sample into a
torque; the plant drops an effort beyond ``max_torque`` and clamps one within it.

Stamp rules (``core.admission.StampGate``; every node reading joint states). A sample is
admitted when its stamp is after the last admitted one by at most ``max_stamp_jump``
periods (1/``rate``); the same stamp again is a repeat (answered again, no update). With
``use_sim_time``, a stamp more than ``future_tolerance`` ahead of the node's clock is
rejected whatever came before, so a far-future sample (sec = 2^31 - 1) never becomes the
reference that makes the real ones look backwards (the default 1 s allows for a node that
stalled: it handles queued samples before the queued /clock, 0.6 s behind seen under
load); a stamp further ahead than ``max_stamp_jump`` periods but within the clock is a
resync (a stream resuming after a gap, dt = the gap). Other samples (backwards; without a
clock, also jumping ahead) are rejected, except that ``RUN`` = 10 rejected samples in a
row that are consistent (each after the previous by at most ``max_stamp_jump`` periods)
and, with a clock, no more than that many periods behind it, start the stamps over: a
**restart** (the algorithm reset) only when the clock went back too (a restarted plant or
a replayed bag) or without a clock; otherwise a resync (the stamp they went back below was
junk ahead: 10 samples lost, no reset). Junk cannot move the clock, so one real restart
gives one reset; a stream of plausible junk stamped within ``future_tolerance`` ahead can
still make real samples look backwards, as on any unauthenticated topic (use SROS2).
Without ``use_sim_time`` only the consistency of the run guards restarts. Bursts of
rejected input are logged as a flood (over 200 rejected messages/s on one input); the
counters (``SampleInput.drops.counts``, ``rate``, ``junk_rate``) are node attributes for
diagnostics.

Lost differentiator. The controllers also subscribe ``joint_states`` and run their own
Levant estimator; when ``estimated_joint_states`` lags ``joint_states`` by more than
``estimate_timeout``, that fallback drives the controller (which keeps its state); the
estimates drive it again once they agree with the fallback within
``handback_tolerance`` for ``handback_time``.
"""
from dataclasses import dataclass

JOINTS = ('pendulum_joint', 'wheel_joint')
# Reliable history depth of the data topics: a recorder lagging up to 1 s at 1 kHz loses nothing.
DATA_DEPTH = 1000
# Queue depth of the nodes' own subscriptions (they answer each sample at once).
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
GROUND_TRUTH = Topic('ground_truth/joint_states', 'sensor_msgs/msg/JointState',
                     doc='true state, for evaluation only (plant)')
DISTURBANCE = Topic('disturbance', 'std_msgs/msg/Float64',
                    doc='pendulum disturbance torque [N m] (plant)')
FALLEN = Topic('fallen', 'std_msgs/msg/Bool', depth=1, transient_local=True,
               doc='latched: true once the pendulum fell (plant)')
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock', depth=10, doc='sim time (plant)')

# What a run's bag holds (the recorder's default topics).
RECORDED = (JOINT_STATES, ESTIMATED_JOINT_STATES, EFFORT, GROUND_TRUTH, DISTURBANCE)
