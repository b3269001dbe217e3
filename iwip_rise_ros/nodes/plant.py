"""
The ``plant`` node: the simulated IWIP (core ``Plant``, eq. 28) as the loop's clock source.

Or another class-I system (parameter ``system``: the TORA, the acrobot, eq. 2).

Time starts once the loop answers sample 0 (repeated until then); the handshake, the
answer matching and the lockstep timeout are :class:`~iwip_rise_ros.contract.lockstep.
Handshake`. Modes (parameter ``mode``): ``realtime`` steps the plant on absolute
deadlines of the steady clock at ``rate`` (core ``DeadlineSchedule``; the executor loop
of nodes/runtime.py sleeps to them), reports the steps' lateness every
``timing_report_period`` and warns about steps more than one period late; ``lockstep``
steps it when the effort answering the last sample arrives, or after
``lockstep_timeout`` wall seconds holding the last torque, and not further ahead of a
recorder than its acknowledgements on ``recorded`` allow (``Handshake``: no lost
messages in a bag). The topic contract is in :mod:`iwip_rise_ros.contract.topics`.
"""
import math
import time

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Header

from .diagnostics import Diagnostics
from .local_bus import OnBus
from .messages import DropCounter, to_stamp
from .parameters import for_system, ParameterTable
from .runtime import run_nodes
from ..contract.joint_state_cdr import encode
from ..contract.lockstep import (ADVANCE, Handshake, LAGGING, OFFER, RECORDED, REPEAT, START,
                                 TIMEOUT)
from ..contract.parameters import check_joint_names, PLANT
from ..contract.stamps import stamp_ns
from ..contract.topics import (CLOCK, DISTURBANCE, EFFORT, FALLEN, GROUND_TRUTH, JOINT_STATES,
                               SUBSCRIPTION_DEPTH, SYSTEM_JOINTS)
from ..core.plant import plant_from_parameters
from ..core.realtime import DeadlineSchedule, Histogram, MS, TimingMonitor

EXIT_ACK_TIMEOUT = 5.0  # s (wall): exit_when_done waits this long for the readers' acks
HANDSHAKE_PERIOD = 0.1   # s (wall): sample 0 is repeated this often until it is answered


