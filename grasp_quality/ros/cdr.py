"""
CDR bytes of the node's two messages, read and written without message objects.

The node's query path handles one ``sensor_msgs/msg/PointCloud2`` in and one
``diagnostic_msgs/msg/DiagnosticArray`` out per query.  Going through rclpy's
``deserialize_message`` and Python message objects costs more than evaluating a grasp
(about 70 us for a 4-contact cloud in a live node, where every Python object is cache-cold),
so the query path reads and writes the serialized bytes here instead:

* :func:`read_point_cloud2` and :func:`write_point_cloud2` for the query,
* :func:`read_diagnostic_array` for the result (the writer, which formats the result values,
  is :func:`grasp_quality.ros.conversion.results_to_diagnostic_cdr`).

The format is plain CDR (XCDR1, as rmw_fastrtps and rmw_cyclonedds write ROS 2 messages):
a 4-byte encapsulation header (``00 01`` little endian, ``00 00`` big endian, then two
option bytes), then the fields in order, each aligned to its own size counted from the end
of the encapsulation header; a string is a uint32 length (terminator included), its bytes
and a NUL.  Both byte orders are read; little endian is written.  Bytes after the last
field (DDS pads a sample to 4 bytes) are ignored, as rclpy does.

Everything here is plain Python and ``struct``; nothing imports ROS.  The tests check every
function against ``rclpy.serialization`` both ways (its padding bytes are not zeroed, so
equal messages need not be equal bytes).
"""

import struct
from typing import List, NamedTuple, Sequence, Tuple

__all__ = ['CdrError', 'CdrReader', 'PointFieldLayout', 'PointCloud2Layout', 'StatusLayout',
           'DiagnosticArrayLayout', 'read_point_cloud2', 'write_point_cloud2',
           'read_diagnostic_array', 'ENCAPSULATION_LE']

#: Encapsulation header of little-endian plain CDR (what this module writes).
ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_BYTE_ORDERS = {b'\x00\x00': '>', b'\x00\x01': '<'}
# The uint32 and int32 formats of each byte order, compiled once.
_INTEGERS = {order: (struct.Struct(order + 'I'), struct.Struct(order + 'i')) for order in '<>'}
_PADDING = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')


class CdrError(ValueError):
    """The bytes are not the CDR serialization of the expected message; says where."""


class CdrReader:
    """
    Sequential reader of one CDR-serialized message.

    Parameters
    ----------
    data : bytes-like
        The serialized message, encapsulation header first.
    what : str
        The message type, for error messages.

    Raises
    ------
    CdrError
        The encapsulation header is missing or names another encoding.

    """

    __slots__ = ('_data', '_size', '_order', '_position', '_u32', '_i32', '_what')

    def __init__(self, data: bytes, what: str = 'message') -> None:
        self._data = data if isinstance(data, bytes) else bytes(data)
        self._size = len(self._data)
        self._what = what
        order = _BYTE_ORDERS.get(self._data[:2])
        if order is None or self._size < 4:
            raise CdrError(f'not a plain CDR {what}: encapsulation header '
                           f'{self._data[:4].hex() or "missing"}')
        self._order = order
        self._u32, self._i32 = _INTEGERS[order]
        self._position = 4

    @property
    def big_endian(self) -> bool:
        """Whether the message is big endian."""
        return self._order == '>'

    def _truncated(self, start: int, size: int, what: str) -> None:
        raise CdrError(f'truncated {self._what}: {what} needs {size} bytes at byte '
                       f'{start}, only {self._size - start} left')

    # Alignment counts from the end of the 4-byte encapsulation header, so a position is
    # 4-aligned when it is a multiple of 4: (-position) & 3 bytes of padding.

    def uint32(self, what: str = 'uint32') -> int:
        """Read an aligned uint32."""
        start = self._position + (-self._position & 3)
        if start + 4 > self._size:
            self._truncated(start, 4, what)
        self._position = start + 4
        return self._u32.unpack_from(self._data, start)[0]

    def int32(self, what: str = 'int32') -> int:
        """Read an aligned int32."""
        start = self._position + (-self._position & 3)
        if start + 4 > self._size:
            self._truncated(start, 4, what)
        self._position = start + 4
        return self._i32.unpack_from(self._data, start)[0]

    def uint8(self, what: str = 'uint8') -> int:
        """Read one byte (uint8, byte, bool)."""
        start = self._position
        if start >= self._size:
            self._truncated(start, 1, what)
        self._position = start + 1
        return self._data[start]

    def octets(self, what: str = 'sequence') -> memoryview:
        """Read a ``sequence<uint8>``: a view of its bytes, not a copy."""
        return self.sequence_body(self.uint32(what + ' length'), what)

    def sequence_body(self, size: int, what: str = 'sequence') -> memoryview:
        """Read the ``size`` bytes of a ``sequence<uint8>`` whose length was read: a view."""
        start = self._position
        if start + size > self._size:
            self._truncated(start, size, what)
        self._position = start + size
        return memoryview(self._data)[start:start + size]

    def string(self, what: str = 'string') -> str:
        """Read UTF-8 text, dropping its terminator."""
        data, position = self._data, self._position + (-self._position & 3)
        if position + 4 > self._size:
            self._truncated(position, 4, what + ' length')
        size = self._u32.unpack_from(data, position)[0]
        start = position + 4
        if start + size > self._size:
            self._truncated(start, size, what)
        self._position = start + size
        if size == 0:  # some writers send an empty string as length 0
            return ''
        try:
            return data[start:start + size - 1].decode('utf-8')
        except UnicodeDecodeError as error:
            raise CdrError(f'{what} at byte {start} is not UTF-8: {error}') from None

    def header(self) -> Tuple[Tuple[int, int], str]:
        """Read a ``std_msgs/Header``: ``((sec, nanosec), frame_id)``."""
        sec = self.int32('header.stamp.sec')
        nanosec = self.uint32('header.stamp.nanosec')
        return (sec, nanosec), self.string('header.frame_id')


