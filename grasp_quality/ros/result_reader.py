"""
The result reader: a query's answer bytes to statuses, or to one BatchResult, column-wise.

One reader with three ends.  :func:`~.diagnostic_cdr.scan_diagnostic_array` finds every
string of the answer once (checking bounds, terminators and UTF-8); a second compiled pass
finds each status' value of each of the node's keys, compares the booleans as bytes and
gathers the distinct number texts (a text equal to the one above it, or a method's value
equal to the quality beside it, once) into one fixed-width byte array that numpy converts
at once (it parses ``repr`` floats, ``'inf'`` and ``'nan'``).  From those columns

* :func:`cdr_to_statuses` builds a :class:`~.result_status.GraspStatus` per status (the
  general end: any keys, query-level errors, statuses read one by one),
* :func:`cdr_to_batch` builds a :class:`~grasp_quality.core.BatchResult` directly (what
  ``GraspQualityClient.evaluate_batch`` returns: no Python object per value), and
* :func:`cdr_to_result` reads a one-grasp query's answer into its one GraspResult (what
  ``GraspQualityClient.evaluate`` returns): from the scan, its one status' values are
  parsed in plain Python, as the columns parse them, skipping the second compiled pass,
  whose fixed cost is most of the read of one status (kept for ``node_roundtrip_ratio``);
  what it cannot read alone, the columns explain.

Every result comes from one mapping, :func:`~.result_status.status_result`.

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

from .diagnostic_cdr import scan_diagnostic_array, ScannedArray
from .result_status import (GRASP_STATUS_PREFIX, GraspStatus, MARGINAL_NOT_CLOSURE_TEXT,
                            MEASURE_KEYS, NOT_CLOSURE_TEXT, QUERY_STATUS_NAME, QueryError,
                            status_result, VALUE_KEYS)
from ..core.results import BatchResult, GraspResult

__all__ = ['cdr_to_statuses', 'cdr_to_batch', 'cdr_to_result',
           'diagnostic_array_to_statuses', 'GraspMismatchError', 'MAX_NUMBER_TEXT']


class GraspMismatchError(ValueError):
    """The answer's grasps are not those asked for (one is missing, extra or repeated)."""


#: Longest text read as a number, bytes.
MAX_NUMBER_TEXT = 64

# The keys read into columns: the measure keys follow the others when a status has them.
_READ_KEYS = VALUE_KEYS + MEASURE_KEYS
_KEY_INDEX = {key: index for index, key in enumerate(_READ_KEYS)}
# Column len(_READ_KEYS) of the offsets: the grasp id in a grasp status' name.
_NAME_ID = len(_READ_KEYS)
_FLOAT_KEYS = ('quality', 'q_p3', 'q_p4', 'epsilon', 'margin', 'eval_time_us',
               'friction') + MEASURE_KEYS
_INT_KEYS = ('grasp_id', 'n_contacts', 'cone_edges')
_BOOL_KEYS = ('force_closure', 'marginal')
_FLOAT_COLUMNS = np.array([_KEY_INDEX[k] for k in _FLOAT_KEYS], dtype=np.int64)
# A method's value column is often the quality column itself (p3: quality is Q_P3).
_FLOAT_ALIAS = np.array([0 if k in ('q_p3', 'q_p4', 'epsilon', 'margin') else -1
                         for k in _FLOAT_KEYS], dtype=np.int64)
