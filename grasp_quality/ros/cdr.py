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
field (DDS pads a sample to 4 bytes) are ignored, as rclpy does.  The tests check both
functions against ``rclpy.serialization`` both ways.  What cannot be read is a
:class:`CdrError` with a code of :mod:`grasp_quality.core.codes` (CLOUD_NOT_CDR,
CLOUD_TRUNCATED, CLOUD_BAD_STRING).
"""

import struct
from typing import Iterable, NamedTuple, Optional, Sequence, Tuple

from ..core.codes import Code, describe

__all__ = ['CdrError', 'PointFieldLayout', 'PointCloud2Layout', 'KnownFields', 'known_fields',
           'read_point_cloud2', 'write_point_cloud2', 'encode_fields', 'read_header']

_BYTE_ORDERS = {b'\x00\x00': '>', b'\x00\x01': '<'}
# In each byte order: the header's stamp and frame length, the shape, a PointField after its
# name (offset, datatype, 3 bytes of padding, count), a length, the steps and data length.
_FORMATS = {order: tuple(struct.Struct(order + text)
                         for text in ('iII', 'II', 'IB3xI', 'I', 'III')) for order in '<>'}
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


def _read_fields(data: bytes, position: int,
                 order: str) -> Tuple[Tuple[PointFieldLayout, ...], int]:
    """Read a ``PointField[]`` whose count starts at ``position``; return it and its end."""
    _, _, tail, u32, _ = _FORMATS[order]
    total = u32.unpack_from(data, position)[0]
    position += 4
    fields = []
    for _ in range(total):
        position += -position & 3
        start = position + 4
        position = start + u32.unpack_from(data, position)[0]
        name = _text(data, start, position)
        position += -position & 3
        offset, datatype, count = tail.unpack_from(data, position)
        position += tail.size
        fields.append(_point_field((name, offset, datatype, count)))
    return tuple(fields), position


#: Encoded field lists (:func:`encode_fields`) with the fields they read as.
KnownFields = Tuple[Tuple[bytes, Tuple[PointFieldLayout, ...]], ...]


def known_fields(encoded: Iterable[bytes]) -> KnownFields:
    """Read writers' encoded field lists once, for :func:`read_point_cloud2`'s ``known``."""
    return tuple((block, _read_fields(block, 0, '<')[0]) for block in encoded)


def read_point_cloud2(data: bytes, known: KnownFields = ()) -> PointCloud2Layout:
    """
    Read a serialized ``sensor_msgs/msg/PointCloud2``.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes as received.
    known : KnownFields
        Little-endian field lists (:func:`known_fields`) taken as they are where they match.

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
    data = data if isinstance(data, bytes) else bytes(data)
    size = len(data)
    order = _BYTE_ORDERS.get(data[:2])
    if order is None or size < 4:
        raise CdrError(Code.CLOUD_NOT_CDR)
    header, shape, _, _, steps = _FORMATS[order]
    # Alignment counts from the end of the 4-byte encapsulation header, so a position is
    # 4-aligned when it is a multiple of 4: (-position) & 3 bytes of padding.
    try:
        sec, nanosec, length = header.unpack_from(data, 4)
        position = 16 + length
        frame_id = _text(data, 16, position)
        position += -position & 3
        height, width = shape.unpack_from(data, position)
        position += 8
        # A writer's field list in one comparison buys about 12 % of node_roundtrip_ratio
        # (1.47 against 1.68; parsing an answer's 24 fields takes 50 us).
        for encoded, fields in known if order == '<' else ():
            if data.startswith(encoded, position):
                position += len(encoded)
                break
        else:
            fields, position = _read_fields(data, position, order)
        is_bigendian = data[position] != 0
        position += 1 + (-(position + 1) & 3)
        point_step, row_step, length = steps.unpack_from(data, position)
        start = position + 12
        if start + length >= size:
            raise CdrError(Code.CLOUD_TRUNCATED, size)
    except (struct.error, IndexError):
        raise CdrError(Code.CLOUD_TRUNCATED, size) from None
    return PointCloud2Layout((sec, nanosec), frame_id, height, width, fields,
                             is_bigendian, point_step, row_step,
                             memoryview(data)[start:start + length], data[start + length] != 0,
                             start)


def _padded(text: str) -> bytes:
    """Encode a string that starts 4-aligned, padded so that what follows is aligned too."""
    encoded = text.encode('utf-8') + b'\x00'
    return _U32.pack(len(encoded)) + encoded + _PADDING[(4 + len(encoded)) & 3]


def encode_fields(fields: Sequence[Tuple[str, int, int, int]]) -> bytes:
    """
    Encode a ``sensor_msgs/PointField[]`` for :func:`write_point_cloud2`.

    ``fields`` are (name, offset, datatype, count); the bytes are the sequence as it sits in
    a message (starting and ending 4-aligned), so a writer of one layout encodes it once.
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

    The arguments are the message's attributes (``stamp`` as ``(sec, nanosec)``, ``fields``
    as :func:`encode_fields` wrote them); the bytes are what ``serialize_message`` writes for
    the same message, except that padding bytes are zero.
    """
    return b''.join((b'\x00\x01\x00\x00', _STAMP.pack(*stamp), _padded(frame_id),
                     _SHAPE.pack(height, width), fields,
                     b'\x01\x00\x00\x00' if is_bigendian else b'\x00\x00\x00\x00',
                     _STEPS.pack(point_step, row_step, len(data)), data,
                     b'\x01' if is_dense else b'\x00'))


_STAMP = struct.Struct('<iI')
_, _SHAPE, _FIELD_TAIL, _U32, _STEPS = _FORMATS['<']


def read_header(data: bytes) -> Optional[Tuple[int, int, str]]:
    """
    Read ``(sec, nanosec, frame_id)`` from a serialized message that starts with a Header.

    The header is read as :func:`read_point_cloud2` reads it; None when the bytes are not
    plain CDR, end early or hold a frame id that is not NUL-terminated UTF-8.
    """
    try:
        header = _FORMATS[_BYTE_ORDERS[bytes(data[:2])]][0]
        sec, nanosec, length = header.unpack_from(data, 4)
        return sec, nanosec, _text(bytes(data[:16 + length]), 16, 16 + length)
    except (KeyError, struct.error, CdrError):      # not CDR, too short, a bad frame id
        return None
