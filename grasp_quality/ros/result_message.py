"""
Results: a query's ``diagnostic_msgs/msg/DiagnosticArray`` answer, to and from CDR bytes.

One writer, :func:`results_to_cdr` (results -> bytes; :func:`query_error_to_cdr` for a
query that could not be used), and one reader, :func:`cdr_to_statuses` (bytes ->
:class:`GraspStatus` per status), whose statuses give a :class:`~grasp_quality.core.GraspResult`
each (:attr:`GraspStatus.result`) or one :class:`~grasp_quality.core.BatchResult` for all
(:func:`statuses_to_batch`, column-wise).  Message objects are
``rclpy.serialization`` away: :func:`results_to_diagnostic_array` and
:func:`diagnostic_array_to_statuses` are exactly that.

An answer may carry an HMAC-SHA256 of its bytes, as one more status that this reader skips
(:mod:`grasp_quality.ros.answer_auth`).

The message: one status per grasp, named ``grasp_quality/grasp/<id>``, level OK (force
closure), WARN (not force closure) or ERROR (invalid input), ``hardware_id`` the object
frame, and the :data:`VALUE_KEYS` values in that order: floats as ``repr`` (``'inf'``,
``'nan'``), booleans ``'true'``/``'false'``, per-contact friction as ``'[0.5, 0.6, ...]'``,
and ``''`` for values not computed (also ``quality``, ``friction`` and ``cone_edges`` of an
invalid grasp).
"""

import math
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

from .cdr import (read_diagnostic_array, write_diagnostic_array,
                  write_diagnostic_array_slices)
from .header import stamp_to_tuple
from ..core.results import BatchResult, GraspResult

__all__ = [
    'GraspStatus', 'GRASP_STATUS_PREFIX', 'QUERY_STATUS_NAME', 'VALUE_KEYS', 'results_to_cdr',
    'query_error_to_cdr', 'query_error_to_diagnostic_array',
    'cdr_to_statuses', 'statuses_to_batch', 'results_to_diagnostic_array',
    'diagnostic_array_to_statuses',
]

#: Status name of one grasp is this prefix followed by its id.
GRASP_STATUS_PREFIX = 'grasp_quality/grasp/'

#: Status name of a whole query whose cloud could not be used.
QUERY_STATUS_NAME = 'grasp_quality/query'

#: Keys of every status' ``values``, in this order.
VALUE_KEYS: Tuple[str, ...] = (
    'grasp_id', 'force_closure', 'method', 'quality', 'q_p3', 'q_p4', 'epsilon', 'margin',
    'marginal', 'n_contacts', 'friction', 'cone_edges', 'eval_time_us', 'error')

# The label of each method's value in the human status message.
_VALUE_LABELS: Mapping[str, str] = {
    'p3': 'Q_P3', 'p4': 'Q_P4', 'exact': 't*', 'ray_shooting': 'z*', 'epsilon': 'epsilon'}

_FORCE_CLOSURE_PREFIX = 'force closure'
_NOT_FORCE_CLOSURE_PREFIX = 'not force closure'
_NOT_CLOSURE_TEXT = f'{_NOT_FORCE_CLOSURE_PREFIX}: '
_MARGINAL_NOT_CLOSURE_TEXT = f'{_NOT_FORCE_CLOSURE_PREFIX} (marginal): '
_INVALID_PREFIX = 'invalid input: '

ResultsLike = Union[BatchResult, Sequence[GraspResult]]

#: Statuses written at a time: a large answer costs its bytes and this many statuses'
#: Python texts, not a Python object per value of every status.
STATUS_SLICE = 4096


