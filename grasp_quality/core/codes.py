"""
What decided a verdict, and why an input was refused: one integer code each, one text table.

Every answer carries ``code`` and ``detail`` as numbers: the core's results
(:class:`~.results.GraspResult`, :class:`~.results.BatchResult`, each method's
:class:`~.results.MethodOutcome`), the node's result cloud, the dataset labels, a bag.  The
texts people read (a result's ``reasons`` and ``error``, the node's ``~/statuses``, the
command line's JSON and tables, replay reports) are all made here, by :func:`describe`, from
the code, its detail and the few numbers the answer carries beside them, with the template
of :data:`TEXTS`.

Codes are grouped by their hundreds:

* 100-199: a method's decision (force closure or not, and what showed it);
* 200-299: a grasp whose input is invalid;
* 300-399: a grasp or query refused by a limit, or by the node's state;
* 400-499: a query cloud that cannot be read at all.

``detail`` is a non-negative integer below 2**32 whose meaning each code states (the second
entry of :data:`TEXTS`): a rank, a contact index, a count of wrenches, a limit's value, a
byte count, a field of the cloud; 0 for a code whose text names none.
The templates name it ``{detail}``; they may also use ``{value}`` (the deciding method's
own value: the answer's ``quality``), ``{n_t}`` (``detail * value``: N t* of the exact
test, whose detail is N), ``{n_contacts}``, ``{cone_edges}``, ``{wrenches}`` (their
product), and, where the detail is a field or a datatype of the cloud, ``{field}``,
``{fields}`` and ``{datatype}``.
"""

from enum import IntEnum
import math
from typing import Dict, Iterable, Tuple

__all__ = ['Code', 'TEXTS', 'describe', 'status_text', 'summary_text', 'is_refusal',
           'uses_detail', 'fields_mask', 'FIELD_NAMES', 'DATATYPE_NAMES', 'VALUE_LABELS']


#: The contact cloud's field names, in the order a ``field`` detail counts them (and a
#: ``fields`` detail's bits: bit k set for ``FIELD_NAMES[k]``).
FIELD_NAMES: Tuple[str, ...] = ('x', 'y', 'z', 'normal_x', 'normal_y', 'normal_z',
                                'grasp_id', 'friction')
#: ``sensor_msgs/PointField`` datatypes by number, for a ``datatype`` detail.
DATATYPE_NAMES: Dict[int, str] = {1: 'INT8', 2: 'UINT8', 3: 'INT16', 4: 'UINT16', 5: 'INT32',
                                  6: 'UINT32', 7: 'FLOAT32', 8: 'FLOAT64'}


