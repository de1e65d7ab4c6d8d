"""
A query's answer as data: one row per grasp of a numpy structured array.

The rows are the result cloud's point data: :mod:`grasp_quality.ros.result_cloud` lays their
bytes into a ``sensor_msgs/PointCloud2`` as they are, and reads them back with one
``np.frombuffer``.  Every other view of an answer is read from them, through this module:
the client's :class:`~grasp_quality.core.GraspResult` and
:class:`~grasp_quality.core.BatchResult` (:func:`row_result`, :func:`rows_batch`), the
texts of ``~/statuses`` (:func:`row_text`), the ``~/evaluate`` JSON, the markers, replay's
comparison.

:data:`ANSWER_FIELDS` is the layout, in memory order (floats 8-aligned, the row padded to
:data:`ROW_BYTES`); ``docs/result-format.md`` describes each field.  Every float is NaN
where it was not computed; ``code`` and ``detail`` say what decided, or why the grasp (or
the whole query) was refused, as :mod:`grasp_quality.core.codes` tabulates them.
"""

import math
from typing import Any, List, Optional, Tuple

import numpy as np

from ..core.codes import status_text
from ..core.results import (BatchResult, construct, GraspResult, MEASURE_FIELDS,
                            METHOD_INDEX, METHODS, VALUE_FIELDS)

__all__ = ['ANSWER_FIELDS', 'ROW_BYTES', 'FORCE_CLOSURE', 'NOT_FORCE_CLOSURE', 'INVALID',
           'answer_dtype', 'new_rows', 'refusal_rows', 'fill_results', 'fill_refused',
           'result_row', 'row_result', 'rows_batch', 'row_text']

#: ``status`` of a grasp: force closure, not force closure, invalid input or refused.
FORCE_CLOSURE, NOT_FORCE_CLOSURE, INVALID = 0, 1, 2


#: The methods whose value a row carries besides ``quality``, in their columns
#: (``margin`` is the exact test's t*; z* of ray shooting is its quality only).
ROW_VALUE_COLUMNS = {method: VALUE_FIELDS[method]
                     for method in ('p3', 'p4', 'epsilon', 'exact')}

#: The fields of a row: name, numpy type, and what it holds.  ``grasp_id`` is ``<i4`` when
#: the query's ids are a signed type (:func:`answer_dtype`).
ANSWER_FIELDS: Tuple[Tuple[str, str, str], ...] = (
    ('x', '<f4', "the grasp's contact centroid, object frame (NaN for a refused query)"),
    ('y', '<f4', ''),
    ('z', '<f4', ''),
    ('grasp_id', '<u4', "the query's grasp id; 0 when the query has none"),
    ('quality', '<f8', "the primary method's value: Q_P3, Q_P4, t*, z* or epsilon"),
    ('q_p3', '<f8', 'Q_P3 (inf: not force closure)'),
    ('q_p4', '<f8', 'Q_P4 (inf: not force closure)'),
    ('epsilon', '<f8', 'Ferrari-Canny epsilon (0: not force closure)'),
    ('margin', '<f8', "the exact test's t* (-inf: its LP is infeasible)"),
    ('friction', '<f8', "the grasp's friction coefficient; NaN when its contacts differ"),
    ('p_force_closure', '<f8', 'share of perturbed samples in force closure'),
    ('p_force_closure_low', '<f8', 'its Wilson 95 % interval, low end'),
    ('p_force_closure_high', '<f8', 'its Wilson 95 % interval, high end'),
    ('expected_margin', '<f8', "mean of the exact test's N t* over the samples"),
    ('min_friction', '<f8', 'least common friction for force closure (inf: not at 10)'),
    ('task_force', '<f8', 'least total normal force balancing the task wrench'),
    ('n_contacts', '<u4', 'contacts of the grasp; 0 for a refused query'),
    ('detail', '<u4', "the code's detail"),
    ('eval_time_us', '<f4', 'evaluation time of the grasp, microseconds'),
    ('code', '<u2', 'what decided, or why the grasp or query was refused'),
    ('cone_edges', '<u2', 'edges of each friction cone'),
    ('status', 'u1', '0 force closure, 1 not force closure, 2 invalid or refused'),
    ('marginal', 'u1', '1 when the verdict lay within tolerance of the boundary'),
    ('method', 'u1', 'the primary method: 0 p3, 1 p4, 2 exact, 3 ray_shooting, 4 epsilon'),
)
_NAMES = tuple(name for name, _, _ in ANSWER_FIELDS)
_INDEX = {name: index for index, name in enumerate(_NAMES)}
_FLOATS = tuple(name for name, kind, _ in ANSWER_FIELDS if kind[-2] == 'f')
#: Bytes of one row: the fields, and padding to a multiple of 8.
ROW_BYTES = 136


