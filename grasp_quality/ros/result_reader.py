"""
The result reader: a query's answer bytes to statuses, or to one BatchResult, column-wise.

One reader with two ends.  :func:`~.diagnostic_cdr.scan_diagnostic_array` finds every
string of the answer once (checking bounds, terminators and UTF-8); then each of the node's
:data:`~.result_status.VALUE_KEYS` is a column of offsets, parsed for all statuses at once
(numbers gathered into fixed-width byte arrays and converted by numpy, which parses
``repr`` floats, ``'inf'`` and ``'nan'``; booleans compared as bytes).  From those columns

* :func:`cdr_to_statuses` builds a :class:`~.result_status.GraspStatus` per status (the
  general end: any keys, query-level errors, statuses read one by one), and
* :func:`cdr_to_batch` builds a :class:`~grasp_quality.core.BatchResult` directly (what
  ``GraspQualityClient.evaluate_batch`` returns: no Python object per value).

Statuses named neither ``grasp_quality/grasp/<id>`` nor ``grasp_quality/query`` (the MAC
of :func:`~.answer_auth.sign_result`, say) are skipped.  A number's text is at most
:data:`MAX_NUMBER_TEXT` bytes (``repr`` of a float64 takes 24).
"""

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

from diagnostic_msgs.msg import DiagnosticArray
import numba
import numpy as np
from rclpy.serialization import serialize_message

from .diagnostic_cdr import scan_diagnostic_array
from .result_status import (GRASP_STATUS_PREFIX, GraspStatus, MARGINAL_NOT_CLOSURE_TEXT,
                            MEASURE_KEYS, NOT_CLOSURE_TEXT, QUERY_STATUS_NAME, QueryError,
                            VALUE_KEYS)
from ..core.results import BatchResult

__all__ = ['cdr_to_statuses', 'cdr_to_batch', 'diagnostic_array_to_statuses',
           'MAX_NUMBER_TEXT']

#: Longest text read as a number, bytes.
MAX_NUMBER_TEXT = 64

_FLOAT_KEYS = ('quality', 'q_p3', 'q_p4', 'epsilon', 'margin', 'eval_time_us')
_INT_KEYS = ('grasp_id', 'n_contacts', 'cone_edges')
_BOOL_KEYS = ('force_closure', 'marginal')
# The keys read into columns: the measure keys follow the others when a status has them.
_READ_KEYS = VALUE_KEYS + MEASURE_KEYS
_KEY_INDEX = {key: index for index, key in enumerate(_READ_KEYS)}
_KEY_BLOB = np.frombuffer(''.join(_READ_KEYS).encode(), dtype=np.uint8)
_KEY_STARTS = np.cumsum([0] + [len(k) for k in _READ_KEYS[:-1]]).astype(np.int64)
_KEY_LENGTHS = np.array([len(k) for k in _READ_KEYS], dtype=np.int64)
_GRASP, _QUERY = 1, 2
_NOT_CLOSURE = np.frombuffer(NOT_CLOSURE_TEXT.encode(), dtype=np.uint8)
_MARGINAL_NOT_CLOSURE = np.frombuffer(MARGINAL_NOT_CLOSURE_TEXT.encode(), dtype=np.uint8)


@numba.njit(cache=True, nogil=True)
def _same_bytes(data: np.ndarray, a: int, b: int, length: int) -> bool:
    for offset in range(length):
        if data[a + offset] != data[b + offset]:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _status_kinds(data: np.ndarray, names: np.ndarray, prefix: np.ndarray,
                  query: np.ndarray) -> np.ndarray:
    """1 for a status named prefix + something, 2 for the query status, 0 for others."""
    kinds = np.zeros(names.shape[0], np.int64)
    for status in range(names.shape[0]):
        start, length = names[status, 0], names[status, 1]
        if length == query.size and np.all(data[start:start + length] == query):
            kinds[status] = _QUERY
        elif length >= prefix.size and np.all(data[start:start + prefix.size] == prefix):
            kinds[status] = _GRASP
    return kinds


