"""
Results: a query's ``diagnostic_msgs/msg/DiagnosticArray`` answer, written.

One writer, :func:`results_to_cdr` (results -> bytes; :func:`query_error_to_cdr` for a
query that could not be used; :func:`result_to_cdr`, the same bytes for the one result of a
one-grasp query, written without the column bookkeeping, for ``node_roundtrip_ratio``); one
reader, :mod:`grasp_quality.ros.result_reader`
(:func:`cdr_to_statuses`, a :class:`GraspStatus` per status, and :func:`cdr_to_batch`, one
:class:`~grasp_quality.core.BatchResult`), whose names this module also exports.  Message
objects are ``rclpy.serialization`` away: :func:`results_to_diagnostic_array` and
:func:`diagnostic_array_to_statuses` are exactly that.  The message's form (names, keys,
texts) is described in :mod:`grasp_quality.ros.result_status`.

The writer works column by column: each value key's texts for a slice of statuses are
formatted together (floats as ``repr``, a value repeated in a slice once), then joined,
encoded and laid out at once by a compiled loop
(:func:`~.diagnostic_cdr.write_diagnostic_array_slices`).

An answer may carry an HMAC-SHA256 of its bytes, as one more status that the reader skips
(:mod:`grasp_quality.ros.answer_auth`).
"""

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header

from .diagnostic_cdr import Column, write_diagnostic_array, write_diagnostic_array_slices
from .header import stamp_to_tuple
from .result_reader import (cdr_to_batch, cdr_to_result, cdr_to_statuses,
                            diagnostic_array_to_statuses)
from .result_status import (FORCE_CLOSURE_PREFIX, GRASP_STATUS_PREFIX, GraspStatus,
                            INVALID_PREFIX, MEASURE_KEYS, NOT_FORCE_CLOSURE_PREFIX,
                            QUERY_STATUS_NAME, QueryError, VALUE_KEYS, VALUE_LABELS)
from ..core.results import BatchResult, GraspResult

__all__ = [
    'GraspStatus', 'QueryError', 'GRASP_STATUS_PREFIX', 'QUERY_STATUS_NAME', 'VALUE_KEYS',
    'results_to_cdr', 'result_to_cdr', 'query_error_to_cdr', 'query_error_to_diagnostic_array',
    'results_to_diagnostic_array', 'cdr_to_statuses', 'cdr_to_batch', 'cdr_to_result',
    'diagnostic_array_to_statuses', 'STATUS_SLICE',
]

ResultsLike = Union[BatchResult, Sequence[GraspResult]]

#: Statuses written at a time: a large answer costs its bytes and this many statuses'
#: texts, not a Python object per value of every status.
STATUS_SLICE = 4096

_FLOAT_COLUMNS = ('quality', 'q_p3', 'q_p4', 'epsilon', 'margin')
# The method whose value fills each float column (quality: the primary method's).
_COLUMN_METHODS = {'q_p3': 'p3', 'q_p4': 'p4', 'epsilon': 'epsilon', 'margin': 'exact'}


def _friction_text(friction: Any) -> str:
    if isinstance(friction, (tuple, list, np.ndarray)):
        return repr([float(f) for f in friction])
    if friction is None or math.isnan(float(friction)):
        return ''
    return repr(float(friction))


def _result_columns(results: ResultsLike, start: int, stop: int) -> Dict[str, Any]:
    """
    Return the values statuses ``start:stop`` are written from, column by column, as lists.

    A value not written (not computed, or of an invalid grasp) is None; ``method`` is one
    str for a BatchResult, else a list.
    """
    if isinstance(results, BatchResult):
        span = slice(start, stop)
        valid = results.valid[span].tolist()
        count = len(valid)
        computed = results.methods
        columns: Dict[str, Any] = {
            name: ([v if ok else None
                    for v, ok in zip(getattr(results, name)[span].tolist(), valid)]
                   if name == 'quality' or _COLUMN_METHODS[name] in computed else
                   [None] * count)
            for name in _FLOAT_COLUMNS}
        reasons = results.reasons.get(results.method)
        columns.update(
            valid=valid, method=results.method,
            force_closure=results.force_closure[span].tolist(),
            marginal=results.marginal[span].tolist(),
            n_contacts=results.n_contacts[span].tolist(), friction=results.friction[span],
            cone_edges=[results.cone_edges] * count,
            eval_time_us=results.eval_time_us[span].tolist(), error=results.errors[span],
            reason=[''] * count if reasons is None else reasons[span])
        for key in MEASURE_KEYS:
            column = getattr(results, key)
            if column is not None:
                columns[key] = [v if ok else None
                                for v, ok in zip(column[span].tolist(), valid)]
        return columns
    chosen = list(results[start:stop])
    sent = {key for r in chosen for key in MEASURE_KEYS if getattr(r, key) is not None}
    measures = tuple(key for key in MEASURE_KEYS if key in sent)
    rows = [_result_row(r, measures) for r in chosen]
    names = _ROW_COLUMNS + measures
    if not rows:
        return {name: [] for name in names}
    return dict(zip(names, map(list, zip(*rows))))


