"""
CDR bytes of a ``diagnostic_msgs/msg/DiagnosticArray``, scanned and written by compiled loops.

A query's answer holds one status per grasp and 31 strings per status: 310,000 strings for
10,000 grasps.  A Python loop over them costs more than evaluating the grasps, so both
directions are compiled (numba) and work on string *offsets*:

* :func:`scan_diagnostic_array` walks the bytes once and finds every string's start and
  length, checking every bound, every terminator and UTF-8 on the way (damaged bytes give
  a :class:`~.cdr.CdrError` naming the field, the status and the byte).  What is decoded,
  and how, is up to the caller: :func:`read_diagnostic_array` makes every string Python
  text; :mod:`grasp_quality.ros.result_reader` parses the values of a result column by
  column straight from the offsets.
* :func:`write_diagnostic_array_slices` (and :func:`write_diagnostic_array`, one slice)
  take the statuses' texts column by column (a text per status, or one for all), join and
  encode them at once, and a compiled loop lays out lengths, terminators and padding.

The format is that of :mod:`grasp_quality.ros.cdr` (plain CDR, XCDR1): strings are a uint32
length (terminator included), the bytes and a NUL, each length 4-aligned; a status is its
level byte, name, message, hardware_id and a sequence of key/value pairs.
"""

import struct
from typing import Any, Iterable, List, NamedTuple, Sequence, Tuple, Union

import numba
import numpy as np

from .cdr import CdrError, CdrReader, ENCAPSULATION_LE

__all__ = ['Column', 'ScannedArray', 'scan_diagnostic_array', 'StatusLayout',
           'DiagnosticArrayLayout', 'read_diagnostic_array', 'write_diagnostic_array',
           'write_diagnostic_array_slices']

# What each field code of the compiled scan names, for error messages.
_FIELDS = ('status.level', 'status.name', 'status.message', 'status.hardware_id',
           'status.values length', 'values.key', 'values.value')
_TRUNCATED, _UNTERMINATED, _NOT_UTF8 = 1, 2, 3
# Fewest bytes a status takes: its level, three string lengths and the values' length.
_MIN_STATUS_BYTES = 17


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


class ScannedArray(NamedTuple):
    """
    Where every string of a serialized DiagnosticArray is; the texts themselves stay bytes.

    Attributes
    ----------
    data : bytes
        The message's bytes.
    buffer : (size,) ndarray of uint8
        The same bytes as an array (no copy).
    stamp : (int, int)
        ``header.stamp``.
    frame_id : str
        ``header.frame_id``.
    levels : (S,) ndarray of uint8
        Each status' level.
    texts : (S, 3, 2) ndarray of int64
        Start and length (terminator excluded) of each status' name, message and
        hardware_id.
    first_value : (S + 1,) ndarray of int64
        Status ``s``'s values are ``values[first_value[s]:first_value[s + 1]]``.
    values : (V, 2, 2) ndarray of int64
        Start and length of each value's key and text, all statuses' in order.

    """

    data: bytes
    buffer: np.ndarray
    stamp: Tuple[int, int]
    frame_id: str
    levels: np.ndarray
    texts: np.ndarray
    first_value: np.ndarray
    values: np.ndarray

    def text(self, start: int, length: int) -> str:
        """Return the string at ``start`` (checked UTF-8 by the scan)."""
        return self.data[start:start + length].decode()


@numba.njit(cache=True, nogil=True)
def _u32(data: np.ndarray, at: int, big_endian: bool) -> int:
    a, b, c, d = np.int64(data[at]), np.int64(data[at + 1]), np.int64(data[at + 2]), \
        np.int64(data[at + 3])
    if big_endian:
        return (a << 24) | (b << 16) | (c << 8) | d
    return (d << 24) | (c << 16) | (b << 8) | a