class Code(IntEnum):
    """Every code; :data:`TEXTS` holds the text and the detail of each."""

    # A method's decision: what decided its verdict.
    TOO_FEW = 100
    P3_SPANS = 101
    P3_ONE_SIDED = 102
    P3_IN_SUBSPACE = 103
    P3_NOT_INSIDE = 104
    P3_FLAT = 105
    P3_LP_INFEASIBLE = 106
    P3_LP_FAILED = 107
    P4_CLOSURE = 111
    P4_LP_INFEASIBLE = 112
    P4_RANK_DEFICIENT = 113
    P4_LP_FAILED = 114
    EXACT_CLOSURE = 121
    EXACT_NOT_CLOSURE = 122
    RANK_DEFICIENT = 123
    NO_NULL_VECTOR = 124
    MARGIN_LP_FAILED = 125
    EQUILIBRIUM_BALANCE = 131
    EQUILIBRIUM_SPAN = 132
    RAY_CLOSURE = 141
    RAY_NOT_CLOSURE = 142
    RAY_UNBOUNDED = 143
    RAY_LP_FAILED = 144
    EPSILON_CLOSURE = 151
    EPSILON_NOT_INSIDE = 152
    EPSILON_RANK_FLAT = 153
    EPSILON_QHULL_FLAT = 154
    # Invalid input of one grasp.
    POINTS_NOT_NUMERIC = 201
    NORMALS_NOT_NUMERIC = 202
    FRICTION_NOT_NUMERIC = 203
    POINTS_NAN = 204
    NORMALS_NAN = 205
    FRICTION_NAN = 206
    POINTS_INFINITE = 207
    NORMALS_INFINITE = 208
    FRICTION_INFINITE = 209
    POINTS_TOO_LARGE = 210
    NORMALS_TOO_LARGE = 211
    FRICTION_TOO_LARGE = 212
    NORMAL_ZERO = 213
    FRICTION_NEGATIVE = 214
    NO_CONTACTS = 215
    POINTS_SHAPE = 216
    SHAPES_DIFFER = 217
    FRICTION_SHAPE = 218
    CONE_EDGES_TOO_FEW = 219
    CONE_EDGES_INVALID = 220
    NORMAL_DIRECTION_INVALID = 221
    TORQUE_ORIGIN_INVALID = 222
    OBJECT_RADIUS_INVALID = 223
    DIMENSIONS_DIFFER = 224
    # Refused by a limit, or by the node's state.
    TOO_MANY_CONTACTS = 301
    TOO_MANY_LP_COLUMNS = 302
    TOO_MANY_HULL_POINTS = 303
    QUERY_TOO_COSTLY = 304
    TOO_MANY_POINTS = 305
    NODE_BUSY = 306
    INTERRUPTED = 307
    INTERNAL_ERROR = 308
    # A query cloud that cannot be read at all.
    CLOUD_NOT_CDR = 401
    CLOUD_TRUNCATED = 402
    CLOUD_BAD_STRING = 403
    FIELDS_MISSING = 404
    FIELD_REPEATED = 405
    FIELD_COUNT = 406
    GRASP_ID_DATATYPE = 407
    FIELD_DATATYPE = 408
    POINT_STEP_SMALL = 409
    FIELD_BEYOND_STEP = 410
    FIELDS_OVERLAP = 411
    ROW_STEP_SMALL = 412
    DATA_SHORT = 413
    DATA_LONG = 414
    CLOUD_EMPTY = 415