_INT_COLUMNS = np.array([_KEY_INDEX[k] for k in _INT_KEYS] + [_NAME_ID], dtype=np.int64)
_NO_ALIAS = np.full(len(_INT_COLUMNS), -1, dtype=np.int64)
_BOOL_COLUMNS = np.array([_KEY_INDEX[k] for k in _BOOL_KEYS], dtype=np.int64)
_ERROR_KEY = _KEY_INDEX['error']
_FRICTION_KEY = _KEY_INDEX['friction']
_KEY_BLOB = np.frombuffer(''.join(_READ_KEYS).encode(), dtype=np.uint8)
_KEY_STARTS = np.cumsum([0] + [len(k) for k in _READ_KEYS[:-1]]).astype(np.int64)
_KEY_LENGTHS = np.array([len(k) for k in _READ_KEYS], dtype=np.int64)
_PREFIX = np.frombuffer(GRASP_STATUS_PREFIX.encode(), dtype=np.uint8)
_QUERY_NAME = np.frombuffer(QUERY_STATUS_NAME.encode(), dtype=np.uint8)
_NOT_CLOSURE = np.frombuffer(NOT_CLOSURE_TEXT.encode(), dtype=np.uint8)
_MARGINAL_NOT_CLOSURE = np.frombuffer(MARGINAL_NOT_CLOSURE_TEXT.encode(), dtype=np.uint8)
_TRUE, _FALSE = np.frombuffer(b'true', dtype=np.uint8), np.frombuffer(b'false', np.uint8)


@numba.njit(cache=True, nogil=True)
def _same_bytes(data: np.ndarray, a: int, b: int, length: int) -> bool:
    for offset in range(length):
        if data[a + offset] != data[b + offset]:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _same_text(data: np.ndarray, start: int, other: np.ndarray, other_start: int,
               length: int) -> bool:
    for offset in range(length):
        if data[start + offset] != other[other_start + offset]:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _is(data: np.ndarray, start: int, length: int, text: np.ndarray) -> bool:
    """Whether ``data[start:start + length]`` starts with ``text``."""
    if length < text.size:
        return False
    for offset in range(text.size):
        if data[start + offset] != text[offset]:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _index(data, texts, first, values):
    """
    Index an answer's grasp and query statuses and their values, in one pass.

    Returns the kept statuses, which are the query's, which have other keys, the start and
    length of each kept status' value of each key (the last of repeated keys; length 0
    where none; the last column is the grasp id in the name), its booleans (1 true, 0
    false, -1 none, -2 neither), where its message's reason starts (-1: none), and whether
    its friction is a list.
    """
    # The key tables are module constants, frozen into the compiled code: a dispatch
    # with four arrays costs less than one with fifteen arguments.
    keys, key_starts, key_lengths = _KEY_BLOB, _KEY_STARTS, _KEY_LENGTHS
    bool_columns, error_key, friction_key = _BOOL_COLUMNS, _ERROR_KEY, _FRICTION_KEY
    statuses = texts.shape[0]
    count = key_starts.size
    kinds = np.zeros(statuses, np.int64)
    for status in range(statuses):
        start, length = texts[status, 0, 0], texts[status, 0, 1]
        if length == _QUERY_NAME.size and _is(data, start, length, _QUERY_NAME):
            kinds[status] = 2
        elif _is(data, start, length, _PREFIX):
            kinds[status] = 1
    kept = np.flatnonzero(kinds)
    rows = kept.size
    starts = np.zeros((rows, count + 1), np.int64)
    lengths = np.zeros((rows, count + 1), np.int64)
    extra = np.zeros(rows, np.bool_)
    booleans = np.full((rows, bool_columns.size), -1, np.int8)
    reasons = np.full(rows, -1, np.int64)
    listed = np.zeros(rows, np.bool_)
    for row in range(rows):
        status = kept[row]
        if kinds[status] == 1:
            starts[row, count] = texts[status, 0, 0] + _PREFIX.size
            lengths[row, count] = texts[status, 0, 1] - _PREFIX.size
        for pair in range(first[status], first[status + 1]):
            start, length = values[pair, 0, 0], values[pair, 0, 1]
            found = -1
            guess = pair - first[status]       # the node writes the keys in order
            for attempt in range(count + 1):
                key = guess if attempt == 0 else attempt - 1
                if key < count and key_lengths[key] == length and _same_text(
                        data, start, keys, key_starts[key], length):
                    found = key
                    break
            if found < 0:
                extra[row] = True
            else:
                starts[row, found] = values[pair, 1, 0]
                lengths[row, found] = values[pair, 1, 1]
        for index in range(bool_columns.size):
            start, length = starts[row, bool_columns[index]], lengths[row, bool_columns[index]]
            if length:
                booleans[row, index] = (1 if length == 4 and _is(data, start, 4, _TRUE) else
                                        0 if length == 5 and _is(data, start, 5, _FALSE)
                                        else -2)
        if lengths[row, friction_key] and data[starts[row, friction_key]] == 91:    # '['
            listed[row] = True
        if lengths[row, error_key] == 0:
            start, length = texts[status, 1, 0], texts[status, 1, 1]
            for prefix in (_NOT_CLOSURE, _MARGINAL_NOT_CLOSURE):
                if _is(data, start, length, prefix):
                    reasons[row] = start + prefix.size
                    break
    return kept, kinds[kept] == 2, extra, starts, lengths, booleans, reasons, listed


