"""
Stamps of the contract: integer nanoseconds, builtin_interfaces/Time and seconds; no ROS import.

A stamp is the sample's sim time in integer nanoseconds; on the wire it is a
builtin_interfaces/Time ``(sec, nanosec)`` with ``0 <= nanosec < 1e9``. The nodes, the
recorder, the bag reader and writer and the tools convert through these functions only.
``stamp_ns`` reads any object with ``sec`` and ``nanosec`` (an rclpy message or a rosbags
one).
"""
import struct

NS_PER_S = 1_000_000_000


def split_ns(ns: int) -> tuple:
    """Return ``(sec, nanosec)`` of integer nanoseconds ``ns``, ``0 <= nanosec < 1e9``."""
    return divmod(int(ns), NS_PER_S)


def join_ns(sec: int, nanosec: int) -> int:
    """Return the integer nanoseconds of ``(sec, nanosec)``."""
    return sec * NS_PER_S + nanosec


def stamp_ns(stamp) -> int:
    """Return the integer nanoseconds of a builtin_interfaces/Time (``sec``, ``nanosec``)."""
    return join_ns(stamp.sec, stamp.nanosec)


def to_seconds(ns):
    """Return nanoseconds (an int or an integer array) in seconds, correctly rounded."""
    return ns / NS_PER_S


def from_seconds(seconds: float) -> int:
    """Return ``seconds`` in integer nanoseconds, rounded to the nearest."""
    return int(round(float(seconds) * NS_PER_S))


def header_stamp_ns(raw: bytes) -> int:
    """
    Return the stamp of a CDR-serialized message whose first field is a std_msgs/Header.

    After the 4-byte encapsulation header (its second byte 1 for little endian) come
    ``stamp.sec`` (int32) and ``stamp.nanosec`` (uint32).
    """
    return join_ns(*struct.unpack('<iI' if raw[1] else '>iI', raw[4:12]))
