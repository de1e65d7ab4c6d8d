"""
The field layout of a contact cloud: the ``PointField`` names and datatypes it may carry.

A contact cloud is a ``sensor_msgs/msg/PointCloud2`` with the :data:`REQUIRED_FIELDS` (the
contact point and its normal) and, optionally, ``grasp_id`` (an integer type) and
``friction`` (FLOAT32 or FLOAT64); the reader
(:mod:`grasp_quality.ros.contact_cloud`) and the writer
(:mod:`grasp_quality.ros.cloud_writer`) share these tables, and both cloud readers view the
point data through :func:`field_records`.
"""

from typing import Any, Mapping, Tuple

import numpy as np
from sensor_msgs.msg import PointField

__all__ = ['field_records', 'REQUIRED_FIELDS', 'DATATYPE_CODES', 'DATATYPE_SIZES',
           'FLOAT_TYPES', 'INT_TYPES', 'SIGNED_TYPES']

#: Fields every contact cloud must carry, FLOAT32 or FLOAT64, count 1.
REQUIRED_FIELDS: Tuple[str, ...] = ('x', 'y', 'z', 'normal_x', 'normal_y', 'normal_z')

#: numpy type codes without byte order; the order is added from ``is_bigendian``.
DATATYPE_CODES: Mapping[int, str] = {
    PointField.INT8: 'i1', PointField.UINT8: 'u1', PointField.INT16: 'i2',
    PointField.UINT16: 'u2', PointField.INT32: 'i4', PointField.UINT32: 'u4',
    PointField.FLOAT32: 'f4', PointField.FLOAT64: 'f8'}

#: Bytes of each datatype.
DATATYPE_SIZES: Mapping[int, int] = {
    datatype: np.dtype(code).itemsize for datatype, code in DATATYPE_CODES.items()}

#: The datatypes of coordinates and friction, and those of grasp ids.
FLOAT_TYPES = frozenset((PointField.FLOAT32, PointField.FLOAT64))
INT_TYPES = frozenset((PointField.INT8, PointField.UINT8, PointField.INT16,
                       PointField.UINT16, PointField.INT32, PointField.UINT32))
#: The signed ones among them (a query with such ids is answered with INT32 ids).
SIGNED_TYPES = frozenset((PointField.INT8, PointField.INT16, PointField.INT32))


def field_records(fields: Mapping[str, Any], buffer: Any, height: int, width: int,
                  point_step: int, row_step: int, order: str) -> np.ndarray:
    """View a cloud's checked point data as (height, width) records of ``fields``: no copy."""
    names = list(fields)
    dtype = np.dtype({'names': names,
                      'formats': [order + DATATYPE_CODES[fields[n].datatype] for n in names],
                      'offsets': [int(fields[n].offset) for n in names],
                      'itemsize': point_step})
    return np.ndarray(shape=(height, width), dtype=dtype, buffer=buffer,
                      strides=(row_step, point_step))
