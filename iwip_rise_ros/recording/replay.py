"""
Offline replay of recorded measurements through a differentiator and a controller; no ROS.

``load_measurements`` reads a bag's measured ``joint_states`` (ours or ``ros2 bag
record``'s, joint names mapped by the caller); ``replay`` runs an estimator (eqs. 22-26)
and a controller (eqs. 37-48 or the SMC) open-loop on them exactly as the
``levant_differentiator`` and controller nodes do: dt from the integer-ns stamps, the
first sample only initialises the estimator, a repeated stamp is answered again without
an update. ``compare`` sets the result against what the bag recorded: the estimates
(by stamp), the ground-truth pendulum rate (by stamp) and the effort commands (in order,
repeats merged). ``write_replay_bag`` writes the replayed topics.

Replaying a bag with the parameters it was recorded with reproduces the recorded estimates
and torques to ``REPRODUCTION_TOLERANCE`` (in practice bit for bit: the same float64
operations in the same order).
"""
from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from .bag_format import _one_line, BagError, typestore
from .bag_metadata import finish_bag
from .bag_read import open_reader
from .bag_write import add_topic, open_writer, qos
from ..contract.topics import (EFFORT, ESTIMATED_JOINT_STATES, GROUND_TRUTH, JOINT_STATES,
                               JOINTS, SYSTEM_JOINTS, system_of_joints)

REPRODUCTION_TOLERANCE = 1e-12   # rad, rad/s, N m: replay vs recording, same parameters


@dataclass
class Measurements:
    """Measured samples in stamp order: integer-ns stamps, pendulum angle, wheel state."""

    ns: np.ndarray
    theta1: np.ndarray
    wheel_position: np.ndarray
    wheel_speed: np.ndarray


@dataclass
class Recorded:
    """What the bag recorded besides the measurements (each may be None)."""

    estimates: dict          # stamp ns -> (theta1_hat, theta1_dot_hat)
    truth_rate: dict         # stamp ns -> true theta1_dot
    efforts: list            # effort commands in bag order


@dataclass
class ReplayResult:
    """The replayed estimates and torques, one row a measured sample."""

    ns: np.ndarray
    theta1_hat: np.ndarray
    theta1_dot_hat: np.ndarray
    torque: np.ndarray


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _topic_messages(reader, store, topic: str, msgtype: str) -> list:
    conns = [c for c in reader.connections if c.topic.lstrip('/') == topic.lstrip('/')]
    for conn in conns:
        if conn.msgtype != msgtype:
            raise BagError(f'{reader.path}: topic {conn.topic} has type {conn.msgtype}, '
                           f'expected {msgtype}')
    if not conns:
        return []
    return [(stamp, store.deserialize_cdr(raw, conn.msgtype))
            for conn, stamp, raw in reader.messages(connections=conns)]


def _joint_value(msg, field: str, name: str, k: int, topic: str) -> float:
    values = getattr(msg, field)
    names = list(msg.name)
    if name not in names:
        raise BagError(f'{topic} sample {k}: no joint {name!r} (it has {names}); map the '
                       'joint names with --pendulum-joint/--wheel-joint')
    index = names.index(name)
    if index >= len(values):
        raise BagError(f'{topic} sample {k}: no {field} for joint {name!r}')
    return float(values[index])


def load_measurements(path, pendulum_joint: str = JOINTS[0], wheel_joint: str = JOINTS[1],
                      topic: str = JOINT_STATES.name) -> tuple:
    """
    Read (Measurements, Recorded) from the bag at ``path``.

    The pendulum angle and the wheel position and speed come from ``topic`` under the
    given joint names; the recorded estimates, ground truth and efforts from the package's
    topics when present (joints in the contract's names). Raises BagError (one line) for
    a broken bag, a bag without ``topic``, an unknown joint name or a non-finite value.
    """
    store = typestore()
    reader = open_reader(path)
    try:
        measured = _topic_messages(reader, store, topic, JOINT_STATES.msg_type)
        estimated = _topic_messages(reader, store, ESTIMATED_JOINT_STATES.name,
                                    ESTIMATED_JOINT_STATES.msg_type)
        truth = _topic_messages(reader, store, GROUND_TRUTH.name, GROUND_TRUTH.msg_type)
        efforts = _topic_messages(reader, store, EFFORT.name, EFFORT.msg_type)
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f'{path}: truncated or corrupt bag: {_one_line(exc)}') from None
    finally:
        reader.close()
    if not measured:
        raise BagError(f'{path}: no {topic.lstrip("/")} messages to replay')
    system = system_of_joints((truth or measured)[0][1].name)   # as BagData.system
    if system != 'iwip':
        raise BagError(f'{path}: a {system} run (its ground truth names '
                       f'{", ".join(SYSTEM_JOINTS[system])}); iwip replay re-runs the '
                       "IWIP's loop only")
    measured.sort(key=lambda item: _stamp_ns(item[1]))
    rows = []
    for k, (_, msg) in enumerate(measured):
        row = (_stamp_ns(msg), _joint_value(msg, 'position', pendulum_joint, k, topic),
               _joint_value(msg, 'position', wheel_joint, k, topic),
               _joint_value(msg, 'velocity', wheel_joint, k, topic))
        bad = [what for what, v in zip(('pendulum position', 'wheel position', 'wheel speed'),
                                       row[1:]) if not math.isfinite(v)]
        if bad:
            raise BagError(f'{topic} sample {k} (t = {row[0] * 1e-9:.9f} s): non-finite '
                           f'{bad[0]}')
        rows.append(row)
    ns, theta1, wheel_pos, wheel_speed = (np.array(c) for c in zip(*rows))
    recorded = Recorded(
        {_stamp_ns(m): (m.position[0], m.velocity[0]) for _, m in estimated
         if len(m.position) and len(m.velocity)},
        {_stamp_ns(m): _joint_value(m, 'velocity', JOINTS[0], k, GROUND_TRUTH.name)
         for k, (_, m) in enumerate(truth)},
        [float(m.data) for _, m in efforts])
    return Measurements(ns.astype(np.int64), theta1, wheel_pos, wheel_speed), recorded


