"""
Contact clouds: a ``sensor_msgs/msg/PointCloud2``'s CDR bytes to and from arrays.

One reader, :func:`cdr_to_contacts` (bytes -> :class:`ContactCloud`), here, and one
writer, :func:`contacts_to_cdr` (arrays -> bytes; :func:`grasps_to_cdr` packs many grasps
into one cloud through it), in :mod:`grasp_quality.ros.cloud_writer` and exported from
here too; the field tables are :mod:`grasp_quality.ros.cloud_layout`.  A message object is
``rclpy.serialization.serialize_message`` (or ``deserialize_message``) away:
:func:`cloud_to_contacts` and :func:`contacts_to_cloud` are exactly that.

Reading is vectorised numpy: a structured dtype built from the ``PointField`` list
(offsets, ``itemsize = point_step``, byte order from ``is_bigendian``) is laid over the
data with strides ``(row_step, point_step)``, so padded rows and points cost no copy and
no per-point Python loop.  ``sensor_msgs_py`` is not needed.
"""

from typing import Any, Dict, Mapping, NamedTuple, Optional, Sequence, Tuple

import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2

from .cdr import CdrError, CdrReader, read_point_cloud2
from .cloud_layout import (DATATYPE_CODES, DATATYPE_NAMES, DATATYPE_SIZES, DEFAULT_MAX_POINTS,
                           FLOAT_TYPES, INT_TYPES, OPTIONAL_FIELDS, REQUIRED_FIELDS)
from .cloud_writer import contacts_to_cdr, contacts_to_cloud, grasps_to_cdr, grasps_to_cloud

__all__ = ['CloudFormatError', 'ContactCloud', 'DEFAULT_MAX_POINTS', 'REQUIRED_FIELDS',
           'OPTIONAL_FIELDS', 'cdr_to_contacts', 'cloud_to_contacts', 'contacts_to_cdr',
           'contacts_to_cloud', 'grasps_to_cdr', 'grasps_to_cloud']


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


# ---------------------------------------------------------------------------------------------
# Bytes -> contacts


def _datatype_name(datatype: int) -> str:
    name = DATATYPE_NAMES.get(datatype)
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
            if pf.datatype not in INT_TYPES:
                raise CloudFormatError(
                    f"field 'grasp_id' has datatype {_datatype_name(pf.datatype)}; expected "
                    'an integer type (INT8, UINT8, INT16, UINT16, INT32 or UINT32)')
        elif pf.datatype not in FLOAT_TYPES:
            raise CloudFormatError(
                f"field '{name}' has datatype {_datatype_name(pf.datatype)}; "
                'expected FLOAT32 or FLOAT64')
    return found


def _check_placement(fields: Mapping[str, Any], point_step: int) -> None:
    """Check that the used fields fit in ``point_step`` and do not overlap."""
    placed = sorted([(pf.offset, name, DATATYPE_SIZES[pf.datatype])
                     for name, pf in fields.items()])
    needed = sum([size for _, _, size in placed])
    if point_step < needed:
        raise CloudFormatError(
            f'point_step {point_step} is smaller than the {needed} bytes the fields '
            f"{', '.join(fields)} need")
    for offset, name, size in placed:
        if offset + size > point_step:
            raise CloudFormatError(
                f"field '{name}' (offset {offset}, {size} bytes) ends at byte "
                f'{offset + size}, beyond point_step {point_step}')
    for (offset_a, name_a, size_a), (offset_b, name_b, size_b) in zip(placed, placed[1:]):
        if offset_b < offset_a + size_a:
            raise CloudFormatError(
                f"fields '{name_a}' (bytes {offset_a}-{offset_a + size_a - 1}) and '{name_b}' "
                f'(bytes {offset_b}-{offset_b + size_b - 1}) overlap')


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


def _run(fields: Mapping[str, Any], names: Sequence[str], order: str) -> Optional[Tuple]:
    """``(offset, code, itemsize)`` when the fields are one run of one float type, else None."""
    if names[0] not in fields:
        return None
    first = fields[names[0]]
    size = DATATYPE_SIZES[first.datatype]
    for k, name in enumerate(names):
        pf = fields[name]
        if pf.datatype != first.datatype or pf.offset != first.offset + k * size:
            return None
    return int(first.offset), order + DATATYPE_CODES[first.datatype], size