class GraspStatus:
    """
    One status of a result DiagnosticArray, read back.

    Attributes
    ----------
    name : str
        ``grasp_quality/grasp/<id>`` or, for an unusable cloud, ``grasp_quality/query``.
    level : int
        0 (OK, force closure), 1 (WARN, not force closure) or 2 (ERROR, invalid input).
    message : str
        The human message.
    hardware_id : str
        The object frame.
    grasp_id : int or None
        The grasp id; None for a query-level error.
    values : dict of str to object
        The parsed values, a key for each of :data:`VALUE_KEYS` and any other key sent:
        floats (``inf``/``nan`` included), ints, bools, str, a tuple of floats for
        per-contact friction, None for empty (absent) values.
    result : GraspResult
        The values as a core result (``reasons`` holds the reason given in the message;
        values the message does not carry keep their defaults), built when first read.

    """

    __slots__ = ('name', 'level', 'message', 'hardware_id', 'grasp_id', 'values', '_result')

    def __init__(self, name: str, level: int, message: str, hardware_id: str,
                 grasp_id: Optional[int], values: Dict[str, Any]) -> None:
        self.name = name
        self.level = level
        self.message = message
        self.hardware_id = hardware_id
        self.grasp_id = grasp_id
        self.values = values
        self._result: Optional[GraspResult] = None

    @property
    def is_query_error(self) -> bool:
        """Whether this status reports a cloud that could not be used at all."""
        return self.name == QUERY_STATUS_NAME

    @property
    def result(self) -> GraspResult:
        """Return the status as a :class:`~grasp_quality.core.GraspResult`."""
        if self._result is None:
            values = self.values
            method = values.get('method') or ''
            error = values.get('error')
            force_closure = bool(values.get('force_closure'))
            reason = _reason(self.message, error)
            self._result = GraspResult(
                method=method, force_closure=force_closure,
                quality=_or(values.get('quality'), math.nan),
                marginal=bool(values.get('marginal')),
                verdicts={} if error is not None or not method else {method: force_closure},
                reasons={method: reason} if reason else {}, q_p3=values.get('q_p3'),
                q_p4=values.get('q_p4'), margin=values.get('margin'),
                epsilon=values.get('epsilon'), n_contacts=int(_or(values.get('n_contacts'), 0)),
                friction=_or(values.get('friction'), math.nan),
                cone_edges=int(_or(values.get('cone_edges'), 0)),
                eval_time_us=float(_or(values.get('eval_time_us'), 0.0)), error=error)
        return self._result

    def _key(self) -> Tuple:
        return (self.name, self.level, self.message, self.hardware_id, self.grasp_id,
                self.values)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GraspStatus):
            return NotImplemented
        return _same_values(self._key(), other._key())

    def __repr__(self) -> str:
        return (f'GraspStatus(name={self.name!r}, level={self.level}, '
                f'message={self.message!r}, values={self.values!r})')


def _same_values(a: Any, b: Any) -> bool:
    """Equality in which NaN equals NaN (a status that says 'nan' reads back equal)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_values(a[k], b[k]) for k in a)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(map(_same_values, a, b))
    return a == b


def _or(value: Any, default: Any) -> Any:
    return default if value is None else value


def _reason(message: str, error: Optional[str]) -> str:
    """Return the reason a status' message gives for a verdict that is not force closure."""
    if error is not None:
        return ''
    for prefix in (_NOT_CLOSURE_TEXT, _MARGINAL_NOT_CLOSURE_TEXT):
        if message.startswith(prefix):
            return message[len(prefix):]
    return ''


# ---------------------------------------------------------------------------------------------
# Results -> bytes


def _friction_text(friction: Any) -> str:
    if isinstance(friction, (tuple, list, np.ndarray)):
        return '[' + ', '.join(repr(float(f)) for f in friction) + ']'
    if friction is None or math.isnan(float(friction)):
        return ''
    return repr(float(friction))


