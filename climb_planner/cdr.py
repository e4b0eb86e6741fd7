"""The node's two topics written (and ~/trajectory read) as CDR bytes, at array speed.

Building Python message objects costs ~20 us a pose and rclpy then walks them
again to serialise; the two layouts are fixed, so numpy writes them in one
pass and the publisher sends the bytes as they are (``Publisher.publish`` takes
``bytes``). The output is what ``rclpy.serialization.serialize_message`` gives
for the same message objects, byte for byte except the padding, which rclpy
leaves uninitialised and this writes as zeros (tested).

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
    diagnostic_msgs/DiagnosticArray: header, status[] {byte level, string name,
        string message, string hardware_id, values[] {string key, string value}}
"""

import struct

import numpy as np

#: The encapsulation header of little-endian plain CDR.
ENCAPSULATION = b'\x00\x01\x00\x00'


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

    def time(self, sec, nanosec):
        self.put(struct.pack('<iI', sec, nanosec), 4)

    def string(self, text):
        data = text.encode() + b'\0'
        padding = -self.offset % 4
        self.parts.append(bytes(padding) + struct.pack('<I', len(data)) + data)
        self.offset += padding + 4 + len(data)

    def message(self):
        return b''.join(self.parts)


def float64_multi_array(dims, rows):
    """Serialise a std_msgs/Float64MultiArray (data_offset 0).

    Parameters
    ----------
    dims : sequence of (str, int, int)
        ``layout.dim``: label, size, stride of each dimension.
    rows : sequence of ndarray of float64
        The data, written one array after the other (each C-contiguous).

    Returns
    -------
    bytes
    """
    writer = _Writer()
    writer.uint32(len(dims))
    for label, size, stride in dims:
        writer.string(label)
        writer.uint32(size)
        writer.uint32(stride)
    writer.uint32(0)                                # data_offset
    rows = [np.ascontiguousarray(row, dtype='<f8') for row in rows]
    writer.uint32(sum(row.size for row in rows))
    writer.align(8)
    for row in rows:
        writer.put(memoryview(row).cast('B'))
    return writer.message()


def diagnostic_array(stamp, statuses):
    """Serialise a diagnostic_msgs/DiagnosticArray (header.frame_id empty).

    Parameters
    ----------
    stamp : (int, int)
        ``header.stamp`` as (sec, nanosec).
    statuses : sequence of (int, str, str, str, sequence of (str, str))
        Each DiagnosticStatus: level, name, message, hardware_id and its
        values as (key, value).

    Returns
    -------
    bytes
    """
    writer = _Writer()
    writer.time(*stamp)
    writer.string('')
    writer.uint32(len(statuses))
    for level, name, message, hardware_id, values in statuses:
        writer.put(bytes((level,)))
        for text in (name, message, hardware_id):
            writer.string(text)
        writer.uint32(len(values))
        for key, value in values:
            writer.string(key)
            writer.string(value)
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


def path(stamp, frame_id, seconds, nanoseconds, pose):
    """Serialise a nav_msgs/Path whose poses all carry ``frame_id``.

    Parameters
    ----------
    stamp : (int, int)
        ``header.stamp`` as (sec, nanosec).
    frame_id : str
    seconds, nanoseconds : ndarray of int, shape (P,)
        Each pose's stamp.
    pose : sequence of 7 (ndarray of float64, shape (P,), or float)
        Position x, y, z, orientation (quaternion) x, y, z, w: each an array
        over the poses or one float for all of them. Written straight into
        the message's rows (no (P, 7) array in between).

    Returns
    -------
    bytes
    """
    frame = frame_id.encode() + b'\0'
    writer = _Writer()
    writer.time(*stamp)
    writer.string(frame_id)
    count = len(seconds)
    writer.uint32(count)
    if count == 0:
        return writer.message()
    # The first pose starts 4-aligned and pads its doubles for where it starts;
    # every later one starts 8-aligned (a pose ends with doubles), so they
    # share one layout and numpy writes them all at once.
    writer.time(seconds[0], nanoseconds[0])
    writer.string(frame_id)
    writer.put(struct.pack('<7d', *[value if isinstance(value, float) else value[0]
                                    for value in pose]), 8)
    # Each later pose: sec, nanosec, the frame_id's length and bytes, padding to 8, 7 doubles.
    doubles = (12 + len(frame) + 7) // 8            # where the pose starts, in doubles
    rest = np.zeros((count - 1, doubles + 7))
    rest.view('<i4')[:, 0] = seconds[1:]
    words = rest.view('<u4')
    words[:, 1] = nanoseconds[1:]
    words[:, 2] = len(frame)
    rest.view(np.uint8)[:, 12:12 + len(frame)] = np.frombuffer(frame, np.uint8)
    for column, value in enumerate(pose, doubles):
        if not isinstance(value, float):
            rest[:, column] = value[1:]
        elif value:
            rest[:, column] = value
    writer.put(memoryview(rest).cast('B'), 8)
    return writer.message()
