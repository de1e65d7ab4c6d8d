"""
Contact clouds: a ``sensor_msgs/msg/PointCloud2``'s CDR bytes to and from arrays.

One reader, :func:`cdr_to_contacts`, here; one writer, :func:`contacts_to_cdr` (and
:func:`grasps_to_cdr` through it), in :mod:`.cloud_writer`; the field tables in
:mod:`.cloud_layout`.  Reading lays a structured dtype built from the ``PointField`` list
over the data with strides ``(row_step, point_step)``: padded rows and points cost no copy
and no per-point loop.  A cloud that cannot be used is a :class:`CloudFormatError` with a
code (:mod:`grasp_quality.core.codes`) and detail.
"""

from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from .cdr import CdrError, known_fields, read_point_cloud2
from .cloud_layout import (DATATYPE_CODES, DATATYPE_SIZES, field_records, FLOAT_TYPES,
                           INT_TYPES, REQUIRED_FIELDS, SIGNED_TYPES)
from .cloud_writer import contacts_to_cdr, grasps_to_cdr, WRITTEN_FIELDS
from ..core.codes import Code, describe, FIELD_NAMES, fields_mask
from ..service.contact_cloud import ContactCloud
from ..service.limits import QueryLimits

__all__ = ['CloudFormatError', 'ContactCloud', 'REQUIRED_FIELDS',
           'cdr_to_contacts', 'contacts_to_cdr', 'grasps_to_cdr']


class CloudFormatError(ValueError):
    """
    Raised when a PointCloud2 is not a valid contact cloud; the message says why.

    Attributes
    ----------
    code, detail : int
        Why, as a :class:`~grasp_quality.core.codes.Code`, and its detail.

    """

    def __init__(self, code: Code, detail: int = 0) -> None:
        super().__init__(describe(code, detail))
        self.code, self.detail = code, detail


_KNOWN = known_fields(WRITTEN_FIELDS)      # the writer's own layouts (read_point_cloud2)


def _check_fields(fields: Sequence[Any]) -> Dict[str, Any]:
    """Return the used PointFields by name, raising CloudFormatError on any defect."""
    found: Dict[str, Any] = {}
    for pf in fields:
        if pf.name not in FIELD_NAMES:
            continue
        if pf.name in found:
            raise CloudFormatError(Code.FIELD_REPEATED, FIELD_NAMES.index(pf.name))
        found[pf.name] = pf
    missing = [name for name in REQUIRED_FIELDS if name not in found]
    if missing:
        raise CloudFormatError(Code.FIELDS_MISSING, fields_mask(missing))
    for name, pf in found.items():
        if pf.count != 1:
            raise CloudFormatError(Code.FIELD_COUNT, FIELD_NAMES.index(name))
        if name == 'grasp_id':
            if pf.datatype not in INT_TYPES:
                raise CloudFormatError(Code.GRASP_ID_DATATYPE, pf.datatype)
        elif pf.datatype not in FLOAT_TYPES:
            raise CloudFormatError(Code.FIELD_DATATYPE, FIELD_NAMES.index(name))
    return found


def _check_placement(fields: Mapping[str, Any], point_step: int) -> None:
    """Check that the used fields fit in ``point_step`` and do not overlap."""
    placed = sorted([(pf.offset, name, DATATYPE_SIZES[pf.datatype])
                     for name, pf in fields.items()])
    if point_step < sum([size for _, _, size in placed]):
        raise CloudFormatError(Code.POINT_STEP_SMALL, point_step)
    for offset, name, size in placed:
        if offset + size > point_step:
            raise CloudFormatError(Code.FIELD_BEYOND_STEP, FIELD_NAMES.index(name))
    for (offset_a, _, size_a), (offset_b, name_b, _) in zip(placed, placed[1:]):
        if offset_b < offset_a + size_a:
            raise CloudFormatError(Code.FIELDS_OVERLAP, FIELD_NAMES.index(name_b))


