"""
``sensor_msgs/JointState`` as CDR bytes, without ROS: the raw path of the loop's hot topics.

The nodes publish and read the JointStates of the loop serialized (rclpy's ``publish(bytes)``
and ``raw=True`` subscriptions), which skips building and converting message objects.
The bytes are those of rmw_fastrtps (plain CDR): a 4-byte encapsulation header (``00 01``
little endian, ``00 00`` big endian, then two option bytes), then ``Header`` (int32
``stamp.sec``, uint32 ``stamp.nanosec``, string ``frame_id``), ``string[] name``,
``float64[] position``, ``velocity``, ``effort``. A string is a uint32 length (with the
terminating NUL), its bytes and the NUL; a sequence a uint32 count and its elements.
Alignment counts from the byte after the encapsulation header: a uint32 on 4 bytes, a
float64 on 8. test_joint_state_cdr checks :func:`encode` against rosbags' serializer and
rclpy's ``serialize_message``.
"""
import struct
from typing import NamedTuple

from .stamps import join_ns, split_ns

LITTLE = b'\x00\x01\x00\x00'
MAX_JOINTS = 64     # names a decoded message may have (the loop's have two)


class JointStateFields(NamedTuple):
    """The fields of a JointState; ``stamp_ns`` is ``header.stamp`` in integer ns."""

    stamp_ns: int
    name: tuple
    position: tuple
    velocity: tuple
    effort: tuple
    frame_id: str = ''


def _cdr_string(text: str, offset: int) -> tuple:
    """Return (the CDR bytes of ``text`` at payload ``offset``, with padding; new offset)."""
    data = text.encode()
    pad = -offset % 4
    out = b'\x00' * pad + struct.pack('<I', len(data) + 1) + data + b'\x00'
    return out, offset + len(out)


def _names(names: tuple, offset: int) -> tuple:
    """Return (the CDR bytes of ``string[] names`` at payload ``offset``; new offset)."""
    pad = -offset % 4
    parts, offset = [b'\x00' * pad + struct.pack('<I', len(names))], offset + pad + 4
    for name in names:
        data, offset = _cdr_string(name, offset)
        parts.append(data)
    return b''.join(parts), offset


_NAME_BLOCKS = {}   # (frame_id, names) -> (bytes after the stamp up to the arrays, offset)
_NAME_BLOCKS_KEPT = 64     # distinct (frame_id, names) kept; the loop's nodes use a few


def encode(stamp_ns: int, name, position, velocity, effort=(), frame_id: str = '') -> bytes:
    """Return the little-endian CDR bytes of a JointState (``header.stamp`` from ns)."""
    key = (frame_id, tuple(name))
    block = _NAME_BLOCKS.get(key)
    if block is None:
        head, offset = _cdr_string(frame_id, 8)
        names, offset = _names(key[1], offset)
        block = _NAME_BLOCKS[key] = (head + names, offset)
        if len(_NAME_BLOCKS) > _NAME_BLOCKS_KEPT:
            _NAME_BLOCKS.clear()
    parts, offset = [LITTLE, struct.pack('<iI', *split_ns(stamp_ns)), block[0]], block[1]
    for values in (position, velocity, effort):
        count = len(values)
        pad = -offset % 4
        parts.append(b'\x00' * pad + struct.pack('<I', count))
        offset += pad + 4
        if count:
            pad = -offset % 8
            parts.append(b'\x00' * pad + struct.pack(f'<{count}d', *values))
            offset += pad + 8 * count
    return b''.join(parts)