@numba.njit(cache=True, nogil=True)
def _collect(data, starts, lengths, columns, alias, limit):
    """
    Gather the distinct texts of some columns into one fixed-width array.

    A text equal to the one above it, or to its row's text of column ``alias``, is taken
    once.  Returns the index of each row's text of each column (-1: none), the texts, and
    the row and column of a text over ``limit`` bytes (-1, -1: none).
    """
    rows, count = starts.shape[0], columns.size
    index = np.full((rows, count), -1, np.int64)
    sources = np.empty(rows * count + 1, np.int64)
    width, used = 1, 0
    for row in range(rows):
        for column in range(count):
            key = columns[column]
            start, length = starts[row, key], lengths[row, key]
            if length == 0:
                continue
            if length > limit:
                return index, np.zeros((0, 1), np.uint8), row, column
            other = alias[column]
            if other >= 0 and index[row, other] >= 0 and lengths[row, columns[other]] == \
                    length and _same_bytes(data, start, starts[row, columns[other]], length):
                index[row, column] = index[row, other]
            elif row and index[row - 1, column] >= 0 and lengths[row - 1, key] == length \
                    and _same_bytes(data, start, starts[row - 1, key], length):
                index[row, column] = index[row - 1, column]
            else:
                index[row, column] = used
                sources[used] = row * count + column
                used += 1
                width = max(width, length)
    out = np.zeros((used, width), np.uint8)
    for text in range(used):
        row, column = sources[text] // count, sources[text] % count
        start, length = starts[row, columns[column]], lengths[row, columns[column]]
        out[text, :length] = data[start:start + length]
    return index, out, -1, -1


@numba.njit(cache=True, nogil=True)
def _read(data, texts, first, values):
    """
    Index an answer (:func:`_index`) and gather its distinct number texts (:func:`_collect`).

    Also returns which keys any status sends, a problem found: (code, row, column), code 1
    a grasp status without an id, 2 a boolean that is neither, 3 (4) a float (integer) text
    over ``limit`` bytes, code 0 if none; and whether any friction is a list, any status has
    other keys.
    """
    bool_columns, friction_key, limit = _BOOL_COLUMNS, _FRICTION_KEY, MAX_NUMBER_TEXT
    kept, is_query, extra, starts, lengths, booleans, reasons, listed = _index(
        data, texts, first, values)
    problem = (0, -1, -1)
    for row in range(kept.size):
        if not is_query[row] and lengths[row, lengths.shape[1] - 1] <= 0:
            problem = (1, row, 0)
            break
    for row in range(kept.size):
        for column in range(bool_columns.size):
            if problem[0] == 0 and booleans[row, column] == -2:
                problem = (2, row, column)
    number_lengths = lengths
    if listed.any():          # per-contact friction is read as a list, not a number
        number_lengths = lengths.copy()
        for row in range(kept.size):
            if listed[row]:
                number_lengths[row, friction_key] = 0
    float_index, float_texts, row, column = _collect(data, starts, number_lengths,
                                                     _FLOAT_COLUMNS, _FLOAT_ALIAS, limit)
    if problem[0] == 0 and row >= 0:
        problem = (3, row, column)
    int_index, int_texts, row, column = _collect(data, starts, number_lengths, _INT_COLUMNS,
                                                 _NO_ALIAS, limit)
    if problem[0] == 0 and row >= 0:
        problem = (4, row, column)
    sent = np.zeros(lengths.shape[1], np.bool_)
    for row in range(kept.size):
        for key in range(lengths.shape[1]):
            if lengths[row, key] > 0:
                sent[key] = True
    return (kept, is_query, extra, starts, lengths, booleans, reasons, listed, float_index,
            float_texts, int_index, int_texts, sent, problem, listed.any(), extra.any())


