"""
Conversion between ROS 2 messages and the numpy arrays and results of the core.

This is the only module that knows the message layouts of the node interface:

- ``sensor_msgs/msg/PointCloud2`` contact clouds (:func:`parse_contact_cloud`,
  :func:`group_contacts`, and the builders :func:`make_contact_cloud` and
  :func:`make_batch_cloud`);
- ``diagnostic_msgs/msg/DiagnosticArray`` results (:func:`results_to_diagnostic_array`,
  :func:`query_error_to_diagnostic_array` and the inverse
  :func:`diagnostic_array_to_statuses`; straight to and from bytes,
  :func:`stamped_results_cdr`, :func:`diagnostic_cdr_to_statuses` and the one-pass
  :func:`diagnostic_cdr_to_results`);
- ``visualization_msgs/msg/MarkerArray`` markers (:func:`results_to_marker_array`).

Cloud conversion is vectorised numpy: a structured dtype built from the ``PointField`` list
(offsets, ``itemsize = point_step``, byte order from ``is_bigendian``) is laid over the
message buffer with strides ``(row_step, point_step)``, so padded rows and points cost no
copy and no per-point Python loop.  ``sensor_msgs_py`` is not needed.
"""

from dataclasses import dataclass, field
from itertools import chain
import math
import struct
from typing import (Any, Dict, Iterable, List, Mapping, NamedTuple, Optional, Sequence, Tuple,
                    Union)

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from .cdr import (CdrError, PointFieldLayout, read_diagnostic_array, read_point_cloud2,
                  write_point_cloud2)
from ..core import wrenches
from ..core.results import BatchResult, construct, GraspResult

__all__ = [
    'CloudFormatError', 'ContactCloud', 'GroupedContacts', 'GraspStatus',
    'DEFAULT_MAX_POINTS', 'GRASP_STATUS_PREFIX', 'QUERY_STATUS_NAME', 'VALUE_KEYS',
    'REQUIRED_FIELDS', 'OPTIONAL_FIELDS', 'make_header', 'parse_contact_cloud',
    'parse_contact_cdr', 'group_contacts', 'make_contact_cloud', 'contact_cloud_cdr',
    'make_batch_cloud', 'results_to_diagnostic_array', 'query_error_to_diagnostic_array',
    'diagnostic_array_to_statuses', 'diagnostic_cdr_to_statuses', 'diagnostic_cdr_to_results',
    'results_to_diagnostic_cdr', 'stamped_results_cdr', 'results_to_marker_array',
]

#: Default cap on ``height * width`` (the node's ``max_points_per_message``).
DEFAULT_MAX_POINTS = 1_000_000

#: Fields every contact cloud must carry, FLOAT32 or FLOAT64, count 1.
REQUIRED_FIELDS: Tuple[str, ...] = ('x', 'y', 'z', 'normal_x', 'normal_y', 'normal_z')

#: Optional fields: ``grasp_id`` (an integer type) and ``friction`` (FLOAT32 or FLOAT64).
OPTIONAL_FIELDS: Tuple[str, ...] = ('grasp_id', 'friction')

#: Status name of one grasp is this prefix followed by its id.
GRASP_STATUS_PREFIX = 'grasp_quality/grasp/'

#: Status name of a whole query whose cloud could not be parsed.
QUERY_STATUS_NAME = 'grasp_quality/query'

#: Keys of every status' ``values``, in this order.
VALUE_KEYS: Tuple[str, ...] = (
    'grasp_id', 'force_closure', 'method', 'quality', 'q_p3', 'q_p4', 'epsilon', 'margin',
    'marginal', 'n_contacts', 'friction', 'cone_edges', 'eval_time_us', 'error')

_DATATYPE_NAMES: Mapping[int, str] = {
    PointField.INT8: 'INT8', PointField.UINT8: 'UINT8', PointField.INT16: 'INT16',
    PointField.UINT16: 'UINT16', PointField.INT32: 'INT32', PointField.UINT32: 'UINT32',
    PointField.FLOAT32: 'FLOAT32', PointField.FLOAT64: 'FLOAT64'}

# numpy type codes without byte order; the order is added from ``is_bigendian``.
_DATATYPE_CODES: Mapping[int, str] = {
    PointField.INT8: 'i1', PointField.UINT8: 'u1', PointField.INT16: 'i2',
    PointField.UINT16: 'u2', PointField.INT32: 'i4', PointField.UINT32: 'u4',
    PointField.FLOAT32: 'f4', PointField.FLOAT64: 'f8'}

_DATATYPE_SIZES: Mapping[int, int] = {
    datatype: np.dtype(code).itemsize for datatype, code in _DATATYPE_CODES.items()}

_FLOAT_TYPES = frozenset((PointField.FLOAT32, PointField.FLOAT64))
_INT_TYPES = frozenset((PointField.INT8, PointField.UINT8, PointField.INT16,
                        PointField.UINT16, PointField.INT32, PointField.UINT32))

# The label of each method's value in the human status message.
_VALUE_LABELS: Mapping[str, str] = {
    'p3': 'Q_P3', 'p4': 'Q_P4', 'exact': 't*', 'ray_shooting': 'z*', 'epsilon': 'epsilon'}

_FORCE_CLOSURE_PREFIX = 'force closure'
_NOT_FORCE_CLOSURE_PREFIX = 'not force closure'
_INVALID_PREFIX = 'invalid input: '

_GREEN = (0.1, 0.8, 0.1)
_RED = (0.9, 0.15, 0.1)
_GREY = (0.55, 0.55, 0.55)

# Marker sizes as fractions of the grasp size (the largest contact distance from the
# contacts' centroid); the fallback size is used when that is zero or undefined.
_MARKER_FALLBACK_SIZE = 0.05
_MARKER_LENGTH = 0.3
_MARKER_SPHERE = 0.08
_MARKER_LINE = 0.01
_MARKER_SHAFT = 0.02
_MARKER_HEAD = 0.05

StampLike = Union[Time, Tuple[int, int], None]
ResultsLike = Union[BatchResult, Sequence[GraspResult]]


class CloudFormatError(ValueError):
    """Raised when a PointCloud2 is not a valid contact cloud; the message says why."""


class ContactCloud:
    """
    The contacts of one PointCloud2 query, as arrays.

    Built from columns (``ContactCloud(points, normals, ...)``) or from rows
    (:meth:`from_rows`, what the parser gives for the usual layout, every float field in one
    block); each form is derived from the other when first read, so that a query of one
    grasp, evaluated from its rows, copies nothing more.

    Attributes
    ----------
    points : (P, 3) ndarray of float64
        Contact points ``x, y, z``, object frame, row-major over ``height x width``.
    normals : (P, 3) ndarray of float64
        Normals ``normal_x, normal_y, normal_z`` as carried (not normalised or checked).
    grasp_ids : (P,) ndarray of int64
        Grasp of each contact; all zero when the cloud has no ``grasp_id`` field.
    friction : (P,) ndarray of float64 or None
        Per-contact friction coefficient, None when the cloud has no ``friction`` field.
    rows : (P, 6) or (P, 7) ndarray of float64
        One C-contiguous row per contact: point, normal, then friction if the cloud has it.
    frame_id : str
        ``header.frame_id``, the object frame.
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``; it identifies the query.
    has_grasp_ids : bool
        Whether the cloud had a ``grasp_id`` field.

    """

    __slots__ = ('frame_id', 'stamp', 'has_grasp_ids', '_points', '_normals', '_grasp_ids',
                 '_friction', '_rows')

    def __init__(self, points: np.ndarray, normals: np.ndarray, grasp_ids: np.ndarray,
                 friction: Optional[np.ndarray], frame_id: str, stamp: Tuple[int, int],
                 has_grasp_ids: bool = False) -> None:
        self.frame_id = frame_id
        self.stamp = stamp
        self.has_grasp_ids = has_grasp_ids
        self._points: Optional[np.ndarray] = points
        self._normals: Optional[np.ndarray] = normals
        self._grasp_ids: Optional[np.ndarray] = grasp_ids
        self._friction: Optional[np.ndarray] = friction
        self._rows: Optional[np.ndarray] = None

    @classmethod
    def from_rows(cls, rows: np.ndarray, frame_id: str, stamp: Tuple[int, int],
                  grasp_ids: Optional[np.ndarray] = None) -> 'ContactCloud':
        """
        Build a cloud from its rows.

        Parameters
        ----------
        rows : (P, 6) or (P, 7) ndarray of float64, C-contiguous
            Point, normal and (7 columns) friction of each contact; kept, not copied.
        frame_id, stamp
            As the attributes.
        grasp_ids : (P,) ndarray of int64, optional
            The ``grasp_id`` field; none when omitted.

        Returns
        -------
        ContactCloud

        """
        cloud = cls(None, None, grasp_ids, None, frame_id, stamp, grasp_ids is not None)
        cloud._rows = rows
        return cloud

    def _column(self, start: int, stop: int) -> np.ndarray:
        return np.ascontiguousarray(self._rows[:, start:stop])

    @property
    def points(self) -> np.ndarray:
        if self._points is None:
            self._points = self._column(0, 3)
        return self._points

    @property
    def normals(self) -> np.ndarray:
        if self._normals is None:
            self._normals = self._column(3, 6)
        return self._normals

    @property
    def friction(self) -> Optional[np.ndarray]:
        if self._friction is None and self._rows is not None and self._rows.shape[1] == 7:
            self._friction = self._column(6, 7).reshape(-1)
        return self._friction

    @property
    def grasp_ids(self) -> np.ndarray:
        if self._grasp_ids is None:
            self._grasp_ids = np.zeros(len(self), dtype=np.int64)
        return self._grasp_ids

    @property
    def rows(self) -> np.ndarray:
        if self._rows is None:
            columns = [self.points, self.normals]
            if self.friction is not None:
                columns.append(self.friction[:, None])
            self._rows = np.ascontiguousarray(np.hstack(columns), dtype=np.float64)
        return self._rows

    def __len__(self) -> int:
        if self._rows is not None:
            return int(self._rows.shape[0])
        return int(self._points.shape[0])

    def __repr__(self) -> str:
        return (f'ContactCloud({len(self)} contacts, frame_id={self.frame_id!r}, '
                f'stamp={self.stamp}, has_grasp_ids={self.has_grasp_ids}, '
                f'friction={self.friction is not None})')


