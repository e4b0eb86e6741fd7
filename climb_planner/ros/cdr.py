"""The node's two topics written (and ~/trajectory read) as CDR bytes, at array speed.

Building Python message objects costs ~20 us a pose, and rclpy then walks them
again to serialise; the layouts are fixed, so they are written here and the
publisher sends the bytes as they are (``Publisher.publish`` takes ``bytes``):
a Float64MultiArray is its header (cached) joined with its rows; a nav_msgs/Path
is written pose by pose by a kernel (``_jit``; the poses' own: ``poses``).
The figures are in docs/benchmarks.md. The output is
what ``rclpy.serialization.serialize_message`` gives for the same message
objects, byte for byte except the padding, which rclpy leaves uninitialised and
this writes as zeros (tested).

CDR as ROS 2 sends it (XCDR1, little endian): the 4-byte encapsulation header
``00 01 00 00``, then the fields in declaration order, each aligned to its own
size counted from the end of that header; a string is a uint32 length that
counts its terminating NUL, its bytes and the NUL; a sequence is a uint32 count
and its elements::

    std_msgs/Float64MultiArray: layout {dim[] {string label, uint32 size,
        uint32 stride}, uint32 data_offset}, float64[] data
    nav_msgs/Path: header {stamp {int32 sec, uint32 nanosec}, string frame_id},
        poses[] {header, pose {position {float64 x, y, z},
        orientation {float64 x, y, z, w}}}
"""

import functools
import struct

import numpy as np

from .._jit import kernel

#: The encapsulation header of little-endian plain CDR.
ENCAPSULATION = b'\x00\x01\x00\x00'
_ENCAPSULATION = np.frombuffer(ENCAPSULATION, np.uint8)     # for the kernels


def _string(text, misalignment):
    """Return a CDR string (its length, bytes and NUL) after the padding that 4-aligns it."""
    data = text.encode() + b'\0'
    return bytes(-misalignment % 4) + struct.pack('<I', len(data)) + data


class _Writer:
    """Collect CDR fields, padded to their alignment; ``parts`` joins into the message."""

    def __init__(self):
        self.parts = [ENCAPSULATION]
        self.offset = 0             # bytes written after the encapsulation header

    def align(self, alignment):
        padding = -self.offset % alignment
        if padding:
            self.parts.append(bytes(padding))
            self.offset += padding

    def put(self, data, alignment=1):
        """Append bytes-like ``data`` (any buffer: not copied until the join)."""
        self.align(alignment)
        self.parts.append(data)
        self.offset += memoryview(data).nbytes

    def uint32(self, value):
        self.put(struct.pack('<I', value), 4)

    def string(self, text):
        self.strings((text,))

    def strings(self, texts):
        """Append strings one after the other."""
        for text in texts:
            data = _string(text, self.offset % 4)
            self.parts.append(data)
            self.offset += len(data)

    def message(self):
        return b''.join(self.parts)


def float64_multi_array(dims, rows):
    """Serialise a std_msgs/Float64MultiArray (data_offset 0).

    Parameters
    ----------
    dims : tuple of (str, int, int)
        ``layout.dim``: label, size, stride of each dimension.
    rows : sequence of ndarray of float64
        The data, written one array after the other (each C-contiguous).

    Returns
    -------
    bytes
    """
    rows = [np.ascontiguousarray(row, dtype='<f8') for row in rows]
    return b''.join([_multi_array_header(dims, sum(row.size for row in rows)), *rows])


@functools.lru_cache(maxsize=16)
def _multi_array_header(dims, count):
    """Return the bytes of a Float64MultiArray before its ``count`` doubles.

    Cached: every plan of the same N has the same ones.
    """
    writer = _Writer()
    writer.uint32(len(dims))
    for label, size, stride in dims:
        writer.string(label)
        writer.uint32(size)
        writer.uint32(stride)
    writer.uint32(0)                                # data_offset
    writer.uint32(count)
    writer.align(8)
    return writer.message()


