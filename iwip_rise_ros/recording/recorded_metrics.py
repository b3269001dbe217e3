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

    Named as in ``simulation.CSV_COLUMNS``; the torque is the wheel joint's effort (the
    applied torque). Raises ``BagError`` when the bag has no ground truth.
    """
    truth = data.get('ground_truth/joint_states')
    if truth is None:
        raise BagError(f'{data.path}: no ground_truth/joint_states messages; '
                       'the metrics need the true state')
    return {'t': truth.t,
            'theta1': truth.joint('position', JOINTS[0]),
            'theta1_dot': truth.joint('velocity', JOINTS[0]),
            'theta2': truth.joint('position', JOINTS[1]),
            'theta2_dot': truth.joint('velocity', JOINTS[1]),
            'torque': truth.joint('effort', JOINTS[1])}


def bag_metrics(data: BagData, window=None) -> dict:
    """``metrics.compute_metrics`` of the run in ``data``, as ``RunResult.metrics`` computes it."""
    c = ground_truth_columns(data)
    ref = tracking_reference(c['theta1'], c['theta1_dot'], c['theta2_dot'], NOMINAL)
    return compute_metrics(c['t'], c['theta1'], ref, c['torque'], window)
