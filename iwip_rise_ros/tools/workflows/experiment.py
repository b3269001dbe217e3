"""
``iwip experiment``: the closed loop over the ROS nodes, recorded and reported.

It starts ``bag_recorder``, a controller, ``levant_differentiator`` and ``plant`` as
separate processes (or one ``composed --record`` process with ``--composed``) on a private
ROS_DOMAIN_ID, in lockstep, for the scenario's duration; then stops them cleanly, reads the
bag and writes ``DIR/bag/``, ``DIR/metrics.json`` (the keys of ``iwip sim --json``),
``DIR/params.yaml`` and ``DIR/figures/*.png``. ``--visualize`` adds the ``visualizer``
node, watched live in Foxglove or RViz, and records its markers.
"""
from dataclasses import replace
import datetime
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from ..cli import add_run_arguments, class_one_flags, describe_from_args
from ..helpers import progress
from ..helpers.config_files import ros_parameters
from ..helpers.summary import format_table, json_ready, regulation_text
from ...contract.parameters import plausibility_for
from ...contract.stamps import stamp_ns, to_seconds
from ...contract.topics import DIAGNOSTICS, MARKERS
from ...core.presets import KINDS
from ...core.run_description import describe_run, LEVANT_NODE, PLANT_NODE
from ...core.simulation import run_summary
from ...core.systems import loop_parameters, node_table, regulation_summary, SYSTEMS
from ...recording.bag_format import DEFAULT_TOPICS
from ...recording.bag_read import read_bag
from ...recording.provenance import provenance
from ...recording.recorded_metrics import bag_metrics, ground_truth_columns

NODE_MODULES = {
    'plant': 'iwip_rise_ros.nodes.plant',
    'levant_differentiator': 'iwip_rise_ros.nodes.differentiator',
    **{kind.node: 'iwip_rise_ros.nodes.controller' for kind in KINDS.values()},
    'bag_recorder': 'iwip_rise_ros.nodes.bag_recorder',
    'composed': 'iwip_rise_ros.nodes.composed',
    'visualizer': 'iwip_rise_ros.nodes.visualizer',
}
STOP_GRACE = 10.0  # s: SIGINT, then SIGTERM, then SIGKILL
LOG_LINES = 8  # last lines of a dead node's log in the error
GRAPH_SETTLE = 1.0  # s between seeing the nodes in the graph and starting the plant
# /clock every 10th sample: each of its readers pays for it every sample (4 s runs 1.4x as
# fast); the nodes' clock then lags by 10 ms at most, far within future_tolerance.
CLOCK_DECIMATION = 10


class ExperimentError(RuntimeError):
    """A node failed to start or died, or the run did not finish (exit code 1)."""


def add_arguments(parser):
    """Declare the flags of ``iwip experiment`` (the run's are those of ``iwip sim``)."""
    add_run_arguments(parser, scenario='noisy')
    parser.add_argument('--params-file', help='a ROS params file applied after the scenario')
    parser.add_argument('--composed', action='store_true',
                        help='plant, differentiator, controller and recorder in one process')
    parser.add_argument('--visualize', action='store_true',
                        help='also run the visualizer (markers for Foxglove or RViz) and '
                        'record its markers')
    parser.add_argument('--system', default='iwip', choices=tuple(SYSTEMS),
                        help='the class-I plant (default iwip; tora and acrobot: their RISE or '
                             'SMC + Levant loop, docs/class-one.md)')
    parser.add_argument('--out', help='output directory (default: a new one under runs/)')
    parser.add_argument('--json', action='store_true', help='print metrics.json')