@dataclass(frozen=True)
class GroupedContacts:
    """
    The contacts of a cloud split into grasps, in increasing grasp id order.

    Within a grasp, contacts keep their order in the cloud.

    Attributes
    ----------
    ids : (G,) ndarray of int64
        Sorted unique grasp ids.
    counts : (G,) ndarray of int64
        Contacts per grasp.
    points : list of (n_g, 3) ndarray of float64
        Contact points of each grasp (views into one sorted array).
    normals : list of (n_g, 3) ndarray of float64
        Contact normals of each grasp.
    friction : list of (n_g,) ndarray of float64, or None
        Per-contact friction of each grasp, None when the cloud had none.
    frame_id : str
        The object frame.
    stamp : tuple of int
        ``(sec, nanosec)`` of the query.

    """

    ids: np.ndarray
    counts: np.ndarray
    points: List[np.ndarray]
    normals: List[np.ndarray]
    friction: Optional[List[np.ndarray]]
    frame_id: str
    stamp: Tuple[int, int]
    # (points, normals, friction) as (G, n, ...) arrays when every grasp has n contacts and
    # the split made them anyway; the lists above are views into them.
    blocks: Optional[Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]] = field(
        default=None, repr=False, compare=False)

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    @property
    def uniform(self) -> bool:
        """Whether every grasp has the same number of contacts."""
        return bool(self.counts.size) and bool(np.all(self.counts == self.counts[0]))

    def stacked(self) -> Optional[Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]]:
        """
        Return the grasps as (B, n, 3) arrays when they all have n contacts.

        Returns
        -------
        tuple or None
            ``(points, normals, friction)`` with shapes (B, n, 3), (B, n, 3) and (B, n)
            (friction None when the cloud had none); None when the grasps differ in size.

        """
        if self.blocks is not None:
            return self.blocks
        if not self.uniform:
            return None
        points = np.stack(self.points)
        normals = np.stack(self.normals)
        friction = None if self.friction is None else np.stack(self.friction)
        return points, normals, friction


@dataclass(frozen=True)
class GraspStatus:
    """
    One status of a result DiagnosticArray, read back.

    Attributes
    ----------
    name : str
        ``grasp_quality/grasp/<id>`` or, for an unparseable cloud, ``grasp_quality/query``.
    level : int
        0 (OK, force closure), 1 (WARN, not force closure) or 2 (ERROR, invalid input).
    message : str
        The human message.
    hardware_id : str
        The object frame.
    grasp_id : int or None
        The grasp id; None for a query-level error.
    values : dict of str to object
        The parsed values: floats (``inf``/``nan`` included), ints, bools, str, a tuple of
        floats for per-contact friction, None for empty (absent) values.
    result : GraspResult
        The values as a core result (``reasons`` holds the reason given in the message;
        values the message does not carry keep their defaults).

    """

    name: str
    level: int
    message: str
    hardware_id: str
    grasp_id: Optional[int]
    values: Mapping[str, Any]
    result: GraspResult

    @property
    def is_query_error(self) -> bool:
        """Whether this status reports a cloud that could not be parsed at all."""
        return self.name == QUERY_STATUS_NAME


# ---------------------------------------------------------------------------------------------
# Headers


def _stamp_tuple(stamp: Any) -> Tuple[int, int]:
    return int(stamp.sec), int(stamp.nanosec)


def make_header(frame_id: str = 'object', stamp: StampLike = None) -> Header:
    """
    Build a ``std_msgs/msg/Header``.

    Parameters
    ----------
    frame_id : str
        The object frame.
    stamp : builtin_interfaces.msg.Time or (sec, nanosec) tuple, optional
        The query stamp; zero when omitted.

    Returns
    -------
    std_msgs.msg.Header

    """
    if stamp is None:
        time = Time()
    elif isinstance(stamp, Time):
        time = Time(sec=stamp.sec, nanosec=stamp.nanosec)
    else:
        sec, nanosec = stamp
        time = Time(sec=int(sec), nanosec=int(nanosec))
    return Header(frame_id=str(frame_id), stamp=time)


# ---------------------------------------------------------------------------------------------
# PointCloud2 -> contacts


def _datatype_name(datatype: int) -> str:
    name = _DATATYPE_NAMES.get(datatype)
    return f'{name} ({datatype})' if name else f'{datatype} (unknown)'


def _check_fields(fields: Sequence[Any]) -> Dict[str, Any]:
    """Return the used PointFields by name, raising CloudFormatError on any defect."""
    wanted = REQUIRED_FIELDS + OPTIONAL_FIELDS
    found: Dict[str, Any] = {}
    for pf in fields:
        if pf.name not in wanted:
            continue
        if pf.name in found:
            n = sum(1 for other in fields if other.name == pf.name)
            raise CloudFormatError(f"field '{pf.name}' appears {n} times; expected once")
        found[pf.name] = pf
    missing = [name for name in REQUIRED_FIELDS if name not in found]
    if missing:
        present = ', '.join(pf.name for pf in fields) or 'none'
        names = ', '.join(f"'{name}'" for name in missing)
        plural = 's' if len(missing) > 1 else ''
        raise CloudFormatError(
            f'missing required field{plural} {names} (fields present: {present})')
    for name, pf in found.items():
        if pf.count != 1:
            raise CloudFormatError(f"field '{name}' has count {pf.count}; expected 1")
        if name == 'grasp_id':
            if pf.datatype not in _INT_TYPES:
                raise CloudFormatError(
                    f"field 'grasp_id' has datatype {_datatype_name(pf.datatype)}; expected "
                    'an integer type (INT8, UINT8, INT16, UINT16, INT32 or UINT32)')
        elif pf.datatype not in _FLOAT_TYPES:
            raise CloudFormatError(
                f"field '{name}' has datatype {_datatype_name(pf.datatype)}; "
                'expected FLOAT32 or FLOAT64')
    return found


def _check_placement(fields: Mapping[str, Any], point_step: int) -> None:
    """Check that the used fields fit in ``point_step`` and do not overlap."""
    sizes = {name: _DATATYPE_SIZES[pf.datatype] for name, pf in fields.items()}
    needed = sum(sizes.values())
    if point_step < needed:
        raise CloudFormatError(
            f'point_step {point_step} is smaller than the {needed} bytes the fields '
            f"{', '.join(fields)} need")
    placed = sorted(fields.items(), key=lambda item: (item[1].offset, item[0]))
    for name, pf in placed:
        end = pf.offset + sizes[name]
        if end > point_step:
            raise CloudFormatError(
                f"field '{name}' (offset {pf.offset}, {sizes[name]} bytes) ends at byte "
                f'{end}, beyond point_step {point_step}')
    for (name_a, pf_a), (name_b, pf_b) in zip(placed, placed[1:]):
        end_a = pf_a.offset + sizes[name_a]
        if pf_b.offset < end_a:
            raise CloudFormatError(
                f"fields '{name_a}' (bytes {pf_a.offset}-{end_a - 1}) and '{name_b}' "
                f'(bytes {pf_b.offset}-{pf_b.offset + sizes[name_b] - 1}) overlap')


def _check_extent(height: int, width: int, point_step: int, row_step: int,
                  length: int) -> None:
    """Check row_step and the data length against the cloud's shape."""
    if row_step < width * point_step:
        raise CloudFormatError(
            f'row_step {row_step} is smaller than width*point_step = '
            f'{width}*{point_step} = {width * point_step}')
    expected = height * row_step
    if length < expected:
        raise CloudFormatError(
            f'data has {length} bytes; height*row_step needs {expected} (truncated?)')
    if length > expected:
        raise CloudFormatError(
            f'data has {length} bytes; height*row_step is {expected} (inconsistent: '
            f'{length - expected} bytes too many)')


def _as_buffer(data: Any) -> Any:
    try:
        return memoryview(data).cast('B')
    except TypeError:
        return np.asarray(data, dtype=np.uint8)


@dataclass(frozen=True)
class _CloudPlan:
    """How to read the contacts out of clouds with one field layout (checked once)."""

    dtype: np.dtype                     # structured, itemsize point_step
    has_grasp_id: bool
    # (offset, code, itemsize) of x..z, of normal_x..normal_z and of friction when each is
    # one contiguous run of one float type (friction, when present, always is): a plain
    # strided view reads it in one copy.
    points_run: Optional[Tuple[int, str, int]]
    normals_run: Optional[Tuple[int, str, int]]
    friction_run: Optional[Tuple[int, str, int]]
    # Whether reading converts a float type (float32 or big endian): only then can a
    # signalling NaN raise a floating-point warning, which is silenced.
    converts: bool
    # (offset, code, itemsize, k) when x..normal_z (and friction, k = 7) are one run of one
    # float type, as packed clouds have them: one view and one copy read every column.
    block_run: Optional[Tuple[int, str, int, int]] = None


# Layouts seen recently, keyed by (fields as tuples, point_step, is_bigendian).
_PLANS: Dict[Tuple, _CloudPlan] = {}
_MAX_PLANS = 64


def _run(fields: Mapping[str, Any], names: Sequence[str], order: str) -> Optional[Tuple]:
    if names[0] not in fields:
        return None
    first = fields[names[0]]
    size = _DATATYPE_SIZES[first.datatype]
    for k, name in enumerate(names):
        pf = fields[name]
        if pf.datatype != first.datatype or pf.offset != first.offset + k * size:
            return None
    return int(first.offset), order + _DATATYPE_CODES[first.datatype], size


def _block_run(fields: Mapping[str, Any], order: str) -> Optional[Tuple[int, str, int, int]]:
    names = REQUIRED_FIELDS + (('friction',) if 'friction' in fields else ())
    run = _run(fields, names, order)
    return None if run is None else run + (len(names),)