#: The text template of each code and what its detail holds.
TEXTS: Dict[Code, Tuple[str, str]] = {
    # A method's decision (detail: as each says).
    Code.TOO_FEW: (
        '{detail} primitive wrenches cannot positively span wrench space',
        'N, the primitive wrenches'),
    Code.P3_SPANS: ('LP (11) feasible, rank(M) = {detail}; torques positively span', 'rank(M)'),
    Code.P3_ONE_SIDED: (
        'LP (11) feasible, rank(M) = {detail}; all moments about N_P of one sign: torques do not '
        'positively span',
        'rank(M)'),
    Code.P3_IN_SUBSPACE: (
        'LP (11) feasible, rank(M) = {detail}; all wrenches lie in a proper subspace: torques do '
        'not positively span',
        'rank(M)'),
    Code.P3_NOT_INSIDE: (
        'LP (11) feasible, rank(M) = {detail}; origin not strictly inside the projected '
        "torques' hull (m_ball <= 0): torques do not positively span",
        'rank(M)'),
    Code.P3_FLAT: (
        'LP (11) feasible, rank(M) = {detail}; qhull found the projected torques flat: torques do'
        ' not positively span',
        'rank(M)'),
    Code.P3_LP_INFEASIBLE: (
        'LP (11) infeasible: no pure force -z through contact {detail}',
        'the reference contact'),
    Code.P3_LP_FAILED: (
        'LP (11) solver did not finish (scipy status {detail})',
        "scipy's linprog status"),
    Code.P4_CLOSURE: ('all LPs feasible, rank(W) = {detail}', 'rank(W)'),
    Code.P4_LP_INFEASIBLE: ('LP (11) infeasible at contact {detail}', 'the contact'),
    Code.P4_RANK_DEFICIENT: (
        'all LPs feasible but rank(W) = {detail} < D (contacts collinear or degenerate)',
        'rank(W)'),
    Code.P4_LP_FAILED: (
        'LP (11) at contact {detail} did not finish (solver failure)',
        'the contact'),
    Code.EXACT_CLOSURE: (
        'strictly positive null vector, N t* = {n_t:.6g}',
        'N, the primitive wrenches'),
    Code.EXACT_NOT_CLOSURE: (
        'no strictly positive null vector, N t* = {n_t:.3g}',
        'N, the primitive wrenches'),
    Code.RANK_DEFICIENT: ('rank(W) = {detail} < D', 'rank(W)'),
    Code.NO_NULL_VECTOR: ('no null vector of W sums to 1 (wrenches on one side)', ''),
    Code.MARGIN_LP_FAILED: (
        'margin LP did not finish (scipy status {detail})',
        "scipy's linprog status"),
    Code.EQUILIBRIUM_BALANCE: (
        'equilibrium only: the wrenches balance within a {detail}-dimensional subspace, and the '
        'others lie on one side of it',
        'the subspace dimension'),
    Code.EQUILIBRIUM_SPAN: (
        'equilibrium only: the wrenches span just a {detail}-dimensional subspace',
        'the subspace dimension'),
    Code.RAY_CLOSURE: ('z* = {value:.6g} < 1', ''),
    Code.RAY_NOT_CLOSURE: ('z* = {value:.6g} >= 1', ''),
    Code.RAY_UNBOUNDED: ('ray-shooting LP unbounded: origin outside the wrench hull', ''),
    Code.RAY_LP_FAILED: (
        'ray-shooting LP did not finish (scipy status {detail})',
        "scipy's linprog status"),
    Code.EPSILON_CLOSURE: ('epsilon = {value:.6g}', ''),
    Code.EPSILON_NOT_INSIDE: ('origin not strictly inside the wrench hull', ''),
    Code.EPSILON_RANK_FLAT: ('rank(W) = {detail} < D: the wrench hull is flat', 'rank(W)'),
    Code.EPSILON_QHULL_FLAT: (
        'qhull found the wrenches flat (QH{detail})',
        "qhull's error number"),
    # Invalid input of one grasp.
    Code.POINTS_NOT_NUMERIC: ('points must be numeric', ''),
    Code.NORMALS_NOT_NUMERIC: ('normals must be numeric', ''),
    Code.FRICTION_NOT_NUMERIC: ('friction must be numeric', ''),
    Code.POINTS_NAN: ('points contain NaN (contact {detail})', 'the contact'),
    Code.NORMALS_NAN: ('normals contain NaN (contact {detail})', 'the contact'),
    Code.FRICTION_NAN: ('friction contain NaN (contact {detail})', 'the contact'),
    Code.POINTS_INFINITE: ('points contain an infinite value (contact {detail})', 'the contact'),
    Code.NORMALS_INFINITE: ('normals contain an infinite value (contact {detail})', 'the contact'),
    Code.FRICTION_INFINITE: (
        'friction contain an infinite value (contact {detail})',
        'the contact'),
    Code.POINTS_TOO_LARGE: (
        'contact {detail}: point coordinates too large (|x| > 1e150)',
        'the contact'),
    Code.NORMALS_TOO_LARGE: (
        'contact {detail}: normal components too large (|x| > 1e150)',
        'the contact'),
    Code.FRICTION_TOO_LARGE: ('contact {detail}: friction too large (> 1e150)', 'the contact'),
    Code.NORMAL_ZERO: ('normal of contact {detail} is zero', 'the contact'),
    Code.FRICTION_NEGATIVE: ('friction must be >= 0 (contact {detail})', 'the contact'),
    Code.NO_CONTACTS: ('a grasp needs at least one contact, got none', ''),
    Code.POINTS_SHAPE: ('points must have shape (n, 2) or (n, 3)', ''),
    Code.SHAPES_DIFFER: ('points and normals must have the same shape', ''),
    Code.FRICTION_SHAPE: (
        'friction must be a scalar or have one value for each of the {detail} contacts',
        'the contacts'),
    Code.CONE_EDGES_TOO_FEW: (
        'cone_edges must be >= 3 for frictional contacts, got {detail}',
        'cone_edges'),
    Code.CONE_EDGES_INVALID: ('cone_edges must be a positive integer', ''),
    Code.NORMAL_DIRECTION_INVALID: ("normal_direction must be 'outward' or 'inward'", ''),
    Code.TORQUE_ORIGIN_INVALID: (
        'torque_origin must be {detail} finite numbers of at most 1e150',
        'the dimension'),
    Code.OBJECT_RADIUS_INVALID: ('object_radius must be a finite number >= 0', ''),
    Code.DIMENSIONS_DIFFER: (
        'contacts of different dimensions: contact {detail} differs from contact 0',
        'the contact'),
    # Refused by a limit, or by the node's state.
    Code.TOO_MANY_CONTACTS: (
        'grasp has {n_contacts} contacts, more than max_contacts_per_grasp = {detail}',
        'the limit'),
    Code.TOO_MANY_LP_COLUMNS: (
        'grasp has {n_contacts} contacts x {cone_edges} cone edges = {wrenches} wrenches, more '
        'than max_lp_columns = {detail}',
        'the limit'),
    Code.TOO_MANY_HULL_POINTS: (
        'epsilon: {n_contacts} contacts x {cone_edges} cone edges = {wrenches} hull points, more '
        'than max_hull_points = {detail}',
        'the limit'),
    Code.QUERY_TOO_COSTLY: (
        'query too costly: its estimated work is more than max_query_work = {detail}',
        'the limit'),
    Code.TOO_MANY_POINTS: (
        'cloud has more points than max_points_per_message = {detail}',
        'the limit'),
    Code.NODE_BUSY: (
        'node busy: {detail} queries already waiting or in progress, the most it holds '
        '(qos_depth)',
        'qos_depth'),
    Code.INTERRUPTED: (
        'interrupted: the node is stopping: interrupted after {detail} grasps',
        'grasps evaluated'),
    Code.INTERNAL_ERROR: ('internal error: the answer could not be computed', ''),
    # A query cloud that cannot be read at all.
    Code.CLOUD_NOT_CDR: ('not a plain CDR PointCloud2 (encapsulation header)', ''),
    Code.CLOUD_TRUNCATED: (
        'truncated PointCloud2: its {detail} bytes end inside a field',
        'the message length'),
    Code.CLOUD_BAD_STRING: (
        'PointCloud2 string at byte {detail} is not NUL-terminated UTF-8',
        'the byte'),
    Code.FIELDS_MISSING: ('missing required fields {fields}', 'the missing fields'),
    Code.FIELD_REPEATED: ("field '{field}' appears more than once; expected once", 'the field'),
    Code.FIELD_COUNT: ("field '{field}' has a count other than 1", 'the field'),
    Code.GRASP_ID_DATATYPE: (
        "field 'grasp_id' has datatype {datatype}; expected an integer type "
        '(INT8, UINT8, INT16, UINT16, INT32 or UINT32)',
        'the datatype'),
    Code.FIELD_DATATYPE: ("field '{field}' is not FLOAT32 or FLOAT64", 'the field'),
    Code.POINT_STEP_SMALL: (
        'point_step {detail} is smaller than the bytes the fields need',
        'point_step'),
    Code.FIELD_BEYOND_STEP: ("field '{field}' ends beyond point_step", 'the field'),
    Code.FIELDS_OVERLAP: ("field '{field}' overlaps the field before it", 'the field'),
    Code.ROW_STEP_SMALL: ('row_step {detail} is smaller than width*point_step', 'row_step'),
    Code.DATA_SHORT: (
        'data has {detail} bytes, fewer than height*row_step (truncated?)',
        'the data length'),
    Code.DATA_LONG: ('data has {detail} bytes, more than height*row_step', 'the data length'),
    Code.CLOUD_EMPTY: ('cloud has no points (height*width = 0)', ''),
}