@numba.njit(cache=True, nogil=True)
def _check_text(data: np.ndarray, start: int, end: int) -> Tuple[int, int]:
    """Check ``data[start:end]`` is UTF-8 without NUL and ``data[end]`` is NUL: (code, at)."""
    if data[end] != 0:
        return _UNTERMINATED, end
    at = start
    while at < end:
        byte = data[at]
        if byte < 0x80:
            if byte == 0:
                return _UNTERMINATED, at
            at += 1
            continue
        # Python's strict decoder: no overlong forms, no surrogates, nothing past U+10FFFF.
        low, high = 0x80, 0xBF
        if 0xC2 <= byte <= 0xDF:
            need = 1
        elif byte == 0xE0:
            need, low = 2, 0xA0
        elif 0xE1 <= byte <= 0xEC or byte == 0xEE or byte == 0xEF:
            need = 2
        elif byte == 0xED:
            need, high = 2, 0x9F
        elif byte == 0xF0:
            need, low = 3, 0x90
        elif 0xF1 <= byte <= 0xF3:
            need = 3
        elif byte == 0xF4:
            need, high = 3, 0x8F
        else:
            return _NOT_UTF8, at
        if at + need >= end or not low <= data[at + 1] <= high:
            return _NOT_UTF8, at
        for following in range(2, need + 1):
            if not 0x80 <= data[at + following] <= 0xBF:
                return _NOT_UTF8, at
        at += need + 1
    return 0, 0


# Inlined into the scan: a call per string made a 10,000-grasp read ~10 % slower.
@numba.njit(cache=True, nogil=True, inline='always')
def _string_at(data: np.ndarray, position: int, size: int, big_endian: bool):
    """Read the CDR string at ``position``: (error code, byte, start, length, next position)."""
    position += -position & 3
    if position + 4 > size:
        return _TRUNCATED, position, 0, 0, position
    length = _u32(data, position, big_endian)
    position += 4
    if position + length > size:
        return _TRUNCATED, position, 0, 0, position
    if length:
        code, at = _check_text(data, position, position + length - 1)
        if code:
            return code, at, 0, 0, position
    return 0, 0, position, max(length - 1, 0), position + length


