"""
The PointCloud2 codec: the CDR bytes of a ``sensor_msgs/msg/PointCloud2``, read and written.

Both of the node's messages are PointCloud2 (the query's contacts in, the answer's rows out),
and both directions go through :func:`read_point_cloud2` and :func:`write_point_cloud2`;
numpy lays the point data out (:mod:`.contact_cloud`, :mod:`.result_cloud`).  rclpy's
``deserialize_message`` builds a Python object per ``PointField`` (about 5 us each in a live
node; an answer has 24 fields, a query 6 to 8) and its messages are cache-cold on every query,
so the hand-written codec is kept for ``node_roundtrip_ratio`` (``docs/results/engine/
notes.md`` has the measurement); :func:`read_header` reads the stamp and frame of either.

The format is plain CDR (XCDR1, as rmw_fastrtps and rmw_cyclonedds write ROS 2 messages):
a 4-byte encapsulation header (``00 01`` little endian, ``00 00`` big endian, then two
option bytes), then the fields in order, each aligned to its own size counted from the end
of the encapsulation header; a string is a uint32 length (terminator included), its bytes
and a NUL.  Both byte orders are read; little endian is written.  Bytes after the last
field (DDS pads a sample to 4 bytes) are ignored, as rclpy does.

Everything here is plain Python and ``struct``; nothing imports ROS.  The tests check every
function against ``rclpy.serialization`` both ways (its padding bytes are not zeroed, so
equal messages need not be equal bytes).  What cannot be read is a :class:`CdrError` with a
code of :mod:`grasp_quality.core.codes` (CLOUD_NOT_CDR, CLOUD_TRUNCATED, CLOUD_BAD_STRING).
"""

import struct
from typing import NamedTuple, Optional, Sequence, Tuple

from ..core.codes import Code, describe

__all__ = ['CdrError', 'CdrReader', 'PointFieldLayout', 'PointCloud2Layout',
           'read_point_cloud2', 'write_point_cloud2', 'encode_fields', 'read_header',
           'ENCAPSULATION_LE']

#: Encapsulation header of little-endian plain CDR (what this module writes).
ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_BYTE_ORDERS = {b'\x00\x00': '>', b'\x00\x01': '<'}
# The uint32 and int32 formats of each byte order, compiled once.
_INTEGERS = {order: (struct.Struct(order + 'I'), struct.Struct(order + 'i')) for order in '<>'}
_PADDING = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')


class CdrError(ValueError):
    """
    The bytes are not the CDR serialization of a PointCloud2.

    Attributes
    ----------
    code, detail : int
        What is wrong (a :class:`~grasp_quality.core.codes.Code` of 400-499) and where.

    """

    def __init__(self, code: Code, detail: int = 0) -> None:
        super().__init__(describe(code, detail))
        self.code, self.detail = code, detail


