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

from .cli import UsageError
from .config_files import gain_parameters, levant_parameters
from ..contract.parameters import NODE_TABLES
from ..contract.topics import JOINTS
from ..core.controllers import gains_from_dict, RiseController, RiseGains, SmcController
from ..core.controllers import SmcGains
from ..core.differentiators import ESTIMATORS, make_estimator
from ..core.model import LumpedParams, NOMINAL
from ..core.presets import levant_preset
from ..core.simulation import resolve_controller
from ..recording.bag_format import STORAGES
from ..recording.replay import compare, load_measurements, replay, REPRODUCTION_TOLERANCE
from ..recording.replay import write_replay_bag

DIFFERENTIATOR = 'levant_differentiator'
MODEL = ('I0', 'm0', 'i2', 'g')
# Parameters every node has besides its table; with the table's rows that do not change the
# algorithm offline (stamps, plausibility, scheduling, lifecycle), they are skipped.
IGNORED = {'use_sim_time', 'start_type_description_service'}


def add_arguments(parser):
    """Declare the flags of ``iwip replay``."""
    parser.add_argument('bag', help='rosbag2 directory with joint_states')
    parser.add_argument('--out', required=True, help='new output directory')
    parser.add_argument('--controller', choices=('rise', 'smc'))
    parser.add_argument('--preset', help='controller preset (presets.py)')
    parser.add_argument('--estimator', choices=ESTIMATORS, help='default: levant')
    parser.add_argument('--levant-preset', default='standard')
    parser.add_argument('--params-file', help='ROS params file (differentiator, controller)')
    parser.add_argument('-p', dest='overrides', action='append', default=[],
                        metavar='[NODE.]NAME:=VALUE')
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
    import yaml
    sections = _params_file(args.params_file) if args.params_file else {}
    kind = args.controller
    if kind is None and args.preset is None:
        kinds = [k for k in ('rise', 'smc') if f'{k}_controller' in sections]
        kind = kinds[0] if len(kinds) == 1 else None
    kind, _, preset = resolve_controller(kind, args.preset)
    diff = {'method': 'levant', **levant_parameters(levant_preset(args.levant_preset)),
            'use_initial_estimate': False, 'initial_estimate': 0.16}
    ctrl = {**gain_parameters(preset.gains), 'rate': 1.0 / preset.period,
            **{f'model_{n}': float(getattr(NOMINAL, n)) for n in MODEL}}
    layers = {DIFFERENTIATOR: diff, f'{kind}_controller': ctrl}
    for node, values in layers.items():
        for name, value in sections.get(node, {}).items():
            if name in values:
                values[name] = value
            elif name not in IGNORED and name not in NODE_TABLES[node]:
                raise UsageError(f'{args.params_file}: {node} has no parameter {name!r}')
    if args.estimator:
        diff['method'] = args.estimator
    for text in args.overrides:
        if ':=' not in text:
            raise UsageError(f'override {text!r} is not [NODE.]NAME:=VALUE')
        key, raw = text.split(':=', 1)
        node, _, name = key.rpartition('.')
        targets = [v for n, v in layers.items() if name in v and node in ('', n)]
        if not targets:
            raise UsageError(f'unknown parameter {key!r}; the differentiator has '
                             f'{", ".join(diff)}; the {kind} controller has {", ".join(ctrl)}')
        targets[0][name] = yaml.safe_load(raw)
    return kind, diff, ctrl


def build(kind: str, diff: dict, ctrl: dict) -> tuple:
    """Return (estimator, controller, first dt, initial estimate) from parameter values."""
    cls, controller_cls = {'rise': (RiseGains, RiseController),
                           'smc': (SmcGains, SmcController)}[kind]
    gains = gains_from_dict(cls, {k: v for k, v in ctrl.items()
                                  if k not in ('rate',) and not k.startswith('model_')})
    model = LumpedParams(**{n: float(ctrl[f'model_{n}']) for n in MODEL})
    estimator = make_estimator(diff['method'], float(diff['lipschitz']),
                               tuple(float(diff[f'lambda{i}']) for i in range(3)))
    if not float(ctrl['rate']) > 0.0:
        raise UsageError(f'rate must be > 0, got {ctrl["rate"]!r}')
    initial = float(diff['initial_estimate']) if diff['use_initial_estimate'] else None
    return estimator, controller_cls(gains, model), 1.0 / float(ctrl['rate']), initial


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