class PointFieldLayout(NamedTuple):
    """One ``sensor_msgs/PointField`` (the attributes of the message, same names)."""

    name: str
    offset: int
    datatype: int
    count: int


class PointCloud2Layout(NamedTuple):
    """
    A ``sensor_msgs/PointCloud2`` read from bytes; ``data`` is a view into them.

    Attributes carry the message's field names; ``stamp`` is ``(sec, nanosec)``.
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


class StatusLayout(NamedTuple):
    """One ``diagnostic_msgs/DiagnosticStatus``; ``values`` as ``(key, value)`` pairs."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: List[Tuple[str, str]]


class DiagnosticArrayLayout(NamedTuple):
    """A ``diagnostic_msgs/DiagnosticArray`` read from bytes."""

    stamp: Tuple[int, int]
    frame_id: str
    status: List[StatusLayout]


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
        The bytes end early, a string is not UTF-8, or the encapsulation is not plain CDR.

    """
    reader = CdrReader(data, 'PointCloud2')
    stamp, frame_id = reader.header()
    raw, big_endian = reader._data, reader.big_endian
    start = reader._position + (-reader._position & 3)
    for encoded, order, layout in _KNOWN_LAYOUTS:
        if order == big_endian and raw.startswith(encoded, start):
            reader._position = start + len(encoded)
            height, width, fields, is_bigendian, point_step, row_step, size = layout
            break
    else:
        height = reader.uint32('height')
        width = reader.uint32('width')
        fields = _read_fields(reader)
        is_bigendian = bool(reader.uint8('is_bigendian'))
        point_step = reader.uint32('point_step')
        row_step = reader.uint32('row_step')
        size = reader.uint32('data length')
        _KNOWN_LAYOUTS.insert(0, (raw[start:reader._position], big_endian, (
            height, width, fields, is_bigendian, point_step, row_step, size)))
        del _KNOWN_LAYOUTS[_MAX_KNOWN_LAYOUTS:]
    payload = reader.sequence_body(size, 'data')
    is_dense = bool(reader.uint8('is_dense'))
    return PointCloud2Layout(stamp, frame_id, height, width, fields, is_bigendian,
                             point_step, row_step, payload, is_dense)


# The encoded layouts seen last (from ``height`` to the length of ``data``, 4-aligned) and
# what they decode to, newest first: a sender's queries nearly always repeat one layout,
# whose bytes are then compared, not parsed.  Equal bytes at the same alignment and in the
# same byte order decode to equal values.
_KNOWN_LAYOUTS: List[Tuple[bytes, bool, tuple]] = []
_MAX_KNOWN_LAYOUTS = 8


def _read_fields(reader: CdrReader) -> Tuple[PointFieldLayout, ...]:
    parsed = []
    for index in range(reader.uint32('fields length')):
        what = f'fields[{index}]'
        name = reader.string(what + '.name')
        offset = reader.uint32(what + '.offset')
        datatype = reader.uint8(what + '.datatype')
        parsed.append(PointFieldLayout(name, offset, datatype, reader.uint32(what + '.count')))
    return tuple(parsed)


def _string(text: str, offset: int) -> Tuple[bytes, int]:
    """Encode a string at payload offset ``offset`` (4-aligned): bytes and the new offset."""
    encoded = text.encode('utf-8') + b'\x00'
    chunk = struct.pack('<I', len(encoded)) + encoded
    return chunk, offset + len(chunk)


_FIELDS_CACHE: dict = {}


def _encode_fields(fields: Sequence[Tuple[str, int, int, int]]) -> bytes:
    """Encode the ``fields`` sequence starting 4-aligned; it also ends 4-aligned."""
    key = fields if isinstance(fields, tuple) else tuple(map(tuple, fields))
    try:
        cached = _FIELDS_CACHE.get(key)
    except TypeError:  # a tuple of lists
        key = tuple(map(tuple, fields))
        cached = _FIELDS_CACHE.get(key)
    if cached is not None:
        return cached
    parts = [struct.pack('<I', len(key))]
    offset = 4
    for name, field_offset, datatype, count in key:
        chunk, offset = _string(name, offset)
        padding = _PADDING[offset & 3]
        parts += [chunk, padding, struct.pack('<IB', field_offset, datatype)]
        offset += len(padding) + 5
        padding = _PADDING[offset & 3]
        parts += [padding, struct.pack('<I', count)]
        offset += len(padding) + 4
    encoded = b''.join(parts)
    if len(_FIELDS_CACHE) < 64:
        _FIELDS_CACHE[key] = encoded
    return encoded


def write_point_cloud2(stamp: Tuple[int, int], frame_id: str, height: int, width: int,
                       fields: Sequence[Tuple[str, int, int, int]], is_bigendian: bool,
                       point_step: int, row_step: int, data: bytes, is_dense: bool) -> bytes:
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
    fields : sequence of (name, offset, datatype, count)
        The PointFields.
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
    # Everything between the stamp and the data repeats from query to query of one sender;
    # it is kept, keyed by what it encodes (only for fields given as a tuple: hashable).
    key = (frame_id, height, width, fields, bool(is_bigendian), point_step, row_step,
           len(data)) if isinstance(fields, tuple) else None
    middle = _MIDDLES.get(key) if key is not None else None
    if middle is None:
        frame, offset = _string(frame_id, 8)
        middle = b''.join((frame, _PADDING[offset & 3], struct.pack('<II', height, width),
                           _encode_fields(fields), struct.pack('<?', bool(is_bigendian)),
                           b'\x00\x00\x00',
                           struct.pack('<III', point_step, row_step, len(data))))
        if key is not None:
            if len(_MIDDLES) >= _MAX_MIDDLES:
                _MIDDLES.clear()
            _MIDDLES[key] = middle
    return b''.join((ENCAPSULATION_LE, _STAMP.pack(*stamp), middle, data,
                     b'\x01' if is_dense else b'\x00'))


_STAMP = struct.Struct('<iI')
# The encoded middles of the clouds written last (see write_point_cloud2), bounded.
_MIDDLES: dict = {}
_MAX_MIDDLES = 64


def read_diagnostic_array(data: bytes) -> DiagnosticArrayLayout:
    """
    Read a serialized ``diagnostic_msgs/msg/DiagnosticArray``.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes as received.

    Returns
    -------
    DiagnosticArrayLayout

    Raises
    ------
    CdrError
        The bytes end early, a string is not UTF-8, or the encapsulation is not plain CDR.

    """
    reader = CdrReader(data, 'DiagnosticArray')
    stamp, frame_id = reader.header()
    statuses = []
    string = reader.string
    for _ in range(reader.uint32('status length')):
        level = reader.uint8('status.level')
        name = string('status.name')
        message = string('status.message')
        hardware_id = string('status.hardware_id')
        values = [(string('key'), string('value')) for _ in range(reader.uint32('values'))]
        statuses.append(StatusLayout(level, name, message, hardware_id, values))
    return DiagnosticArrayLayout(stamp, frame_id, statuses)