def _dtype(signed_ids: bool) -> np.dtype:
    formats = [('<i4' if signed_ids and name == 'grasp_id' else kind)
               for name, kind, _ in ANSWER_FIELDS]
    offsets, offset = [], 0
    for kind in formats:
        size = np.dtype(kind).itemsize
        offset += -offset % size
        offsets.append(offset)
        offset += size
    return np.dtype({'names': list(_NAMES), 'formats': formats, 'offsets': offsets,
                     'itemsize': ROW_BYTES})


_DTYPES = {signed: _dtype(signed) for signed in (False, True)}
# A row of a grasp nothing is known of yet: every float NaN, every integer 0, padding zero.
_BLANK = tuple(math.nan if name in _FLOATS else 0 for name in _NAMES)
_BLANK_ROWS = {signed: np.zeros(1, dtype=dtype) for signed, dtype in _DTYPES.items()}
for _row in _BLANK_ROWS.values():
    _row[0] = _BLANK


def answer_dtype(signed_ids: bool = False) -> np.dtype:
    """Return the rows' dtype (``grasp_id`` ``<i4`` when the query's ids are signed)."""
    return _DTYPES[bool(signed_ids)]


def _whole(rows: np.ndarray) -> np.dtype:
    # Rows are copied as whole bytes (a void view), not as records: a structured copy goes
    # field by field (fancy indexing 4 ms against 0.2 ms for 10,000 rows) and leaves the
    # padding unwritten, which must stay zero in the answer.
    return np.dtype((np.void, rows.dtype.itemsize))


def new_rows(count: int, signed_ids: bool = False) -> np.ndarray:
    """Return ``count`` rows with every float NaN and every integer 0 (padding zeroed)."""
    blank = _BLANK_ROWS[bool(signed_ids)]
    return np.repeat(blank.view(_whole(blank)), count).view(blank.dtype)


def refusal_rows(code: int, detail: int, method: str, cone_edges: int,
                 signed_ids: bool = False) -> np.ndarray:
    """
    Return the one row that answers a query refused as a whole.

    ``status`` 2, ``n_contacts`` 0 (no grasp has none), why (``code``, 300-499) and its
    ``detail``, and the ``method`` and ``cone_edges`` the query would have had.
    """
    rows = new_rows(1, signed_ids)
    after = (detail, math.nan, code, cone_edges, INVALID, 0, METHOD_INDEX[method])
    rows[0] = _BLANK[:_INDEX['detail']] + after
    return rows


def _status(valid: np.ndarray, force_closure: np.ndarray) -> np.ndarray:
    return np.where(valid, np.where(force_closure, FORCE_CLOSURE, NOT_FORCE_CLOSURE), INVALID)


def _common_friction(friction: Any) -> float:
    return math.nan if isinstance(friction, tuple) else float(friction)


def _common_frictions(friction: List[Any]) -> np.ndarray:
    """Return each grasp's common friction coefficient, NaN where its contacts differ."""
    try:                          # one coefficient per grasp, the usual case: no loop
        common = np.array(friction, dtype=np.float64)
        if common.ndim == 1:
            return common
    except ValueError:            # grasps of different sizes with per-contact friction
        pass
    return np.array([_common_friction(f) for f in friction], dtype=np.float64)