class CdrReader:
    """
    Sequential reader of one CDR-serialized message.

    Parameters
    ----------
    data : bytes-like
        The serialized message, encapsulation header first.

    Raises
    ------
    CdrError
        The encapsulation header is missing or names another encoding (CLOUD_NOT_CDR).

    """

    __slots__ = ('_data', '_size', '_order', '_position', '_u32', '_i32')

    def __init__(self, data: bytes) -> None:
        self._data = data if isinstance(data, bytes) else bytes(data)
        self._size = len(self._data)
        order = _BYTE_ORDERS.get(self._data[:2])
        if order is None or self._size < 4:
            raise CdrError(Code.CLOUD_NOT_CDR)
        self._order = order
        self._u32, self._i32 = _INTEGERS[order]
        self._position = 4

    @property
    def big_endian(self) -> bool:
        """Whether the message is big endian."""
        return self._order == '>'

    @property
    def position(self) -> int:
        """Where the next field starts reading: the byte after the last one read."""
        return self._position

    def _need(self, end: int) -> None:
        """Raise CLOUD_TRUNCATED unless the message has bytes up to ``end``."""
        if end > self._size:
            raise CdrError(Code.CLOUD_TRUNCATED, self._size)

    # Alignment counts from the end of the 4-byte encapsulation header, so a position is
    # 4-aligned when it is a multiple of 4: (-position) & 3 bytes of padding.

    def uint32(self) -> int:
        """Read an aligned uint32."""
        start = self._position + (-self._position & 3)
        self._need(start + 4)
        self._position = start + 4
        return self._u32.unpack_from(self._data, start)[0]

    def int32(self) -> int:
        """Read an aligned int32."""
        start = self._position + (-self._position & 3)
        self._need(start + 4)
        self._position = start + 4
        return self._i32.unpack_from(self._data, start)[0]

    def uint8(self) -> int:
        """Read one byte (uint8, byte, bool)."""
        start = self._position
        self._need(start + 1)
        self._position = start + 1
        return self._data[start]

    def octets(self) -> memoryview:
        """Read a ``sequence<uint8>``: a view of its bytes, not a copy."""
        size = self.uint32()
        start = self._position
        self._need(start + size)
        self._position = start + size
        return memoryview(self._data)[start:start + size]

    def string(self) -> str:
        """Read UTF-8 text, dropping its terminator."""
        data = self._data
        length = self.uint32()
        start = self._position
        end = start + length
        self._need(end)
        self._position = end
        return _text(data, start, end)

    def header(self) -> Tuple[Tuple[int, int], str]:
        """Read a ``std_msgs/Header``: ``((sec, nanosec), frame_id)``."""
        sec = self.int32()
        nanosec = self.uint32()
        return (sec, nanosec), self.string()

    def point_fields(self) -> Tuple['PointFieldLayout', ...]:
        """
        Read a ``sensor_msgs/PointField[]``: name, offset, datatype and count of each.

        One loop over the bytes with the checks of :meth:`string` and :meth:`uint32`: an
        answer's 24 fields are most of the reading of a one-grasp answer.
        """
        total = self.uint32()
        data, size, position = self._data, self._size, self._position
        u32, tail = self._u32, _FIELD_TAILS[self._order]
        parsed = []
        for _ in range(total):
            position += -position & 3
            if position + 4 > size:
                raise CdrError(Code.CLOUD_TRUNCATED, size)
            start = position + 4
            position = start + u32.unpack_from(data, position)[0]
            name = _text(data, start, position)
            position += -position & 3
            if position + tail.size > size:
                raise CdrError(Code.CLOUD_TRUNCATED, size)
            offset, datatype, count = tail.unpack_from(data, position)
            position += tail.size
            parsed.append(_point_field((name, offset, datatype, count)))
        self._position = position
        return tuple(parsed)


def _text(data: bytes, start: int, end: int) -> str:
    """Decode the string of ``data[start:end]``, its NUL last (an empty one may have none)."""
    if end > len(data):
        raise CdrError(Code.CLOUD_TRUNCATED, len(data))
    if end == start:  # some writers send an empty string as length 0
        return ''
    if data[end - 1] != 0 or data.find(b'\x00', start, end - 1) >= 0:
        raise CdrError(Code.CLOUD_BAD_STRING, start)
    try:
        return data[start:end - 1].decode('utf-8')
    except UnicodeDecodeError:
        raise CdrError(Code.CLOUD_BAD_STRING, start) from None


class PointFieldLayout(NamedTuple):
    """One ``sensor_msgs/PointField`` (the attributes of the message, same names)."""

    name: str
    offset: int
    datatype: int
    count: int


# Builds a PointFieldLayout from a tuple without the keyword handling of its __new__.
_point_field = PointFieldLayout._make


class PointCloud2Layout(NamedTuple):
    """
    A ``sensor_msgs/PointCloud2`` read from bytes; ``data`` is a view into them.

    Attributes carry the message's field names; ``stamp`` is ``(sec, nanosec)``;
    ``data_offset`` is where ``data`` starts in the message's bytes.
    """

    stamp: Tuple[int, int]
    frame_id: str
    height: int
    width: int
    fields: Tuple[PointFieldLayout, ...]
    is_bigendian: bool
    point_step: int
    row_step: int
    data: memoryview
    is_dense: bool
    data_offset: int