def _result_columns(results: ResultsLike, start: int = 0,
                    stop: Optional[int] = None) -> Dict[str, Any]:
    """Return the values statuses ``start:stop`` are written from, column by column."""
    if isinstance(results, BatchResult):
        span = slice(start, len(results) if stop is None else stop)
        valid = results.valid[span].tolist()
        count = len(valid)
        computed = results.methods

        def floats(column: np.ndarray, method: Optional[str] = None) -> List[Optional[float]]:
            if method is not None and method not in computed:
                return [None] * count
            return [v if ok else None for v, ok in zip(column[span].tolist(), valid)]

        reasons = results.reasons.get(results.method)
        return {
            'valid': valid, 'method': [results.method] * count,
            'force_closure': results.force_closure[span].tolist(),
            'quality': floats(results.quality),
            'q_p3': floats(results.q_p3, 'p3'), 'q_p4': floats(results.q_p4, 'p4'),
            'epsilon': floats(results.epsilon, 'epsilon'),
            'margin': floats(results.margin, 'exact'),
            'marginal': results.marginal[span].tolist(),
            'n_contacts': results.n_contacts[span].tolist(), 'friction': results.friction[span],
            'cone_edges': [results.cone_edges] * count,
            'eval_time_us': results.eval_time_us[span].tolist(), 'error': results.errors[span],
            'reason': [''] * count if reasons is None else reasons[span]}
    results = list(results)[start:stop]

    def column(name: str) -> List[Optional[float]]:
        values = [getattr(r, name) for r in results]
        return [None if v is None else float(v) for v in values]

    return {
        'valid': [r.error is None for r in results], 'method': [r.method for r in results],
        'force_closure': [bool(r.force_closure) for r in results],
        'quality': [float(r.quality) if r.error is None else None for r in results],
        'q_p3': column('q_p3'), 'q_p4': column('q_p4'), 'epsilon': column('epsilon'),
        'margin': column('margin'), 'marginal': [bool(r.marginal) for r in results],
        'n_contacts': [int(r.n_contacts) for r in results],
        'friction': [r.friction for r in results],
        'cone_edges': [int(r.cone_edges) for r in results],
        'eval_time_us': [float(r.eval_time_us) for r in results],
        'error': [r.error for r in results],
        'reason': [r.reasons.get(r.method, '') for r in results]}


def _messages(columns: Mapping[str, List[Any]]) -> List[str]:
    out = []
    for ok, method, closure, quality, marginal, reason, error in zip(
            columns['valid'], columns['method'], columns['force_closure'], columns['quality'],
            columns['marginal'], columns['reason'], columns['error']):
        if not ok:
            out.append(_INVALID_PREFIX + error)
        elif closure:
            label = _VALUE_LABELS.get(method, method)
            out.append(f'{_FORCE_CLOSURE_PREFIX} ({method}, {label}={quality:.4g})')
        else:
            flag = ' (marginal)' if marginal else ''
            out.append(f'{_NOT_FORCE_CLOSURE_PREFIX}{flag}: {reason}' if reason
                       else f'{_NOT_FORCE_CLOSURE_PREFIX}{flag} ({method})')
    return out


def results_to_cdr(results: ResultsLike, grasp_ids: Any, stamp: Tuple[int, int],
                   frame_id: str) -> bytes:
    """
    Write a query's result message: one status per grasp.

    Parameters
    ----------
    results : BatchResult or sequence of GraspResult
        B results.
    grasp_ids : (B,) array_like of int
        The id of each grasp, e.g. ``GroupedContacts.ids``.
    stamp : (int, int)
        The query's ``header.stamp`` as ``(sec, nanosec)``.
    frame_id : str
        The query's ``header.frame_id``.

    Returns
    -------
    bytes
        A CDR-serialized ``diagnostic_msgs/msg/DiagnosticArray``.

    Raises
    ------
    ValueError
        ``results`` and ``grasp_ids`` differ in length.

    """
    ids = np.asarray(grasp_ids, dtype=np.int64).reshape(-1)
    if not isinstance(results, BatchResult):
        results = list(results)
    count = len(results)
    if len(ids) != count:
        raise ValueError(f'{count} results but {len(ids)} grasp ids')
    slices = (_statuses_slice(results, ids, start, min(start + STATUS_SLICE, count))
              for start in range(0, count, STATUS_SLICE))
    return write_diagnostic_array_slices((int(stamp[0]), int(stamp[1])), str(frame_id), count,
                                         str(frame_id), VALUE_KEYS, slices)


def _statuses_slice(results: ResultsLike, ids: np.ndarray, start: int,
                    stop: int) -> Tuple[List[int], List[str], List[str], List[List[str]]]:
    """Return the levels, names, messages and value texts of statuses ``start:stop``."""
    columns = _result_columns(results, start, stop)
    valid = columns['valid']
    slice_ids = ids[start:stop].tolist()

    def floats(name: str) -> List[str]:
        return ['' if v is None else repr(v) for v in columns[name]]

    texts = [
        [str(g) for g in slice_ids],
        ['true' if f else 'false' for f in columns['force_closure']],
        columns['method'], floats('quality'), floats('q_p3'), floats('q_p4'),
        floats('epsilon'), floats('margin'),
        ['true' if m else 'false' for m in columns['marginal']],
        [str(n) for n in columns['n_contacts']],
        [_friction_text(f) if ok else '' for f, ok in zip(columns['friction'], valid)],
        [str(m) if ok and m > 0 else '' for m, ok in zip(columns['cone_edges'], valid)],
        [repr(t) for t in columns['eval_time_us']],
        [e or '' for e in columns['error']]]
    levels = [(0 if closure else 1) if ok else 2
              for ok, closure in zip(valid, columns['force_closure'])]
    return (levels, [f'{GRASP_STATUS_PREFIX}{g}' for g in slice_ids], _messages(columns),
            texts)