def _check_extent(height: int, width: int, point_step: int, row_step: int,
                  length: int) -> None:
    """Check row_step and the data length against the cloud's shape."""
    if row_step < width * point_step:
        raise CloudFormatError(Code.ROW_STEP_SMALL, row_step)
    expected = height * row_step
    if length < expected:
        raise CloudFormatError(Code.DATA_SHORT, length)
    if length > expected:
        raise CloudFormatError(Code.DATA_LONG, length)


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


def _read_contacts(found: Mapping[str, Any], buffer: Any, height: int, width: int,
                   point_step: int, row_step: int, big_endian: bool, frame_id: str,
                   stamp: Tuple[int, int]) -> ContactCloud:
    """Copy the contacts out of a checked cloud buffer."""
    order = '>' if big_endian else '<'
    n_points = height * width

    def records() -> np.ndarray:
        return field_records(found, buffer, height, width, point_step, row_step, order)

    def columns(keys: Sequence[str]) -> np.ndarray:
        # A run of one float type is read through a strided view in one copy; every
        # column comes out C-contiguous float64, the one layout the kernels compile for.
        run = _run(found, keys, order)
        if run is not None:
            offset, code, size = run
            view = np.ndarray(shape=(height, width, len(keys)), dtype=code, buffer=buffer,
                              offset=offset, strides=(row_step, point_step, size))
            return np.ascontiguousarray(view, dtype=np.float64).reshape(n_points, len(keys))
        out = np.empty((height, width, len(keys)), dtype=np.float64)
        view = records()
        for k, key in enumerate(keys):
            out[..., k] = view[key]
        return out.reshape(n_points, len(keys))

    has_ids = 'grasp_id' in found
    return ContactCloud(
        points=columns(('x', 'y', 'z')), normals=columns(('normal_x', 'normal_y', 'normal_z')),
        grasp_ids=(records()['grasp_id'].astype(np.int64).reshape(n_points) if has_ids
                   else np.zeros(n_points, dtype=np.int64)),
        friction=columns(('friction',)).reshape(n_points) if 'friction' in found else None,
        frame_id=frame_id, stamp=stamp, has_grasp_ids=has_ids,
        signed_ids=has_ids and found['grasp_id'].datatype in SIGNED_TYPES)


def cdr_to_contacts(data: bytes,
                    max_points: Optional[int] = QueryLimits.max_points) -> ContactCloud:
    """
    Read the contacts of a serialized contact PointCloud2.

    Other fields are ignored; values pass unchanged (NaN or zero normals are for the core to
    reject, per grasp).  Every check is on Python integers before numpy sees a size, so no
    field value (up to 2**32 - 1, products beyond 64 bits) gets anything but this error.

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
        Not a serialized PointCloud2, no points or too many, or any defect of the fields,
        steps or data length; its code says which (docs/result-format.md).

    """
    try:
        cloud = read_point_cloud2(data, _KNOWN)
    except CdrError as error:
        raise CloudFormatError(error.code, error.detail) from None
    height, width = cloud.height, cloud.width
    if height * width == 0:
        raise CloudFormatError(Code.CLOUD_EMPTY)
    if max_points is not None and height * width > max_points:
        raise CloudFormatError(Code.TOO_MANY_POINTS, max_points)
    found = _check_fields(cloud.fields)
    _check_placement(found, cloud.point_step)
    _check_extent(height, width, cloud.point_step, cloud.row_step, len(cloud.data))
    arguments = (found, cloud.data, height, width, cloud.point_step, cloud.row_step,
                 cloud.is_bigendian, cloud.frame_id, cloud.stamp)
    # Only converting a float type (float32, big endian) can raise a floating-point
    # warning (on a signalling NaN), which is silenced.
    if not cloud.is_bigendian and all(DATATYPE_CODES[pf.datatype] == 'f8'
                                      for name, pf in found.items() if name != 'grasp_id'):
        return _read_contacts(*arguments)
    with np.errstate(invalid='ignore'):
        return _read_contacts(*arguments)