def _cloud_plan(fields: Sequence[Any], point_step: int, big_endian: bool) -> _CloudPlan:
    """Check a field layout (CloudFormatError on a defect) and plan its reading, memoised."""
    if not isinstance(fields, tuple):  # PointField messages; the CDR reader gives tuples
        fields = tuple(PointFieldLayout(pf.name, int(pf.offset), int(pf.datatype),
                                        int(pf.count)) for pf in fields)
    key = (fields, point_step, big_endian)
    plan = _PLANS.get(key)
    if plan is not None:
        return plan
    found = _check_fields(fields)
    _check_placement(found, point_step)
    order = '>' if big_endian else '<'
    names = list(found)
    dtype = np.dtype({
        'names': names,
        'formats': [order + _DATATYPE_CODES[found[n].datatype] for n in names],
        'offsets': [int(found[n].offset) for n in names],
        'itemsize': point_step})
    plan = _CloudPlan(dtype=dtype, has_grasp_id='grasp_id' in found,
                      points_run=_run(found, ('x', 'y', 'z'), order),
                      normals_run=_run(found, ('normal_x', 'normal_y', 'normal_z'), order),
                      friction_run=_run(found, ('friction',), order),
                      converts=any(np.dtype(dtype.fields[n][0]) != np.float64
                                   for n in names if n != 'grasp_id'),
                      block_run=_block_run(found, order))
    if len(_PLANS) >= _MAX_PLANS:
        _PLANS.clear()
    _PLANS[key] = plan
    return plan


def _contact_cloud(height: int, width: int, fields: Sequence[Any], big_endian: bool,
                   point_step: int, row_step: int, data: Any, frame_id: str,
                   stamp: Tuple[int, int], max_points: Optional[int]) -> ContactCloud:
    """Check a cloud's values and read its contacts: the body of both parsers."""
    n_points = height * width
    if n_points == 0:
        raise CloudFormatError(f'cloud has no points (height={height}, width={width})')
    if max_points is not None and n_points > max_points:
        raise CloudFormatError(
            f'cloud has {n_points} points (height*width = {height}*{width}); '
            f'at most {max_points} are accepted')
    plan = _cloud_plan(fields, point_step, big_endian)
    buffer = _as_buffer(data)
    _check_extent(height, width, point_step, row_step, len(buffer))
    if plan.converts:  # signalling NaNs are passed through quietly
        with np.errstate(invalid='ignore'):
            return _read_contacts(plan, buffer, height, width, point_step, row_step, frame_id,
                                  stamp)
    return _read_contacts(plan, buffer, height, width, point_step, row_step, frame_id, stamp)


def _read_contacts(plan: _CloudPlan, buffer: Any, height: int, width: int, point_step: int,
                   row_step: int, frame_id: str, stamp: Tuple[int, int]) -> ContactCloud:
    """Copy the contacts out of a checked cloud buffer."""
    n_points = height * width
    records = None
    if plan.has_grasp_id or plan.block_run is None:
        records = np.ndarray(shape=(height, width), dtype=plan.dtype, buffer=buffer,
                             strides=(row_step, point_step))
    grasp_ids = None
    if plan.has_grasp_id:
        grasp_ids = records['grasp_id'].astype(np.int64).reshape(n_points)
    if plan.block_run is not None:
        offset, code, size, k = plan.block_run
        # One copy into C-contiguous float64 rows (whatever the cloud's float type and
        # padding): the compiled kernels then see one array layout, and so do the columns
        # copied out of the rows.
        if row_step == width * point_step:
            block = np.ndarray(shape=(n_points, k), dtype=code, buffer=buffer, offset=offset,
                               strides=(point_step, size)).astype(np.float64, order='C')
        else:
            block = np.ndarray(shape=(height, width, k), dtype=code, buffer=buffer,
                               offset=offset, strides=(row_step, point_step, size)
                               ).astype(np.float64, order='C').reshape(n_points, k)
        return ContactCloud.from_rows(block, frame_id, stamp, grasp_ids)
    if grasp_ids is None:
        grasp_ids = np.zeros(n_points, dtype=np.int64)

    def columns(run: Optional[Tuple[int, str, int]], keys: Sequence[str]) -> np.ndarray:
        if run is not None:
            offset, code, size = run
            view = np.ndarray(shape=(height, width, len(keys)), dtype=code, buffer=buffer,
                              offset=offset, strides=(row_step, point_step, size))
            return view.astype(np.float64).reshape(n_points, len(keys))
        out = np.empty((height, width, len(keys)), dtype=np.float64)
        for k, key in enumerate(keys):
            out[..., k] = records[key]
        return out.reshape(n_points, len(keys))

    points = columns(plan.points_run, ('x', 'y', 'z'))
    normals = columns(plan.normals_run, ('normal_x', 'normal_y', 'normal_z'))
    friction = None
    if plan.friction_run is not None:  # a single field is always one run
        friction = columns(plan.friction_run, ('friction',)).reshape(n_points)
    return ContactCloud(points=points, normals=normals, grasp_ids=grasp_ids,
                        friction=friction, frame_id=frame_id, stamp=stamp,
                        has_grasp_ids=plan.has_grasp_id)


def parse_contact_cloud(msg: PointCloud2,
                        max_points: Optional[int] = DEFAULT_MAX_POINTS) -> ContactCloud:
    """
    Convert a contact PointCloud2 into arrays.

    The conversion lays a structured dtype over the buffer (no per-point Python code); the
    checks and the dtype of a field layout are computed once and reused.  Fields other
    than the required and optional ones are ignored.  Values are passed through
    unchanged: NaN or zero normals are for the core to reject, per grasp.

    Parameters
    ----------
    msg : sensor_msgs.msg.PointCloud2
        Fields ``x, y, z, normal_x, normal_y, normal_z`` (FLOAT32 or FLOAT64, count 1, any
        offsets and order), optional ``grasp_id`` (an integer type) and ``friction`` (FLOAT32
        or FLOAT64).  ``height * width`` points, rows ``row_step`` bytes apart (padding
        allowed), points ``point_step`` bytes apart, byte order from ``is_bigendian``.
    max_points : int or None
        Largest accepted ``height * width``; None for no limit.

    Returns
    -------
    ContactCloud
        P = height * width contacts, row-major.

    Raises
    ------
    CloudFormatError
        The cloud has no points or too many; a field is missing, duplicated, mistyped, has
        count other than 1, overlaps another or lies beyond ``point_step``; ``point_step`` is
        smaller than the fields need; ``row_step < width * point_step``; or the data length
        is not ``height * row_step``.

    """
    return _contact_cloud(int(msg.height), int(msg.width), msg.fields, bool(msg.is_bigendian),
                          int(msg.point_step), int(msg.row_step), msg.data,
                          str(msg.header.frame_id), _stamp_tuple(msg.header.stamp), max_points)


def parse_contact_cdr(data: bytes,
                      max_points: Optional[int] = DEFAULT_MAX_POINTS) -> ContactCloud:
    """
    Convert a serialized contact PointCloud2 into arrays, without a message object.

    The node's query path: the same checks and results as
    ``parse_contact_cloud(deserialize_message(data, PointCloud2))``, at a fraction of the
    cost (:mod:`grasp_quality.ros.cdr` reads the bytes).

    Parameters
    ----------
    data : bytes-like
        The CDR bytes of a ``sensor_msgs/msg/PointCloud2``.
    max_points : int or None
        Largest accepted ``height * width``; None for no limit.

    Returns
    -------
    ContactCloud
        P = height * width contacts, row-major.

    Raises
    ------
    CloudFormatError
        As :func:`parse_contact_cloud`; also when the bytes are not a serialized
        PointCloud2 (the message starts ``cannot decode PointCloud2:``).

    """
    try:
        cloud = read_point_cloud2(data)
    except CdrError as error:
        raise CloudFormatError(f'cannot decode PointCloud2: {error}') from None
    return _contact_cloud(cloud.height, cloud.width, cloud.fields, cloud.is_bigendian,
                          cloud.point_step, cloud.row_step, cloud.data, cloud.frame_id,
                          cloud.stamp, max_points)


def _stable_order(ids: np.ndarray) -> np.ndarray:
    """
    Return the stable argsort of integer ids.

    When it cannot overflow, the ids are combined with the positions into one unique key
    (``(id - min) * P + position``), whose plain argsort is the stable order and is
    several times faster than a stable sort of int64.

    Parameters
    ----------
    ids : (P,) ndarray of int64
        Grasp ids.

    Returns
    -------
    (P,) ndarray of intp

    """
    low = int(ids.min())
    if (int(ids.max()) - low + 1) * ids.size < 2 ** 62:
        return np.argsort((ids - low) * ids.size + np.arange(ids.size))
    return np.argsort(ids, kind='stable')


