"""
A query's contacts as arrays: :class:`ContactCloud`, what the query service evaluates.

The ROS layer reads a ``sensor_msgs/PointCloud2`` into one
(:func:`grasp_quality.ros.contact_cloud.cdr_to_contacts`); nothing here knows of messages.
"""

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

__all__ = ['ContactCloud']


@dataclass(frozen=True)
class ContactCloud:
    """
    The contacts of one query, as C-contiguous float64 arrays (what the kernels compile for).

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
    frame_id : str
        ``header.frame_id``, the object frame.
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``; it identifies the query.
    has_grasp_ids : bool
        Whether the cloud had a ``grasp_id`` field (without one it is one grasp).
    signed_ids : bool
        Whether that field has a signed integer type (the answer's ids then have one too).

    """

    points: np.ndarray
    normals: np.ndarray
    grasp_ids: np.ndarray
    friction: Optional[np.ndarray]
    frame_id: str
    stamp: Tuple[int, int]
    has_grasp_ids: bool = False
    signed_ids: bool = False

    def __len__(self) -> int:
        return int(self.points.shape[0])
