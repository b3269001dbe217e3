"""
The metrics of a recorded run (eqs. 73-76), from its ``ground_truth/joint_states``.

``bag_metrics`` computes the indices of ``metrics.compute_metrics`` exactly as
``simulation.RunResult.metrics`` does from its columns.
"""
from .bag_format import BagError
from .bag_read import BagData
from ..core.simulation import RunResult
from ..core.systems import settling_band, SYSTEMS


def ground_truth_columns(data: BagData) -> dict:
    """
    Columns t, theta1, theta1_dot, theta2, theta2_dot, torque of ``ground_truth/joint_states``.

    The rows of ``simulation.RunResult``, named as its ``CSV_COLUMNS``: row k is the state at
    t_k and the torque applied from t_k. The plant's sample k carries the torque applied up to
    t_k (the actuated joint's effort, 0 at sample 0), so row k takes its torque from sample
    k + 1 and the last sample, with no period after it, makes no row: n periods give n rows,
    as offline. theta1 and theta2 are q1 and q2 of the recorded system (``BagData.system``).
    Raises ``BagError`` when the bag has no ground truth.
    """
    truth = data.get('ground_truth/joint_states')
    if truth is None:
        raise BagError(f'{data.path}: no ground_truth/joint_states messages; '
                       'the metrics need the true state')
    unactuated, actuated = data.joints
    return {'t': truth.t[:-1],
            'theta1': truth.joint('position', unactuated)[:-1],
            'theta1_dot': truth.joint('velocity', unactuated)[:-1],
            'theta2': truth.joint('position', actuated)[:-1],
            'theta2_dot': truth.joint('velocity', actuated)[:-1],
            'torque': truth.joint('effort', actuated)[1:]}


def bag_metrics(data: BagData, window=None) -> dict:
    """
    ``metrics.compute_metrics`` of the run in ``data``, as ``RunResult.metrics`` computes it.

    The IWIP's tracking error is theta1 - theta1d (eq. 38); a TORA's or an acrobot's is q1
    (route A), with its system's settling band.
    """
    code = SYSTEMS[data.system].code
    return RunResult(ground_truth_columns(data), False, data.system != 'iwip',
                     settling_band(code)).metrics(window)
