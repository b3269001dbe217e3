"""
The metrics of a recorded run (eqs. 73-76), from its ``ground_truth/joint_states``.

``bag_metrics`` computes the indices of ``metrics.compute_metrics`` exactly as
``simulation.RunResult.metrics`` does from its columns.
"""
from .bag_format import BagError
from .bag_read import BagData
from ..contract.topics import JOINTS
from ..core.metrics import compute_metrics, tracking_reference
from ..core.model import NOMINAL


def ground_truth_columns(data: BagData) -> dict:
    """
    Columns t, theta1, theta1_dot, theta2, theta2_dot, torque of ``ground_truth/joint_states``.

    The rows of ``simulation.RunResult``, named as its ``CSV_COLUMNS``: row k is the state at
    t_k and the torque applied from t_k. The plant's sample k carries the torque applied up to
    t_k (wheel effort, 0 at sample 0), so row k takes its torque from sample k + 1 and the
    last sample, with no period after it, makes no row: n periods give n rows, as offline.
    Raises ``BagError`` when the bag has no ground truth.
    """
    truth = data.get('ground_truth/joint_states')
    if truth is None:
        raise BagError(f'{data.path}: no ground_truth/joint_states messages; '
                       'the metrics need the true state')
    return {'t': truth.t[:-1],
            'theta1': truth.joint('position', JOINTS[0])[:-1],
            'theta1_dot': truth.joint('velocity', JOINTS[0])[:-1],
            'theta2': truth.joint('position', JOINTS[1])[:-1],
            'theta2_dot': truth.joint('velocity', JOINTS[1])[:-1],
            'torque': truth.joint('effort', JOINTS[1])[1:]}


def bag_metrics(data: BagData, window=None) -> dict:
    """``metrics.compute_metrics`` of the run in ``data``, as ``RunResult.metrics`` computes it."""
    c = ground_truth_columns(data)
    ref = tracking_reference(c['theta1'], c['theta1_dot'], c['theta2_dot'], NOMINAL)
    return compute_metrics(c['t'], c['theta1'], ref, c['torque'], window)