def fill_results(rows: np.ndarray, positions: np.ndarray, results: BatchResult) -> None:
    """Write B evaluated grasps into ``rows[positions]`` (ids and centroids written before)."""
    whole = _whole(rows)
    selected = np.take(rows.view(whole), positions).view(rows.dtype)
    valid = results.valid
    selected['status'] = _status(valid, results.force_closure)
    selected['quality'] = results.quality
    for method, name in ROW_VALUE_COLUMNS.items():
        if method in results.methods:
            selected[name] = getattr(results, name)
    selected['friction'] = np.where(valid, _common_frictions(results.friction), math.nan)
    for name in MEASURE_FIELDS:
        column = getattr(results, name)
        if column is not None:
            selected[name] = column
    selected['n_contacts'] = results.n_contacts
    selected['detail'] = results.detail
    selected['eval_time_us'] = results.eval_time_us
    selected['code'] = results.code
    selected['cone_edges'] = results.cone_edges
    selected['marginal'] = results.marginal
    selected['method'] = METHOD_INDEX[results.method]
    np.put(rows.view(whole), positions, selected.view(whole))


def fill_refused(rows: np.ndarray, positions: Any, code: int, detail: int, n_contacts: Any,
                 method: str, cone_edges: int) -> None:
    """Write grasps refused by a limit (``code``, ``detail``) into their rows."""
    rows['status'][positions] = INVALID
    rows['code'][positions] = code
    rows['detail'][positions] = detail
    rows['n_contacts'][positions] = n_contacts
    rows['method'][positions] = METHOD_INDEX[method]
    rows['cone_edges'][positions] = cone_edges


def _number(value: Optional[float]) -> float:
    return math.nan if value is None else value


def result_row(result: GraspResult, grasp_id: int, centroid: Tuple[float, float, float],
               signed_ids: bool = False) -> np.ndarray:
    """
    Return the one row of a query of one grasp, from its result, id and contact centroid.

    The row :func:`fill_results` writes for the grasp, built from the GraspResult as one
    tuple: the planner's one-grasp query, kept for ``node_roundtrip_ratio``.
    """
    valid = result.valid
    status = (FORCE_CLOSURE if result.force_closure else NOT_FORCE_CLOSURE) if valid else INVALID
    friction = _common_friction(result.friction) if valid else math.nan
    rows = np.zeros(1, dtype=_DTYPES[bool(signed_ids)])   # no stale bytes in the padding
    rows[0] = (*centroid, grasp_id, result.quality, _number(result.q_p3), _number(result.q_p4),
               _number(result.epsilon), _number(result.margin), friction,
               *(_number(getattr(result, name)) for name in MEASURE_FIELDS),
               result.n_contacts, result.detail, result.eval_time_us, result.code,
               result.cone_edges, status, result.marginal, METHOD_INDEX[result.method])
    return rows


def _value(value: float) -> Optional[float]:
    return None if value != value else value


def row_result(row: Any) -> GraspResult:
    """
    Return the GraspResult an answer's row (a structured scalar, or a (1,) array) carries.

    The primary method's verdict, value, code and reason; the values ``q_p3, q_p4,
    epsilon, margin`` and the planner measures where the row has them (None where NaN),
    ``z_star`` as the quality of ray shooting; the epsilon verdict (epsilon > 0) when it was
    computed beside another method; an invalid row's :meth:`GraspResult.invalid`.  A row
    cannot say what its node did not send: the torque origin reads as the origin, the radius
    as NaN, and ``friction`` is NaN for contacts with different coefficients.
    """
    values = (row[0] if isinstance(row, np.ndarray) else row).item()
    (_, _, _, _, quality, q_p3, q_p4, epsilon, margin, friction, *measures) = values[:16]
    n_contacts, detail, eval_time_us, code, cone_edges, status, marginal, number = values[16:]
    method = METHODS[number]
    if status == INVALID:
        return GraspResult.invalid(method, code, detail, n_contacts, 3 if n_contacts else 0,
                                   cone_edges)
    verdicts = {method: status == FORCE_CLOSURE}
    codes = {method: code}
    details = {method: detail}
    if method != 'epsilon' and epsilon == epsilon:
        verdicts['epsilon'], codes['epsilon'], details['epsilon'] = epsilon > 0.0, 0, 0
    fields = {'q_p3': _value(q_p3), 'q_p4': _value(q_p4), 'margin': _value(margin),
              'epsilon': _value(epsilon), 'z_star': None, VALUE_FIELDS[method]: quality}
    return construct(GraspResult, {
        'method': method, 'force_closure': status == FORCE_CLOSURE, 'quality': quality,
        'marginal': bool(marginal), 'verdicts': verdicts, 'codes': codes, 'details': details,
        'n_contacts': n_contacts, 'dimension': 3, 'friction': friction,
        'cone_edges': cone_edges, 'torque_origin': (0.0, 0.0, 0.0), 'object_radius': math.nan,
        'eval_time_us': float(eval_time_us), 'error_code': 0, 'error_detail': 0, **fields,
        **{name: _value(value) for name, value in zip(MEASURE_FIELDS, measures)}})