def node_parameters(run, bag_path, visualize: bool = False) -> dict:
    """
    Parameters of every node of ``run`` (a RunDescription), by node name, ``-p`` applied.

    ``visualize``: the recorder records the visualizer's markers too.
    """
    values = run.values(overrides=False)
    bounds = plausibility_for(float(values[PLANT_NODE]['torque_limit']))
    rate = 1.0 / run.period
    params = {PLANT_NODE: {**values[PLANT_NODE], **_plant_run(1 + visualize, run.estimator),
                           'max_torque': bounds['max_torque']}}
    # With "true" the differentiator runs only in --composed, unread: the Levant defaults.
    levant = run if run.estimator != 'true' else replace(run, estimator='levant')
    params[LEVANT_NODE] = {'use_sim_time': True, 'method': levant.estimator, **bounds,
                           'rate': rate, **levant.values(overrides=False)[LEVANT_NODE]}
    params[run.controller_node] = {'use_sim_time': True, 'rate': rate,
                                   **values[run.controller_node], **bounds}
    params['bag_recorder'] = _recorder(bag_path, visualize)
    return run.apply_overrides(params)


def check_params_file(path, system: str = 'iwip') -> dict:
    """
    Load a ROS params file safely and check it against the nodes' tables; return it.

    Raises ValueError with one line: a missing file, malformed YAML, an unsafe tag (no
    Python objects: ``yaml.safe_load``), a layout other than ``node: {ros__parameters:
    {...}}``, or a value a node would refuse (on its ``system``, else ``system``). Checked
    before any node starts, so that a bad file is not first found out by the nodes (or
    ignored).
    """
    import yaml
    from ...contract.parameters import NODE_TABLES
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ValueError(f'--params-file {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        at = f' at line {where.line + 1}' if where is not None else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ValueError(f'--params-file {path}: not valid safe YAML{at}: {problem}') from None
    if not isinstance(doc, dict) or not all(
            isinstance(v, dict) and isinstance(v.get('ros__parameters'), dict)
            for v in doc.values()):
        raise ValueError(f'--params-file {path}: expected node: {{ros__parameters: {{...}}}}')
    for node, body in doc.items():
        node = str(node).strip('/')
        if node in NODE_TABLES:
            values = dict(body['ros__parameters'])
            values.pop('use_sim_time', None)
            if values.get('system', system) != system:
                raise ValueError(f'--params-file {path}: {node} is for the system '
                                 f'{values["system"]!r}; this run is the {system}\'s '
                                 '(--system)')
            try:
                node_table(node, system).check(values)
            except ValueError as exc:
                raise ValueError(f'--params-file {path}: {exc}') from None
    return doc


def write_params(path: Path, params: dict):
    """Write ``params`` as a ROS 2 params file."""
    import yaml
    doc = {node: ros_parameters(values) for node, values in params.items()}
    path.write_text(yaml.safe_dump(doc, sort_keys=True))


class Launch:
    """Child node processes sharing one environment; stopped in reverse start order."""

    def __init__(self, env: dict, log_dir: Path):
        """Start nothing yet; logs go to ``log_dir``."""
        self.env = env
        self.log_dir = log_dir
        self.procs = []

    def start(self, label: str, module: str, args: list):
        """Start ``python -m module args`` as ``label``."""
        log = open(self.log_dir / f'{label}.log', 'w')
        proc = subprocess.Popen([sys.executable, '-m', module, *args], env=self.env,
                                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self.procs.append((label, proc, log))
        return proc

    def dead(self) -> list:
        """Return the labels of children that have exited, with their exit codes."""
        return [(label, proc.returncode) for label, proc, _ in self.procs
                if proc.poll() is not None]

    def log_tail(self, label: str, lines: int = LOG_LINES) -> str:
        """Return the last lines a child wrote, indented, under a line naming the log."""
        path = self.log_dir / f'{label}.log'
        text = path.read_text(errors='replace').strip().splitlines()[-lines:]
        return f'last lines of {path}:\n' + '\n'.join('  ' + line for line in text)

    def check(self, ignore=()):
        """Raise ExperimentError naming the first child (not in ``ignore``) that exited."""
        for label, code in self.dead():
            if label not in ignore:
                raise ExperimentError(f'node {label} exited with code {code}; '
                                      f'{self.log_tail(label)}')

    def stop(self):
        """
        SIGINT every child still running (recorder last), escalating on timeouts.

        A second Ctrl-C during the stop is ignored: the children are stopped in any case.
        """
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            self._stop()
        finally:
            signal.signal(signal.SIGINT, previous)

    def _stop(self):
        for label, proc, log in reversed(self.procs):
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
                if proc.poll() is not None:
                    break
                proc.send_signal(sig)
                try:
                    proc.wait(STOP_GRACE)
                except subprocess.TimeoutExpired:
                    continue
            log.close()


class Monitor:
    """The run's watcher in this process: ``fallen``, ``/clock`` and ``/diagnostics``."""

    def __init__(self, domain_id: int):
        """Join ``domain_id`` in a session of its own."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Bool
        from ..helpers.ros_session import RosSession
        # Ctrl-C stays Python's KeyboardInterrupt: run_experiment's finally stops the nodes.
        self.session = RosSession('experiment_monitor', domain_id=domain_id, signals=False)
        self.node = self.session.node
        self.fell = False
        self.sim_time = 0.0
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(Bool, 'fallen', self._on_fallen, latched)
        self.node.create_subscription(
            Clock, '/clock', self._on_clock,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.diagnostics = {}          # node -> the last status it published
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS.name,
                                      self._on_diagnostics, DIAGNOSTICS.depth)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = {
                'level': int.from_bytes(status.level, 'little')
                if isinstance(status.level, bytes) else int(status.level),
                'message': status.message, 'values': {v.key: v.value for v in status.values}}

    def _on_fallen(self, msg):
        self.fell = self.fell or bool(msg.data)

    def _on_clock(self, msg):
        self.sim_time = to_seconds(stamp_ns(msg.clock))

    def spin(self, seconds: float):
        """Handle the messages that arrive within ``seconds``."""
        self.session.spin_once(seconds)

    def wait_for_graph(self, topics, seconds: float, check=lambda: None) -> bool:
        """Wait until every topic shows a publisher and a bag_recorder subscription."""
        def ready():
            check()
            return all(self.node.count_publishers(t) and any(
                i.node_name == 'bag_recorder'
                for i in self.node.get_subscriptions_info_by_topic(t)) for t in topics)
        return self.session.spin_until(ready, seconds)

    def close(self):
        """Leave the domain."""
        self.session.close()


def run_experiment(out, run=None, composed=False, params_file=None, show_progress=True,
                   visualize=False, **flags) -> dict:
    """
    Run one recorded experiment into directory ``out``; return the summary dict.

    ``run`` is a RunDescription, else ``describe_run(**flags)`` (scenario default noisy);
    ``visualize`` runs the visualizer too, its markers recorded.
    A node that exits early raises ExperimentError at once, with the end of its log.
    """
    if run is None:
        run = describe_run(**{'scenario_name': 'noisy', **flags})
    out = _prepare(out, params_file)
    params = node_parameters(run, out / 'bag', visualize)
    data, fell, diagnostics = _run_loop(out, params, run.kind, run.estimator,
                                        run.scene.duration, composed, params_file, visualize,
                                        show_progress)
    summary = run_summary(ground_truth_columns(data), bag_metrics(data), fell, run.kind,
                          run.estimator, run.scene.duration, run.period)
    summary.update(preset=run.preset, scenario=run.scenario, messages=data.counts,
                   provenance=provenance(), diagnostics=diagnostics)
    return _finish(out, data, summary, f'{run.preset}, {run.estimator}')


def run_class_one_experiment(out, system: str, kind: str = 'rise', estimator: str = 'levant',
                             duration: float = 10.0, period: float = 1e-3, noise_std=None,
                             seed: int = 0, actuation_delay: int = 0, preset: str = None,
                             overrides=(), composed=False, params_file=None,
                             show_progress=True, visualize=False) -> dict:
    """
    Run the route-A loop of the TORA or the acrobot over the nodes into ``out``.

    The nodes' parameters are core.systems.loop_parameters' (``overrides``: (node or '',
    name, value) triples); the summary holds core.systems.regulation_summary's figures.
    ``visualize`` runs the visualizer of the system too, its markers recorded.
    """
    system_ = SYSTEMS[system]
    values = loop_parameters(system_, kind, estimator, duration, period, noise_std, seed,
                             None, actuation_delay, preset, overrides)
    out = _prepare(out, params_file, system)
    controller = KINDS[kind].node
    params = {PLANT_NODE: {**values[PLANT_NODE], **_plant_run(1 + visualize, estimator)},
              controller: {'use_sim_time': True, **values[controller]},
              'bag_recorder': _recorder(out / 'bag', visualize)}
    if visualize:
        params['visualizer'] = {'use_sim_time': True, 'system': system}
    # With "true" the differentiator runs only in --composed, unread: on the same system.
    params[LEVANT_NODE] = {'use_sim_time': True, 'system': system,
                           **values.get(LEVANT_NODE, {})}
    data, fell, diagnostics = _run_loop(out, params, kind, estimator, duration, composed,
                                        params_file, visualize, show_progress)
    preset = preset or system_.regulation.presets[kind]
    summary = {'system': system, 'controller': kind, 'preset': preset, 'estimator': estimator,
               'joints': list(system_.joints), 'duration': duration, 'period': period,
               **regulation_summary(ground_truth_columns(data), period, fell),
               'messages': data.counts, 'provenance': provenance(), 'diagnostics': diagnostics}
    return _finish(out, data, summary, f'{system} {preset}, {estimator}')


def _prepare(out, params_file, system: str = 'iwip') -> Path:
    """Check the params file and the output directory; make its logs/; return it."""
    if params_file:
        check_params_file(params_file, system)
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise ValueError(f'{out} exists and is not empty; choose a new --out')
    (out / 'logs').mkdir(parents=True, exist_ok=True)
    return out


def _plant_run(readers: int, estimator: str) -> dict:
    """Return the plant parameters of a recorded lockstep run that ends by itself."""
    # Sample 0 waits for the recorder's ground truth reader (and the visualizer's).
    return {'mode': 'lockstep', 'exit_when_done': True, 'clock_decimation': CLOCK_DECIMATION,
            'ground_truth_subscribers': readers, 'pendulum_rate_sensor': estimator == 'true'}


def _recorder(bag_path, visualize: bool) -> dict:
    """Return the recorder's parameters: the default topics, the markers with ``visualize``."""
    markers = [f'{MARKERS.name}:{MARKERS.msg_type}'] if visualize else []
    return {'use_sim_time': True, 'bag_path': str(bag_path),
            'topics': list(DEFAULT_TOPICS) + markers}


def _finish(out: Path, data, summary: dict, label: str) -> dict:
    """Write metrics.json and the figures of a run; return ``summary``."""
    (out / 'metrics.json').write_text(json.dumps(json_ready(summary), indent=2))
    from ...recording.figures import write_figures
    write_figures(data, out / 'figures', labels=[label])
    return summary


def _run_loop(out: Path, params: dict, kind: str, estimator: str, duration: float,
              composed: bool, params_file, visualize: bool, show_progress: bool) -> tuple:
    """
    Start the nodes of ``params``, run the loop to its end, stop them: (bag, fell, diagnostics).

    ``params`` ({node: values}) is written to ``out/params.yaml`` and given to every node,
    then ``params_file``; the bag is read from ``out/bag``.
    """
    params_path = out / 'params.yaml'
    write_params(params_path, params)
    ros_args = ['--ros-args', '--params-file', str(params_path)]
    if params_file:
        ros_args += ['--params-file', str(Path(params_file).resolve())]
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env['ROS_AUTOMATIC_DISCOVERY_RANGE']
    launch = Launch(env, out / 'logs')
    monitor = Monitor(int(env['ROS_DOMAIN_ID']))
    controller_node = KINDS[kind].node
    remap = []
    if estimator == 'true':
        remap = ['-r', f'{controller_node}:estimated_joint_states:=joint_states']
    wall_limit = 120.0 + 20.0 * duration
    bar = progress.bar(duration, 'experiment', fmt=progress.SIM_SECONDS, show=show_progress)
    try:
        if not composed:
            launch.start('bag_recorder', NODE_MODULES['bag_recorder'], ros_args)
            time.sleep(1.0)
            launch.check()
        if visualize:
            launch.start('visualizer', NODE_MODULES['visualizer'], ros_args)
        if composed:    # the recorder in the loop's process, on its bus (issue 22)
            plant = launch.start('composed', NODE_MODULES['composed'],
                                 ['--controller', kind, '--record'] + ros_args + remap)
        else:
            launch.start(controller_node, NODE_MODULES[controller_node],
                         [kind] + ros_args + remap)
            if estimator != 'true':
                launch.start('levant_differentiator', NODE_MODULES['levant_differentiator'],
                             ros_args)
            # The plant holds sample 0 until the recorder has matched its ground truth; the
            # controller's and differentiator's outputs must reach the recorder from sample 0.
            outputs = ['/effort'] + (['/estimated_joint_states'] if estimator != 'true' else []) \
                + (['/' + MARKERS.name] if visualize else [])
            if not monitor.wait_for_graph(outputs, 30.0, launch.check):
                raise ExperimentError('the controller or differentiator did not come up '
                                      'within 30 s; their logs: ' + str(out / 'logs'))
            time.sleep(GRAPH_SETTLE)
            plant = launch.start('plant', NODE_MODULES['plant'], ros_args)
        start = time.monotonic()
        label = 'composed' if composed else 'plant'
        while plant.poll() is None:
            launch.check(ignore=(label,))
            if time.monotonic() - start > wall_limit:
                raise ExperimentError(f'the run did not finish within {wall_limit:.0f} s')
            bar.update(min(monitor.sim_time, duration) - bar.n)
            monitor.spin(0.2)
        if plant.returncode != 0:
            launch.check()
        bar.update(duration - bar.n)
        monitor.spin(0.5)
    finally:
        bar.close()
        launch.stop()
        monitor.close()
    return read_bag(out / 'bag'), monitor.fell, monitor.diagnostics


def format_diagnostics(diagnostics: dict) -> str:
    """Format the last /diagnostics status of each node, one line a node."""
    lines = ['last diagnostics:' if diagnostics else 'last diagnostics: none received']
    keep = ('sample rate [1/s]', 'dropped', 'age of last input [s]', 'watchdog', 'fallen')
    for name, status in sorted(diagnostics.items()):
        values = ', '.join(f'{k} {status["values"][k]}' for k in keep if k in status['values'])
        lines.append(f'  {name}: {status["message"]}; {values}')
    return '\n'.join(lines)


def _terminate(signum, frame):
    """Turn SIGTERM into SystemExit so that the children are stopped on the way out."""
    raise SystemExit(128 + signum)


def _class_one(args, out) -> dict:
    """``iwip experiment --system tora|acrobot``: its route-A loop over the nodes."""
    flags = class_one_flags(args, 'noisy')
    return run_class_one_experiment(out, args.system, composed=args.composed,
                                    params_file=args.params_file, visualize=args.visualize,
                                    **flags)


def run(args) -> int:
    """Run ``iwip experiment``: 0 on success, 1 on a fall or a failed node."""
    signal.signal(signal.SIGTERM, _terminate)
    out = args.out or Path('runs') / datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    try:
        summary = _class_one(args, out) if args.system != 'iwip' else run_experiment(
            out, describe_from_args(args), args.composed, args.params_file,
            visualize=args.visualize)
    except ExperimentError as exc:
        print(f'iwip experiment: {exc}', file=sys.stderr)
        return 1
    except OSError as exc:      # a read-only or missing output directory, a full disk
        print(f'iwip experiment: cannot write {exc.filename or out}: {exc.strerror or exc}',
              file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(json_ready(summary)))
    elif args.system != 'iwip':
        print(regulation_text(summary))
        print(format_diagnostics(summary['diagnostics']))
        print(f'written: {out}/bag, {out}/metrics.json, {out}/figures/')
    else:
        print(format_table(summary))
        print(format_diagnostics(summary['diagnostics']))
        print(f'written: {out}/bag, {out}/metrics.json, {out}/figures/')
    if summary['fell']:
        print(f"iwip experiment: the {'pendulum' if args.system == 'iwip' else args.system} "
              'fell', file=sys.stderr)
        return 1
    return 0