def group_contacts(cloud: ContactCloud) -> GroupedContacts:
    """
    Split a contact cloud into grasps by grasp id.

    A stable argsort by id keeps each grasp's contacts in cloud order (skipped when the ids
    are already sorted); the arrays are then sliced at the id boundaries (a loop over grasps,
    not over points; a reshape when all grasps have the same size).

    Parameters
    ----------
    cloud : ContactCloud
        P contacts.  With ``has_grasp_ids`` False they are one grasp (id 0): the ids are
        then all zero, as :class:`ContactCloud` documents, and are not compared.

    Returns
    -------
    GroupedContacts
        G grasps in increasing id order.

    """
    ids_all = cloud.grasp_ids
    if ids_all.size == 0:
        empty = np.empty(0, dtype=np.int64)
        return GroupedContacts(ids=empty, counts=empty, points=[], normals=[],
                               friction=None if cloud.friction is None else [],
                               frame_id=cloud.frame_id, stamp=cloud.stamp)
    if not cloud.has_grasp_ids or ids_all.min() == ids_all.max():
        # One grasp (the usual single query): no sorting, no splitting.  Without a grasp_id
        # field every id is 0 (as ContactCloud documents), so there is nothing to compare.
        mu = cloud.friction
        blocks = (cloud.points[None], cloud.normals[None], None if mu is None else mu[None])
        return GroupedContacts(ids=ids_all[:1].copy(), counts=np.array([ids_all.size]),
                               points=[cloud.points], normals=[cloud.normals],
                               friction=None if mu is None else [mu],
                               frame_id=cloud.frame_id, stamp=cloud.stamp, blocks=blocks)
    if np.all(ids_all[1:] >= ids_all[:-1]):
        order = None
        sorted_ids = ids_all
    else:
        order = _stable_order(ids_all)
        sorted_ids = ids_all[order]
    starts = np.flatnonzero(np.r_[True, sorted_ids[1:] != sorted_ids[:-1]])
    counts = np.diff(np.r_[starts, sorted_ids.size]).astype(np.int64)
    ids = sorted_ids[starts].astype(np.int64)

    uniform = bool(counts.size) and bool(np.all(counts == counts[0]))

    def ordered(array: Optional[np.ndarray]) -> Optional[np.ndarray]:
        if array is None or order is None:
            return array
        return np.take(array, order, axis=0)

    def split(array: Optional[np.ndarray]) -> Optional[List[np.ndarray]]:
        if array is None:
            return None
        if uniform:
            return list(array)
        bounds = np.r_[starts, array.shape[0]].tolist()
        return [array[a:b] for a, b in zip(bounds[:-1], bounds[1:])]

    points, normals = ordered(cloud.points), ordered(cloud.normals)
    friction = ordered(cloud.friction)
    blocks = None
    if uniform:
        shape = (counts.size, int(counts[0]))
        blocks = (points.reshape(shape + (3,)), normals.reshape(shape + (3,)),
                  None if friction is None else friction.reshape(shape))
        points, normals, friction = blocks
    return GroupedContacts(ids=ids, counts=counts, points=split(points),
                           normals=split(normals), friction=split(friction),
                           frame_id=cloud.frame_id, stamp=cloud.stamp, blocks=blocks)


# ---------------------------------------------------------------------------------------------
# numpy -> PointCloud2


def _float_code(dtype: Any) -> Tuple[str, int]:
    dt = np.dtype(dtype)
    if dt == np.float32:
        return 'f4', PointField.FLOAT32
    if dt == np.float64:
        return 'f8', PointField.FLOAT64
    raise ValueError(f'dtype must be float32 or float64, not {dt}')


def make_contact_cloud(points: Any, normals: Any, grasp_ids: Any = None,
                       friction: Any = None, frame_id: str = 'object',
                       stamp: StampLike = None, dtype: Any = np.float32,
                       big_endian: bool = False) -> PointCloud2:
    """
    Build a contact PointCloud2 from arrays.

    The fields are packed in the order ``x, y, z, normal_x, normal_y, normal_z``, then
    ``grasp_id`` (UINT32, or INT32 when an id is negative) and ``friction`` when given;
    ``height`` is 1 and ``row_step = width * point_step``.

    Parameters
    ----------
    points : (P, 3) array_like
        Contact points.
    normals : (P, 3) array_like
        Contact normals.
    grasp_ids : (P,) array_like of int, optional
        Grasp of each contact; no ``grasp_id`` field when omitted.
    friction : float or (P,) array_like, optional
        Per-contact friction coefficient; no ``friction`` field when omitted.
    frame_id : str
        The object frame.
    stamp : builtin_interfaces.msg.Time or (sec, nanosec) tuple, optional
        The query stamp; zero when omitted.
    dtype : numpy dtype
        ``np.float32`` or ``np.float64``, for the coordinates, normals and friction.
    big_endian : bool
        Write big-endian data (``is_bigendian`` true).

    Returns
    -------
    sensor_msgs.msg.PointCloud2

    Raises
    ------
    ValueError
        Shapes disagree, ``dtype`` is not a float type, or ids are not integers that fit
        in 32 bits.

    """
    packed = _pack_contacts(points, normals, grasp_ids, friction, dtype, big_endian)
    msg = PointCloud2()
    msg.header = make_header(frame_id, stamp)
    msg.height = 1
    msg.width = packed.width
    msg.fields = [PointField(name=name, offset=offset, datatype=datatype, count=count)
                  for name, offset, datatype, count in packed.fields]
    msg.is_bigendian = bool(big_endian)
    msg.point_step = packed.point_step
    msg.row_step = packed.point_step * packed.width
    msg.is_dense = packed.is_dense
    msg.data = packed.data
    return msg


def contact_cloud_cdr(points: Any, normals: Any, grasp_ids: Any = None, friction: Any = None,
                      frame_id: str = 'object', stamp: Tuple[int, int] = (0, 0),
                      dtype: Any = np.float32, big_endian: bool = False) -> bytes:
    """
    Build a contact PointCloud2 as serialized bytes, without a message object.

    The client's path: the bytes decode to exactly :func:`make_contact_cloud` of the same
    arguments, and rclpy publishers take them as they are.

    Parameters
    ----------
    points, normals, grasp_ids, friction, frame_id, dtype, big_endian
        As for :func:`make_contact_cloud`.
    stamp : (int, int)
        The query stamp ``(sec, nanosec)``.

    Returns
    -------
    bytes
        A CDR-serialized ``sensor_msgs/msg/PointCloud2``.

    Raises
    ------
    ValueError
        As :func:`make_contact_cloud`.

    """
    packed = None
    if grasp_ids is None and not big_endian and (dtype is np.float64 or dtype == _FLOAT64):
        packed = _pack_plain_float64(points, normals, friction)
    if packed is None:
        packed = _pack_contacts(points, normals, grasp_ids, friction, dtype, big_endian)
    return write_point_cloud2(
        (int(stamp[0]), int(stamp[1])), str(frame_id), 1, packed.width, packed.fields,
        big_endian, packed.point_step, packed.point_step * packed.width, packed.data,
        packed.is_dense)


class _PackedContacts(NamedTuple):
    """The point data of a one-row contact cloud and its layout."""

    fields: Sequence[Tuple[str, int, int, int]]     # (name, offset, datatype, count)
    point_step: int
    width: int
    data: bytes
    is_dense: bool


_PLAIN_FIELDS: Dict[Tuple[int, bool], Tuple[Tuple[str, int, int, int], ...]] = {}


def _plain_fields(datatype: int, with_friction: bool) -> Tuple[Tuple[str, int, int, int], ...]:
    """Return the fields of a packed cloud of one float type: x..normal_z, then friction."""
    key = (datatype, with_friction)
    if key not in _PLAIN_FIELDS:
        names = REQUIRED_FIELDS + (('friction',) if with_friction else ())
        size = _DATATYPE_SIZES[datatype]
        _PLAIN_FIELDS[key] = tuple((name, k * size, datatype, 1) for k, name in enumerate(names))
    return _PLAIN_FIELDS[key]


_FLOAT64 = np.dtype(np.float64)
#: Largest cloud :func:`_pack_plain_float64` packs; larger ones are numpy's.
_MAX_PLAIN_POINTS = 64
_PLAIN_SCALARS = (float, int)


def _plain_rows(rows: Any, width: int) -> Optional[Sequence[Sequence[float]]]:
    """Return (P, width) numbers as rows of Python numbers, or None for anything else."""
    if isinstance(rows, np.ndarray):
        if rows.dtype != _FLOAT64 or rows.ndim != 2 or rows.shape[1] != width:
            return None
        return rows.tolist()                  # floats, by the dtype
    if not isinstance(rows, (list, tuple)):
        return None
    for row in rows:
        if not isinstance(row, (list, tuple)) or len(row) != width:
            return None
        for value in row:
            if type(value) not in _PLAIN_SCALARS:
                return None
    return rows


def _pack_plain_float64(points: Any, normals: Any, friction: Any
                        ) -> Optional[_PackedContacts]:
    """
    Pack a small float64 cloud without grasp ids in plain Python, or return None.

    The client's one-grasp query: numpy's conversions, each cheap when warm, cost tens
    of microseconds together on a query's cold start, more than the rest of the message.
    The bytes equal :func:`_pack_contacts`' (a test compares them); anything but lists or
    float64 arrays of plain numbers in the expected shapes returns None, and numpy packs
    it (and explains what is wrong with it).
    """
    if isinstance(points, np.ndarray) and points.shape[0:1] > (_MAX_PLAIN_POINTS,):
        return None
    coordinates = _plain_rows(points, 3)
    directions = _plain_rows(normals, 3)
    if coordinates is None or directions is None:
        return None
    n_points = len(coordinates)
    if not 0 < n_points <= _MAX_PLAIN_POINTS or len(directions) != n_points:
        return None
    values: List[float] = []
    if friction is None:
        for point, normal in zip(coordinates, directions):
            values += point
            values += normal
    else:
        if type(friction) in _PLAIN_SCALARS:
            mu: Sequence[float] = (friction,) * n_points
        else:
            rows = _plain_rows([friction], n_points) if isinstance(friction, (list, tuple)) \
                else None
            if rows is None:
                return None
            mu = rows[0]
        for point, normal, coefficient in zip(coordinates, directions, mu):
            values += point
            values += normal
            values.append(coefficient)
    try:
        data = struct.pack(f'<{len(values)}d', *values)
    except OverflowError:            # an int too large for a double: numpy's to explain
        return None
    finite = math.isfinite
    is_dense = (all(map(finite, chain.from_iterable(coordinates)))
                and all(map(finite, chain.from_iterable(directions))))
    return _PackedContacts(_plain_fields(PointField.FLOAT64, friction is not None),
                           8 * (6 if friction is None else 7), n_points, data, is_dense)


