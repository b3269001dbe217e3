"""
The ``plant`` node: the simulated IWIP (core ``Plant``, eq. 28) as the loop's clock source.

Time starts once the loop answers sample 0 (repeated until then). Modes (parameter
``mode``): ``realtime`` then steps the plant on a steady wall timer at ``rate``;
``lockstep`` steps it when the effort answering the last sample arrives, or after
``lockstep_timeout`` wall seconds holding the last torque. The topic contract is in
:mod:`iwip_rise_ros.contract.topics`.
"""
import math
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from .diagnostics import Diagnostics
from .messages import DropCounter, to_stamp
from .parameters import ParameterTable
from .runtime import run_nodes
from ..contract.parameters import PLANT
from ..contract.topics import (CLOCK, DISTURBANCE, EFFORT, FALLEN, GROUND_TRUTH, JOINT_STATES,
                               JOINTS, SUBSCRIPTION_DEPTH)
from ..core.plant import plant_from_parameters

HANDSHAKE_PERIOD = 0.1   # s (wall): sample 0 is repeated this often until it is answered
MAX_LATENCIES = 1_000_000   # latencies kept for the p50/p99 of the final report


class PlantNode(Node):
    """Steps the core Plant and publishes measured and true joint states, stamped in sim time."""

    def __init__(self, name: str = 'plant', **kwargs):
        """Declare the parameters, build the plant and start the mode's timers."""
        super().__init__(name, **kwargs)
        self.params = ParameterTable(self, PLANT, self._build, self._apply)
        v = self.params.values
        self.plant = plant_from_parameters(v)
        self.period_ns = int(round(1e9 / v['rate']))
        self.period = self.period_ns * 1e-9
        self.lockstep = v['mode'] == 'lockstep'
        self.rate_sensor = v['pendulum_rate_sensor']
        self.timeouts = self.params.current
        self.drops = DropCounter(self)
        self.k = 0                    # index of the last published sample
        self.torque = 0.0             # last finite effort received [N m]
        self.torque_k = None          # sample index at which it arrived
        self.answered = False         # lockstep: the last sample has its answer
        self.started = False          # lockstep: sample 0 answered, subscribers there
        self.done = False
        self.published_at = None      # wall time of the last sample's publication
        self.latencies = []           # wall seconds from a sample to the next effort
        self.missed = 0
        self.timeouts_hit = 0
        self.reported_fall = False
        self.clock_pub = self.create_publisher(ClockMsg, CLOCK.name, CLOCK.depth)
        self.js_pub = self.create_publisher(JointState, JOINT_STATES.name, JOINT_STATES.depth)
        self.truth_pub = self.create_publisher(JointState, GROUND_TRUTH.name, GROUND_TRUTH.depth)
        self.dist_pub = self.create_publisher(Float64, DISTURBANCE.name, DISTURBANCE.depth)
        latched = QoSProfile(depth=FALLEN.depth, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.fallen_pub = self.create_publisher(Bool, FALLEN.name, latched)
        self.create_subscription(Float64, EFFORT.name, self._on_effort, SUBSCRIPTION_DEPTH)
        self.fallen_pub.publish(Bool(data=False))
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.started_at = time.monotonic()
        self.sample = None            # (clock, joint_states) of the last sample published
        self.timer = self.create_timer(min(HANDSHAKE_PERIOD, self.timeouts['lockstep'] / 4),
                                       self._on_wait_timer, clock=self.steady)
        self.tick_timer = None
        self.diagnostics = Diagnostics(self, self._report, self.drops)
        self.get_logger().info(
            f"{v['mode']} at {v['rate']:g} Hz from theta1 = {v['theta0']:g} rad")

    @staticmethod
    def _build(v: dict) -> dict:
        plant_from_parameters(v)
        return {'lockstep': v['lockstep_timeout'], 'command': v['command_timeout']}

    def _apply(self, timeouts: dict):
        self.timeouts = timeouts

    def _report(self):
        """Diagnostics: mode, fallen, missed periods, lockstep timeouts, watchdog."""
        stale = self.started and self.torque_k is not None and self._command() == 0.0 \
            and self.torque != 0.0
        fallen = self.plant.fallen
        level = 'error' if fallen else 'warn' if stale else 'ok'
        mode = 'lockstep' if self.lockstep else 'realtime'
        return level, f'{mode}, k = {self.k}{", fallen" if fallen else ""}', {
            'fallen': str(fallen), 'missed periods': str(self.missed),
            'lockstep timeouts': str(self.timeouts_hit),
            'watchdog': 'stale effort: zero torque' if stale else 'ok'}

    def _on_effort(self, msg: Float64):
        value = msg.data
        self.diagnostics.sample()
        if not math.isfinite(value):
            self.drops.drop('effort', f'non-finite value {value!r}')
            return
        self.torque = value
        self.torque_k = self.k
        if self.published_at is not None and len(self.latencies) < MAX_LATENCIES:
            self.latencies.append(time.monotonic() - self.published_at)
            self.published_at = None
        if self.done:
            return
        if not self.started:
            self._try_start()
        elif self.lockstep and not self.answered:
            self.answered = True
            self._advance()

    def _try_start(self):
        """Start time once sample 0 is answered and the ground truth has its subscribers."""
        wanted = self.params.values['ground_truth_subscribers']
        if self.sample is None or self.torque_k is None or \
                self.truth_pub.get_subscription_count() < wanted:
            return
        self.started = True
        self.started_at = time.monotonic()
        self._publish_truth()
        if self.lockstep:
            self._advance()
        else:
            self.timer.cancel()
            self.next_tick = time.monotonic() + self.period
            self.tick_timer = self.create_timer(self.period, self._on_tick, clock=self.steady)

    def _command(self) -> float:
        """Return the torque to hold over the coming period: zero when the effort is stale."""
        if self.torque_k is None:
            return 0.0
        age = (self.k - self.torque_k) * self.period
        return self.torque if age <= self.timeouts['command'] + 1e-12 else 0.0

    def _advance(self):
        """Apply the command over one period and publish the new sample."""
        self.plant.step(self._command(), self.period)
        self.k += 1
        self._publish_measured()
        self._publish_truth()
        duration = self.params.values['duration']
        if duration > 0.0 and self.k * self.period_ns >= duration * 1e9 - 0.5 * self.period_ns:
            self._finish()

    def _on_wait_timer(self):
        if self.done or self.published_at is None and self.started:
            return
        if not self.started:
            if self.sample is None:
                # Sample 0 goes out once the ground truth's recorders are there.
                if self.truth_pub.get_subscription_count() >= \
                        self.params.values['ground_truth_subscribers']:
                    self._publish_measured()
                return
            self._try_start()
        if not self.started:
            # Handshake: repeat sample 0 (the same messages) until the loop answers it.
            self.published_at = time.monotonic()
            self.js_pub.publish(self.sample[1])
            self.clock_pub.publish(self.sample[0])
        elif time.monotonic() - self.published_at >= self.timeouts['lockstep']:
            self.timeouts_hit += 1
            self.get_logger().warning(f'no effort for sample {self.k} within '
                                      f"{self.timeouts['lockstep']:g} s; holding the torque",
                                      throttle_duration_sec=1.0)
            self._advance()

    def _on_tick(self):
        now = time.monotonic()
        late = int((now - self.next_tick) / self.period)
        if late > 0:
            self.missed += late
            self.next_tick += late * self.period
        self.next_tick += self.period
        if not self.done:
            self._advance()

    def _publish_measured(self):
        """Publish joint_states at t_k, then /clock: the loop's critical path first."""
        plant = self.plant
        stamp = to_stamp(self.k * self.period_ns)
        theta1_m, theta2_m, wheel_speed_m = plant.measure()
        msg = JointState(name=list(JOINTS), position=[theta1_m, theta2_m],
                         velocity=[float(plant.x[1]) if self.rate_sensor else math.nan,
                                   wheel_speed_m],
                         effort=[0.0, plant.applied_torque])
        msg.header.stamp = stamp
        clock = ClockMsg(clock=stamp)
        self.sample = (clock, msg)
        self.answered = False
        self.published_at = time.monotonic()
        self.js_pub.publish(msg)
        if self.k % self.params.values['clock_decimation'] == 0:
            self.clock_pub.publish(clock)

    def _publish_truth(self):
        """Publish the true state and the disturbance at t_k; report a fall once."""
        plant = self.plant
        x = plant.x
        truth = JointState(name=list(JOINTS), position=[float(x[0]), float(x[2])],
                           velocity=[float(x[1]), float(x[3])],
                           effort=[0.0, plant.applied_torque])
        truth.header.stamp = self.sample[1].header.stamp
        self.truth_pub.publish(truth)
        self.dist_pub.publish(Float64(data=float(plant.disturbance(plant.t))))
        if plant.fallen and not self.reported_fall:
            self.reported_fall = True
            self.fallen_pub.publish(Bool(data=True))
            self.get_logger().error(f'the pendulum fell (|theta1| > {plant.fall_limit:g} rad) '
                                    f'at t = {plant.t:.3f} s; the state is held')

    def _finish(self):
        self.done = True
        for timer in (self.timer, self.tick_timer):
            if timer is not None:
                timer.cancel()
        wall = time.monotonic() - self.started_at
        lat = sorted(self.latencies)
        pct = (lambda q: lat[min(len(lat) - 1, int(q * len(lat)))] * 1e3) if lat \
            else (lambda q: math.nan)
        self.get_logger().info(
            f'done: {self.k} cycles in {wall:.3f} s wall = {self.k / wall:.1f} cycles/s; '
            f'latency p50 {pct(0.5):.3f} ms p99 {pct(0.99):.3f} ms; missed periods '
            f'{self.missed}; lockstep timeouts {self.timeouts_hit}; '
            f'dropped efforts {self.drops.total}; fallen {self.plant.fallen}')
        if self.params.values['exit_when_done']:
            self.context.try_shutdown()


def main(args=None) -> int:
    """Run the plant node (``ros2 run iwip_rise_ros plant``)."""
    return run_nodes([PlantNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