#: How the text of a status starts (``~/statuses`` and the command line).
FORCE_CLOSURE_PREFIX = 'force closure'
NOT_FORCE_CLOSURE_PREFIX = 'not force closure'
INVALID_PREFIX = 'invalid input: '
REFUSED_PREFIX = 'refused: '
#: The label of each method's value in a status text.
VALUE_LABELS: Dict[str, str] = {'p3': 'Q_P3', 'p4': 'Q_P4', 'exact': 't*',
                                'ray_shooting': 'z*', 'epsilon': 'epsilon'}


def fields_mask(names: Iterable[str]) -> int:
    """Return the ``fields`` detail of the given field names (a bit per :data:`FIELD_NAMES`)."""
    return sum(1 << FIELD_NAMES.index(name) for name in names)


def _field(detail: int) -> str:
    return FIELD_NAMES[detail] if 0 <= detail < len(FIELD_NAMES) else f'#{detail}'


def _datatype(detail: int) -> str:
    name = DATATYPE_NAMES.get(detail)
    return f'{name} ({detail})' if name else f'{detail} (unknown)'


def describe(code: int, detail: int = 0, value: float = math.nan, n_contacts: int = 0,
             cone_edges: int = 0) -> str:
    """
    Write a code as text.

    Parameters
    ----------
    code : int
        A :class:`Code` (or its number); 0 gives ''.
    detail : int
        The code's detail.
    value : float
        The deciding method's value (the answer's ``quality``).
    n_contacts, cone_edges : int
        The grasp's, for the limits' texts.

    Returns
    -------
    str
        The text; an unknown code says so with its number.

    """
    try:
        template = TEXTS[Code(int(code))][0]
    except ValueError:
        return '' if code == 0 else f'unknown code {int(code)} (detail {int(detail)})'
    detail = int(detail)
    if '{' not in template:
        return template
    names = {'detail': detail, 'n_contacts': int(n_contacts), 'cone_edges': int(cone_edges),
             'wrenches': int(n_contacts) * int(cone_edges)}
    if '{value' in template:
        names['value'] = float(value)
    if '{n_t' in template:
        names['n_t'] = detail * float(value)
    if '{field}' in template:
        names['field'] = _field(detail)
    if '{fields}' in template:
        names['fields'] = ', '.join(f"'{name}'" for k, name in enumerate(FIELD_NAMES)
                                    if detail >> k & 1) or 'none'
    if '{datatype}' in template:
        names['datatype'] = _datatype(detail)
    return template.format(**names)


