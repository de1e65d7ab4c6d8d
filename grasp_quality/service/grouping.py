"""A contact cloud split into grasps by grasp id."""

from dataclasses import dataclass
from functools import cached_property
from typing import List, Optional, Tuple

import numpy as np

from .contact_cloud import ContactCloud

__all__ = ['GroupedContacts', 'group_contacts']


@dataclass(frozen=True)
class GroupedContacts:
    """
    The contacts of a cloud sorted into grasps, in increasing grasp id order.

    Within a grasp, contacts keep their order in the cloud.  The contacts are held as three
    sorted arrays; the per-grasp lists are views into them, made when first read (a query of
    250,000 grasps that are all evaluated as one block never makes them).

    Attributes
    ----------
    ids : (G,) ndarray of int64
        Sorted unique grasp ids.
    counts : (G,) ndarray of int64
        Contacts per grasp.
    sorted_points, sorted_normals : (P, 3) ndarray of float64
        The contacts, grasp after grasp.
    sorted_friction : (P,) ndarray of float64 or None
        Their friction, None when the cloud had none.
    frame_id : str
        The object frame.
    stamp : tuple of int
        ``(sec, nanosec)`` of the query.
    points, normals : list of (n_g, 3) ndarray
        Each grasp's contacts (views).
    friction : list of (n_g,) ndarray, or None
        Each grasp's friction.
    centroids : (G, 3) ndarray of float64
        Each grasp's mean contact point (where the answer draws it).

    """

    ids: np.ndarray
    counts: np.ndarray
    sorted_points: np.ndarray
    sorted_normals: np.ndarray
    sorted_friction: Optional[np.ndarray]
    frame_id: str
    stamp: Tuple[int, int]

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    @cached_property
    def uniform(self) -> bool:
        """Whether every grasp has the same number of contacts."""
        return bool(self.counts.size) and bool(np.all(self.counts == self.counts[0]))

    def _split(self, array: Optional[np.ndarray]) -> Optional[List[np.ndarray]]:
        if array is None:
            return None
        bounds = np.concatenate([[0], np.cumsum(self.counts)]).tolist()
        return [array[a:b] for a, b in zip(bounds[:-1], bounds[1:])]

    @cached_property
    def points(self) -> List[np.ndarray]:
        return self._split(self.sorted_points)

    @cached_property
    def normals(self) -> List[np.ndarray]:
        return self._split(self.sorted_normals)

    @cached_property
    def friction(self) -> Optional[List[np.ndarray]]:
        return self._split(self.sorted_friction)

    @cached_property
    def centroids(self) -> np.ndarray:
        if self.uniform:
            # einsum, not mean(axis=1): numpy reduces a short middle axis element by element
            # (1,000 grasps of 4 contacts: 32 against 154 us), and the sums are the same bits.
            return np.einsum('gnc->gc', self.stacked()[0]) / self.counts[0]
        starts = np.concatenate([[0], np.cumsum(self.counts)[:-1]])
        return np.add.reduceat(self.sorted_points, starts, axis=0) / self.counts[:, None]

    @cached_property
    def mixed_friction(self) -> np.ndarray:
        """(G,) bool: grasps with frictionless and frictional contacts (the reference's)."""
        mu = self.sorted_friction
        if mu is None or not mu.size:
            return np.zeros(len(self), dtype=bool)
        starts = np.concatenate([[0], np.cumsum(self.counts)[:-1]])
        frictionless = np.add.reduceat((mu == 0.0).astype(np.int64), starts)
        return (frictionless > 0) & (frictionless < self.counts)

    def stacked(self) -> Optional[Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]]:
        """
        Return the grasps as (B, n, 3) arrays when they all have n contacts.

        Returns
        -------
        tuple or None
            ``(points, normals, friction)`` with shapes (B, n, 3), (B, n, 3) and (B, n)
            (friction None when the cloud had none), views of the sorted arrays; None when
            the grasps differ in size.

        """
        if not self.uniform:
            return None
        shape = (len(self), int(self.counts[0]))
        mu = self.sorted_friction
        return (self.sorted_points.reshape(shape + (3,)),
                self.sorted_normals.reshape(shape + (3,)),
                None if mu is None else mu.reshape(shape))

    def first(self, count: int) -> 'GroupedContacts':
        """Return the first ``count`` grasps (the markers draw those)."""
        contacts = int(self.counts[:count].sum())
        mu = self.sorted_friction
        return GroupedContacts(self.ids[:count], self.counts[:count],
                               self.sorted_points[:contacts], self.sorted_normals[:contacts],
                               None if mu is None else mu[:contacts], self.frame_id,
                               self.stamp)


def _stable_order(ids: np.ndarray) -> np.ndarray:
    """
    Return the stable argsort (P,) of (P,) int64 grasp ids.

    When it cannot overflow, the ids are combined with the positions into one unique key
    (``(id - min) * P + position``), whose plain argsort is the stable order and is
    several times faster than a stable sort of int64.
    """
    low = int(ids.min())
    if (int(ids.max()) - low + 1) * ids.size < 2 ** 62:
        return np.argsort((ids - low) * ids.size + np.arange(ids.size))
    return np.argsort(ids, kind='stable')


def group_contacts(cloud: ContactCloud) -> GroupedContacts:
    """
    Sort a contact cloud into grasps by grasp id.

    A stable argsort by id keeps each grasp's contacts in cloud order (skipped when the ids
    are already sorted, as a client writes them).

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
    ids = cloud.grasp_ids
    if not cloud.has_grasp_ids or ids.size == 0 or ids.min() == ids.max():
        # One grasp (the usual single query), or none: nothing to sort.
        grasps = min(ids.size, 1)
        return GroupedContacts(ids[:grasps].copy(), np.full(grasps, ids.size), cloud.points,
                               cloud.normals, cloud.friction, cloud.frame_id, cloud.stamp)
    if np.all(ids[1:] >= ids[:-1]):
        order = None
    else:
        order = _stable_order(ids)
        ids = ids[order]
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    counts = np.diff(np.r_[starts, ids.size]).astype(np.int64)

    def ordered(array: Optional[np.ndarray]) -> Optional[np.ndarray]:
        if array is None or order is None:
            return array
        return np.take(array, order, axis=0)

    return GroupedContacts(ids[starts].astype(np.int64), counts, ordered(cloud.points),
                           ordered(cloud.normals), ordered(cloud.friction), cloud.frame_id,
                           cloud.stamp)