# The columns of :func:`_result_row`, in its order.
_ROW_COLUMNS = _FLOAT_COLUMNS + ('valid', 'method', 'force_closure', 'marginal', 'n_contacts',
                                 'friction', 'cone_edges', 'eval_time_us', 'error', 'reason')


def _number(value: Any) -> Optional[float]:
    return None if value is None else float(value)


def _result_row(result: GraspResult, measures: Tuple[str, ...]) -> Tuple:
    """Return one result's values in :data:`_ROW_COLUMNS` order, then its ``measures``."""
    valid = result.error is None
    return ((_number(result.quality) if valid else None, _number(result.q_p3),
             _number(result.q_p4), _number(result.epsilon), _number(result.margin), valid,
             result.method, bool(result.force_closure), bool(result.marginal),
             int(result.n_contacts), result.friction, int(result.cone_edges),
             float(result.eval_time_us), result.error, result.reasons.get(result.method, ''))
            + tuple(_number(getattr(result, key)) if valid else None for key in measures))


def _message(valid: bool, method: str, closure: bool, quality: Optional[float],
             marginal: bool, reason: str, error: Optional[str]) -> str:
    """Return a status' human message (:mod:`.result_status` describes its forms)."""
    if not valid:
        return INVALID_PREFIX + error
    if closure:
        return (f'{FORCE_CLOSURE_PREFIX} ({method}, '
                f'{VALUE_LABELS.get(method, method)}={quality:.4g})')
    flag = ' (marginal)' if marginal else ''
    return (f'{NOT_FORCE_CLOSURE_PREFIX}{flag}: {reason}' if reason
            else f'{NOT_FORCE_CLOSURE_PREFIX}{flag} ({method})')


def _messages(columns: Dict[str, Any]) -> List[str]:
    count = len(columns['valid'])
    methods = columns['method']
    if isinstance(methods, str):
        methods = [methods] * count
    return [_message(*row) for row in zip(
        columns['valid'], methods, columns['force_closure'], columns['quality'],
        columns['marginal'], columns['reason'], columns['error'])]


def _number_texts(values: Sequence[Any], texts: Dict[Any, str]) -> List[str]:
    """
    Return ``repr`` of each number ('inf', 'nan'), '' for None.

    ``texts`` keeps the texts of numbers already formatted: shared by a slice's float
    columns, a value repeated among them (friction, the timing of a slice, quality and the
    primary method's value) is formatted once.  Zeros are formatted each time (0.0 and
    -0.0 are equal keys with different texts).
    """
    return ['' if v is None else (texts[v] if v in texts else texts.setdefault(v, repr(v)))
            if v else repr(v) for v in values]


def _friction_texts(friction: Sequence[Any], valid: Sequence[bool],
                    texts: Dict[Any, str]) -> List[str]:
    scalars = [None if f is None or not ok or f != f else float(f)
               for f, ok in zip(friction, valid)
               if not isinstance(f, (tuple, list, np.ndarray))]
    if len(scalars) == len(friction):
        return _number_texts(scalars, texts)
    return [_friction_text(f) if ok else '' for f, ok in zip(friction, valid)]


