"""
The contact cloud writer: arrays to a ``sensor_msgs/msg/PointCloud2``'s CDR bytes.

One writer, :func:`contacts_to_cdr` (the contacts of one cloud); :func:`grasps_to_cdr`
packs many grasps into one cloud through it.  The points are packed with numpy, one
structured array; an rclpy publisher takes the bytes as they are (``deserialize_message``
gives the message object).  The reader is
:func:`~grasp_quality.ros.contact_cloud.cdr_to_contacts`.
"""

from typing import Any, Tuple

import numpy as np
from sensor_msgs.msg import PointField

from .cdr import encode_fields, write_point_cloud2
from .cloud_layout import REQUIRED_FIELDS
from .header import stamp_to_tuple, StampLike

__all__ = ['contacts_to_cdr', 'grasps_to_cdr', 'WRITTEN_FIELDS']


def _float_code(dtype: Any) -> str:
    dt = np.dtype(dtype)
    if dt not in (np.float32, np.float64):
        raise ValueError(f'dtype must be float32 or float64, not {dt}')
    return dt.str[1:]


def contacts_to_cdr(points: Any, normals: Any, grasp_ids: Any = None, friction: Any = None,
                    frame_id: str = 'object', stamp: StampLike = None,
                    dtype: Any = np.float32, big_endian: bool = False) -> bytes:
    """
    Write contacts as a serialized PointCloud2.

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
        Write big-endian point data (``is_bigendian`` true).

    Returns
    -------
    bytes
        A CDR-serialized ``sensor_msgs/msg/PointCloud2``; rclpy publishers take it as it is.

    Raises
    ------
    ValueError
        Shapes disagree, ``dtype`` is not a float type, or ids are not integers that fit
        in 32 bits.

    """
    code = _float_code(dtype)
    pts = np.asarray(points, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f'points must have shape (P, 3), not {pts.shape}')
    if nrm.shape != pts.shape:
        raise ValueError(f'normals must have shape {pts.shape}, not {nrm.shape}')
    count = pts.shape[0]
    order = '>' if big_endian else '<'
    id_code = ''
    if grasp_ids is not None:
        ids = np.asarray(grasp_ids)
        if ids.shape != (count,):
            raise ValueError(f'grasp_ids must have shape ({count},), not {ids.shape}')
        if ids.size and not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f'grasp_ids must be integers, not {ids.dtype}')
        signed = bool(ids.size) and int(ids.min()) < 0
        info = np.iinfo(np.int32 if signed else np.uint32)
        if ids.size and (int(ids.min()) < info.min or int(ids.max()) > info.max):
            raise ValueError(f'grasp_ids must fit in {info.dtype}')
        id_code = 'i4' if signed else 'u4'
    if friction is not None:
        mu = np.asarray(friction, dtype=np.float64)
        if mu.shape not in ((), (count,)):
            raise ValueError(f'friction must be a scalar or have shape ({count},), '
                             f'not {mu.shape}')
    packed, fields = _layout(order, code, id_code, friction is not None)
    array = np.empty(count, dtype=packed)
    # The six float fields are one (P, 6) block of the array: one strided copy fills them.
    block = np.ndarray((count, 6), dtype=order + code, buffer=array, strides=(
        packed.itemsize, packed.fields['x'][0].itemsize))
    block[:, :3] = pts
    block[:, 3:] = nrm
    if grasp_ids is not None:
        array['grasp_id'] = ids
    if friction is not None:
        array['friction'] = mu
    dense = bool(np.isfinite(pts).all() and np.isfinite(nrm).all())
    return write_point_cloud2(stamp_to_tuple(stamp), str(frame_id), 1, count, fields, big_endian,
                              packed.itemsize, packed.itemsize * count, array.tobytes(), dense)


def _layout(order: str, code: str, id_code: str, friction: bool) -> Tuple[np.dtype, bytes]:
    """Return a layout's point dtype and encoded ``PointField[]`` (ids: u4, i4 or none)."""
    floats = PointField.FLOAT32 if code == 'f4' else PointField.FLOAT64
    fields = [(name, order + code, floats) for name in REQUIRED_FIELDS]
    if id_code:
        fields.append(('grasp_id', order + id_code,
                       PointField.INT32 if id_code == 'i4' else PointField.UINT32))
    if friction:
        fields.append(('friction', order + code, floats))
    packed = np.dtype({'names': [f[0] for f in fields], 'formats': [f[1] for f in fields]})
    return packed, encode_fields([(name, packed.fields[name][1], kind, 1)
                                  for name, _, kind in fields])


#: The little-endian field lists this writer writes (readers know them by their bytes).
WRITTEN_FIELDS = tuple(_layout('<', code, ids, mu)[1] for code in ('f4', 'f8')
                       for ids in ('', 'u4', 'i4') for mu in (False, True))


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


def grasps_to_cdr(points: Any, normals: Any, friction: Any = None, grasp_ids: Any = None,
                  frame_id: str = 'object', stamp: StampLike = None, dtype: Any = np.float32,
                  big_endian: bool = False) -> bytes:
    """
    Write many grasps as one serialized contact PointCloud2 (through :func:`contacts_to_cdr`).

    Parameters
    ----------
    points, normals : (B, n, 3) array_like or list of (n_b, 3) array_like
        Contact points and normals of each grasp.
    friction : float, (B,) array_like, (B, n) array_like or list of (n_b,) array_like, optional
        Friction per cloud, per grasp or per contact; no ``friction`` field when omitted.
    grasp_ids : (B,) array_like of int, optional
        Id of each grasp; ``0 .. B-1`` when omitted.
    frame_id, stamp, dtype, big_endian
        As for :func:`contacts_to_cdr`.

    Returns
    -------
    bytes
        A CDR-serialized ``sensor_msgs/msg/PointCloud2`` of ``sum(n_b)`` points, grasp after
        grasp, with a ``grasp_id`` field.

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
    return contacts_to_cdr(all_pts, all_nrm, grasp_ids=point_ids, friction=mu,
                           frame_id=frame_id, stamp=stamp, dtype=dtype, big_endian=big_endian)