def replay(data: Measurements, estimator, controller, first_dt: float,
           initial_estimate: float = None) -> ReplayResult:
    """Run ``estimator`` then ``controller`` on every sample, as the nodes do (open loop)."""
    estimator.reset(initial_estimate)
    controller.reset()
    n = len(data.ns)
    out = np.full((3, n), math.nan)
    last = None
    for k in range(n):
        ns = int(data.ns[k])
        if last is not None and ns == last:
            out[:, k] = out[:, k - 1]            # a repeated sample: the same answer again
            continue
        dt = None if last is None else (ns - last) * 1e-9
        theta1, theta1_dot, _ = estimator.update(float(data.theta1[k]), dt or 1.0)
        torque = controller.step((theta1, theta1_dot, float(data.wheel_position[k]),
                                  float(data.wheel_speed[k])),
                                 dt or first_dt)
        if not all(math.isfinite(v) for v in (theta1, theta1_dot, torque)):
            raise ArithmeticError(f'sample {k}: non-finite output')
        out[:, k] = (theta1, theta1_dot, torque)
        last = ns
    return ReplayResult(data.ns, out[0], out[1], out[2])


def _merged(values) -> list:
    """Drop consecutive repeats (a repeated sample answered twice)."""
    return [v for i, v in enumerate(values) if i == 0 or v != values[i - 1]]


def compare(result: ReplayResult, recorded: Recorded) -> dict:
    """Differences between the replay and the recording, and estimate errors vs truth."""
    report = {'samples': int(len(result.ns)),
              'distinct_samples': int(len(np.unique(result.ns)))}
    firsts = {}
    for k, ns in enumerate(result.ns.tolist()):
        firsts.setdefault(ns, k)
    common = [(firsts[ns], est) for ns, est in recorded.estimates.items() if ns in firsts]
    if common:
        rows = np.array([k for k, _ in common])
        rec = np.array([est for _, est in common])
        report['estimates_compared'] = len(common)
        report['max_abs_theta1_hat_difference'] = float(
            np.max(np.abs(result.theta1_hat[rows] - rec[:, 0])))
        report['max_abs_theta1_dot_hat_difference'] = float(
            np.max(np.abs(result.theta1_dot_hat[rows] - rec[:, 1])))
    truth = [(firsts[ns], v) for ns, v in recorded.truth_rate.items() if ns in firsts]
    if truth:
        rows = np.array([k for k, _ in truth])
        true_rate = np.array([v for _, v in truth])
        report['rms_theta1_dot_error_vs_truth'] = float(
            np.sqrt(np.mean((result.theta1_dot_hat[rows] - true_rate) ** 2)))
        rec_rows = [(k, recorded.estimates[ns][1], v) for ns, v in recorded.truth_rate.items()
                    if ns in firsts and ns in recorded.estimates for k in (firsts[ns],)]
        if rec_rows:
            err = np.array([r - v for _, r, v in rec_rows])
            report['recorded_rms_theta1_dot_error_vs_truth'] = float(np.sqrt(np.mean(err ** 2)))
    if recorded.efforts:
        replayed = _merged([float(v) for k, v in enumerate(result.torque)
                            if k == 0 or result.ns[k] != result.ns[k - 1]])
        rec = _merged(recorded.efforts)
        m = min(len(replayed), len(rec))
        report['efforts_compared'] = m
        report['max_abs_effort_difference'] = float(
            np.max(np.abs(np.array(replayed[:m]) - np.array(rec[:m])))) if m else math.nan
    return report


def write_replay_bag(path, data: Measurements, result: ReplayResult, storage: str = 'mcap'):
    """Write the replayed /estimated_joint_states and /effort, stamped with the samples."""
    import time
    store = typestore()
    types = store.types
    js, header, stamp_t = (types[JOINT_STATES.msg_type], types['std_msgs/msg/Header'],
                           types['builtin_interfaces/msg/Time'])
    float64 = types[EFFORT.msg_type]
    writer = open_writer(path, storage)
    try:
        est = add_topic(writer, '/' + ESTIMATED_JOINT_STATES.name,
                        ESTIMATED_JOINT_STATES.msg_type, [qos(ESTIMATED_JOINT_STATES.depth)],
                        store)
        eff = add_topic(writer, '/' + EFFORT.name, EFFORT.msg_type, [qos(EFFORT.depth)], store)
        for k, ns in enumerate(result.ns.tolist()):
            stamp = header(stamp=stamp_t(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                           frame_id='')
            msg = js(header=stamp, name=list(JOINTS),
                     position=np.array([result.theta1_hat[k], data.wheel_position[k]]),
                     velocity=np.array([result.theta1_dot_hat[k], data.wheel_speed[k]]),
                     effort=np.array([], dtype=float))
            writer.write(est, ns, store.serialize_cdr(msg, JOINT_STATES.msg_type))
            writer.write(eff, ns, store.serialize_cdr(float64(data=float(result.torque[k])),
                                                      EFFORT.msg_type))
    finally:
        writer.close()
    finish_bag(path, time.time_ns())
    return Path(path)