def _statuses_slice(results: ResultsLike, ids: np.ndarray, frame_id: str, start: int,
                    stop: int) -> Tuple[bytes, List[Column]]:
    """Return the levels and the text columns of statuses ``start:stop``."""
    columns = _result_columns(results, start, stop)
    valid, closure = columns['valid'], columns['force_closure']
    floats: Dict[Any, str] = {}            # texts of the float columns' values
    measures = tuple(key for key in MEASURE_KEYS if key in columns)
    values: Dict[str, Column] = {
        name: _number_texts(columns[name], floats)
        for name in _FLOAT_COLUMNS + ('eval_time_us',) + measures}
    grasp_ids = [str(g) for g in ids[start:stop].tolist()]
    booleans = ('false', 'true')
    values.update(
        grasp_id=grasp_ids, force_closure=[booleans[b] for b in closure],
        method=columns['method'], marginal=[booleans[b] for b in columns['marginal']],
        n_contacts=[str(n) for n in columns['n_contacts']],
        friction=_friction_texts(columns['friction'], valid, floats),
        cone_edges=[str(m) if ok and m > 0 else ''
                    for m, ok in zip(columns['cone_edges'], valid)],
        error=[e or '' for e in columns['error']])
    text: List[Column] = [[GRASP_STATUS_PREFIX + g for g in grasp_ids], _messages(columns),
                          frame_id]
    for key in VALUE_KEYS + measures:
        text += [key, values[key]]
    levels = bytes((0 if fc else 1) if ok else 2 for ok, fc in zip(valid, closure))
    return levels, text


def _result_status_texts(result: GraspResult, grasp_id: int,
                         frame_id: str) -> Tuple[int, List[Column]]:
    """Return the level and the texts of one result's status, as :func:`_statuses_slice`."""
    valid = result.error is None
    method = result.method
    quality = None if result.quality is None or not valid else float(result.quality)
    floats = ['' if value is None else repr(float(value)) for value in (
        quality, result.q_p3, result.q_p4, result.epsilon, result.margin)]
    closure = bool(result.force_closure)
    marginal = bool(result.marginal)
    friction_text = _friction_text(result.friction) if valid else ''
    cone_edges = int(result.cone_edges)
    grasp = str(grasp_id)
    error = result.error
    message = _message(valid, method, closure, quality, marginal,
                       result.reasons.get(method, ''), error)
    # One status: each column is one text (a str column is the text of every status).
    texts: List[Column] = [
        GRASP_STATUS_PREFIX + grasp, message, frame_id,
        'grasp_id', grasp, 'force_closure', 'true' if closure else 'false',
        'method', method, 'quality', floats[0], 'q_p3', floats[1], 'q_p4', floats[2],
        'epsilon', floats[3], 'margin', floats[4], 'marginal', 'true' if marginal else 'false',
        'n_contacts', str(int(result.n_contacts)), 'friction', friction_text,
        'cone_edges', str(cone_edges) if valid and cone_edges > 0 else '',
        'eval_time_us', repr(float(result.eval_time_us)), 'error', error or '']
    for key in MEASURE_KEYS:
        value = getattr(result, key)
        if value is not None:
            texts += [key, repr(float(value)) if valid else '']
    return (0 if closure else 1) if valid else 2, texts


def result_to_cdr(result: GraspResult, grasp_id: int, stamp: Tuple[int, int],
                  frame_id: str) -> bytes:
    """
    Write the result message of one grasp: ``results_to_cdr([result], [grasp_id], ...)``.

    The node's answer to a planner's one-grasp query.  Its texts are built straight from the
    result, without the column bookkeeping :func:`results_to_cdr` needs for many statuses,
    which costs three times this for one (``node_roundtrip_ratio`` in ``grasp-quality
    bench``); the bytes are the same.

    Parameters
    ----------
    result : GraspResult
        The grasp's result.
    grasp_id : int
        Its id.
    stamp, frame_id
        The query's header, as for :func:`results_to_cdr`.

    Returns
    -------
    bytes
        A CDR-serialized ``diagnostic_msgs/msg/DiagnosticArray`` with one status.

    """
    frame_id = str(frame_id)
    level, texts = _result_status_texts(result, int(grasp_id), frame_id)
    return write_diagnostic_array_slices((int(stamp[0]), int(stamp[1])), frame_id, 1,
                                         [(bytes((level,)), texts)])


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
    frame_id = str(frame_id)
    slices = (_statuses_slice(results, ids, frame_id, start, min(start + STATUS_SLICE, count))
              for start in range(0, count, STATUS_SLICE))
    return write_diagnostic_array_slices((int(stamp[0]), int(stamp[1])), frame_id, count,
                                         slices)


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
        [INVALID_PREFIX + text], str(frame_id), VALUE_KEYS, [[texts[k]] for k in VALUE_KEYS])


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