def _pack_contacts(points: Any, normals: Any, grasp_ids: Any, friction: Any, dtype: Any,
                   big_endian: bool) -> _PackedContacts:
    """Check and pack contacts as :func:`make_contact_cloud` documents."""
    code, datatype = _float_code(dtype)
    pts = np.asarray(points, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f'points must have shape (P, 3), not {pts.shape}')
    if nrm.shape != pts.shape:
        raise ValueError(f'normals must have shape {pts.shape}, not {nrm.shape}')
    n_points = pts.shape[0]
    order = '>' if big_endian else '<'

    ids = None
    if grasp_ids is not None:
        ids = np.asarray(grasp_ids)
        if ids.shape != (n_points,):
            raise ValueError(f'grasp_ids must have shape ({n_points},), not {ids.shape}')
        if ids.size and not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f'grasp_ids must be integers, not {ids.dtype}')
        ids = ids.astype(np.int64)
        negative = bool(ids.size) and int(ids.min()) < 0
        info = np.iinfo(np.int32 if negative else np.uint32)
        if ids.size and (int(ids.min()) < info.min or int(ids.max()) > info.max):
            raise ValueError(f'grasp_ids must fit in {info.dtype}')

    mu = None
    if friction is not None:
        mu = np.asarray(friction, dtype=np.float64)
        if mu.shape not in ((), (n_points,)):
            raise ValueError(f'friction must be a scalar or have shape ({n_points},), '
                             f'not {mu.shape}')

    if ids is None:  # one float type throughout: the point data is a plain (P, k) array
        block = np.empty((n_points, 6 if mu is None else 7), dtype=order + code)
        block[:, 0:3] = pts
        block[:, 3:6] = nrm
        if mu is not None:
            block[:, 6] = mu
        # Checked before any conversion: a float64 too large for float32 is still finite.
        finite = np.isfinite(block[:, 0:6] if code == 'f8' else np.concatenate((pts, nrm)))
        return _PackedContacts(
            fields=_plain_fields(datatype, mu is not None),
            point_step=block.shape[1] * _DATATYPE_SIZES[datatype], width=n_points,
            data=block.tobytes(), is_dense=bool(finite.all()))
    is_dense = bool(np.isfinite(pts).all() and np.isfinite(nrm).all())
    negative = bool(ids.size) and int(ids.min()) < 0
    names = list(REQUIRED_FIELDS) + ['grasp_id']
    formats = [order + code] * len(REQUIRED_FIELDS) + [order + ('i4' if negative else 'u4')]
    types = [datatype] * len(REQUIRED_FIELDS) + [
        PointField.INT32 if negative else PointField.UINT32]
    if mu is not None:
        names.append('friction')
        formats.append(order + code)
        types.append(datatype)
    packed = np.dtype({'names': names, 'formats': formats})
    array = np.empty(n_points, dtype=packed)
    for k, name in enumerate(('x', 'y', 'z')):
        array[name] = pts[:, k]
    for k, name in enumerate(('normal_x', 'normal_y', 'normal_z')):
        array[name] = nrm[:, k]
    array['grasp_id'] = ids
    if mu is not None:
        array['friction'] = mu

    return _PackedContacts(
        fields=[(name, packed.fields[name][1], t, 1) for name, t in zip(names, types)],
        point_step=packed.itemsize, width=n_points, data=array.tobytes(), is_dense=is_dense)


def _flatten_grasps(value: Any, name: str) -> Tuple[np.ndarray, np.ndarray]:
    """Return (P, 3) rows and (B,) counts of a (B, n, 3) array or a list of (n_b, 3)."""
    if isinstance(value, np.ndarray):
        if value.ndim != 3 or value.shape[2] != 3:
            raise ValueError(f'{name} must be a (B, n, 3) array or a list of (n_b, 3) '
                             f'arrays, not an array of shape {value.shape}')
        rows = np.asarray(value, dtype=np.float64).reshape(-1, 3)
        return rows, np.full(value.shape[0], value.shape[1], dtype=np.int64)
    parts = [np.asarray(v, dtype=np.float64) for v in value]
    for b, part in enumerate(parts):
        if part.ndim != 2 or part.shape[1] != 3:
            raise ValueError(f'grasp {b}: {name} must have shape (n_b, 3), not {part.shape}')
    counts = np.array([part.shape[0] for part in parts], dtype=np.int64)
    rows = np.concatenate(parts) if parts else np.empty((0, 3))
    return rows, counts


def make_batch_cloud(points: Any, normals: Any, friction: Any = None,
                     grasp_ids: Any = None, frame_id: str = 'object',
                     stamp: StampLike = None, dtype: Any = np.float32,
                     big_endian: bool = False) -> PointCloud2:
    """
    Build one contact PointCloud2 carrying many grasps.

    Parameters
    ----------
    points : (B, n, 3) array_like or list of (n_b, 3) array_like
        Contact points of each grasp.
    normals : (B, n, 3) array_like or list of (n_b, 3) array_like
        Contact normals of each grasp, shaped like ``points``.
    friction : float, (B,) array_like, (B, n) array_like or list of (n_b,) array_like, optional
        Friction per cloud, per grasp or per contact; no ``friction`` field when omitted.
    grasp_ids : (B,) array_like of int, optional
        Id of each grasp; ``0 .. B-1`` when omitted.
    frame_id : str
        The object frame.
    stamp : builtin_interfaces.msg.Time or (sec, nanosec) tuple, optional
        The query stamp; zero when omitted.
    dtype : numpy dtype
        ``np.float32`` or ``np.float64``.
    big_endian : bool
        Write big-endian data.

    Returns
    -------
    sensor_msgs.msg.PointCloud2
        ``sum(n_b)`` points, grasp after grasp, with a ``grasp_id`` field.

    Raises
    ------
    ValueError
        Shapes disagree.

    """
    all_pts, counts = _flatten_grasps(points, 'points')
    all_nrm, normal_counts = _flatten_grasps(normals, 'normals')
    n_grasps = counts.size
    if normal_counts.size != n_grasps:
        raise ValueError(f'{n_grasps} grasps of points but {normal_counts.size} of normals')
    if np.any(counts != normal_counts):
        b = int(np.flatnonzero(counts != normal_counts)[0])
        raise ValueError(f'grasp {b}: {normal_counts[b]} normals for {counts[b]} points')
    if grasp_ids is None:
        ids = np.arange(n_grasps, dtype=np.int64)
    else:
        ids = np.asarray(grasp_ids)
        if ids.shape != (n_grasps,):
            raise ValueError(f'grasp_ids must have shape ({n_grasps},), not {ids.shape}')
    point_ids = np.repeat(ids, counts)
    total = int(counts.sum())

    mu = None
    if friction is not None:
        if isinstance(friction, (list, tuple)) and len(friction) == n_grasps and any(
                np.ndim(f) > 0 for f in friction):
            parts = [np.asarray(f, dtype=np.float64) for f in friction]
            for b, (part, c) in enumerate(zip(parts, counts.tolist())):
                if part.shape not in ((), (c,)):
                    raise ValueError(f'grasp {b}: friction of shape {part.shape} does not '
                                     f'fit {c} contacts')
            mu = np.concatenate([np.broadcast_to(part, (c,))
                                 for part, c in zip(parts, counts.tolist())])
        else:
            fr = np.asarray(friction, dtype=np.float64)
            if fr.ndim == 0:
                mu = np.full(total, float(fr))
            elif fr.shape == (n_grasps,):
                mu = np.repeat(fr, counts)
            elif fr.ndim == 2 and fr.shape[0] == n_grasps and np.all(counts == fr.shape[1]):
                mu = fr.reshape(-1)
            else:
                raise ValueError(f'friction of shape {fr.shape} does not fit {n_grasps} '
                                 'grasps')
    return make_contact_cloud(all_pts, all_nrm, grasp_ids=point_ids, friction=mu,
                              frame_id=frame_id, stamp=stamp, dtype=dtype,
                              big_endian=big_endian)


# ---------------------------------------------------------------------------------------------
# Results -> DiagnosticArray


def _fmt_float(value: Optional[float]) -> str:
    return '' if value is None else repr(float(value))


def _fmt_bool(value: bool) -> str:
    return 'true' if value else 'false'


def _fmt_friction(friction: Any) -> str:
    if isinstance(friction, (tuple, list, np.ndarray)):
        return '[' + ', '.join(repr(float(f)) for f in friction) + ']'
    if friction is None or math.isnan(float(friction)):
        return ''
    return repr(float(friction))


def _status_message(result: GraspResult) -> str:
    if result.error is not None:
        return _INVALID_PREFIX + result.error
    if result.force_closure:
        label = _VALUE_LABELS.get(result.method, result.method)
        return f'{_FORCE_CLOSURE_PREFIX} ({result.method}, {label}={result.quality:.4g})'
    reason = result.reasons.get(result.method, '')
    marginal = ' (marginal)' if result.marginal else ''
    if reason:
        return f'{_NOT_FORCE_CLOSURE_PREFIX}{marginal}: {reason}'
    return f'{_NOT_FORCE_CLOSURE_PREFIX}{marginal} ({result.method})'


def _result_level(result: GraspResult) -> int:
    if result.error is not None:
        return 2                        # DiagnosticStatus.ERROR
    return 0 if result.force_closure else 1     # OK, WARN


def _result_texts(grasp_id: int, result: GraspResult) -> Tuple[str, ...]:
    """Return the :data:`VALUE_KEYS` texts of one result's status."""
    valid = result.error is None
    return (
        str(int(grasp_id)),
        _fmt_bool(result.force_closure),
        result.method,
        _fmt_float(result.quality) if valid else '',
        _fmt_float(result.q_p3),
        _fmt_float(result.q_p4),
        _fmt_float(result.epsilon),
        _fmt_float(result.margin),
        _fmt_bool(result.marginal),
        str(int(result.n_contacts)),
        _fmt_friction(result.friction),
        str(int(result.cone_edges)) if result.cone_edges > 0 else '',
        _fmt_float(result.eval_time_us),
        result.error or '',
    )


def _result_status(grasp_id: int, result: GraspResult, frame_id: str) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=_LEVEL_BYTES[_result_level(result)], name=f'{GRASP_STATUS_PREFIX}{int(grasp_id)}',
        message=_status_message(result), hardware_id=frame_id,
        values=[KeyValue(key=k, value=v)
                for k, v in zip(VALUE_KEYS, _result_texts(grasp_id, result))])