@numba.njit(cache=True, nogil=True)
def _scan(data: np.ndarray, position: int, count: int, big_endian: bool):
    """Find every status string; returns (error code, status, field, byte, arrays...)."""
    size = data.size
    capacity = min(count, max(size - position, 0) // _MIN_STATUS_BYTES + 1)
    levels = np.empty(capacity, np.uint8)
    texts = np.empty((capacity, 3, 2), np.int64)
    first = np.zeros(capacity + 1, np.int64)
    values = np.empty((max(capacity, 16), 2, 2), np.int64)
    used = 0
    for status in range(count):
        first[min(status, capacity)] = used
        if status >= capacity or position >= size:
            return _TRUNCATED, status, 0, position, levels, texts, first, values[:used]
        levels[status] = data[position]
        position += 1
        for field in range(3):
            code, at, start, length, position = _string_at(data, position, size, big_endian)
            if code:
                return code, status, field + 1, at, levels, texts, first, values[:used]
            texts[status, field, 0] = start
            texts[status, field, 1] = length
        position += -position & 3
        if position + 4 > size:
            return _TRUNCATED, status, 4, position, levels, texts, first, values[:used]
        pairs = _u32(data, position, big_endian)
        position += 4
        for _ in range(pairs):
            if used == values.shape[0]:
                grown = np.empty((2 * used, 2, 2), np.int64)
                grown[:used] = values
                values = grown
            for part in range(2):
                code, at, start, length, position = _string_at(data, position, size,
                                                               big_endian)
                if code:
                    return code, status, part + 5, at, levels, texts, first, values[:used]
                values[used, part, 0] = start
                values[used, part, 1] = length
            used += 1
    first[count] = used
    return 0, count, 0, position, levels, texts, first, values[:used]


def scan_diagnostic_array(data: bytes) -> ScannedArray:
    """
    Find every string of a serialized ``diagnostic_msgs/msg/DiagnosticArray``.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes as received (either byte order).

    Returns
    -------
    ScannedArray
        The header, and each status' level and string offsets.

    Raises
    ------
    CdrError
        The bytes end early, a string lacks its terminator, holds a NUL or is not UTF-8, or
        the encapsulation is not plain CDR; the message names the field, the status and
        the byte.

    """
    reader = CdrReader(data, 'DiagnosticArray')
    stamp, frame_id = reader.header()
    count = reader.uint32('status length')
    raw = reader._data
    buffer = np.frombuffer(raw, dtype=np.uint8)
    code, status, field, at, levels, texts, first, values = _scan(
        buffer, reader._position, count, reader.big_endian)
    if code:
        what = _FIELDS[field]
        if code == _TRUNCATED:
            raise CdrError(f'truncated DiagnosticArray: {what} of status {status} ends '
                           f'beyond the {len(raw)} bytes')
        if code == _UNTERMINATED:
            raise CdrError(f'{what} of status {status} at byte {at} does not end with its '
                           'NUL terminator or has a NUL inside')
        raise CdrError(f'{what} of status {status} is not UTF-8 at byte {at}')
    return ScannedArray(raw, buffer, stamp, frame_id, levels, texts, first, values)


def read_diagnostic_array(data: bytes) -> DiagnosticArrayLayout:
    """
    Read a serialized ``diagnostic_msgs/msg/DiagnosticArray``, every string as text.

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
        As :func:`scan_diagnostic_array`.

    """
    scanned = scan_diagnostic_array(data)
    raw = scanned.data
    values = [(raw[k:k + kl].decode(), raw[v:v + vl].decode())
              for k, kl, v, vl in scanned.values.reshape(-1, 4).tolist()]
    first = scanned.first_value.tolist()
    statuses = [StatusLayout(level, raw[n:n + nl].decode(), raw[m:m + ml].decode(),
                             raw[h:h + hl].decode(), values[first[s]:first[s + 1]])
                for s, (level, (n, nl, m, ml, h, hl)) in enumerate(zip(
                    scanned.levels.tolist(), scanned.texts.reshape(-1, 6).tolist()))]
    return DiagnosticArrayLayout(scanned.stamp, scanned.frame_id, statuses)


# ---------------------------------------------------------------------------------------------
# Writing


#: A column of status texts: one text per status, or one ``str`` for every status.
Column = Union[str, Sequence[str]]


@numba.njit(cache=True, nogil=True)
def _put_u32(out: np.ndarray, at: int, value: int) -> None:
    out[at] = value & 0xFF
    out[at + 1] = (value >> 8) & 0xFF
    out[at + 2] = (value >> 16) & 0xFF
    out[at + 3] = (value >> 24) & 0xFF


@numba.njit(cache=True, nogil=True)
def _lay_out(blob: np.ndarray, per_status: np.ndarray, levels: np.ndarray,
             end: int) -> Tuple[np.ndarray, int, int]:
    """
    Lay out statuses whose strings are name, message, hardware_id, key, value, key, ....

    ``blob`` holds the columns' texts, NUL-separated, column after column: string ``c`` of
    every status is a text of column ``c``, which has one text per status where
    ``per_status[c]``, else one for all.  ``end`` is where the bytes before end, modulo 4.
    Returns the bytes, where they end (modulo 4), and the texts found in ``blob`` (not as
    many as the columns need if a text held a NUL).
    """
    count = levels.size
    strings = per_status.size
    first = np.zeros(strings + 1, np.int64)
    for column in range(strings):
        first[column + 1] = first[column] + (count if per_status[column] else 1)
    starts = np.empty(first[strings], np.int64)
    lengths = np.empty(first[strings], np.int64)
    piece, start = 0, 0
    for at in range(blob.size + 1):
        if at == blob.size or blob[at] == 0:
            if piece < starts.size:
                starts[piece] = start
                lengths[piece] = at - start
            piece += 1
            start = at + 1
    if piece != starts.size:
        return np.zeros(0, np.uint8), end, piece
    pairs = (strings - 3) // 2
    position = end
    for status in range(count):
        position += 1
        for string in range(strings):
            if string == 3:
                position += (-position & 3) + 4
            text = first[string] + (status if per_status[string] else 0)
            position += (-position & 3) + 4 + lengths[text] + 1
        if strings == 3:
            position += (-position & 3) + 4
    out = np.zeros(position - end, np.uint8)
    at = 0                                 # out[at] is at position (at + end) of the message
    for status in range(count):
        out[at] = levels[status]
        at += 1
        for string in range(strings):
            if string == 3:
                at += -(at + end) & 3
                _put_u32(out, at, pairs)
                at += 4
            at += -(at + end) & 3
            text = first[string] + (status if per_status[string] else 0)
            length = lengths[text]
            _put_u32(out, at, length + 1)
            at += 4
            begin = starts[text]
            for offset in range(length):
                out[at + offset] = blob[begin + offset]
            at += length + 1
        if strings == 3:
            at += -(at + end) & 3
            _put_u32(out, at, 0)
            at += 4
    return out, (at + end) & 3, piece


def _statuses_bytes(levels: Sequence[int], columns: Sequence[Column],
                    end: int) -> Tuple[memoryview, int]:
    """Lay out statuses given column by column (a ``str`` column: one text for all)."""
    count = len(levels)
    texts: List[str] = []
    per_status = bytearray(len(columns))
    for index, column in enumerate(columns):
        if isinstance(column, str):
            texts.append(column)
            continue
        if len(column) != count:
            raise ValueError(f'{count} levels and a column of {len(column)} texts do not fit')
        texts.extend(column)
        per_status[index] = 1
    blob = '\x00'.join(texts).encode('utf-8')
    out, end, found = _lay_out(np.frombuffer(blob, dtype=np.uint8),
                               np.frombuffer(per_status, dtype=np.bool_),
                               np.frombuffer(bytes(levels), dtype=np.uint8), end)
    if found != len(texts):
        raise ValueError(f'{found - len(texts)} NUL characters in the texts: a CDR string '
                         'cannot carry one')
    return memoryview(out), end


def _head(stamp: Tuple[int, int], frame_id: str, count: int) -> bytes:
    frame = frame_id.encode('utf-8') + b'\x00'
    head = ENCAPSULATION_LE + struct.pack('<iII', stamp[0], stamp[1], len(frame)) + frame
    return head + b'\x00' * (-len(head) & 3) + struct.pack('<I', count)


def write_diagnostic_array_slices(
        stamp: Tuple[int, int], frame_id: str, count: int,
        slices: Iterable[Tuple[Sequence[int], Sequence[Column]]]) -> bytes:
    """
    Serialize a ``DiagnosticArray`` of ``count`` statuses given slice by slice (little endian).

    Every status has the same number of values; a slice's columns are its statuses' names,
    messages and hardware_ids, then each value's key and text, in order.  A slice is written
    and dropped before the next is taken, so a large message costs its bytes and one slice's
    texts.

    Parameters
    ----------
    stamp : (int, int)
        ``header.stamp``.
    frame_id : str
        ``header.frame_id``.
    count : int
        Statuses in all slices together.
    slices : iterable of (levels, columns)
        Consecutive statuses: their levels (0 to 255) and ``3 + 2 K`` columns, each a
        sequence of one text per status or one ``str`` for all.

    Returns
    -------
    bytes
        What ``rclpy.serialization.serialize_message`` writes for the same message, except
        that padding bytes are zero.

    Raises
    ------
    ValueError
        A column's length differs from its slice's, a slice has an even number of columns
        or fewer than 3, a text holds a NUL, or the slices hold other than ``count``
        statuses.

    """
    parts: List[Any] = [_head(stamp, frame_id, count)]
    end = 0          # where the bytes so far end, modulo 4 (the count ends 4-aligned)
    written = 0
    for levels, columns in slices:
        if len(columns) < 3 or len(columns) % 2 == 0:
            raise ValueError(f'{len(columns)} columns: a status has a name, a message, a '
                             'hardware_id and key/value pairs')
        piece, end = _statuses_bytes(levels, columns, end)
        parts.append(piece)
        written += len(levels)
    if written != count:
        raise ValueError(f'{written} statuses in the slices, {count} announced')
    return b''.join(parts)


def write_diagnostic_array(stamp: Tuple[int, int], frame_id: str, levels: Sequence[int],
                           names: Sequence[str], messages: Sequence[str], hardware_id: str,
                           keys: Sequence[str], columns: Sequence[Sequence[str]]) -> bytes:
    """
    Serialize a ``diagnostic_msgs/msg/DiagnosticArray`` given column-wise (little endian).

    Every status has the same ``hardware_id`` and the same keys, in order; status ``i``'s
    value of key ``k`` is ``columns[k][i]``.

    Parameters
    ----------
    stamp : (int, int)
        ``header.stamp``.
    frame_id : str
        ``header.frame_id``.
    levels : sequence of int
        The level of each of S statuses (0 to 255).
    names, messages : sequence of str
        S names and S messages.
    hardware_id : str
        Every status' ``hardware_id``.
    keys : sequence of str
        K keys.
    columns : sequence of K sequences of S str
        The values, key by key.

    Returns
    -------
    bytes
        As :func:`write_diagnostic_array_slices`.

    Raises
    ------
    ValueError
        The sequences differ in length, or a text holds a NUL.

    """
    count = len(levels)
    if not len(names) == len(messages) == count or len(columns) != len(keys) or any(
            len(column) != count for column in columns):
        raise ValueError(f'{count} levels, {len(names)} names, {len(messages)} messages, '
                         f'{len(keys)} keys and columns of '
                         f'{sorted({len(column) for column in columns})} values do not fit')
    text: List[Column] = [list(names), list(messages), str(hardware_id)]
    for key, column in zip(keys, columns):
        text += [str(key), list(column)]
    return write_diagnostic_array_slices(stamp, frame_id, count, [(levels, text)])