class _Answer:
    """A scanned answer: its grasp and query statuses, and their values as columns."""

    def __init__(self, data: bytes) -> None:
        scanned = scan_diagnostic_array(data)
        self.scanned = scanned
        (self.kept, self.is_query, self.extra, self.starts, self.lengths, self._booleans,
         self.reason_starts, self.listed, self.float_index, float_texts, self.int_index,
         int_texts, sent, (problem, row, column), self.any_listed, self.any_extra) = _read(
            scanned.buffer, scanned.texts, scanned.first_value, scanned.values)
        self.sent_keys = sent.tolist()
        if problem:
            self._problem(problem, row, column)
        self.float_values = self._parse(float_texts, self.float_index, _FLOAT_KEYS,
                                        np.float64)
        self.int_values = self._parse(int_texts, self.int_index, _INT_KEYS + ('grasp id',),
                                      np.int64)

    def _problem(self, problem: int, row: int, column: int) -> None:
        if problem == 1:
            raise ValueError(f'{self._where(row)} is named {GRASP_STATUS_PREFIX!r}: it lacks '
                             'its grasp id')
        if problem == 2:
            key = _BOOL_COLUMNS[column]
            text = self._text(int(self.starts[row, key]), int(self.lengths[row, key]))
            raise ValueError(f'value {_BOOL_KEYS[column]!r} of {self._where(row)} is '
                             f"{text!r}; expected 'true' or 'false'")
        names, columns = ((_FLOAT_KEYS, _FLOAT_COLUMNS) if problem == 3 else
                          (_INT_KEYS + ('grasp id',), _INT_COLUMNS))
        raise ValueError(f'value {names[column]!r} of {self._where(row)} is '
                         f'{int(self.lengths[row, columns[column]])} bytes long; a number '
                         f'takes at most {MAX_NUMBER_TEXT}')

    def __len__(self) -> int:
        return int(self.kept.size)

    def _where(self, row: int) -> str:
        return f'status {int(self.kept[row])}'

    def _text(self, start: int, length: int) -> str:
        return self.scanned.text(start, length)

    def _parse(self, texts: np.ndarray, index: np.ndarray, keys: Tuple[str, ...],
               dtype: Any) -> np.ndarray:
        """Convert the distinct number texts; ValueError naming a text that is no number."""
        texts = texts.view(f'S{texts.shape[1]}')[:, 0]
        try:
            return texts.astype(dtype)
        except (ValueError, OverflowError):
            for text_index, text in enumerate(texts.tolist()):
                if not _parses(text, dtype):
                    row, column = np.argwhere(index == text_index)[0].tolist()
                    raise ValueError(f'value {keys[column]!r} of {self._where(row)} is '
                                     f'{text.decode()!r}; expected a number') from None
            raise

    def number(self, key: str, default: Any) -> np.ndarray:
        """Return one key's numbers, ``default`` where a status sends none."""
        if key in _INT_KEYS:
            index, values = self.int_index[:, _INT_KEYS.index(key)], self.int_values
        else:
            index, values = self.float_index[:, _FLOAT_KEYS.index(key)], self.float_values
        if not values.size:
            return np.full(index.shape, default, dtype=values.dtype)
        return np.where(index >= 0, values[index], default)

    def sent(self, key: str) -> np.ndarray:
        """Tell, status by status, whether it sends a (non-empty) value of ``key``."""
        return self.lengths[:, _KEY_INDEX[key]] > 0

    def booleans(self, key: str) -> np.ndarray:
        """Return one key's booleans: False where a status sends none."""
        return self._booleans[:, _BOOL_KEYS.index(key)] == 1

    def texts(self, key: str) -> List[Optional[str]]:
        """Decode one key's value texts, each distinct one once; None for ''."""
        raw = self.scanned.data
        column = _KEY_INDEX[key]
        decoded: Dict[bytes, str] = {}
        out: List[Optional[str]] = []
        for start, length in zip(self.starts[:, column].tolist(),
                                 self.lengths[:, column].tolist()):
            if not length:
                out.append(None)
                continue
            text = raw[start:start + length]
            known = decoded.get(text)
            if known is None:
                known = decoded[text] = text.decode()
            out.append(known)
        return out

    def _columns(self, index: np.ndarray, values: np.ndarray) -> List[List[Any]]:
        """Each column of ``index`` as a list of its values (None where -1)."""
        parsed = values.tolist()
        return [[parsed[i] if i >= 0 else None for i in column] for column in index.T.tolist()]

    def friction(self, floats: Optional[List[List[Any]]] = None) -> List[Any]:
        """Per-grasp friction: a float, a tuple of floats for per-contact values, or None."""
        column = _FLOAT_KEYS.index('friction')
        if floats is None:
            parsed = self.float_values.tolist()
            out = [parsed[i] if i >= 0 else None
                   for i in self.float_index[:, column].tolist()]
        else:
            out = list(floats[column])
        key = _KEY_INDEX['friction']
        for row in (np.flatnonzero(self.listed).tolist() if self.any_listed else ()):
            text = self._text(int(self.starts[row, key]), int(self.lengths[row, key]))
            try:
                out[row] = _friction_list(text)
            except ValueError:
                raise ValueError(f"value 'friction' of {self._where(row)} is {text!r}; "
                                 'expected a number or a list of numbers') from None
        return out

    def grasp_ids(self) -> np.ndarray:
        """Return the ids the grasp statuses' names carry (0 for the query status)."""
        index = self.int_index[:, -1]
        if not self.int_values.size:
            return np.zeros(index.shape, dtype=np.int64)
        return np.where(index >= 0, self.int_values[index], 0)

    def reasons(self) -> List[str]:
        """Return the reason each status' message gives for not force closure ('')."""
        raw = self.scanned.data
        messages = self.scanned.texts[self.kept, 1]
        ends = (messages[:, 0] + messages[:, 1]).tolist()
        return [raw[start:end].decode() if start >= 0 else ''
                for start, end in zip(self.reason_starts.tolist(), ends)]

    def values(self) -> Tuple[Tuple[str, ...], List[List[Any]]]:
        """Every key's parsed values, as columns (None where a status sends none)."""
        measured = tuple(key for key in MEASURE_KEYS if self.sent_keys[_KEY_INDEX[key]])
        keys = VALUE_KEYS + measured      # measures: sent only by a query that asked
        floats = self._columns(self.float_index, self.float_values)
        parsed: Dict[str, List[Any]] = dict(zip(_FLOAT_KEYS, floats))
        parsed.update(zip(_INT_KEYS, self._columns(self.int_index, self.int_values)))
        for key, column in zip(_BOOL_KEYS, self._booleans.T.tolist()):
            parsed[key] = [None if v < 0 else v == 1 for v in column]
        parsed['friction'] = self.friction(floats)
        columns = [parsed[key] if key in parsed else self.texts(key) for key in keys]
        if self.any_extra:         # keys the node does not send: kept as text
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

    def result(self, row: int) -> GraspResult:
        """
        Return one status as a GraspResult, from the columns: ``statuses()[row].result``.

        Only the keys a result carries are read, straight from the parsed columns, into the
        values :func:`~.result_status.status_result` takes.
        """
        raw, starts, lengths = self.scanned.data, self.starts[row], self.lengths[row]
        floats, ints = self.float_values.tolist(), self.int_values.tolist()
        values: Dict[str, Any] = dict(zip(_FLOAT_KEYS, [
            floats[i] if i >= 0 else None for i in self.float_index[row].tolist()]))
        values.update(zip(_INT_KEYS, [ints[i] if i >= 0 else None
                                      for i in self.int_index[row].tolist()]))
        values.update(zip(_BOOL_KEYS, [None if flag < 0 else flag == 1
                                       for flag in self._booleans[row].tolist()]))
        for key in ('method', 'error'):
            column = _KEY_INDEX[key]
            start, length = int(starts[column]), int(lengths[column])
            values[key] = raw[start:start + length].decode() if length else None
        if self.listed[row]:
            values['friction'] = self.friction()[row]
        start, length = self.scanned.texts[self.kept[row], 1].tolist()
        return status_result(values, raw[start:start + length].decode())

    def statuses(self) -> List[GraspStatus]:
        keys, columns = self.values()
        scanned, raw = self.scanned, self.scanned.data
        ints = self.int_values.tolist()
        ids = [ints[i] if i >= 0 else 0 for i in self.int_index[:, -1].tolist()]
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


