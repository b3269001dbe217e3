"""
The raw JointState path (contract.joint_state_cdr) against the typed one.

The nodes publish :func:`encode`'s bytes and read with :func:`decode`; outside readers and
writers use rclpy's typed messages. Both ways must give the same message: bytes from
``encode`` deserialize (rclpy) to the typed message, the typed message serialized by
rclpy decodes to the same fields, and ``encode`` writes rosbags' bytes exactly (rclpy's
padding bytes are not zeroed, so its bytes are compared by value). Bytes that are not a
JointState raise ValueError, never another exception.
"""
import math
import random
import struct

from builtin_interfaces.msg import Time
from iwip_rise_ros.contract.joint_state_cdr import decode, encode, JointStateFields, MAX_JOINTS
from iwip_rise_ros.contract.stamps import join_ns
from iwip_rise_ros.contract.topics import JOINTS
from iwip_rise_ros.recording.bag_format import typestore
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

TYPE = 'sensor_msgs/msg/JointState'
NAN = math.nan
# name -> (stamp ns, names, position, velocity, effort, frame_id)
CASES = {
    "the plant's sample": (5_000_000, JOINTS, (0.1, 0.2), (0.3, 0.4), (0.0, 0.5), ''),
    'no effort': (1, JOINTS, (0.1, 0.2), (0.3, 0.4), (), ''),
    'no velocity (a rate sensor missing)': (7, JOINTS, (0.1, 0.2), (), (0.0, 0.5), ''),
    'a NaN velocity (no rate sensor)': (3_000_000, JOINTS, (0.1, 0.2), (NAN, 0.4),
                                        (0.0, 0.5), ''),
    'a controller_state with a frame_id': (2_000_000, ('theta1d', 'e1', 'e2', 'u'),
                                           (1.0, -2.0, 3.5, 1e-300), (), (),
                                           '/rise_controller'),
    'empty': (0, (), (), (), (), ''),
    "a URDF's names": (10**18, ('iwip/pendulum', 'iwip/wheel'), (-0.0, 6.0), (1e308, -1e308),
                       (0.0, 0.0), 'base_link'),
    'names of every length mod 4': (123_456_789, ('', 'a', 'ab', 'abc', 'abcd'),
                                    (1.0,), (2.0, 3.0), (4.0, 5.0, 6.0), 'xyz'),
    'a name not ASCII': (999_999_999, ('pendel_gelenk_\u00e4', 'rad'), (0.5, 0.25), (0.0, 0.0),
                         (), ''),
    'a negative stamp': (-1_500_000_000, JOINTS, (0.0, 0.0), (0.0, 0.0), (), ''),
}


def _typed(ns, names, position, velocity, effort, frame_id) -> JointState:
    msg = JointState(name=list(names), position=list(position), velocity=list(velocity),
                     effort=list(effort))
    sec, nanosec = divmod(ns, 1_000_000_000)
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    msg.header.frame_id = frame_id
    return msg


def _same(a, b) -> bool:
    """Equal sequences of floats, NaN equal to NaN and -0.0 told from 0.0."""
    return len(a) == len(b) and all(struct.pack('<d', x) == struct.pack('<d', y)
                                    for x, y in zip(a, b))


def _fields_equal(fields: JointStateFields, case) -> bool:
    ns, names, position, velocity, effort, frame_id = case
    return (fields.stamp_ns == ns and fields.name == tuple(names)
            and fields.frame_id == frame_id and _same(fields.position, position)
            and _same(fields.velocity, velocity) and _same(fields.effort, effort))


@pytest.mark.parametrize('name', CASES)
def test_encode_gives_the_typed_message_and_decode_reads_the_typed_bytes(name):
    case = CASES[name]
    raw = encode(*case[:5], frame_id=case[5])
    back = deserialize_message(raw, JointState)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == divmod(case[0], 10**9)
    assert _fields_equal(decode(raw), case)
    assert _fields_equal(JointStateFields(
        join_ns(back.header.stamp.sec, back.header.stamp.nanosec), tuple(back.name),
        tuple(back.position), tuple(back.velocity), tuple(back.effort),
        back.header.frame_id), case)
    assert _fields_equal(decode(serialize_message(_typed(*case))), case)


@pytest.mark.parametrize('little_endian', [True, False])
@pytest.mark.parametrize('name', CASES)
def test_encode_writes_rosbags_bytes_and_decode_reads_both_byte_orders(name, little_endian):
    case = CASES[name]
    store = typestore()
    msg = store.deserialize_cdr(encode(*case[:5], frame_id=case[5]), TYPE)
    raw = bytes(store.serialize_cdr(msg, TYPE, little_endian=little_endian))
    if little_endian:
        assert raw == encode(*case[:5], frame_id=case[5])
    assert _fields_equal(decode(raw), case)


def test_random_messages_round_trip_both_ways():
    rng = random.Random(7)
    for _ in range(300):
        n = rng.randint(0, 4)
        names = tuple(''.join(rng.choice('abc_/') for _ in range(rng.randint(0, 9)))
                      for _ in range(n))
        arrays = [tuple(rng.uniform(-10, 10) for _ in range(rng.choice((0, n, 3))))
                  for _ in range(3)]
        case = (rng.randint(0, 2**31 * 10**9 - 1), names, *arrays, rng.choice(('', 'f', 'fr')))
        assert _fields_equal(decode(encode(*case[:5], frame_id=case[5])), case), case
        assert _fields_equal(decode(serialize_message(_typed(*case))), case), case


GOOD = encode(5_000_000, JOINTS, (0.1, 0.2), (0.3, 0.4), (0.0, 0.5))
# Offsets in GOOD: 20 the count of names, 24 the first name's length, 28-42 its bytes and
# NUL, 60 the count of positions.
MALFORMED = {
    'empty': b'',
    'an unknown encapsulation': b'\x00\x02' + GOOD[2:],
    'a count of names past MAX_JOINTS': GOOD[:20] + struct.pack('<I', MAX_JOINTS + 1) + GOOD[24:],
    'a string length of zero': GOOD[:24] + struct.pack('<I', 0) + GOOD[28:],
    'a string length past the end': GOOD[:24] + struct.pack('<I', 10**6) + GOOD[28:],
    'a string without its NUL': GOOD[:42] + b'x' + GOOD[43:],
    'a name that is not UTF-8': GOOD[:28] + b'\xff' + GOOD[29:],
    'a count of values past the end': GOOD[:60] + struct.pack('<I', 10**6) + GOOD[64:],
    **{f'truncated to {n} bytes': GOOD[:n] for n in range(1, len(GOOD))},
}


@pytest.mark.parametrize('name', MALFORMED)
def test_bytes_that_are_not_a_joint_state_raise_value_error(name):
    raw = MALFORMED[name]
    with pytest.raises(ValueError, match='malformed JointState'):
        decode(raw)