def _records(found: Mapping[str, Any], buffer: Any, height: int, width: int, point_step: int,
             row_step: int, order: str) -> np.ndarray:
    """View the cloud as (height, width) records of the used fields: no copy."""
    names = list(found)
    dtype = np.dtype({
        'names': names,
        'formats': [order + DATATYPE_CODES[found[n].datatype] for n in names],
        'offsets': [int(found[n].offset) for n in names],
        'itemsize': point_step})
    return np.ndarray(shape=(height, width), dtype=dtype, buffer=buffer,
                      strides=(row_step, point_step))


def _read_contacts(found: Mapping[str, Any], buffer: Any, height: int, width: int,
                   point_step: int, row_step: int, big_endian: bool, frame_id: str,
                   stamp: Tuple[int, int]) -> ContactCloud:
    """Copy the contacts out of a checked cloud buffer."""
    order = '>' if big_endian else '<'
    n_points = height * width
    has_grasp_id = 'grasp_id' in found
    records = None
    grasp_ids = None
    if has_grasp_id:
        records = _records(found, buffer, height, width, point_step, row_step, order)
        grasp_ids = records['grasp_id'].astype(np.int64).reshape(n_points)
    # x..normal_z (and friction) in one run of one float type, as packed clouds have them:
    # one view and one copy read every column.
    block = REQUIRED_FIELDS + (('friction',) if 'friction' in found else ())
    block_run = _run(found, block, order)
    if block_run is not None:
        offset, code, size = block_run
        k = len(block)
        # One copy into C-contiguous float64 rows (whatever the cloud's float type and
        # padding): the compiled kernels then see one array layout, and so do the columns
        # copied out of the rows.
        if row_step == width * point_step:
            rows = np.ndarray(shape=(n_points, k), dtype=code, buffer=buffer, offset=offset,
                              strides=(point_step, size)).astype(np.float64, order='C')
        else:
            rows = np.ndarray(shape=(height, width, k), dtype=code, buffer=buffer,
                              offset=offset, strides=(row_step, point_step, size)
                              ).astype(np.float64, order='C').reshape(n_points, k)
        return ContactCloud.from_rows(rows, frame_id, stamp, grasp_ids)
    if records is None:
        records = _records(found, buffer, height, width, point_step, row_step, order)
        grasp_ids = np.zeros(n_points, dtype=np.int64)

    def columns(keys: Sequence[str]) -> np.ndarray:
        # A run of one float type is read through a strided view in one copy.
        run = _run(found, keys, order)
        if run is not None:
            offset, code, size = run
            view = np.ndarray(shape=(height, width, len(keys)), dtype=code, buffer=buffer,
                              offset=offset, strides=(row_step, point_step, size))
            return view.astype(np.float64).reshape(n_points, len(keys))
        out = np.empty((height, width, len(keys)), dtype=np.float64)
        for k, key in enumerate(keys):
            out[..., k] = records[key]
        return out.reshape(n_points, len(keys))

    points = columns(('x', 'y', 'z'))
    normals = columns(('normal_x', 'normal_y', 'normal_z'))
    friction = None
    if 'friction' in found:
        friction = columns(('friction',)).reshape(n_points)
    return ContactCloud(points=points, normals=normals, grasp_ids=grasp_ids,
                        friction=friction, frame_id=frame_id, stamp=stamp,
                        has_grasp_ids=has_grasp_id)


class _Layout(NamedTuple):
    """A checked cloud layout, and the bytes of a message that fix it."""

    prefix: bytes                    # from the end of the header to the first data byte
    height: int
    width: int
    point_step: int
    row_step: int
    big_endian: bool
    found: Dict[str, Any]
    converts: bool
    size: int                        # bytes of point data


#: Layouts kept, at most (a new one past these forgets them all), and the longest kept, in
#: bytes from header to data (a cloud's own seven fields take about 200): a query with
#: thousands of ignored fields is read, not remembered, so the layouts hold 256 KiB at most.
MAX_LAYOUTS = 64
MAX_LAYOUT_BYTES = 4096
# The layouts read lately, by the length of a message after its header.
_LAYOUTS: Dict[int, _Layout] = {}