def cdr_to_result(data: bytes) -> Tuple[Tuple[int, int], str, GraspResult]:
    """
    Read the answer to a query of one grasp: its one status as a GraspResult.

    The client's read of a planner's one-grasp answer: the scan finds the strings, and the
    one status' values are parsed from them in plain Python, as the column reader parses
    them (numbers by Python's ``float`` and ``int``, as numpy converts the column texts),
    without its compiled indexing, whose fixed cost is most of this read for one status
    (``node_roundtrip_ratio`` in ``grasp-quality bench``).  An answer that is not one
    well-formed grasp status is given to the column reader, which says what is wrong.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes received on ``~/result``.

    Returns
    -------
    stamp : (int, int)
        The header stamp.
    frame_id : str
        The header frame id.
    result : GraspResult
        What ``cdr_to_statuses(data)[2][0].result`` is.

    Raises
    ------
    QueryError
        The answer is a query-level error (the node could not use the cloud).
    GraspMismatchError
        The answer holds other than one grasp status.
    ValueError
        As :func:`cdr_to_statuses`.

    """
    scanned = scan_diagnostic_array(data)
    result = _one_result(scanned)
    if result is not None:
        return scanned.stamp, scanned.frame_id, result
    answer = _Answer(data)           # raises what is wrong with the values
    _raise_query_error(answer, scanned.stamp)
    if len(answer) != 1:
        raise GraspMismatchError(f'expected one result for one grasp, got {len(answer)}')
    answer.result(0)                 # raises for a per-contact friction that does not parse
    raise RuntimeError('internal error: the one-status reader refused an answer the column '
                       'reader reads')