def rows_batch(rows: np.ndarray, method: Optional[str] = None) -> BatchResult:
    """
    Return the BatchResult (B,) rows carry, column by column.

    ``rows_batch(rows)[i]`` equals :func:`row_result` of ``rows[i]``; a planner measure is
    None when no valid row has it; ``method`` names the primary method of an answer without
    rows ('p3' by default).
    """
    count = len(rows)
    numbers = rows['method']
    method = METHODS[int(numbers[0])] if count else (method or 'p3')
    status = rows['status']
    valid = status != INVALID
    force_closure = status == FORCE_CLOSURE
    quality = rows['quality'].astype(np.float64)
    epsilon = rows['epsilon'].astype(np.float64)
    methods: Tuple[str, ...] = (method,)
    if method != 'epsilon' and bool((valid & ~np.isnan(epsilon)).any()):
        methods += ('epsilon',)
    values = {name: rows[name].astype(np.float64) for name in ('q_p3', 'q_p4', 'margin')}
    values['epsilon'] = epsilon
    values['z_star'] = np.full(count, np.nan)
    primary = VALUE_FIELDS[method]
    values[primary] = np.where(valid, quality, values[primary])
    code = rows['code'].astype(np.int32)
    detail = rows['detail'].astype(np.int64)
    zeros = np.zeros(count, dtype=np.int32)
    codes = {method: np.where(valid, code, 0).astype(np.int32)}
    details = {method: np.where(valid, detail, 0)}
    verdicts = {method: force_closure}
    if 'epsilon' in methods[1:]:
        codes['epsilon'], details['epsilon'] = zeros, zeros.astype(np.int64)
        verdicts['epsilon'] = valid & (epsilon > 0.0)
    measures = {}
    for name in MEASURE_FIELDS:
        column = rows[name].astype(np.float64)
        measures[name] = column if bool((valid & ~np.isnan(column)).any()) else None
    cone_edges = rows['cone_edges']
    n_contacts = rows['n_contacts'].astype(np.int64)
    return BatchResult(
        method=method, methods=methods, force_closure=force_closure, quality=quality,
        marginal=rows['marginal'].astype(bool), valid=valid,
        object_radius=np.full(count, np.nan),
        eval_time_us=rows['eval_time_us'].astype(np.float64), n_contacts=n_contacts,
        dimension=np.where(n_contacts > 0, 3, 0), friction=rows['friction'].tolist(),
        verdicts=verdicts, codes=codes, details=details,
        error_code=np.where(valid, 0, code).astype(np.int32),
        error_detail=np.where(valid, 0, detail), cone_edges=int(cone_edges[0]) if count else 0,
        torque_origin=(), **values, **measures)


def row_text(row: Any) -> str:
    """Write one row as a sentence (:func:`~grasp_quality.core.codes.status_text`)."""
    item = (row[0] if isinstance(row, np.ndarray) else row)
    return status_text(int(item['status']), METHODS[int(item['method'])],
                       float(item['quality']), bool(item['marginal']), int(item['code']),
                       int(item['detail']), int(item['n_contacts']), int(item['cone_edges']))


def is_refused_query(rows: np.ndarray) -> bool:
    """Tell whether an answer refuses its whole query: one row of status 2 and no contacts."""
    return (len(rows) == 1 and int(rows['status'][0]) == INVALID
            and int(rows['n_contacts'][0]) == 0)
