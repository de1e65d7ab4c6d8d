"""A contact cloud split into grasps by grasp id."""

from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

from .contact_cloud import ContactCloud

__all__ = ['GroupedContacts', 'group_contacts']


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
    centroids : (G, 3) ndarray of float64
        Each grasp's mean contact point (where the answer draws it).

    """

    ids: np.ndarray
    counts: np.ndarray
    points: List[np.ndarray]
    normals: List[np.ndarray]
    friction: Optional[List[np.ndarray]]
    frame_id: str
    stamp: Tuple[int, int]
    centroids: np.ndarray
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
                               frame_id=cloud.frame_id, stamp=cloud.stamp,
                               centroids=np.empty((0, 3)))
    if not cloud.has_grasp_ids or ids_all.min() == ids_all.max():
        # One grasp (the usual single query): no sorting, no splitting.  Without a grasp_id
        # field every id is 0 (as ContactCloud documents), so there is nothing to compare.
        mu = cloud.friction
        blocks = (cloud.points[None], cloud.normals[None], None if mu is None else mu[None])
        return GroupedContacts(ids=ids_all[:1].copy(), counts=np.array([ids_all.size]),
                               points=[cloud.points], normals=[cloud.normals],
                               friction=None if mu is None else [mu],
                               frame_id=cloud.frame_id, stamp=cloud.stamp,
                               centroids=cloud.points.mean(axis=0)[None], blocks=blocks)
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
    centroids = np.add.reduceat(points, starts, axis=0) / counts[:, None]
    blocks = None
    if uniform:
        shape = (counts.size, int(counts[0]))
        blocks = (points.reshape(shape + (3,)), normals.reshape(shape + (3,)),
                  None if friction is None else friction.reshape(shape))
        points, normals, friction = blocks
    return GroupedContacts(ids=ids, counts=counts, points=split(points),
                           normals=split(normals), friction=split(friction),
                           frame_id=cloud.frame_id, stamp=cloud.stamp, centroids=centroids,
                           blocks=blocks)
