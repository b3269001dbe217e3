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

``rise_controller`` and ``smc_controller`` are lifecycle nodes (rclpy.lifecycle, the
standard ``~/change_state``, ``~/get_state``, ``~/get_available_transitions`` services and
``~/transition_event``). They subscribe ``estimated_joint_states``, ``effort`` and
``controller_state``, and publish ``controller_state`` for every sample and ``effort`` for
the samples they answer. With ``use_sim_time``, a sample older than ``input_timeout`` on
the controller's clock is dropped and not answered: the controller stops commanding.

- ``inactive`` (a standby): tracks the loop. For each sample it runs its law holding the
  torque applied (effort[1] of the sample, the plant's report passed through by the
  differentiator: part of the sample, so deterministic in lockstep), so its state stays
  consistent with the loop; it publishes no effort.
- ``active``: answers the samples stamped at or after its *claim* stamp ``since``.
  ``autostart`` (default true) configures and activates at start; false leaves it
  inactive, a standby.
- ``controller_state`` (sensor_msgs/JointState used as a named vector, like
  control_toolbox's PidState): header.stamp = the sample's stamp, header.frame_id = the
  node's fully qualified name, ``name`` = the signal labels, ``position`` = their values:
  theta1d, e1, then e2 and v_f (RISE) or s and blend (SMC, the blend weight), then
  raw_torque (before the limit), torque, saturated (0/1), applied (the torque the sample
  reports applied, NaN if none), active (1 when this sample was answered), since (the
  claim stamp in seconds, NaN when inactive). r (eqs. 17-21) is not computed: the law
  needs no e2'. ``velocity`` and ``effort`` are empty.

Hand-over (arbitration by the controllers; every sample answered by exactly one):

1. A controller activated while another one answers (``ros2 lifecycle set /smc_controller
   activate``, or ``iwip switch --to smc``, which calls just that and waits for the other
   one to report inactive) does not answer at once: at its next sample k it claims ``since =
   k + HANDOVER_LEAD`` periods and announces it in its ``controller_state``; it answers from
   ``since`` on, its first torque equal to the torque the sample reports applied (bumpless).
   The torque jump at a switch (first torque of the new controller minus last of the old) is
   then the change of the applied torque over the plant's delay, no larger than the old
   controller's own sample-to-sample change: with one period of delay (realtime) it is 0; in
   lockstep the plant pairs efforts with samples by order and may lag one more, so it is one
   sample's change. With ``handover_at`` later than k (``iwip switch --at``), the claim is
   that stamp, whoever answers meanwhile: a deterministic hand-over.
2. The controller answering sees the newer claim and answers the samples before
   ``since`` only; at ``since`` it publishes no effort and deactivates itself. The lead
   (0.1 s at 1 kHz) covers the state message's delivery and a claimer that lags the loop
   (it handles queued samples after a stall: up to 66 ms seen on a loaded 2-core
   machine); in lockstep the plant waits, so the hand-over is exact and, with
   ``handover_at``, deterministic.
3. Conflicts: whenever two controllers answer the same sample (a claim seen late, a crashed
   controller restarted with autostart, a second one started by mistake), the newest claim
   wins ((since, node name) compared; the older one deactivates on the first sample at which
   it sees the other's state marked answered: typically 1-2 periods, at most about twice
   SUBSCRIPTION_DEPTH when it lags the loop by a full queue; a claim not ahead of
   the sample where it was first seen is honoured only once its owner answers, so a claimer
   that stalls cannot open a gap). Torques are never averaged: the plant applies the latest
   effort; one controller always stops. A controller activated with no other claim in sight
   (no ``controller_state`` with a claim within PEER_WINDOW periods) answers at once,
   holding the applied torque; at stamp 0 (a loop's start) it starts as the paper does (v_f
   = 0, e2(0) taken).
4. Failover: an inactive controller with ``failover:=true`` (only it reads ``effort``),
   once it has seen efforts flowing (FAILOVER_ARMING = 1000 of them, past the start-up
   jitter), activates itself at the first sample stamped more than ``failover_timeout``
   (default 3 ms) after the sample it had handled when the last ``effort`` arrived (time
   in sample stamps: sim time, whatever the /clock rate, in realtime as in lockstep), and
   answers from that same sample (no lead): a SIGKILLed active controller costs
   failover_timeout plus the standby's reaction, about 3-5 periods at 1 kHz. A stall of
   the active controller longer than failover_timeout also triggers it; rule 3 then leaves
   the standby in charge (bumpless), never both. Give the role to one standby at a time
   (two would hand a stalling loop back and forth), and on a machine whose stalls exceed
   3 ms (10-15 ms on a loaded 2-core VM) a failover_timeout above them.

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

Diagnostics: every node publishes ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, one
status named after the node) once a second on the steady clock: sample rate, samples,
dropped (by reason: malformed, stale, ...), age of the last input, and its own keys
(controllers: lifecycle state, role, claim, watchdog; plant: fallen, missed periods,
lockstep timeouts, watchdog).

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
CONTROLLER_NODES = ('rise_controller', 'smc_controller')
TRANSITION_EVENTS = tuple(Topic(f'{node}/transition_event', 'lifecycle_msgs/msg/TransitionEvent',
                                doc=f'lifecycle transitions of {node}')
                          for node in CONTROLLER_NODES)
# Hand-over: the claim lead and the window in which a peer's state counts as current
# (periods).
HANDOVER_LEAD = 100
PEER_WINDOW = 150

# What a run's bag holds (the recorder's default topics).
RECORDED = (JOINT_STATES, ESTIMATED_JOINT_STATES, EFFORT, GROUND_TRUTH, DISTURBANCE,
            CONTROLLER_STATE) + TRANSITION_EVENTS
