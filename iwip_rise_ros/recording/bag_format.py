"""
What a bag of the package is: its topics and their types, the storages, the error.

A bag of a run holds the topics of ``DEFAULT_TOPICS`` (``contract.topics.RECORDED``); an
offline run's bag (``bag_write.write_run_bag``) those of ``RUN_TOPICS``. Every module of
the bags (read, write, metadata, recover) raises ``BagError`` with one line.
"""
from ..contract.topics import CONTROLLER_STATE, EFFORT, JOINT_STATES, RECORDED


JOINT_STATE = JOINT_STATES.msg_type
FLOAT64 = EFFORT.msg_type
TRANSITION_EVENT = 'lifecycle_msgs/msg/TransitionEvent'
DEFAULT_TOPICS = {topic.name: topic.msg_type for topic in RECORDED}
# What an offline run has (write_run_bag): the data topics, no controller state or events.
RUN_TOPICS = {name: msgtype for name, msgtype in DEFAULT_TOPICS.items()
              if msgtype in (JOINT_STATE, FLOAT64) and name != CONTROLLER_STATE.name}
STORAGES = ('mcap', 'sqlite3')


class BagError(ValueError):
    """A bag that cannot be used: missing, foreign, truncated, empty or of the wrong types."""


def typestore():
    """Return the rosbags type store of ROS 2 Jazzy (std_msgs, sensor_msgs, ...)."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _one_line(exc: BaseException) -> str:
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text[:200]