# How :func:`_one_result` parses each key's text, by the key's bytes (other keys are not a
# result's): 0 a float (or friction's list), 1 an int64, 2 a boolean, 3 a text.
_PLAIN_KINDS = {key.encode(): (key, kind) for keys, kind in (
    (_FLOAT_KEYS, 0), (_INT_KEYS, 1), (_BOOL_KEYS, 2), (('method', 'error'), 3))
    for key in keys}
_PLAIN_BOOLEANS = {b'true': True, b'false': False}
_QUERY_NAME_BYTES = QUERY_STATUS_NAME.encode()
_GRASP_PREFIX_BYTES = GRASP_STATUS_PREFIX.encode()
_INT64 = (-2 ** 63, 2 ** 63)


def _one_result(scanned: ScannedArray) -> Optional[GraspResult]:
    """
    Return the result of an answer that holds one grasp status, or None for anything else.

    None also for a value that does not parse (the column reader then raises its error).
    """
    raw, prefix = scanned.data, _GRASP_PREFIX_BYTES
    found = None
    for status, (start, length) in enumerate(scanned.texts[:, 0].tolist()):
        name = raw[start:start + length]
        if name.startswith(prefix):
            if found is not None:
                return None
            found = status
        elif name == _QUERY_NAME_BYTES:
            return None
    if found is None:
        return None
    (start, length), (message_start, message_length) = scanned.texts[found, :2].tolist()
    if length - len(prefix) > MAX_NUMBER_TEXT:
        return None
    try:
        grasp_id = int(raw[start + len(prefix):start + length])
    except ValueError:
        return None
    if not _INT64[0] <= grasp_id < _INT64[1]:
        return None
    texts: Dict[str, Tuple[int, bytes]] = {}    # a repeated key's last, as the columns take
    first, last = scanned.first_value[found:found + 2].tolist()
    for key_start, key_length, start, length in scanned.values[first:last].reshape(
            -1, 4).tolist():
        entry = _PLAIN_KINDS.get(raw[key_start:key_start + key_length])
        if entry is not None:
            texts[entry[0]] = entry[1], raw[start:start + length]
    values: Dict[str, Any] = {}
    for key, (kind, text) in texts.items():
        if not text:
            values[key] = None
        elif kind == 3:
            values[key] = text.decode()
        elif kind == 2:
            flag = _PLAIN_BOOLEANS.get(text)
            if flag is None:
                return None
            values[key] = flag
        elif kind == 0 and key == 'friction' and text.startswith(b'['):
            try:
                values[key] = _friction_list(text.decode())
            except ValueError:
                return None
        elif len(text) > MAX_NUMBER_TEXT:
            return None
        else:
            try:
                number = float(text) if kind == 0 else int(text)
            except ValueError:
                return None
            if kind == 1 and not _INT64[0] <= number < _INT64[1]:
                return None
            values[key] = number
    return status_result(values, raw[message_start:message_start + message_length].decode())