def read_point_cloud2(data: bytes) -> PointCloud2Layout:
    """
    Read a serialized ``sensor_msgs/msg/PointCloud2``.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes as received.

    Returns
    -------
    PointCloud2Layout
        The message's values; nothing is checked beyond the encoding itself.

    Raises
    ------
    CdrError
        The bytes end early, a string is not NUL-terminated UTF-8, or the encapsulation is
        not plain CDR.

    """
    reader = CdrReader(data)
    stamp, frame_id = reader.header()
    height = reader.uint32()
    width = reader.uint32()
    fields = reader.point_fields()
    is_bigendian = bool(reader.uint8())
    point_step = reader.uint32()
    row_step = reader.uint32()
    payload = reader.octets()
    data_offset = reader.position - len(payload)
    is_dense = bool(reader.uint8())
    return PointCloud2Layout(stamp, frame_id, height, width, fields, is_bigendian,
                             point_step, row_step, payload, is_dense, data_offset)


def _string(text: str) -> bytes:
    """Encode a string that starts 4-aligned: length, text and terminator, unpadded."""
    encoded = text.encode('utf-8') + b'\x00'
    return _U32.pack(len(encoded)) + encoded


def _padded(text: str) -> bytes:
    """Encode a string that starts 4-aligned, padded so that what follows is aligned too."""
    encoded = _string(text)
    return encoded + _PADDING[len(encoded) & 3]


def encode_fields(fields: Sequence[Tuple[str, int, int, int]]) -> bytes:
    """
    Encode a ``sensor_msgs/PointField[]`` for :func:`write_point_cloud2`.

    Parameters
    ----------
    fields : sequence of (name, offset, datatype, count)
        The PointFields.

    Returns
    -------
    bytes
        The sequence as it sits in a message (it starts and ends 4-aligned there), so that
        a writer of one layout encodes it once.

    """
    # Each PointField is name (padded to 4), offset, datatype, 3 bytes of padding, count.
    return _U32.pack(len(fields)) + b''.join(
        _padded(name) + _FIELD_TAIL.pack(offset, datatype, count)
        for name, offset, datatype, count in fields)


def write_point_cloud2(stamp: Tuple[int, int], frame_id: str, height: int, width: int,
                       fields: bytes, is_bigendian: bool, point_step: int, row_step: int,
                       data: bytes, is_dense: bool) -> bytes:
    """
    Serialize a ``sensor_msgs/msg/PointCloud2`` (little-endian CDR).

    Parameters
    ----------
    stamp : (int, int)
        ``header.stamp`` as ``(sec, nanosec)``.
    frame_id : str
        ``header.frame_id``.
    height, width : int
        The cloud's shape.
    fields : bytes
        The PointFields, as :func:`encode_fields` wrote them.
    is_bigendian : bool
        Byte order of ``data`` (not of the CDR, which is little endian).
    point_step, row_step : int
        Bytes per point and per row.
    data : bytes-like
        The points.
    is_dense : bool
        Whether every point is finite.

    Returns
    -------
    bytes
        What ``rclpy.serialization.serialize_message`` writes for the same message, except
        that padding bytes are zero.

    """
    return b''.join((ENCAPSULATION_LE, _STAMP.pack(*stamp), _padded(frame_id),
                     _SHAPE.pack(height, width), fields,
                     b'\x01\x00\x00\x00' if is_bigendian else b'\x00\x00\x00\x00',
                     _STEPS.pack(point_step, row_step, len(data)), data,
                     b'\x01' if is_dense else b'\x00'))


_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_SHAPE = struct.Struct('<II')
_STEPS = struct.Struct('<III')
_FIELD_TAIL = struct.Struct('<IB3xI')
# A PointField after its name, read in each byte order: offset, datatype, 3 bytes of
# padding, count (the name ends wherever; the offset starts 4-aligned).
_FIELD_TAILS = {'<': _FIELD_TAIL, '>': struct.Struct('>IB3xI')}


def read_header(data: bytes) -> Optional[Tuple[int, int, str]]:
    """
    Read ``(sec, nanosec, frame_id)`` from a serialized message that starts with a Header.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes of a ``PointCloud2``, or of any message whose first field is a
        ``std_msgs/Header``.

    Returns
    -------
    tuple or None
        The stamp and frame id, or None when the bytes are not plain CDR or end early.

    """
    order = _BYTE_ORDERS.get(bytes(data[:2]))
    if order is None or len(data) < 16:
        return None
    sec, nanosec, length = struct.unpack_from(order + 'iII', data, 4)
    if length == 0 or 16 + length > len(data):
        return None
    try:
        frame_id = bytes(data[16:16 + length - 1]).decode('utf-8')
    except UnicodeDecodeError:
        return None
    return sec, nanosec, frame_id