def query_error_to_cdr(error: Union[str, BaseException], stamp: Tuple[int, int],
                       frame_id: str, method: str = '') -> bytes:
    """
    Write the result message of a query whose cloud could not be used.

    Parameters
    ----------
    error : str or exception
        What was wrong, typically the :class:`~.contact_cloud.CloudFormatError`.
    stamp, frame_id
        The query's header, as for :func:`results_to_cdr`.
    method : str
        The method the node would have run, for the ``method`` value.

    Returns
    -------
    bytes
        A serialized DiagnosticArray with one ERROR status named ``grasp_quality/query``
        and the usual value keys, all empty except ``force_closure`` (``'false'``),
        ``marginal`` (``'false'``), ``method`` and ``error``.

    """
    text = str(error)
    texts = dict.fromkeys(VALUE_KEYS, '')
    texts.update(force_closure='false', marginal='false', method=method, error=text)
    return write_diagnostic_array(
        (int(stamp[0]), int(stamp[1])), str(frame_id), [2], [QUERY_STATUS_NAME],
        [_INVALID_PREFIX + text], str(frame_id), VALUE_KEYS, [[texts[k]] for k in VALUE_KEYS])


def query_error_to_diagnostic_array(error: Union[str, BaseException], header: Header,
                                    method: str = '') -> DiagnosticArray:
    """Write a query error as a message object: :func:`query_error_to_cdr`, decoded."""
    return deserialize_message(
        query_error_to_cdr(error, stamp_to_tuple(header.stamp), header.frame_id, method),
        DiagnosticArray)


def results_to_diagnostic_array(results: ResultsLike, grasp_ids: Any,
                                header: Header) -> DiagnosticArray:
    """Write a query's result message as a message object: :func:`results_to_cdr`, decoded."""
    return deserialize_message(
        results_to_cdr(results, grasp_ids, stamp_to_tuple(header.stamp), header.frame_id),
        DiagnosticArray)


# ---------------------------------------------------------------------------------------------
# Bytes -> statuses -> results


def _parse_bool(key: str, text: str) -> bool:
    if text == 'true':
        return True
    if text == 'false':
        return False
    raise ValueError(f"value '{key}' is {text!r}; expected 'true' or 'false'")


def _parse_friction(key: str, text: str) -> Union[float, Tuple[float, ...]]:
    if text.startswith('['):
        inner = text.strip('[]').strip()
        return tuple(float(f) for f in inner.split(',')) if inner else ()
    return float(text)


def _parse_column(key: str, texts: List[str]) -> List[Any]:
    """Parse one key's value texts ('' is None); keys not of the node's stay text."""
    if key in ('force_closure', 'marginal'):
        return [None if not t else t == 'true' if t in ('true', 'false') else _parse_bool(key, t)
                for t in texts]
    if key in ('grasp_id', 'n_contacts', 'cone_edges'):
        return [int(t) if t else None for t in texts]
    if key in ('quality', 'q_p3', 'q_p4', 'epsilon', 'margin', 'eval_time_us'):
        return [float(t) if t else None for t in texts]
    if key == 'friction':
        return [_parse_friction(key, t) if t else None for t in texts]
    return [t or None for t in texts]