def _friction_list(text: str) -> Tuple[float, ...]:
    """Read a per-contact friction text, ``'[0.5, 0.6]'``; ValueError if it is not one."""
    inner = text.strip('[]').strip()
    return tuple(float(f) for f in inner.split(',')) if inner else ()


def _raise_query_error(answer: _Answer, stamp: Tuple[int, int]) -> None:
    """Raise the QueryError of an answer that holds a query-level error status."""
    if answer.is_query.any():
        index = int(np.flatnonzero(answer.is_query)[0])
        status = answer.statuses()[index]
        raise QueryError(str(status.values.get('error') or status.message), status, stamp)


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
    GraspMismatchError
        The answer does not hold each of ``grasp_ids`` exactly once, or holds others.
    ValueError
        As :func:`cdr_to_statuses`; also statuses of different methods.

    """
    answer = _Answer(data)
    stamp = answer.scanned.stamp
    _raise_query_error(answer, stamp)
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
    raise GraspMismatchError(
        f'the result does not fit the query: missing grasps {wanted[~found][:5].tolist()}, '
        'unexpected or repeated grasps '
        f'{sorted(set(extra[:5].tolist()) | set(repeated[:5].tolist()))}')


def _batch(answer: _Answer, order: np.ndarray) -> BatchResult:
    methods = {m or '' for m in answer.texts('method')}
    if len(methods) > 1:
        raise ValueError(f'statuses of one answer name different methods: {sorted(methods)}')
    method = methods.pop() if methods else ''
    count = len(answer)

    def floats(key: str, default: float = math.nan) -> np.ndarray:
        return answer.number(key, default)[order]

    errors = answer.texts('error')
    valid = np.array([e is None for e in errors], dtype=bool)[order]
    force_closure = answer.booleans('force_closure')[order]
    edges = answer.number('cone_edges', 0)[answer.sent('cone_edges')]
    friction = answer.friction()
    reasons = answer.reasons()
    picked = order.tolist()
    nan = np.full(count, math.nan)
    return BatchResult(
        method=method, methods=(method,), force_closure=force_closure,
        quality=floats('quality'), marginal=answer.booleans('marginal')[order], valid=valid,
        q_p3=floats('q_p3'), q_p4=floats('q_p4'), margin=floats('margin'), z_star=nan,
        epsilon=floats('epsilon'), object_radius=nan.copy(),
        eval_time_us=floats('eval_time_us', 0.0),
        n_contacts=answer.number('n_contacts', 0)[order],
        dimension=np.full(count, 3, dtype=np.int64),
        friction=[math.nan if friction[i] is None else friction[i] for i in picked],
        verdicts={method: force_closure & valid},
        reasons={method: [reasons[i] for i in picked]},
        errors=[errors[i] for i in picked], cone_edges=int(edges[0]) if edges.size else 0,
        **{key: floats(key) if answer.sent_keys[_KEY_INDEX[key]] else None
           for key in MEASURE_KEYS})