def read_float64_multi_array(data):
    """Parse a std_msgs/Float64MultiArray from CDR bytes.

    Returns
    -------
    (list of (str, int, int), int, ndarray)
        ``layout.dim`` as (label, size, stride), ``layout.data_offset`` and the
        data: a read-only view into ``data``, not a copy.

    Raises
    ------
    ValueError
        When the bytes are not a little-endian CDR Float64MultiArray.
    """
    view = memoryview(data)
    if bytes(view[:4]) != ENCAPSULATION:
        raise ValueError('not little-endian CDR')
    offset = 0

    def uint32():
        nonlocal offset
        offset += -offset % 4
        value = int(np.frombuffer(view, '<u4', 1, 4 + offset)[0])
        offset += 4
        return value

    dims = []
    for _ in range(uint32()):
        length = uint32()
        label = bytes(view[4 + offset:4 + offset + length - 1]).decode()
        offset += length
        dims.append((label, uint32(), uint32()))
    data_offset = uint32()
    count = uint32()
    offset += -offset % 8
    if 4 + offset + 8 * count > len(view):
        raise ValueError('truncated Float64MultiArray')
    return dims, data_offset, np.frombuffer(view, '<f8', count, 4 + offset)


def path(stamp, frame_id, stamps, rows):
    """Serialise a nav_msgs/Path whose poses all carry ``frame_id``.

    Parameters
    ----------
    stamp : (int, int)
        ``header.stamp`` as (sec, nanosec).
    frame_id : str
    stamps : ndarray of int64, shape (P, 2)
        Each pose's stamp as (sec, nanosec).
    rows : ndarray of float64, shape (P, 7)
        Each pose's position x, y, z and orientation (quaternion) x, y, z, w.

    Returns
    -------
    bytes
    """
    frame = np.frombuffer(frame_id.encode() + b'\0', np.uint8)
    # The doubles' bytes in little-endian order, read as native doubles: the kernel
    # copies them as they are (a no-op on a little-endian machine).
    rows = np.ascontiguousarray(rows, dtype='<f8').view(np.float64)
    buffer, size = _path_message(stamp[0], stamp[1], frame, stamps, rows)
    return buffer[_BODY - 4:_BODY + size].tobytes()


#: Where the message body (after the encapsulation header) starts in a kernel's
#: buffer: 8-aligned, so that its aligned fields are aligned in memory too.
_BODY = 8


@kernel(inline=True)
def _align(offset, alignment):
    """Return ``offset`` rounded up to a multiple of ``alignment``."""
    return (offset + alignment - 1) // alignment * alignment


@kernel(inline=True)
def _put_uint32(body, offset, value):
    """Write ``value`` as a little-endian uint32 at ``offset`` of ``body`` (bytes)."""
    for j in range(4):
        body[offset + j] = np.uint8((value >> (8 * j)) & 0xFF)


@kernel(inline=True)     # IR-inlined: as calls, these made the pose loop 4x slower
def _put_header(body, offset, sec, nanosec, frame):
    """Write a std_msgs/Header (stamp, frame_id) at the 4-aligned ``offset`` of ``body``."""
    _put_uint32(body, offset, sec & 0xFFFFFFFF)                # int32, two's complement
    _put_uint32(body, offset + 4, nanosec)
    _put_uint32(body, offset + 8, frame.shape[0])
    for j in range(frame.shape[0]):
        body[offset + 12 + j] = frame[j]


@kernel
def _path_message(sec, nanosec, frame, stamps, rows):
    """Return (buffer, size): the message from ``_BODY - 4``, its body of ``size`` bytes.

    The first pose starts 4-aligned and pads its doubles for where it starts;
    every later one starts 8-aligned (a pose ends with doubles), so all the
    poses' doubles are ``stride`` bytes apart and each later header sits the
    same distance before them.
    """
    poses = rows.shape[0]
    header = 12 + frame.shape[0]                        # a Header's bytes
    count_at = _align(header, 4)                        # the pose count, after the header
    first = count_at + 4                                # the first pose's header
    doubles_at = _align(first + header, 8)              # the first pose's doubles
    stride = _align(header, 8) + 56
    size = first if poses == 0 else doubles_at + (poses - 1) * stride + 56
    buffer = np.zeros(_BODY + _align(size, 8), np.uint8)    # zeros: the padding
    for j in range(4):
        buffer[_BODY - 4 + j] = _ENCAPSULATION[j]
    body = buffer[_BODY:]
    doubles = body.view(np.float64)         # ``rows`` holds little-endian bytes already
    _put_header(body, 0, sec, nanosec, frame)
    _put_uint32(body, count_at, poses)
    for i in range(poses):
        at = doubles_at + i * stride
        _put_header(body, first if i == 0 else at - (stride - 56), stamps[i, 0],
                    stamps[i, 1], frame)
        for j in range(7):
            doubles[at // 8 + j] = rows[i, j]
    return buffer, size