def results_to_diagnostic_array(results: ResultsLike, grasp_ids: Any,
                                header: Header) -> DiagnosticArray:
    """
    Build the result message of one query: one DiagnosticStatus per grasp.

    Level OK is force closure, WARN not force closure, ERROR invalid input.  Each status is
    named ``grasp_quality/grasp/<id>``, has ``hardware_id = header.frame_id`` and the
    :data:`VALUE_KEYS` values in that order: floats as ``repr`` (``'inf'``, ``'nan'``),
    booleans ``'true'``/``'false'``, per-contact friction as ``'[0.5, 0.6, ...]'``, and
    ``''`` for values not computed (also ``quality`` of an invalid grasp).

    Parameters
    ----------
    results : BatchResult or sequence of GraspResult
        B results.
    grasp_ids : (B,) array_like of int
        The id of each grasp, e.g. ``GroupedContacts.ids``.
    header : std_msgs.msg.Header
        The query's header (stamp and object frame).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray

    Raises
    ------
    ValueError
        ``results`` and ``grasp_ids`` differ in length.

    """
    results = list(results)
    ids = np.asarray(grasp_ids, dtype=np.int64).reshape(-1).tolist()
    if len(ids) != len(results):
        raise ValueError(f'{len(results)} results but {len(ids)} grasp ids')
    frame_id = str(header.frame_id)
    msg = DiagnosticArray(header=header)
    msg.status = [_result_status(g, r, frame_id) for g, r in zip(ids, results)]
    return msg


def query_error_to_diagnostic_array(error: Union[str, BaseException], header: Header,
                                    method: str = '') -> DiagnosticArray:
    """
    Build the result message of a query whose cloud could not be parsed.

    Parameters
    ----------
    error : str or exception
        What was wrong, typically the :class:`CloudFormatError`.
    header : std_msgs.msg.Header
        The query's header.
    method : str
        The method the node would have run, for the ``method`` value.

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
        One ERROR status named ``grasp_quality/query`` with the usual value keys, all
        empty except ``force_closure`` (``'false'``), ``marginal`` (``'false'``),
        ``method`` and ``error``.

    """
    text = str(error)
    texts = dict.fromkeys(VALUE_KEYS, '')
    texts.update(force_closure='false', marginal='false', method=method, error=text)
    status = DiagnosticStatus(
        level=DiagnosticStatus.ERROR, name=QUERY_STATUS_NAME,
        message=_INVALID_PREFIX + text, hardware_id=str(header.frame_id),
        values=[KeyValue(key=k, value=texts[k]) for k in VALUE_KEYS])
    return DiagnosticArray(header=header, status=[status])


_INT_KEYS = frozenset(('grasp_id', 'n_contacts', 'cone_edges'))
_BOOL_KEYS = frozenset(('force_closure', 'marginal'))
_FLOAT_KEYS = frozenset(('quality', 'q_p3', 'q_p4', 'epsilon', 'margin', 'eval_time_us'))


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


def _parse_int(key: str, text: str) -> int:
    return int(text)


def _parse_float(key: str, text: str) -> float:
    return float(text)


def _parse_text(key: str, text: str) -> str:
    return text


# key -> parser(key, text) of a non-empty value text; other keys stay text.
_VALUE_PARSERS = {
    **dict.fromkeys(_BOOL_KEYS, _parse_bool), **dict.fromkeys(_INT_KEYS, _parse_int),
    **dict.fromkeys(_FLOAT_KEYS, _parse_float), 'friction': _parse_friction}


def _or(values: Mapping[str, Any], key: str, default: Any) -> Any:
    value = values.get(key)
    return default if value is None else value


def _level_int(level: Any) -> int:
    if isinstance(level, (bytes, bytearray)):
        return level[0] if level else 0
    return int(level)


def diagnostic_array_to_statuses(msg: DiagnosticArray) -> List[GraspStatus]:
    """
    Read a result DiagnosticArray back (the inverse of :func:`results_to_diagnostic_array`).

    Statuses whose name is neither ``grasp_quality/grasp/<id>`` nor ``grasp_quality/query``
    are skipped.  Values are parsed back exactly (``repr`` round-trips a float64).

    Parameters
    ----------
    msg : diagnostic_msgs.msg.DiagnosticArray
        A message published on ``~/result``.

    Returns
    -------
    list of GraspStatus
        In message order.

    Raises
    ------
    ValueError
        A value cannot be parsed.

    """
    return _statuses((status.level, status.name, status.message, status.hardware_id,
                      [(kv.key, kv.value) for kv in status.values]) for status in msg.status)


def diagnostic_cdr_to_statuses(data: bytes) -> Tuple[Tuple[int, int], str, List[GraspStatus]]:
    """
    Read a serialized result DiagnosticArray back, without a message object.

    The client's path: the same statuses as
    ``diagnostic_array_to_statuses(deserialize_message(data, DiagnosticArray))``.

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
        The bytes are not a serialized DiagnosticArray (a :class:`~.cdr.CdrError`), or a
        value cannot be parsed.

    """
    array = read_diagnostic_array(data)
    return array.stamp, array.frame_id, _statuses(array.status)


_LE_HEAD = struct.Struct('<iII')            # header.stamp.sec, .nanosec, frame_id length
_LE_UINT32 = struct.Struct('<I')
_GRASP_PREFIX_BYTES = GRASP_STATUS_PREFIX.encode()


def _value_bytes(data: bytes, position: int, size: int) -> Tuple[bytes, int]:
    """Return one CDR string's bytes (no terminator) at ``position`` and the end position."""
    position += -position & 3
    length = _LE_UINT32.unpack_from(data, position)[0]
    start = position + 4
    end = start + length
    if end > size or (length and data[end - 1] != 0):
        raise ValueError('bad string')
    return data[start:end - 1], end


def _number(text: bytes) -> Optional[float]:
    return float(text) if text else None


def diagnostic_cdr_to_results(data: bytes) -> Optional[List[Tuple[int, GraspResult]]]:
    """
    Read the grasp results of a serialized result message in one pass, if it has the usual form.

    The client's path for answers: the bytes of a little-endian ``~/result`` message whose
    statuses are all grasp statuses with the node's keys in the node's order (what the node
    publishes for a usable query) are read straight into results; values are parsed from
    the bytes, and keys compared as bytes, not decoded.  Anything else - a query-level
    error, another writer's key order, damaged bytes, a value that does not parse - returns
    None, and :func:`diagnostic_cdr_to_statuses` reads it (or says what is wrong).  When
    not None, the results equal those of :func:`diagnostic_cdr_to_statuses`.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/result``.

    Returns
    -------
    list of (int, GraspResult) or None
        ``(grasp_id, result)`` per status, in message order.

    """
    if not isinstance(data, bytes) or not data.startswith(b'\x00\x01'):
        return None
    size = len(data)
    key_chunks = _KEY_CHUNKS
    unpack = _LE_UINT32.unpack_from
    results = []
    try:
        frame_length = _LE_HEAD.unpack_from(data, 4)[2]
        position = 16 + frame_length
        if position > size:
            return None
        data[16:position - 1].decode()              # UTF-8, as the general reader checks
        position += -position & 3
        count = unpack(data, position)[0]
        position += 4
        for _ in range(count):
            position += 1                          # the level byte
            name, position = _value_bytes(data, position, size)
            if not name.startswith(_GRASP_PREFIX_BYTES):
                return None
            grasp_id = int(name[len(_GRASP_PREFIX_BYTES):])
            message_bytes, position = _value_bytes(data, position, size)
            message = message_bytes.decode()
            hardware_id, position = _value_bytes(data, position, size)
            hardware_id.decode()
            position += -position & 3
            if unpack(data, position)[0] != len(key_chunks):
                return None
            position += 4
            texts = []
            for key in key_chunks:
                position += -position & 3
                if not data.startswith(key, position):
                    return None
                text, position = _value_bytes(data, position + len(key), size)
                texts.append(text)
            (id_text, closure_text, method_text, quality, q_p3, q_p4, epsilon, margin,
             marginal_text, n_contacts, friction_text, cone_edges, eval_time,
             error_text) = texts
            if closure_text not in _BOOL_TEXTS or marginal_text not in _BOOL_TEXTS:
                return None
            values = {   # as _VALUE_PARSERS parses the texts, straight from the bytes
                'grasp_id': int(id_text) if id_text else None,
                'force_closure': closure_text == b'true',
                'method': method_text.decode() or None, 'quality': _number(quality),
                'q_p3': _number(q_p3), 'q_p4': _number(q_p4), 'epsilon': _number(epsilon),
                'margin': _number(margin), 'marginal': marginal_text == b'true',
                'n_contacts': int(n_contacts) if n_contacts else None,
                'friction': _parse_friction('friction', friction_text.decode())
                if friction_text else None,
                'cone_edges': int(cone_edges) if cone_edges else None,
                'eval_time_us': _number(eval_time), 'error': error_text.decode() or None}
            results.append((grasp_id, _status_result(values, message)))
    except (struct.error, ValueError):     # UnicodeDecodeError is a ValueError
        return None
    return results


_NOT_CLOSURE_TEXT = f'{_NOT_FORCE_CLOSURE_PREFIX}: '
_MARGINAL_NOT_CLOSURE_TEXT = f'{_NOT_FORCE_CLOSURE_PREFIX} (marginal): '
_BOOL_TEXTS = (b'true', b'false')