def _checked_layout(data: bytes, start: int, max_points: Optional[int]) -> _Layout:
    """Read and check the layout of a cloud whose header ends at ``start``; remember it."""
    try:
        cloud = read_point_cloud2(data)
    except CdrError as error:
        raise CloudFormatError(f'cannot decode PointCloud2: {error}') from None
    height, width = cloud.height, cloud.width
    n_points = height * width
    if n_points == 0:
        raise CloudFormatError(f'cloud has no points (height={height}, width={width})')
    _check_points(height, width, max_points)
    found = _check_fields(cloud.fields)
    _check_placement(found, cloud.point_step)
    _check_extent(height, width, cloud.point_step, cloud.row_step, len(cloud.data))
    # Only converting a float type (float32, big endian) can raise a floating-point
    # warning (on a signalling NaN), which is silenced.
    converts = cloud.is_bigendian or any(
        DATATYPE_CODES[pf.datatype] != 'f8' for name, pf in found.items() if name != 'grasp_id')
    layout = _Layout(data[start:cloud.data_offset], height, width, cloud.point_step,
                     cloud.row_step, cloud.is_bigendian, found, converts, len(cloud.data))
    if len(layout.prefix) <= MAX_LAYOUT_BYTES:
        if len(_LAYOUTS) >= MAX_LAYOUTS:
            _LAYOUTS.clear()
        _LAYOUTS[len(data) - start] = layout
    return layout


def _check_points(height: int, width: int, max_points: Optional[int]) -> None:
    n_points = height * width
    if max_points is not None and n_points > max_points:
        raise CloudFormatError(
            f'cloud has {n_points} points (height*width = {height}*{width}), more than '
            f'max_points_per_message = {max_points}')


def cdr_to_contacts(data: bytes,
                    max_points: Optional[int] = DEFAULT_MAX_POINTS) -> ContactCloud:
    """
    Read the contacts of a serialized contact PointCloud2.

    Fields other than the required and optional ones are ignored.  The layout of a cloud
    (every byte between its header and its point data) is checked once: a cloud whose
    bytes there equal those of one read lately (:data:`MAX_LAYOUTS`) is read without
    parsing and checking its fields again, as a planner's queries, which share a layout,
    are (``node_roundtrip_ratio`` in ``grasp-quality bench``).  Values are passed
    through unchanged: NaN or zero normals are for the core to reject, per grasp.  Every
    check is done on Python integers before numpy sees a size, so no field value (offsets
    and steps up to 2**32 - 1, shapes whose products exceed 64 bits) gets anything but a
    CloudFormatError.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes of a ``sensor_msgs/msg/PointCloud2``: fields ``x, y, z, normal_x,
        normal_y, normal_z`` (FLOAT32 or FLOAT64, count 1, any offsets and order),
        optional ``grasp_id`` (an integer type) and ``friction`` (FLOAT32 or FLOAT64);
        ``height * width`` points, rows ``row_step`` bytes apart (padding allowed), points
        ``point_step`` bytes apart, byte order from ``is_bigendian``.
    max_points : int or None
        Largest accepted ``height * width``; None for no limit.

    Returns
    -------
    ContactCloud
        P = height * width contacts, row-major.

    Raises
    ------
    CloudFormatError
        The bytes are not a serialized PointCloud2 (the message starts ``cannot decode
        PointCloud2:``); the cloud has no points or too many; a field is missing,
        duplicated, mistyped, has count other than 1, overlaps another or lies beyond
        ``point_step``; ``point_step`` is smaller than the fields need;
        ``row_step < width * point_step``; or the data length is not ``height * row_step``.

    """
    data = data if isinstance(data, bytes) else bytes(data)
    try:
        reader = CdrReader(data, 'PointCloud2')
        stamp, frame_id = reader.header()
    except CdrError as error:
        raise CloudFormatError(f'cannot decode PointCloud2: {error}') from None
    start = reader.position
    layout = _LAYOUTS.get(len(data) - start)
    if layout is None or not data.startswith(layout.prefix, start):
        layout = _checked_layout(data, start, max_points)
    else:
        _check_points(layout.height, layout.width, max_points)
    offset = start + len(layout.prefix)
    arguments = (layout.found, memoryview(data)[offset:offset + layout.size], layout.height,
                 layout.width, layout.point_step, layout.row_step, layout.big_endian,
                 frame_id, stamp)
    if not layout.converts:
        return _read_contacts(*arguments)
    with np.errstate(invalid='ignore'):
        return _read_contacts(*arguments)


def cloud_to_contacts(msg: PointCloud2,
                      max_points: Optional[int] = DEFAULT_MAX_POINTS) -> ContactCloud:
    """
    Read the contacts of a PointCloud2 message: :func:`cdr_to_contacts` of its bytes.

    Parameters
    ----------
    msg : sensor_msgs.msg.PointCloud2
        The contact cloud.
    max_points : int or None
        As for :func:`cdr_to_contacts`.

    Returns
    -------
    ContactCloud

    Raises
    ------
    CloudFormatError
        As :func:`cdr_to_contacts`.

    """
    return cdr_to_contacts(serialize_message(msg), max_points)