def decode(raw: bytes) -> JointStateFields:
    """
    Return the fields of CDR-serialized JointState ``raw``.

    Raises ValueError naming the fault (``malformed ...``) for bytes that are not one:
    too short, an unknown encapsulation, a count or string running past the end, more
    than MAX_JOINTS names, or a string without its NUL. Offsets count from the start of
    ``raw``: 4 bytes before the payload, so a uint32 is on 4 either way and a float64 on
    8 of the payload is at an offset of 4 modulo 8.
    """
    size = len(raw)
    little = _endianness(raw)
    for block_little, block, frame, names in _READ_BLOCKS:
        if block_little == little and raw.startswith(block, 12):
            offset = 12 + len(block)
            break
    else:
        frame, names, offset = _names_block(raw, little)
    arrays = []
    for _ in range(3):
        n, offset = _count(raw, offset, little)
        if n:
            offset += 4 - offset % 8 if offset % 8 != 4 else 0
            if offset + 8 * n > size:
                raise ValueError(f'malformed JointState: {n} values past the end')
            arrays.append(_values(little, n)(raw, offset))
            offset += 8 * n
        else:
            arrays.append(())
    sec, nanosec = _STAMP[little](raw, 4)
    return JointStateFields(join_ns(sec, nanosec), names, *arrays, frame_id=frame)


def frame_id(raw: bytes) -> str:
    """Return ``header.frame_id`` of CDR-serialized JointState ``raw`` (ValueError as decode)."""
    return _string(raw, 12, _endianness(raw))[0]


def _endianness(raw: bytes) -> int:
    """Return 1 for little-endian CDR, 0 for big; ValueError without a header and stamp."""
    if len(raw) < 24 or raw[0] != 0 or raw[1] not in (0, 1):
        raise ValueError('malformed JointState: no CDR encapsulation header or truncated')
    return raw[1]


# The frame_id and names blocks read last, as bytes: a message that starts with the same
# bytes has the same frame_id and names (the loop's topics repeat a few).
_READ_BLOCKS = []   # (endianness, bytes from offset 12 to the end of the names, frame_id, names)
_READ_BLOCKS_KEPT = 8      # scanned in order at every decode: the loop's topics use a few
_U32 = (struct.Struct('>I').unpack_from, struct.Struct('<I').unpack_from)
_STAMP = (struct.Struct('>iI').unpack_from, struct.Struct('<iI').unpack_from)
_VALUES = {}        # (endianness, count) -> the unpack_from of count float64


def _names_block(raw: bytes, little: int) -> tuple:
    """Return (frame_id, names, the offset after them) read from ``raw``; remember them."""
    frame, offset = _string(raw, 12, little)
    n, offset = _count(raw, offset, little)
    if n > MAX_JOINTS:
        raise ValueError(f'malformed JointState: {n} names')
    names = []
    for _ in range(n):
        name, offset = _string(raw, offset, little)
        names.append(name)
    names = tuple(names)
    if len(_READ_BLOCKS) >= _READ_BLOCKS_KEPT:
        _READ_BLOCKS.clear()
    _READ_BLOCKS.append((little, raw[12:offset], frame, names))
    return frame, names, offset


def _values(little: int, n: int):
    """Return the unpack_from of ``n`` float64 of the given endianness."""
    unpack = _VALUES.get((little, n))
    if unpack is None:
        unpack = _VALUES[(little, n)] = struct.Struct(f'{"<" if little else ">"}{n}d').unpack_from
    return unpack


def _count(raw: bytes, offset: int, little: int) -> tuple:
    """Return (the uint32 at ``offset`` aligned to 4, the offset after it)."""
    offset += -offset % 4
    if offset + 4 > len(raw):
        raise ValueError('malformed JointState: truncated')
    return _U32[little](raw, offset)[0], offset + 4


def _string(raw: bytes, offset: int, little: int) -> tuple:
    """Return (the string at ``offset``, the offset after its NUL)."""
    n, offset = _count(raw, offset, little)
    end = offset + n - 1
    if n == 0 or end >= len(raw) or raw[end] != 0:
        raise ValueError('malformed JointState: a bad string')
    try:
        return raw[offset:end].decode(), end + 1
    except UnicodeDecodeError:
        raise ValueError('malformed JointState: a string that is not UTF-8') from None