def uses_detail(code: int) -> bool:
    """Tell whether a code's text names its detail (else the detail is 0)."""
    entry = TEXTS.get(int(code))
    return entry is not None and any(name in entry[0] for name in _DETAIL_NAMES)


_DETAIL_NAMES = ('{detail', '{n_t', '{field', '{datatype')


def is_refusal(code: int) -> bool:
    """Tell whether a code is a limit's or the node's refusal (300-399)."""
    return 300 <= int(code) < 400


def status_text(status: int, method: str, quality: float, marginal: bool, code: int,
                detail: int, n_contacts: int = 0, cone_edges: int = 0) -> str:
    """
    Write one grasp's answer as a sentence: its verdict, then why.

    Parameters
    ----------
    status : int
        0 force closure, 1 not force closure, 2 invalid or refused.
    method : str
        The primary method.
    quality : float
        Its value.
    marginal : bool
        Whether the verdict lay within tolerance of the boundary.
    code, detail, n_contacts, cone_edges
        As for :func:`describe`.

    Returns
    -------
    str
        ``force closure (p3, Q_P3=0.123)``, ``not force closure: <why>``, ``not force
        closure (marginal): <why>``, ``invalid input: <why>`` or ``refused: <why>``.

    """
    why = describe(code, detail, quality, n_contacts, cone_edges)
    if status == 2:
        return (REFUSED_PREFIX if is_refusal(code) else INVALID_PREFIX) + why
    if status == 0:
        return (f'{FORCE_CLOSURE_PREFIX} ({method}, '
                f'{VALUE_LABELS.get(method, method)}={quality:.4g})')
    flag = ' (marginal)' if marginal else ''
    return (f'{NOT_FORCE_CLOSURE_PREFIX}{flag}: {why}' if why
            else f'{NOT_FORCE_CLOSURE_PREFIX}{flag} ({method})')


def summary_text(grasps: int, force_closure: int, invalid: int, marginal: int = 0) -> str:
    """
    Write the counts of a set of answers as one sentence.

    Parameters
    ----------
    grasps : int
        Answers in all.
    force_closure, invalid : int
        Those force closure, and those invalid or refused; the rest are not force closure.
    marginal : int
        Valid answers whose verdict lay within tolerance of the boundary.

    Returns
    -------
    str
        E.g. ``'3 grasps: 1 force closure, 1 not force closure, 1 invalid (1 marginal)'``.

    """
    text = (f'{grasps} grasp{"" if grasps == 1 else "s"}: {force_closure} force closure, '
            f'{grasps - force_closure - invalid} not force closure, {invalid} invalid')
    return text + (f' ({marginal} marginal)' if marginal else '')
