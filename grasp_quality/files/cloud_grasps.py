"""
A contact file's grasps as a contacts cloud carries them.

``grasp-quality send``, the regression bag and the tests send contact files to the node; this
is the one place that decides which of a file's grasps a ``sensor_msgs/PointCloud2`` of
contacts can carry, and how.
"""

from typing import List, NamedTuple, Optional, Tuple

import numpy as np

from .contact_file import ContactFile, GraspSpec
from ..core.contacts import inward_sign

__all__ = ['CloudGrasps', 'cloud_grasps']


class CloudGrasps(NamedTuple):
    """
    The grasps of a contact file that a contacts cloud carries (:func:`cloud_grasps`).

    Attributes
    ----------
    positions : list of int
        Each carried grasp's position in :attr:`ContactFile.grasps`.
    points, normals : list of (n, 3) ndarray of float64
        Its contact points and outward normals.
    friction : list of (n,) ndarray of float64
        Its friction coefficient per contact.
    skipped : list of (int, str)
        The position of each other grasp, and why a cloud cannot carry it.

    """

    positions: List[int]
    points: List[np.ndarray]
    normals: List[np.ndarray]
    friction: List[np.ndarray]
    skipped: List[Tuple[int, str]]


def cloud_grasps(contact_file: ContactFile) -> CloudGrasps:
    """
    Return the grasps of a contact file as a contacts cloud carries them.

    The normals of an inward file are negated (exactly, a sign flip); each grasp's friction,
    or the file's, is given to each of its contacts.  A grasp read with an error, without
    contacts or not in 3-D is skipped, with the reason.

    Parameters
    ----------
    contact_file : ContactFile
        As :func:`~.contact_file.load_contact_file` read it.

    Returns
    -------
    CloudGrasps

    """
    carried = CloudGrasps([], [], [], [], [])
    sign = -inward_sign(contact_file.normals)        # to outward
    for position, spec in enumerate(contact_file.grasps):
        problem = _problem(spec)
        if problem is not None:
            carried.skipped.append((position, problem))
            continue
        carried.positions.append(position)
        carried.points.append(spec.points)
        carried.normals.append(sign * spec.normals)
        mu = contact_file.friction if spec.friction is None else spec.friction
        carried.friction.append(np.full(spec.points.shape[0], float(mu)))
    return carried


def _problem(spec: GraspSpec) -> Optional[str]:
    """Say why a grasp cannot go into a contacts cloud, or return None if it can."""
    if spec.error is not None:
        return f'cannot be sent: {spec.error}'
    if spec.points.shape[0] == 0:
        return 'has no contacts: a PointCloud2 cannot carry an empty grasp'
    if spec.points.shape[1] == 2 and spec.normals.shape[1] == 2:
        return ('is planar (2-D contacts): skipped, the node evaluates spatial contacts '
                'only (grasp-quality evaluate handles planar grasps)')
    if spec.points.shape[1] != 3 or spec.normals.shape[1] != 3:
        return (f'has {spec.points.shape[1]}-D points and {spec.normals.shape[1]}-D '
                'normals: a contacts cloud needs 3-D points and normals')
    return None