def cdr_to_statuses(data: bytes) -> Tuple[Tuple[int, int], str, List[GraspStatus]]:
    """
    Read a serialized result message back (the inverse of :func:`results_to_cdr`).

    Statuses whose name is neither ``grasp_quality/grasp/<id>`` nor ``grasp_quality/query``
    (the MAC of :func:`~.answer_auth.sign_result`, say) are skipped.  Values are parsed back
    exactly (``repr`` round-trips a float64), key by key over all statuses.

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
        In message order.

    Raises
    ------
    ValueError
        The bytes are not a serialized DiagnosticArray (a :class:`~.cdr.CdrError` saying
        where), a grasp id is not an integer, or a value cannot be parsed.

    """
    array = read_diagnostic_array(data)
    kept = []
    ids: List[Optional[int]] = []
    for status in array.status:
        if status.name == QUERY_STATUS_NAME:
            ids.append(None)
        elif status.name.startswith(GRASP_STATUS_PREFIX):
            ids.append(int(status.name[len(GRASP_STATUS_PREFIX):]))
        else:
            continue
        kept.append(status)
    if all(len(s.values) == len(VALUE_KEYS) for s in kept) and all(
            tuple(k for k, _ in s.values) == VALUE_KEYS for s in kept):
        keys = VALUE_KEYS          # the node's keys, in its order: read column by column
        rows = [[v for _, v in s.values] for s in kept]
    else:
        keys = tuple(dict.fromkeys(VALUE_KEYS + tuple(k for s in kept for k, _ in s.values)))
        maps = [dict(s.values) for s in kept]
        rows = [[m.get(k, '') for k in keys] for m in maps]
    columns = [_parse_column(key, list(texts)) for key, texts in zip(keys, zip(*rows))]
    values = zip(*columns) if columns else ([] for _ in kept)
    statuses = [GraspStatus(s.name, s.level, s.message, s.hardware_id, grasp_id,
                            dict(zip(keys, row)))
                for s, grasp_id, row in zip(kept, ids, values)]
    return array.stamp, array.frame_id, statuses


def diagnostic_array_to_statuses(msg: DiagnosticArray) -> List[GraspStatus]:
    """Read a result message object back: :func:`cdr_to_statuses` of its bytes."""
    return cdr_to_statuses(serialize_message(msg))[2]


def statuses_to_batch(statuses: Sequence[GraspStatus]) -> Tuple[np.ndarray, BatchResult]:
    """
    Gather grasp statuses into one BatchResult, column by column.

    Parameters
    ----------
    statuses : sequence of GraspStatus
        B grasp statuses of one answer (no query-level error), as :func:`cdr_to_statuses`
        reads them.

    Returns
    -------
    ids : (B,) ndarray of int64
        The grasp ids.
    results : BatchResult
        The values sent: ``method`` is the statuses' method, and the only one in
        ``methods`` and ``verdicts``, since an answer carries its verdict alone; the
        columns ``q_p3, q_p4, margin, epsilon`` hold the values of the other methods the
        node computed (NaN where it sent none; ``z_star`` and ``object_radius`` are not
        sent, NaN), ``dimension`` is 3.

    Raises
    ------
    ValueError
        A query-level error among the statuses, or statuses of different methods.

    """
    if any(s.is_query_error for s in statuses):
        raise ValueError('a query-level error status has no grasp result')
    values = [s.values for s in statuses]
    methods = {v['method'] or '' for v in values}
    if len(methods) > 1:
        raise ValueError(f'statuses of one answer name different methods: {sorted(methods)}')
    method = methods.pop() if methods else ''
    count = len(values)

    def column(key: str, default: Any, dtype: Any) -> np.ndarray:
        return np.array([_or(v[key], default) for v in values], dtype=dtype)

    errors = [v['error'] for v in values]
    valid = np.array([e is None for e in errors], dtype=bool)
    force_closure = column('force_closure', False, bool)
    edges = [v['cone_edges'] for v in values if v['cone_edges'] is not None]
    nan = np.full(count, math.nan)
    results = BatchResult(
        method=method, methods=(method,), force_closure=force_closure,
        quality=column('quality', math.nan, np.float64),
        marginal=column('marginal', False, bool), valid=valid,
        q_p3=column('q_p3', math.nan, np.float64), q_p4=column('q_p4', math.nan, np.float64),
        margin=column('margin', math.nan, np.float64), z_star=nan,
        epsilon=column('epsilon', math.nan, np.float64), object_radius=nan.copy(),
        eval_time_us=column('eval_time_us', 0.0, np.float64),
        n_contacts=column('n_contacts', 0, np.int64),
        dimension=np.full(count, 3, dtype=np.int64),
        friction=[_or(v['friction'], math.nan) for v in values],
        verdicts={method: force_closure & valid},
        reasons={method: [_reason(s.message, e) for s, e in zip(statuses, errors)]},
        errors=errors, cone_edges=int(edges[0]) if edges else 0)
    return np.array([s.grasp_id for s in statuses], dtype=np.int64), results