def _status_result(values: Mapping[str, Any], message: str) -> GraspResult:
    """Build the GraspResult of one status from its parsed values and its message."""
    method = values.get('method') or ''
    error = values.get('error')
    force_closure = bool(values.get('force_closure'))
    reasons: Dict[str, str] = {}
    if error is None and message.startswith(_NOT_CLOSURE_TEXT):
        reasons[method] = message[len(_NOT_CLOSURE_TEXT):]
    elif error is None and message.startswith(_MARGINAL_NOT_CLOSURE_TEXT):
        reasons[method] = message[len(_MARGINAL_NOT_CLOSURE_TEXT):]
    return construct(GraspResult, {
        'method': method, 'force_closure': force_closure,
        'quality': _or(values, 'quality', math.nan), 'marginal': bool(values.get('marginal')),
        'verdicts': {} if error is not None or not method else {method: force_closure},
        'reasons': reasons, 'q_p3': values.get('q_p3'), 'q_p4': values.get('q_p4'),
        'margin': values.get('margin'), 'z_star': None, 'epsilon': values.get('epsilon'),
        'n_contacts': int(_or(values, 'n_contacts', 0)), 'dimension': 0,
        'friction': _or(values, 'friction', math.nan),
        'cone_edges': int(_or(values, 'cone_edges', 0)), 'torque_origin': (),
        'object_radius': math.nan, 'eval_time_us': float(_or(values, 'eval_time_us', 0.0)),
        'error': error})


def _statuses(entries: Iterable[Tuple[Any, str, str, str, Sequence[Tuple[str, str]]]]
              ) -> List[GraspStatus]:
    """Parse ``(level, name, message, hardware_id, [(key, value)])`` status entries."""
    statuses = []
    for level, name, message, hardware_id, pairs in entries:
        name = str(name)
        if name == QUERY_STATUS_NAME:
            grasp_id = None
        elif name.startswith(GRASP_STATUS_PREFIX):
            grasp_id = int(name[len(GRASP_STATUS_PREFIX):])
        else:
            continue
        values: Dict[str, Any] = dict.fromkeys(VALUE_KEYS)
        for key, text in pairs:
            key = str(key)
            values[key] = _VALUE_PARSERS.get(key, _parse_text)(key, text) if text else None
        message = str(message)
        result = _status_result(values, message)
        statuses.append(GraspStatus(
            name=name, level=_level_int(level), message=message,
            hardware_id=str(hardware_id), grasp_id=grasp_id, values=values,
            result=result))
    return statuses


# ---------------------------------------------------------------------------------------------
# Results -> MarkerArray


def _points(array: np.ndarray) -> List[Point]:
    return [Point(x=a, y=b, z=c) for a, b, c in array.tolist()]


def _marker(header: Header, ns: str, marker_id: int, kind: int,
            rgb: Tuple[float, float, float], alpha: float = 1.0) -> Marker:
    mk = Marker(header=header, ns=ns, id=marker_id, type=kind, action=Marker.ADD,
                color=ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=alpha),
                lifetime=Duration(), frame_locked=False)
    mk.pose.orientation.w = 1.0
    return mk


def _contact_friction(result: GraspResult, cloud_friction: Optional[np.ndarray], n: int,
                      default: float) -> np.ndarray:
    fr = result.friction
    if isinstance(fr, tuple) and len(fr) == n:
        return np.asarray(fr, dtype=np.float64)
    if not isinstance(fr, tuple) and fr is not None and math.isfinite(fr):
        return np.full(n, float(fr))
    if cloud_friction is not None:
        return np.asarray(cloud_friction, dtype=np.float64)
    return np.full(n, float(default))


def _grasp_markers(header: Header, ns: str, rgb: Tuple[float, float, float],
                   points: np.ndarray, normals: np.ndarray, mu: np.ndarray, m: int,
                   sign: float) -> List[Marker]:
    """
    Draw one grasp: contact spheres, friction cones and normal arrows.

    Parameters
    ----------
    header : std_msgs.msg.Header
        Frame and stamp of the markers.
    ns : str
        The grasp's namespace.
    rgb : tuple of float
        Colour.
    points : (n, 3) ndarray
        Contact points.
    normals : (n, 3) ndarray
        Normals as carried by the cloud.
    mu : (n,) ndarray
        Friction coefficients.
    m : int
        Edges per cone.
    sign : float
        -1 when the normals are outward, 1 when inward.

    Returns
    -------
    list of visualization_msgs.msg.Marker

    """
    finite = np.all(np.isfinite(points), axis=1)
    size = 0.0
    if finite.any():
        centre = points[finite].mean(axis=0)
        size = float(np.max(np.linalg.norm(points[finite] - centre, axis=1)))
    if not (math.isfinite(size) and size > 0.0):
        size = _MARKER_FALLBACK_SIZE
    h = _MARKER_LENGTH * size

    spheres = _marker(header, ns, 0, Marker.SPHERE_LIST, rgb)
    spheres.scale.x = spheres.scale.y = spheres.scale.z = _MARKER_SPHERE * size
    spheres.points = _points(points[finite])

    length = np.linalg.norm(normals, axis=1)
    usable = finite & np.isfinite(length) & (length > 0.0)
    with np.errstate(invalid='ignore', divide='ignore'):
        z = sign * normals / length[:, None]
    cones = _marker(header, ns, 1, Marker.LINE_LIST, rgb, 0.6)
    cones.scale.x = _MARKER_LINE * size
    coned = usable & np.isfinite(mu) & (mu >= 0.0)
    segments = np.empty((0, 2, 3))
    if coned.any() and m > 0:
        cc, mm = points[coned], mu[coned]
        edges, index = wrenches.cone_edges(z[coned], mm, m)  # (N, 3), (N,)
        tails = cc[index] - h * edges
        segments = np.stack([tails, cc[index]], axis=1)  # (N, 2, 3)
        rough = mm[index] > 0.0
        if rough.any():
            rim = tails[rough].reshape(-1, m, 3)  # one block of m edges per contact
            rims = np.stack([rim, np.roll(rim, -1, axis=1)], axis=2).reshape(-1, 2, 3)
            segments = np.concatenate([segments, rims])
    cones.points = _points(segments.reshape(-1, 3))

    markers = [spheres, cones]
    for i in np.flatnonzero(usable).tolist():
        arrow = _marker(header, ns, 2 + i, Marker.ARROW, rgb)
        arrow.scale.x = _MARKER_SHAFT * size
        arrow.scale.y = arrow.scale.z = _MARKER_HEAD * size
        arrow.points = _points(np.stack([points[i] - 1.2 * h * z[i], points[i]]))
        markers.append(arrow)
    return markers


def results_to_marker_array(grasps: GroupedContacts, results: ResultsLike,
                            header: Optional[Header] = None, max_grasps: int = 50,
                            normal_direction: str = 'outward', friction: float = 0.5,
                            cone_edges: int = 12) -> MarkerArray:
    """
    Draw a query's grasps for RViz or Foxglove.

    The first marker is a DELETEALL, so markers of earlier queries vanish.  Then, for each
    of the first ``max_grasps`` grasps, in namespace ``grasp_quality/grasp/<id>``:
    id 0, a SPHERE_LIST of the contact points; id 1, a LINE_LIST of the friction-cone edges
    and their rims; id 2 + i, an ARROW along the inward normal of contact i, ending at the
    contact.  Cones and arrows are drawn outside the object, as the forces a finger
    applies: each edge ``v_ij`` (from :func:`grasp_quality.core.wrenches.cone_edges`, the
    tangent frame of CONVENTIONS.md about the inward normal) is the segment from
    ``c_i - h v_ij`` to ``c_i``; a frictionless contact has the single edge ``z_i``.  Green
    is force closure, red not force closure, grey invalid input.  Sizes scale with the
    grasp (h is 0.3 times the largest distance of a contact from the contacts' centroid).
    Contacts with non-finite points are not drawn; the cones and arrows of contacts with
    zero or non-finite normals or friction neither.

    Parameters
    ----------
    grasps : GroupedContacts
        G grasps.
    results : BatchResult or sequence of GraspResult
        G results, in the order of ``grasps.ids``.
    header : std_msgs.msg.Header, optional
        Frame and stamp of the markers; the query's when omitted.
    max_grasps : int
        Draw at most this many grasps (the first ones).
    normal_direction : {'outward', 'inward'}
        Direction of the normals carried by the cloud.
    friction : float
        Friction used for cones when neither the result nor the cloud gives one.
    cone_edges : int
        Edges per cone when the result does not say.

    Returns
    -------
    visualization_msgs.msg.MarkerArray

    Raises
    ------
    ValueError
        ``results`` and ``grasps`` differ in length, or a bad ``normal_direction``.

    """
    results = list(results)
    if len(results) != len(grasps):
        raise ValueError(f'{len(results)} results but {len(grasps)} grasps')
    if normal_direction not in ('outward', 'inward'):
        raise ValueError(
            f"normal_direction must be 'outward' or 'inward', not {normal_direction!r}")
    if header is None:
        header = make_header(grasps.frame_id, grasps.stamp)
    sign = -1.0 if normal_direction == 'outward' else 1.0
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    for g in range(min(max(int(max_grasps), 0), len(grasps))):
        result = results[g]
        if result.error is not None:
            rgb = _GREY
        elif result.force_closure:
            rgb = _GREEN
        else:
            rgb = _RED
        points = np.asarray(grasps.points[g], dtype=np.float64)
        cloud_mu = None if grasps.friction is None else grasps.friction[g]
        mu = _contact_friction(result, cloud_mu, points.shape[0], friction)
        m = int(result.cone_edges) if result.cone_edges > 0 else int(cone_edges)
        markers.extend(_grasp_markers(
            header, f'{GRASP_STATUS_PREFIX}{int(grasps.ids[g])}', rgb, points,
            np.asarray(grasps.normals[g], dtype=np.float64), mu, m, sign))
    return MarkerArray(markers=markers)


# ---------------------------------------------------------------------------------------------
# Results -> serialized DiagnosticArray, column-wise