class PlantNode(OnBus, Node):
    """Steps the core Plant and publishes measured and true joint states, stamped in sim time."""

    def __init__(self, name: str = 'plant', **kwargs):
        """Declare the parameters, build the plant, offer sample 0 on a wait timer."""
        super().__init__(name, **kwargs)
        self.params = ParameterTable(self, for_system(self, PLANT), self._build, self._apply)
        v = self.params.values
        self.plant = plant_from_parameters(v)
        self.period_ns = int(round(1e9 / v['rate']))
        self.period = self.period_ns * 1e-9
        self.lockstep = v['mode'] == 'lockstep'
        self.rate_sensor = v['pendulum_rate_sensor']
        self.joints = (v['unactuated_joint'], v['actuated_joint'])   # of joint_states
        self.truth_joints = SYSTEM_JOINTS[v['system']]     # of ground_truth/joint_states
        # Realtime: /clock, ground truth and disturbance wait until the answer (off the
        # loop's critical path); lockstep has no idle time to move them into.
        self.defer = v['defer_outputs'] and not self.lockstep
        self.timeouts = self.params.current
        self.handshake = Handshake(v['ground_truth_subscribers'], self.timeouts['lockstep'],
                                   self.lockstep, recorder_timeout=self.timeouts['recorder'])
        self.drops = DropCounter(self)
        self.latency = Histogram()    # wall ns from a sample to the next effort
        self.schedule = None          # realtime, once started: DeadlineSchedule
        self.timing = None            # realtime, once started: TimingMonitor
        self.sample = None            # (joint_states, clock) of the last sample
        self.pending = ()             # deferred messages of the last sample: (publisher, msg)
        self.done = False
        self.timeouts_hit = 0
        self.reported_fall = False
        self.clock_pub = self.create_publisher(ClockMsg, CLOCK.name, CLOCK.depth)
        self.js_pub = self.create_publisher(JointState, JOINT_STATES.name, JOINT_STATES.depth)
        self.truth_pub = self.create_publisher(JointState, GROUND_TRUTH.name, GROUND_TRUTH.depth)
        self.dist_pub = self.create_publisher(Float64, DISTURBANCE.name, DISTURBANCE.depth)
        latched = QoSProfile(depth=FALLEN.depth, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.fallen_pub = self.create_publisher(Bool, FALLEN.name, latched)
        self.create_subscription(Float64, EFFORT.name, self._on_effort, SUBSCRIPTION_DEPTH)
        if self.lockstep:
            self.create_subscription(Header, RECORDED.name, self._on_recorded, RECORDED.depth)
        self.fallen_pub.publish(Bool(data=False))
        self.started_at = time.monotonic()
        self.timer = self.create_timer(min(HANDSHAKE_PERIOD, self.timeouts['lockstep'] / 4),
                                       self._on_wait_timer,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diagnostics = Diagnostics(self, self._report, self.drops)
        self.get_logger().info(
            f"{v['system']}: {v['mode']} at {v['rate']:g} Hz from q1 = {v['theta0']:g}")

    @staticmethod
    def _build(v: dict) -> dict:
        check_joint_names(v['unactuated_joint'], v['actuated_joint'])
        plant_from_parameters(v)
        return {'lockstep': v['lockstep_timeout'], 'command': v['command_timeout'],
                'recorder': v['recorder_timeout']}

    def _apply(self, timeouts: dict):
        self.timeouts = timeouts
        self.handshake.timeout = timeouts['lockstep']
        self.handshake.recorder_timeout = timeouts['recorder']

    def _subscribers(self) -> int:
        return self.truth_pub.get_subscription_count()

    # --- events -------------------------------------------------------------------------

    def _report(self):
        """Diagnostics: mode, fallen, missed periods, lockstep timeouts, watchdog."""
        shake = self.handshake
        stale = shake.started and shake.torque_k is not None and shake.torque != 0.0 and \
            shake.command(shake.k, self.period, self.timeouts['command']) == 0.0
        fallen = self.plant.fallen
        level = 'error' if fallen else 'warn' if stale else 'ok'
        mode = 'lockstep' if self.lockstep else 'realtime'
        missed = self.timing.missed if self.timing is not None else 0
        return level, f'{mode}, k = {shake.k}{", fallen" if fallen else ""}', {
            'fallen': str(fallen), 'missed periods': str(missed),
            'lockstep timeouts': str(self.timeouts_hit),
            'watchdog': 'stale effort: zero torque' if stale else 'ok'}

    def _on_effort(self, msg: Float64):
        value = msg.data
        self.diagnostics.sample()
        if not math.isfinite(value):
            self.drops.drop('effort', f'non-finite value {value!r}')
            return
        limit = self.params.values['max_torque']
        if abs(value) > limit:
            self.drops.drop('effort', f'implausible torque: |{value:.3g}| N m > max_torque '
                            f'{limit:g}')
            return
        shake = self.handshake
        action, latency = shake.effort(value, time.monotonic(),
                                       0 if shake.started else self._subscribers())
        if latency is not None:
            self.latency.add(int(latency * 1e9))
        self._flush()
        if action == START:
            self._start()
        elif action == ADVANCE:
            self._advance()

    def _on_recorded(self, msg: Header):
        k = round(stamp_ns(msg.stamp) / self.period_ns)
        if self.handshake.recorded(msg.frame_id, k, time.monotonic()) == ADVANCE:
            self._advance()

    def _on_wait_timer(self):
        action = self.handshake.poll(time.monotonic(), self._subscribers())
        if action in (OFFER, REPEAT):
            # Sample 0, the same messages each time, until the loop answers it.
            if action == OFFER:
                self.sample = self._measured(0)
            self._publish_sample()
        elif action == START:
            self._start()
        elif action == TIMEOUT:
            self.timeouts_hit += 1
            self.get_logger().warning(f'no effort for sample {self.handshake.k} within '
                                      f'{self.handshake.timeout:g} s; holding the torque',
                                      throttle_duration_sec=1.0)
            self._advance()
        elif action == LAGGING:
            self.get_logger().warning(
                f'recorder {", ".join(self.handshake.lagging)} acknowledged nothing within '
                f'{self.handshake.recorder_timeout:g} s; not waiting for it until it does')
            self._advance()

    def deadline_ns(self):
        """Return the steady-clock time of the next realtime step [ns], or None."""
        return None if self.schedule is None or self.done else self.schedule.deadline_ns

    def on_deadline(self, now_ns: int):
        """Take the realtime step due at ``now_ns`` (called by the runtime's loop)."""
        late, missed = self.schedule.step(now_ns)
        self._advance()
        if missed:
            self.get_logger().warning(
                f'step {self.handshake.k} was {late / MS:.3f} ms late: {missed} periods '
                f'missed ({self.timing.missed + missed} so far)', throttle_duration_sec=1.0)
        report = self.timing.step(now_ns, late, missed)
        if report:
            self.get_logger().info(report)

    # --- stepping -----------------------------------------------------------------------

    def _start(self):
        """Sample 0 is answered: publish its true state; step now (lockstep) or on deadlines."""
        self.started_at = time.monotonic()
        truth, disturbance = self._truth(0)
        self.truth_pub.publish(truth)
        self.dist_pub.publish(disturbance)
        if self.lockstep:
            self._advance()
            return
        self.timer.cancel()
        now = time.monotonic_ns()
        self.schedule = DeadlineSchedule(self.period_ns, now)
        self.timing = TimingMonitor(self.period_ns, now,
                                    int(self.params.values['timing_report_period'] * 1e9))

    def _advance(self):
        """Apply the command over one period and publish the new sample: joint_states first."""
        shake = self.handshake
        if shake.ending:
            self._finish()
            return
        self.plant.step(shake.command(shake.k, self.period, self.timeouts['command']),
                        self.period)
        k = shake.k + 1
        self.sample = js, clock = self._measured(k)
        self.js_pub.publish(js)
        shake.published(k, time.monotonic())
        self._flush()         # the last sample's, if its answer never came
        truth, disturbance = self._truth(k)
        rest = [(self.truth_pub, truth), (self.dist_pub, disturbance)]
        if k % self.params.values['clock_decimation'] == 0:
            rest.insert(0, (self.clock_pub, clock))
        if self.defer:
            self.pending = rest
        else:
            for pub, msg in rest:
                pub.publish(msg)
        self._check_fall()
        duration = self.params.values['duration']
        if duration > 0.0 and k * self.period_ns >= duration * 1e9 - 0.5 * self.period_ns:
            if self.lockstep:      # finish on its answer, once the recorders have it
                shake.ending = True
            else:
                self._finish()

    def _measured(self, k: int) -> tuple:
        """Return (joint_states as CDR bytes, clock) of sample ``k``: the sensor's reading."""
        plant = self.plant
        ns = k * self.period_ns
        theta1_m, theta2_m, wheel_speed_m = plant.measure()
        js = encode(ns, self.joints, (theta1_m, theta2_m),
                    (float(plant.x[1]) if self.rate_sensor else math.nan, wheel_speed_m),
                    (0.0, plant.applied_torque))
        return js, ClockMsg(clock=to_stamp(ns))

    def _truth(self, k: int) -> tuple:
        """Return (ground truth as CDR bytes, disturbance) of sample ``k``."""
        plant = self.plant
        x = plant.x
        truth = encode(k * self.period_ns, self.truth_joints, (float(x[0]), float(x[2])),
                       (float(x[1]), float(x[3])), (0.0, plant.applied_torque))
        return truth, Float64(data=float(plant.disturbance(plant.t)))

    def _publish_sample(self):
        js, clock = self.sample
        self.js_pub.publish(js)
        self.clock_pub.publish(clock)
        self.handshake.published(0, time.monotonic())

    def _flush(self):
        """Publish the deferred messages of the last sample."""
        pending, self.pending = self.pending, ()
        for pub, msg in pending:
            pub.publish(msg)

    def _check_fall(self):
        plant = self.plant
        if plant.fallen and not self.reported_fall:
            self.reported_fall = True
            self.fallen_pub.publish(Bool(data=True))
            self.get_logger().error(f'the pendulum fell (|q1| > {plant.fall_limit:g}) '
                                    f'at t = {plant.t:.3f} s; the state is held')

    def _finish(self):
        self._flush()
        self.done = self.handshake.done = True
        self.timer.cancel()
        k = self.handshake.k
        wall = time.monotonic() - self.started_at
        lat = self.latency
        timing = f'; realtime: {self.timing.summary()}' if self.timing else ''
        missed = self.timing.missed if self.timing else 0
        self.get_logger().info(
            f'done: {k} cycles in {wall:.3f} s wall = {k / wall:.1f} cycles/s; '
            f'latency p50 {lat.percentile(0.5) / MS:.3f} ms p99 '
            f'{lat.percentile(0.99) / MS:.3f} ms; missed periods {missed}; lockstep '
            f'timeouts {self.timeouts_hit}; dropped efforts {self.drops.total}; fallen '
            f'{self.plant.fallen}{timing}')
        if self.params.values['exit_when_done']:
            # Readers still get the last samples: a writer gone takes unacked ones with it.
            deadline = time.monotonic() + EXIT_ACK_TIMEOUT
            unacked = [pub.topic_name for pub in (self.js_pub, self.truth_pub, self.dist_pub)
                       if not pub.wait_for_all_acked(Duration(
                           seconds=max(0.0, deadline - time.monotonic())))]
            if unacked:
                self.get_logger().warning(f'exiting with samples of {", ".join(unacked)} '
                                          f'unacknowledged after {EXIT_ACK_TIMEOUT:g} s')
            self.context.try_shutdown()


def main(args=None) -> int:
    """Run the plant node (``ros2 run iwip_rise_ros plant``)."""
    return run_nodes([PlantNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
