"""
Stamp conversions (contract.stamps) against rclpy's and rosbags' own.

The nodes, the recorder, the bag reader and writer all convert through contract.stamps;
here it must agree with rclpy.time.Time and with the CDR that rosbags serializes.
"""
from iwip_rise_ros.contract.stamps import (from_seconds, header_stamp_ns, join_ns, split_ns,
                                           stamp_ns, to_seconds)
from iwip_rise_ros.nodes.messages import to_stamp
from iwip_rise_ros.recording.bag_format import typestore
import numpy as np
import pytest
import rclpy.time

EDGES = [0, 1, 999_999_999, 1_000_000_000, 1_000_000_001, 1_700_000_000_123_456_789,
         2 ** 31 * 1_000_000_000 - 1]


@pytest.mark.parametrize('ns', EDGES)
def test_split_and_join_agree_with_rclpy(ns):
    msg = rclpy.time.Time(nanoseconds=ns).to_msg()
    assert split_ns(ns) == (msg.sec, msg.nanosec)
    assert join_ns(msg.sec, msg.nanosec) == stamp_ns(msg) == ns
    assert to_stamp(ns) == msg


def test_seconds_are_correctly_rounded_both_ways():
    """1 ms is exactly the float 1e-3 (not 1e6 * 1e-9); seconds round to the nearest ns."""
    assert to_seconds(1_000_000) == 1e-3
    assert to_seconds(7_000_000_000) == 7.0
    np.testing.assert_array_equal(to_seconds(np.array([0, 1_500_000], dtype=np.int64)),
                                  [0.0, 1.5e-3])
    assert from_seconds(1e-3) == 1_000_000 and from_seconds(np.float64(2.9999999996)) == \
        3_000_000_000
    assert [from_seconds(k * 1e-3) for k in range(3001)] == [k * 1_000_000 for k in range(3001)]


@pytest.mark.parametrize('little_endian', [True, False])
@pytest.mark.parametrize('ns', [0, 1_234_567_890, 10 ** 6 * 1_000_000_000 + 5])
def test_header_stamp_of_serialized_messages(little_endian, ns):
    """The stamp read from raw CDR (what the recorder does) is the one serialized."""
    store = typestore()
    types = store.types
    sec, nanosec = split_ns(ns)
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), frame_id='base')
    msg = types['sensor_msgs/msg/JointState'](
        header=header, name=['pendulum_joint'], position=np.array([0.1]),
        velocity=np.array([0.0]), effort=np.array([]))
    raw = bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState',
                                    little_endian=little_endian))
    assert header_stamp_ns(raw) == ns