_UINT32 = struct.Struct('<I')
_CDR_HEADER = b'\x00\x01\x00\x00'          # XCDR1, little endian
# Each key as CDR writes it (length, then the text and its terminator); it always starts
# 4-aligned, so only the padding before it varies.
_KEY_CHUNKS = [struct.pack('<I', len(k) + 1) + k.encode() + b'\x00' for k in VALUE_KEYS]
_PADDING = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')
# A string's terminator plus the padding that re-aligns what follows, by (length + 1) % 4.
_CHUNK_END = (b'\x00', b'\x00\x00\x00\x00', b'\x00\x00\x00', b'\x00\x00')
_KEY_PADDED = [c + _PADDING[len(c) & 3] for c in _KEY_CHUNKS]
_LEVEL_BYTES = {0: b'\x00', 1: b'\x01', 2: b'\x02'}
_KEY_COUNT = struct.pack('<I', len(VALUE_KEYS))
# Encoded texts, kept from message to message: most values repeat (booleans, the method,
# counts, friction, '' for values not computed, reasons), so they are encoded once.
_TEXT_CHUNKS: Dict[str, bytes] = {}
_MAX_TEXT_CHUNKS = 4096
# For each key after grasp_id but the last: value text -> the key and the value, encoded.
_PAIR_CHUNKS: List[Dict[str, bytes]] = [{} for _ in VALUE_KEYS[1:-1]]
# (position in a status's texts, its cache, its padded key) for each key but the first and last.
_PAIR_LAYOUT = tuple(zip(range(1, len(VALUE_KEYS) - 1), _PAIR_CHUNKS, _KEY_PADDED[1:-1]))
_CHUNK_CACHES = [_TEXT_CHUNKS] + _PAIR_CHUNKS       # all of them, each bounded by _remember


def _column_texts(results: BatchResult, grasp_ids: List[int]) -> List[List[str]]:
    """Return the 14 value texts of every status, as :func:`_result_status` writes them."""
    count = len(results)
    valid = results.valid.tolist()

    def floats(column: np.ndarray, computed: bool = True) -> List[str]:
        if not computed:
            return [''] * count
        return ['' if not ok else repr(v) for v, ok in zip(column.tolist(), valid)]

    methods = results.methods
    friction = [_fmt_friction(f) if ok else '' for f, ok in zip(results.friction, valid)]
    cone_edges = str(int(results.cone_edges)) if results.cone_edges > 0 else ''
    return [
        [str(g) for g in grasp_ids],
        ['true' if f else 'false' for f in results.force_closure.tolist()],
        [results.method] * count,
        floats(results.quality),
        floats(results.q_p3, 'p3' in methods),
        floats(results.q_p4, 'p4' in methods),
        floats(results.epsilon, 'epsilon' in methods),
        floats(results.margin, 'exact' in methods),
        ['true' if m else 'false' for m in results.marginal.tolist()],
        [str(n) for n in results.n_contacts.tolist()],
        friction,
        [cone_edges if ok else '' for ok in valid],
        [repr(t) for t in results.eval_time_us.tolist()],
        [e or '' for e in results.errors],
    ]


def _messages(results: BatchResult) -> List[str]:
    label = _VALUE_LABELS.get(results.method, results.method)
    reasons = results.reasons[results.method]
    out = []
    for index, (ok, closure, quality, marginal) in enumerate(zip(
            results.valid.tolist(), results.force_closure.tolist(),
            results.quality.tolist(), results.marginal.tolist())):
        if not ok:
            out.append(_INVALID_PREFIX + results.errors[index])
        elif closure:
            out.append(f'{_FORCE_CLOSURE_PREFIX} ({results.method}, {label}={quality:.4g})')
        else:
            reason = reasons[index]
            flag = ' (marginal)' if marginal else ''
            out.append(f'{_NOT_FORCE_CLOSURE_PREFIX}{flag}: {reason}' if reason
                       else f'{_NOT_FORCE_CLOSURE_PREFIX}{flag} ({results.method})')
    return out


def results_to_diagnostic_cdr(results: BatchResult, grasp_ids: Any, header: Header) -> bytes:
    """
    Serialize a query's result message directly, without building message objects.

    The bytes decode (``rclpy.serialization.deserialize_message``) to exactly the message
    :func:`results_to_diagnostic_array` builds; the node publishes them as they are, which
    costs a few microseconds per grasp instead of tens.

    Parameters
    ----------
    results : BatchResult
        B results.
    grasp_ids : (B,) array_like of int
        The id of each grasp.
    header : std_msgs.msg.Header
        The query's header.

    Returns
    -------
    bytes
        A CDR-serialized ``diagnostic_msgs/msg/DiagnosticArray``.

    """
    return stamped_results_cdr(results, grasp_ids, _stamp_tuple(header.stamp),
                               str(header.frame_id))


def stamped_results_cdr(results: BatchResult, grasp_ids: Any, stamp: Tuple[int, int],
                        frame_id: str) -> bytes:
    """
    Serialize a query's result message, as :func:`results_to_diagnostic_cdr`.

    The node's path: the header is given as its values, so no message object is built.

    Parameters
    ----------
    results, grasp_ids
        As for :func:`results_to_diagnostic_cdr`.
    stamp : (int, int)
        The query's ``header.stamp`` as ``(sec, nanosec)``.
    frame_id : str
        The query's ``header.frame_id``.

    Returns
    -------
    bytes
        A CDR-serialized ``diagnostic_msgs/msg/DiagnosticArray``.

    """
    ids = np.asarray(grasp_ids, dtype=np.int64).reshape(-1).tolist()
    if len(ids) != len(results):
        raise ValueError(f'{len(results)} results but {len(ids)} grasp ids')
    if len(ids) == 1:               # a planner's single query: no column bookkeeping
        return grasp_result_cdr(results[0], ids[0], stamp, frame_id)
    levels = np.where(~results.valid, 2, np.where(results.force_closure, 0, 1)).tolist()
    return _statuses_cdr(ids, zip(*_column_texts(results, ids)), _messages(results), levels,
                         stamp, frame_id)


def grasp_result_cdr(result: GraspResult, grasp_id: int, stamp: Tuple[int, int],
                     frame_id: str) -> bytes:
    """
    Serialize the result message of a query of one grasp.

    The node's path for a planner's single query, from the GraspResult of
    :meth:`~grasp_quality.core.BatchEvaluator.evaluate_one`; the bytes are those of
    :func:`stamped_results_cdr` for a batch of that one result.

    Parameters
    ----------
    result : GraspResult
        The grasp's result.
    grasp_id : int
        Its id.
    stamp, frame_id
        As for :func:`stamped_results_cdr`.

    Returns
    -------
    bytes
        A CDR-serialized ``diagnostic_msgs/msg/DiagnosticArray`` with one status.

    """
    grasp_id = int(grasp_id)
    return _statuses_cdr([grasp_id], [_result_texts(grasp_id, result)],
                         [_status_message(result)], [_result_level(result)], stamp, frame_id)


def _chunk(text: str) -> bytes:
    """Encode a string that starts 4-aligned, padded so that what follows is aligned too."""
    data = text.encode()
    size = len(data) + 1
    return _UINT32.pack(size) + data + _CHUNK_END[size & 3]


def _remember(cache: Dict[str, bytes], text: str, piece: bytes) -> bytes:
    """Keep an encoded piece for ``text``; a full cache starts over (unique values pile up)."""
    if len(cache) >= _MAX_TEXT_CHUNKS:
        cache.clear()
    cache[text] = piece
    return piece


def _statuses_cdr(ids: List[int], statuses: Iterable[Sequence[str]], messages: List[str],
                  levels: List[int], stamp: Tuple[int, int], frame_id: str) -> bytes:
    """Write the result message of statuses given as texts (the VALUE_KEYS texts of each)."""
    frame_text = str(frame_id)
    frame = frame_text.encode() + b'\x00'
    # After the frame and its padding the status count ends 4-aligned.
    parts = [_CDR_HEADER, _LE_HEAD.pack(int(stamp[0]), int(stamp[1]), len(frame)), frame,
             _PADDING[len(frame) & 3] + _UINT32.pack(len(ids))]
    # Inside a status every string but the last starts 4-aligned, so each can be written as
    # a self-padded chunk, and each key with its value as one piece; texts that repeat
    # (booleans, method, counts, '' for values not computed, eval_time_us per chunk,
    # reasons) are encoded once and kept from message to message.
    pack = _UINT32.pack
    chunk = _chunk
    messages_get = _TEXT_CHUNKS.get
    head = chunk(frame_text) + _KEY_COUNT + _KEY_PADDED[0]
    last_key = _KEY_PADDED[-1]
    append = parts.append
    # The level byte follows the previous status directly, then padding to 4; every piece
    # of a status is a multiple of 4 bytes long but its last string, so the offset mod 4
    # after a status is that string's length (with terminator) mod 4.
    offset = 0
    for grasp_id, texts, message, level in zip(ids, statuses, messages, levels):
        append(_LEVEL_BYTES[level] + _PADDING[(offset + 1) & 3]
               + chunk(f'{GRASP_STATUS_PREFIX}{grasp_id}'))
        append(messages_get(message) or _remember(_TEXT_CHUNKS, message, chunk(message)))
        append(head)
        append(chunk(texts[0]))       # the id: unique to each grasp, the rest looked up
        for position, pairs, key in _PAIR_LAYOUT:
            text = texts[position]
            append(pairs.get(text) or _remember(pairs, text, key + chunk(text)))
        last = texts[-1].encode() + b'\x00'
        append(last_key + pack(len(last)) + last)
        offset = len(last) & 3
    return b''.join(parts)


# ---------------------------------------------------------------------------------------------
# Serialized messages

_CDR_BYTE_ORDER = {b'\x00\x00': '>', b'\x00\x01': '<'}


def peek_header(data: bytes) -> Optional[Tuple[int, int, str]]:
    """
    Read ``(sec, nanosec, frame_id)`` from a serialized message that starts with a Header.

    Parameters
    ----------
    data : bytes
        The CDR bytes of a ``DiagnosticArray`` (any message whose first field is a Header).

    Returns
    -------
    tuple or None
        The stamp and frame id, or None when the bytes are not plain CDR.

    """
    order = _CDR_BYTE_ORDER.get(bytes(data[:2]))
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
