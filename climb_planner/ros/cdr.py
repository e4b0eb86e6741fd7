"""The node's two topics written (and ~/trajectory read) as CDR bytes, at array speed.

Building Python message objects costs ~20 us a pose, and rclpy then walks them
again to serialise; the layouts are fixed, so they are written here and the
publisher sends the bytes as they are (``Publisher.publish`` takes ``bytes``):
a Float64MultiArray is its header (cached) joined with its rows; a nav_msgs/Path
is its header and first pose joined with the other poses, which share one layout
and are written as one numpy record array (the poses' values: ``poses``). The
figures are in docs/benchmarks.md. The output is what
``rclpy.serialization.serialize_message`` gives for the same message objects,
byte for byte except the padding, which rclpy leaves uninitialised and this
writes as zeros (tested).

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

#: The encapsulation header of little-endian plain CDR.
ENCAPSULATION = b'\x00\x01\x00\x00'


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
    rows = np.ascontiguousarray(rows, dtype='<f8')
    writer = _Writer()
    _header(writer, stamp, frame_id)
    writer.uint32(len(rows))
    if len(rows):
        # The first pose starts 4-aligned and pads its doubles for where it starts; it
        # ends 8-aligned, as every later one then does: those are records of one layout.
        _header(writer, stamps[0], frame_id)
        writer.put(rows[0], 8)
        writer.put(_pose_records(frame_id, stamps[1:], rows[1:]).view(np.uint8))
    return writer.message()


def _header(writer, stamp, frame_id):
    """Append a std_msgs/Header: stamp (int32 sec, two's complement; uint32 nanosec), frame_id."""
    writer.put(struct.pack('<II', int(stamp[0]) & 0xFFFFFFFF, int(stamp[1])), 4)
    writer.string(frame_id)


def _pose_records(frame_id, stamps, rows):
    """Return the poses after the first: each its header, the padding to 8, its 7 doubles."""
    frame = frame_id.encode() + b'\0'
    records = np.zeros(len(rows), _pose_record(len(frame)))     # zeros: the padding
    records['sec'] = stamps[:, 0] & 0xFFFFFFFF
    records['nanosec'] = stamps[:, 1]
    records['frame_length'] = len(frame)
    records['frame_id'] = frame
    records['pose'] = rows
    return records


@functools.lru_cache(maxsize=16)
def _pose_record(frame_length):
    """Return the numpy dtype of a pose that starts 8-aligned, its frame_id ``frame_length`` bytes.

    A Header (12 bytes and the frame_id's), then the doubles at the next multiple of 8.
    """
    doubles_at = -(-(12 + frame_length) // 8) * 8
    return np.dtype({'names': ['sec', 'nanosec', 'frame_length', 'frame_id', 'pose'],
                     'formats': ['<u4', '<u4', '<u4', f'S{frame_length}', ('<f8', 7)],
                     'offsets': [0, 4, 8, 12, doubles_at], 'itemsize': doubles_at + 56})
