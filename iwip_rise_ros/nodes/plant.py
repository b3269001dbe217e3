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

from .messages import DropCounter, to_stamp
from .parameters import ParameterTable, Spec
from .runtime import run_nodes
from ..contract.topics import (CLOCK, DISTURBANCE, EFFORT, FALLEN, GROUND_TRUTH, JOINT_STATES,
                               JOINTS, SUBSCRIPTION_DEPTH)
from ..core.model import IwipParams
from ..core.plant import build_plant

MODES = ('realtime', 'lockstep')
HANDSHAKE_PERIOD = 0.1   # s (wall): sample 0 is repeated this often until it is answered
MAX_LATENCIES = 1_000_000   # latencies kept for the p50/p99 of the final report
_TABLE1 = IwipParams()


def _physical_specs():
    units = {'i1': 'kg m^2', 'i2': 'kg m^2', 'l': 'm', 'L': 'm', 'm': 'kg', 'M': 'kg',
             'g': 'm/s^2'}
    what = {'i1': 'body inertia', 'i2': 'wheel inertia', 'l': 'body centre of mass position',
            'L': 'wheel centre of mass position', 'm': 'body mass', 'M': 'wheel mass',
            'g': 'gravity'}
    return [Spec(name, getattr(_TABLE1, name), f'{what[name]} [{units[name]}], Table 1.',
                 0.0, 100.0, read_only=True) for name in units]


SPECS = _physical_specs() + [
    Spec('theta0', 0.2, 'initial pendulum angle [rad] (paper: 0.2).', -math.pi, math.pi,
         read_only=True),
    Spec('theta1_dot0', 0.0, 'initial pendulum rate [rad/s] (paper: 0).', -100.0, 100.0,
         read_only=True),
    Spec('uncertainty', 0.0, "fraction added to the plant's I0 and m0, scenario 1 "
         '(the controllers keep the nominal values).', -0.9, 10.0, read_only=True),
    Spec('uncertainty_I0', 0.0, "fraction added to uncertainty for the plant's I0 only: "
         'I0 (1 + uncertainty + uncertainty_I0).', -0.9, 10.0, read_only=True),
    Spec('uncertainty_m0', 0.0, "fraction added to uncertainty for the plant's m0 only: "
         'm0 (1 + uncertainty + uncertainty_m0).', -0.9, 10.0, read_only=True),
    Spec('actuation_delay', 0, 'whole control periods between an effort and its torque on '
         'the plant (sim time: exact, deterministic in lockstep).', 0, 1000, read_only=True),
    Spec('noise_std', 0.0, 'Gaussian noise on the measured angles [rad].', 0.0, 1.0,
         read_only=True),
    Spec('encoder_cpr', 0, 'encoder counts per revolution (0: no quantisation).', 0, 1 << 30,
         read_only=True),
    Spec('seed', 0, 'seed of the sensor noise.', 0, 2 ** 31 - 1, read_only=True),
    Spec('sawtooth_amplitude', 0.0, 'pendulum sawtooth disturbance amplitude [N m] '
         '(scenario 2: 0.3).', -100.0, 100.0, read_only=True),
    Spec('sawtooth_start', 4.0, 'sawtooth start [s].', 0.0, 1e9, read_only=True),
    Spec('sawtooth_duration', 3.0, 'sawtooth duration [s].', 0.0, 1e9, read_only=True),
    Spec('sawtooth_period', 1.0, 'sawtooth period [s] (not in the paper).', 1e-6, 1e9,
         read_only=True),
    Spec('sine_offset', 0.0, 'offset of the biased sine disturbance [N m] (scenario 2: 0.15).',
         -100.0, 100.0, read_only=True),
    Spec('sine_amplitude', 0.0, 'sine disturbance amplitude [N m] (scenario 2: 0.1).',
         -100.0, 100.0, read_only=True),
    Spec('sine_omega', 15.0, 'sine disturbance angular frequency [rad/s].', -1e6, 1e6,
         read_only=True),
    Spec('sine_start', 10.0, 'sine disturbance start [s].', 0.0, 1e9, read_only=True),
    Spec('sine_end', 13.0, 'sine disturbance end [s].', 0.0, 1e9, read_only=True),
    Spec('added_mass', 0.0, 'mass added on the body during added_mass_intervals [kg] '
         '(experiment scenario 2; 0: none).', 0.0, 100.0, read_only=True),
    Spec('added_mass_arm', 0.1, 'distance of the added mass from the pivot [m].', 0.0, 10.0,
         read_only=True),
    Spec('added_mass_intervals', (10.5, 16.5, 21.0, 26.0), 'flat [start, end, ...] times [s] '
         'when the mass is on.', read_only=True),
    Spec('torque_limit', 5.0, 'actuator limit: the applied torque is clamped to it [N m].',
         1e-6, 1e4, read_only=True),
    Spec('fall_limit', 1.0, '|theta1| beyond which the pendulum has fallen [rad].', 1e-3,
         math.pi, read_only=True),
    Spec('substeps', 4, 'RK4 substeps per control period.', 1, 1000, read_only=True),
    Spec('rate', 1000.0, 'control rate [Hz]; the period is 1/rate.', 1.0, 1e5, read_only=True),
    Spec('mode', 'realtime', 'realtime: a steady wall timer at rate; lockstep: step when '
         'the effort answering the last sample arrives.', read_only=True, choices=MODES),
    Spec('duration', 0.0, 'stop stepping at this sim time [s] (0: never).', 0.0, 1e9,
         read_only=True),
    Spec('exit_when_done', False, 'shut the process down when duration is reached.',
         read_only=True),
    Spec('clock_decimation', 1, 'publish /clock every this many samples (1: every sample; '
         'more lightens the loop, the clock then lags by up to that many periods).', 1, 1000,
         read_only=True),
    Spec('pendulum_rate_sensor', False, 'publish the true theta1_dot as the pendulum velocity '
         'of joint_states (an ideal rate sensor; the simulation scenarios feed the true '
         'state); off: NaN, the pendulum has no speed sensor.', read_only=True),
    Spec('ground_truth_subscribers', 0, 'hold sample 0 until '
         'ground_truth/joint_states has this many subscribers (a recorder: 1), so that '
         'they miss nothing of the run.', 0, 1000, read_only=True),
    Spec('lockstep_timeout', 1.0, 'lockstep: advance without an answer after this wall '
         'time [s], holding the last torque.', 1e-3, 3600.0),
    Spec('command_timeout', 0.05, 'apply zero torque when the last effort is older than '
         'this (sim time) [s].', 0.0, 3600.0),
]


class PlantNode(Node):
    """Steps the core Plant and publishes measured and true joint states, stamped in sim time."""

    def __init__(self, name: str = 'plant', **kwargs):
        """Declare the parameters, build the plant and start the mode's timers."""
        super().__init__(name, **kwargs)
        self.params = ParameterTable(self, SPECS, self._build, self._apply)
        v = self.params.values
        self.plant = build_plant(v)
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
        self.get_logger().info(
            f"{v['mode']} at {v['rate']:g} Hz from theta1 = {v['theta0']:g} rad")

    @staticmethod
    def _build(v: dict) -> dict:
        build_plant(v)
        return {'lockstep': v['lockstep_timeout'], 'command': v['command_timeout']}

    def _apply(self, timeouts: dict):
        self.timeouts = timeouts

    def _on_effort(self, msg: Float64):
        value = msg.data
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