@numba.njit(cache=True, nogil=True)
def _match_keys(data: np.ndarray, first: np.ndarray, values: np.ndarray, kept: np.ndarray,
                keys: np.ndarray, key_starts: np.ndarray,
                key_lengths: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Find each kept status' value of each key: start and length (0 where none).

    The last of repeated keys counts; ``extra`` says whether a status has other keys.
    """
    count = key_starts.size
    starts = np.zeros((kept.size, count), np.int64)
    lengths = np.zeros((kept.size, count), np.int64)
    extra = np.zeros(kept.size, np.bool_)
    for index in range(kept.size):
        status = kept[index]
        for row in range(first[status], first[status + 1]):
            start, length = values[row, 0, 0], values[row, 0, 1]
            found = -1
            guess = row - first[status]       # the node writes the keys in order
            for attempt in range(count + 1):
                key = guess if attempt == 0 else attempt - 1
                if key >= count or key_lengths[key] != length:
                    continue
                same = True
                for offset in range(length):
                    if data[start + offset] != keys[key_starts[key] + offset]:
                        same = False
                        break
                if same:
                    found = key
                    break
            if found < 0:
                extra[index] = True
            else:
                starts[index, found] = values[row, 1, 0]
                lengths[index, found] = values[row, 1, 1]
    return starts, lengths, extra


@numba.njit(cache=True, nogil=True)
def _gather(data: np.ndarray, starts: np.ndarray, lengths: np.ndarray,
            width: int) -> np.ndarray:
    out = np.zeros((starts.size, width), np.uint8)
    for item in range(starts.size):
        out[item, :lengths[item]] = data[starts[item]:starts[item] + lengths[item]]
    return out


@numba.njit(cache=True, nogil=True)
def _new_runs(data: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Whether each text differs from the one before it (the first always does)."""
    new = np.ones(starts.size, np.bool_)
    for item in range(1, starts.size):
        length = lengths[item]
        new[item] = length != lengths[item - 1] or not _same_bytes(
            data, starts[item], starts[item - 1], length)
    return new


@numba.njit(cache=True, nogil=True)
def _reason_starts(data: np.ndarray, messages: np.ndarray, valid: np.ndarray,
                   plain: np.ndarray, marginal: np.ndarray) -> np.ndarray:
    """Where the reason starts in each valid status' message that gives one (else -1)."""
    out = np.full(messages.shape[0], -1, np.int64)
    for status in range(messages.shape[0]):
        if not valid[status]:
            continue
        start, length = messages[status, 0], messages[status, 1]
        for prefix in (plain, marginal):
            if length >= prefix.size and np.all(data[start:start + prefix.size] == prefix):
                out[status] = start + prefix.size
                break
    return out


class _Column:
    """One key's texts over the kept statuses: start and length, ``present`` if not ''."""

    __slots__ = ('starts', 'lengths', 'present')

    def __init__(self, starts: np.ndarray, lengths: np.ndarray) -> None:
        self.starts, self.lengths, self.present = starts, lengths, lengths > 0


class _Answer:
    """A scanned answer: its grasp and query statuses, and their values as columns."""

    def __init__(self, data: bytes) -> None:
        scanned = scan_diagnostic_array(data)
        self.scanned = scanned
        buffer = scanned.buffer
        kinds = _status_kinds(buffer, scanned.texts[:, 0],
                              np.frombuffer(GRASP_STATUS_PREFIX.encode(), dtype=np.uint8),
                              np.frombuffer(QUERY_STATUS_NAME.encode(), dtype=np.uint8))
        self.kept = np.flatnonzero(kinds).astype(np.int64)
        self.is_query = kinds[self.kept] == _QUERY
        self.starts, self.lengths, self.extra = _match_keys(
            buffer, scanned.first_value, scanned.values, self.kept, _KEY_BLOB, _KEY_STARTS,
            _KEY_LENGTHS)

    def __len__(self) -> int:
        return int(self.kept.size)

    def column(self, key: str) -> _Column:
        index = _KEY_INDEX[key]
        return _Column(self.starts[:, index], self.lengths[:, index])

    def _where(self, index: int) -> str:
        return f'status {int(self.kept[index])}'

    def _text(self, start: int, length: int) -> str:
        return self.scanned.text(start, length)

    def numbers(self, key: str, column: _Column, dtype: Any, default: Any) -> np.ndarray:
        """Parse a column of numbers; ``default`` where a status sends none."""
        out = np.full(len(self), default, dtype=dtype)
        present = np.flatnonzero(column.present)
        if not present.size:
            return out
        starts, lengths = column.starts[present], column.lengths[present]
        width = int(lengths.max())
        if width > MAX_NUMBER_TEXT:
            index = int(present[np.argmax(lengths)])
            raise ValueError(f'value {key!r} of {self._where(index)} is {width} bytes long; '
                             f'a number takes at most {MAX_NUMBER_TEXT}')
        new = _new_runs(self.scanned.buffer, starts, lengths)
        texts = _gather(self.scanned.buffer, starts[new], lengths[new], width).view(
            f'S{width}')[:, 0]
        try:
            parsed = texts.astype(dtype)
        except (ValueError, OverflowError):
            for index, text in zip(present[new].tolist(), texts.tolist()):
                if not _parses(text, dtype):
                    raise ValueError(f'value {key!r} of {self._where(index)} is '
                                     f'{text.decode()!r}; expected a number') from None
            raise
        out[present] = parsed[np.cumsum(new) - 1]
        return out

    def booleans(self, key: str, column: _Column) -> Tuple[np.ndarray, np.ndarray]:
        """Return the values (False where none) and where a status sends one."""
        width = 5
        texts = _gather(self.scanned.buffer, column.starts,
                        np.minimum(column.lengths, width + 1), width + 1).view('S6')[:, 0]
        true, false = texts == b'true', texts == b'false'
        bad = np.flatnonzero(column.present & ~true & ~false)
        if bad.size:
            index = int(bad[0])
            text = self._text(int(column.starts[index]), int(column.lengths[index]))
            raise ValueError(f'value {key!r} of {self._where(index)} is {text!r}; expected '
                             "'true' or 'false'")
        return true, column.present

    def texts(self, column: _Column, indices: Optional[np.ndarray] = None) -> List[
            Optional[str]]:
        """Decode a column ('' is None), each run of equal texts once."""
        starts, lengths = column.starts, column.lengths
        if indices is not None:
            starts, lengths = starts[indices], lengths[indices]
        new = _new_runs(self.scanned.buffer, starts, lengths)
        raw = self.scanned.data
        decoded = np.empty(int(new.sum()), dtype=object)
        decoded[:] = [raw[start:start + length].decode() if length else None
                      for start, length in zip(starts[new].tolist(), lengths[new].tolist())]
        return decoded[np.cumsum(new) - 1].tolist()

    def friction(self, column: _Column) -> List[Any]:
        """Per-grasp friction: a float, a tuple of floats for per-contact values, or None."""
        buffer = self.scanned.buffer
        listed = column.present & (buffer[column.starts] == ord('['))
        scalars = self.numbers('friction', _Column(column.starts, np.where(
            listed, 0, column.lengths)), np.float64, math.nan).tolist()
        out: List[Any] = [v if ok else None for v, ok in zip(
            scalars, (column.present & ~listed).tolist())]
        for index in np.flatnonzero(listed).tolist():
            text = self._text(int(column.starts[index]), int(column.lengths[index]))
            inner = text.strip('[]').strip()
            try:
                out[index] = tuple(float(f) for f in inner.split(',')) if inner else ()
            except ValueError:
                raise ValueError(f"value 'friction' of {self._where(index)} is {text!r}; "
                                 'expected a number or a list of numbers') from None
        return out

    def grasp_ids(self) -> np.ndarray:
        """Parse the ids the grasp statuses' names carry (0 for the query status)."""
        names = self.scanned.texts[self.kept, 0]
        skip = len(GRASP_STATUS_PREFIX)
        column = _Column(names[:, 0] + skip, np.where(self.is_query, 0, names[:, 1] - skip))
        unnamed = np.flatnonzero(~self.is_query & ~column.present)
        if unnamed.size:
            raise ValueError(f'{self._where(int(unnamed[0]))} is named '
                             f'{GRASP_STATUS_PREFIX!r}: it lacks its grasp id')
        return self.numbers('grasp id', column, np.int64, 0)

    def messages(self, indices: np.ndarray) -> List[str]:
        texts = self.scanned.texts[self.kept[indices], 1]
        raw = self.scanned.data
        return [raw[s:s + n].decode() for s, n in texts.tolist()]

    def reasons(self, valid: np.ndarray) -> List[str]:
        """Return the reason each status' message gives for not force closure ('')."""
        messages = self.scanned.texts[self.kept, 1]
        starts = _reason_starts(self.scanned.buffer, messages, valid, _NOT_CLOSURE,
                                _MARGINAL_NOT_CLOSURE)
        out = np.full(len(self), '', dtype=object)
        given = np.flatnonzero(starts >= 0)
        raw = self.scanned.data
        ends = (messages[given, 0] + messages[given, 1]).tolist()
        out[given] = [raw[start:end].decode()
                      for start, end in zip(starts[given].tolist(), ends)]
        return out.tolist()

    def values(self) -> Tuple[Tuple[str, ...], List[List[Any]]]:
        """Every key's parsed values, as columns (None where a status sends none)."""
        columns: List[List[Any]] = []
        for key in VALUE_KEYS:
            column = self.column(key)
            present = column.present.tolist()
            if key in _FLOAT_KEYS or key in _INT_KEYS:
                dtype = np.float64 if key in _FLOAT_KEYS else np.int64
                parsed = self.numbers(key, column, dtype, 0).tolist()
                columns.append([v if ok else None for v, ok in zip(parsed, present)])
            elif key in _BOOL_KEYS:
                values, _ = self.booleans(key, column)
                columns.append([v if ok else None for v, ok in zip(values.tolist(), present)])
            elif key == 'friction':
                columns.append(self.friction(column))
            else:
                columns.append(self.texts(column))
        keys = VALUE_KEYS
        measured = [key for key in MEASURE_KEYS if self.column(key).present.any()]
        for key in measured:       # sent only by a query that computed them
            column = self.column(key)
            parsed = self.numbers(key, column, np.float64, 0).tolist()
            columns.append([v if ok else None for v, ok in zip(parsed, column.present.tolist())])
        keys = keys + tuple(measured)
        if self.extra.any():       # keys the node does not send: kept as text
            extra = self._extra_values()
            names = list(dict.fromkeys(k for pairs in extra.values() for k in pairs))
            keys = keys + tuple(names)
            for name in names:
                columns.append([extra.get(i, {}).get(name) for i in range(len(self))])
        return keys, columns

    def _extra_values(self) -> Dict[int, Dict[str, Optional[str]]]:
        scanned, out = self.scanned, {}
        for index in np.flatnonzero(self.extra).tolist():
            status = int(self.kept[index])
            pairs: Dict[str, Optional[str]] = {}
            for row in range(int(scanned.first_value[status]),
                             int(scanned.first_value[status + 1])):
                (ks, kl), (vs, vl) = scanned.values[row].tolist()
                key = scanned.text(ks, kl)
                if key not in _KEY_INDEX:
                    pairs[key] = scanned.text(vs, vl) or None
            out[index] = pairs
        return out

    def statuses(self) -> List[GraspStatus]:
        keys, columns = self.values()
        scanned, raw = self.scanned, self.scanned.data
        ids = self.grasp_ids().tolist()
        rows = zip(*columns) if columns else ([] for _ in range(len(self)))
        out = []
        levels = scanned.levels[self.kept].tolist()
        for (name, message, hardware), query, level, grasp_id, row in zip(
                scanned.texts[self.kept].tolist(), self.is_query.tolist(), levels, ids, rows):
            (n, nl), (m, ml), (h, hl) = name, message, hardware
            out.append(GraspStatus(raw[n:n + nl].decode(), level,
                                   raw[m:m + ml].decode(), raw[h:h + hl].decode(),
                                   None if query else grasp_id, dict(zip(keys, row))))
        return out


def _parses(text: bytes, dtype: Any) -> bool:
    """Whether Python reads ``text`` as a number of ``dtype`` (int64 or float64)."""
    try:
        value = float(text) if np.dtype(dtype).kind == 'f' else int(text)
    except ValueError:
        return False
    return isinstance(value, float) or -2 ** 63 <= value < 2 ** 63


def cdr_to_statuses(data: bytes) -> Tuple[Tuple[int, int], str, List[GraspStatus]]:
    """
    Read a serialized result message back (the inverse of :func:`~.results_to_cdr`).

    Parameters
    ----------
    data : bytes-like
        The CDR bytes received on ``~/result``.

    Returns
    -------
    stamp : (int, int)
        The header stamp ``(sec, nanosec)``.
    frame_id : str
        The header frame id.
    statuses : list of GraspStatus
        In message order; values parsed back exactly (``repr`` round-trips a float64).

    Raises
    ------
    ValueError
        The bytes are not a serialized DiagnosticArray (a :class:`~.cdr.CdrError` saying
        where), a grasp id is not an integer, or a value cannot be parsed.

    """
    answer = _Answer(data)
    return answer.scanned.stamp, answer.scanned.frame_id, answer.statuses()


def diagnostic_array_to_statuses(msg: DiagnosticArray) -> List[GraspStatus]:
    """Read a result message object back: :func:`cdr_to_statuses` of its bytes."""
    return cdr_to_statuses(serialize_message(msg))[2]


def cdr_to_batch(data: bytes, grasp_ids: Optional[Sequence[int]] = None) -> Tuple[
        Tuple[int, int], str, np.ndarray, BatchResult]:
    """
    Read a serialized result message into one BatchResult, column by column.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes received on ``~/result``.
    grasp_ids : (B,) sequence of int, optional
        Return the results of these grasps in this order (each must be in the answer
        once); the answer's order when omitted.

    Returns
    -------
    stamp : (int, int)
        The header stamp.
    frame_id : str
        The header frame id.
    ids : (B,) ndarray of int64
        The grasp ids.
    results : BatchResult
        The values sent: ``method`` is the statuses' method, and the only one in
        ``methods`` and ``verdicts``, since an answer carries its verdict alone; the
        columns ``q_p3, q_p4, margin, epsilon`` hold the values of the other methods the
        node computed (NaN where it sent none; ``z_star`` and ``object_radius`` are not
        sent, NaN), ``dimension`` is 3, ``cone_edges`` the first the answer sends.  Row
        ``i`` carries what ``cdr_to_statuses(data)[2][i].result`` does.

    Raises
    ------
    QueryError
        The answer is a query-level error (the node could not use the cloud).
    ValueError
        As :func:`cdr_to_statuses`; also statuses of different methods, or ``grasp_ids``
        that the answer does not hold exactly once each.

    """
    answer = _Answer(data)
    stamp = answer.scanned.stamp
    if answer.is_query.any():
        index = int(np.flatnonzero(answer.is_query)[0])
        status = answer.statuses()[index]
        raise QueryError(str(status.values.get('error') or status.message), status, stamp)
    ids = answer.grasp_ids()
    order = np.arange(len(answer))
    if grasp_ids is not None:
        order = _order(ids, np.asarray(grasp_ids, dtype=np.int64).reshape(-1))
    return stamp, answer.scanned.frame_id, ids[order], _batch(answer, order)


def _order(sent: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Index into ``sent`` of each of ``wanted``; ValueError unless it is a permutation."""
    by_id = np.argsort(sent, kind='stable')
    ranked = sent[by_id]
    at = np.minimum(np.searchsorted(ranked, wanted), max(ranked.size - 1, 0))
    found = (ranked[at] == wanted) if ranked.size else np.zeros(wanted.size, bool)
    repeated = ranked[1:][ranked[1:] == ranked[:-1]]
    if found.all() and not repeated.size and sent.size == wanted.size:
        return by_id[at]
    extra = np.setdiff1d(sent, wanted)
    raise ValueError(f'the result does not fit the query: missing grasps '
                     f'{wanted[~found][:5].tolist()}, unexpected or repeated grasps '
                     f'{sorted(set(extra[:5].tolist()) | set(repeated[:5].tolist()))}')


def _batch(answer: _Answer, order: np.ndarray) -> BatchResult:
    methods = {m or '' for m in answer.texts(answer.column('method'))}
    if len(methods) > 1:
        raise ValueError(f'statuses of one answer name different methods: {sorted(methods)}')
    method = methods.pop() if methods else ''
    count = len(answer)

    def floats(key: str, default: float = math.nan) -> np.ndarray:
        return answer.numbers(key, answer.column(key), np.float64, default)[order]

    errors = answer.texts(answer.column('error'))
    valid = np.array([e is None for e in errors], dtype=bool)
    force_closure = answer.booleans('force_closure', answer.column('force_closure'))[0]
    marginal = answer.booleans('marginal', answer.column('marginal'))[0]
    edges_column = answer.column('cone_edges')
    edges = answer.numbers('cone_edges', edges_column, np.int64, 0)[edges_column.present]
    friction = [math.nan if f is None else f for f in answer.friction(answer.column('friction'))]
    reasons = answer.reasons(valid)
    picked = order.tolist()
    nan = np.full(count, math.nan)
    force_closure, valid = force_closure[order], valid[order]
    return BatchResult(
        method=method, methods=(method,), force_closure=force_closure,
        quality=floats('quality'), marginal=marginal[order], valid=valid,
        q_p3=floats('q_p3'), q_p4=floats('q_p4'), margin=floats('margin'), z_star=nan,
        epsilon=floats('epsilon'), object_radius=nan.copy(),
        eval_time_us=floats('eval_time_us', 0.0),
        n_contacts=answer.numbers('n_contacts', answer.column('n_contacts'), np.int64,
                                  0)[order],
        dimension=np.full(count, 3, dtype=np.int64),
        friction=[friction[i] for i in picked],
        verdicts={method: force_closure & valid},
        reasons={method: [reasons[i] for i in picked]},
        errors=[errors[i] for i in picked], cone_edges=int(edges[0]) if edges.size else 0,
        **{key: floats(key) if answer.column(key).present.any() else None
           for key in MEASURE_KEYS})
