"""
``iwip replay BAG``: re-run a differentiator and a controller offline on recorded data.

Takes the bag's measured ``joint_states`` (ours, or ``ros2 bag record``'s from a real
pendulum: ``--pendulum-joint``/``--wheel-joint`` name its joints), runs any estimator
and controller open-loop on them, as the nodes would have, and compares the estimated
pendulum rate with the ground truth when the bag has it and the torques with the recorded
``effort``. Parameters: the ``--preset`` and ``--levant-preset``, then ``--params-file``
(e.g. the ``params.yaml`` of an ``iwip experiment`` run: its ``levant_differentiator``
and controller sections), then ``-p [NODE.]NAME:=VALUE``. Writes ``OUT/bag/`` (the
replayed ``estimated_joint_states`` and ``effort``) and ``OUT/report.json``; OUT must
not exist, and nothing is left there on error. No ROS needed.
"""
import json
from pathlib import Path
import shutil
import tempfile

from ..cli import add_run_arguments, describe_from_args, UsageError
from ...contract.parameters import NODE_TABLES
from ...contract.topics import JOINTS
from ...core.presets import KINDS
from ...core.run_description import build_controller, build_estimator, LEVANT_NODE
from ...recording.bag_format import STORAGES
from ...recording.replay import compare, load_measurements, replay, REPRODUCTION_TOLERANCE
from ...recording.replay import write_replay_bag

# Parameters every node has besides its table; with the table's rows that do not change the
# algorithm offline (stamps, plausibility, scheduling, lifecycle), they are skipped.
IGNORED = {'use_sim_time', 'start_type_description_service'}


def add_arguments(parser):
    """Declare the flags of ``iwip replay``."""
    parser.add_argument('bag', help='rosbag2 directory with joint_states')
    parser.add_argument('--out', required=True, help='new output directory')
    add_run_arguments(parser, plant=False)
    parser.add_argument('--params-file', help='ROS params file (differentiator, controller)')
    parser.add_argument('--pendulum-joint', default=JOINTS[0],
                        help="the bag's name of the pendulum joint")
    parser.add_argument('--wheel-joint', default=JOINTS[1], help="the bag's name of the wheel")
    parser.add_argument('--topic', default='joint_states', help='measured JointState topic')
    parser.add_argument('--storage', choices=STORAGES, default='mcap')
    parser.add_argument('--json', action='store_true', help='print report.json')


def _params_file(path: str) -> dict:
    import yaml
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(f'cannot read params file {path}: {" ".join(str(exc).split())}')
    if not isinstance(doc, dict):
        raise UsageError(f'{path}: not a params file')
    return {str(k).lstrip('/'): (v or {}).get('ros__parameters', {}) for k, v in doc.items()
            if isinstance(v, dict)}


def resolve_parameters(args) -> tuple:
    """Return (kind, differentiator values, controller values) after file and -p layers."""
    sections = _params_file(args.params_file) if args.params_file else {}
    kind = args.controller
    if kind is None and args.preset is None:
        kinds = [k for k in KINDS if KINDS[k].node in sections]
        kind = kinds[0] if len(kinds) == 1 else None
    run = describe_from_args(args, controller=kind, estimator=args.estimator or 'levant')
    values = run.values(overrides=False)
    layers = {LEVANT_NODE: {'method': run.estimator, **values[LEVANT_NODE]},
              run.controller_node: {**values[run.controller_node], 'rate': 1.0 / run.period}}
    for node, layer in layers.items():
        system = sections.get(node, {}).get('system', 'iwip')
        if system != 'iwip':
            raise UsageError(f'{args.params_file}: {node} is for the {system}; iwip replay '
                             'replays IWIP bags only (docs/class-one.md)')
        for name, value in sections.get(node, {}).items():
            if name in layer:
                layer[name] = value
            elif name not in IGNORED and name not in NODE_TABLES[node]:
                raise UsageError(f'{args.params_file}: {node} has no parameter {name!r}')
    if args.estimator:
        layers[LEVANT_NODE]['method'] = args.estimator
    layers = run.apply_overrides(layers, only_known=True)
    return run.kind, layers[LEVANT_NODE], layers[run.controller_node]


def build(kind: str, diff: dict, ctrl: dict) -> tuple:
    """Return (estimator, controller, first dt, initial estimate) from parameter values."""
    controller = build_controller(kind, {k: v for k, v in ctrl.items() if k != 'rate'})
    estimator = build_estimator(diff['method'], diff)
    if not float(ctrl['rate']) > 0.0:
        raise UsageError(f'rate must be > 0, got {ctrl["rate"]!r}')
    initial = float(diff['initial_estimate']) if diff['use_initial_estimate'] else None
    return estimator, controller, 1.0 / float(ctrl['rate']), initial


def run(args) -> int:
    """Replay, compare, write OUT/bag and OUT/report.json; return the exit code."""
    out = Path(args.out)
    if out.exists():
        raise UsageError(f'{out} exists already; not overwriting it')
    kind, diff, ctrl = resolve_parameters(args)
    try:
        estimator, controller, first_dt, initial = build(kind, diff, ctrl)
    except (TypeError, KeyError) as exc:
        raise UsageError(f'bad parameter value: {exc}') from None
    data, recorded = load_measurements(args.bag, args.pendulum_joint, args.wheel_joint,
                                       args.topic)
    try:
        result = replay(data, estimator, controller, first_dt, initial)
    except ArithmeticError as exc:
        raise UsageError(f'replay diverged: {exc}') from None
    report = {'bag': str(args.bag), 'controller': kind, 'differentiator': diff,
              'controller_parameters': ctrl, 'reproduction_tolerance': REPRODUCTION_TOLERANCE,
              **compare(result, recorded)}
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', dir=out.parent))
    try:
        write_replay_bag(work / 'bag', data, result, args.storage)
        (work / 'report.json').write_text(json.dumps(report, indent=2, sort_keys=True) + '\n')
        work.rename(out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    if args.json:
        print(json.dumps(report, indent=2, sort_keys=True))
    else:
        for key in sorted(k for k, v in report.items() if not isinstance(v, dict)):
            print(f'{key}: {report[key]}')
        print(f'wrote {out}/bag and {out}/report.json')
    return 0
