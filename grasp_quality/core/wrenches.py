"""
Friction cones and primitive contact wrenches (eq. 2 and eq. 4 of the paper).

Conventions (``docs/conventions.md``): at a contact with inward unit normal z the
tangent frame is ``a = e_x if |z_x| < 0.9 else e_y``, ``x = normalize(a x z)``,
``y = z x x``; cone edge j is ``mu cos(2 pi j / m) x + mu sin(2 pi j / m) y + z`` (not a
unit vector: its z component is 1).  A frictionless contact has the single edge z.  Planar
cones have the two edges ``z + mu t`` and ``z - mu t`` with ``t = (-z_y, z_x)``.

A primitive wrench is ``[v ; (c - o) x v / r]``: force and torque about the torque origin
o, the torque scaled by the object radius r.  Planar wrenches are ``(fx, fy, tau_z)``.
"""

from dataclasses import dataclass

import numpy as np

from .contacts import Grasp


def tangent_frames(normals: np.ndarray) -> np.ndarray:
    """
    Return the fixed contact frames of spatial contacts.

    Parameters
    ----------
    normals : (n, 3) ndarray
        Unit inward normals z.

    Returns
    -------
    (n, 3, 3) ndarray
        Rotations R_i whose columns are x, y, z of each contact frame.

    """
    normals = np.asarray(normals, dtype=np.float64)
    helper = np.zeros_like(normals)
    use_x = np.abs(normals[:, 0]) < 0.9
    helper[use_x, 0] = 1.0
    helper[~use_x, 1] = 1.0
    x_axis = np.cross(helper, normals)
    x_axis /= np.linalg.norm(x_axis, axis=1, keepdims=True)
    y_axis = np.cross(normals, x_axis)
    return np.stack([x_axis, y_axis, normals], axis=2)


def cone_edges(normals: np.ndarray, friction: np.ndarray, cone_edges: int) -> tuple:
    """
    Return the edges of every linearised friction cone.

    Parameters
    ----------
    normals : (n, d) ndarray
        Unit inward normals, d = 2 or 3.
    friction : (n,) ndarray
        Friction coefficients; a contact with 0 gets the single edge z.
    cone_edges : int
        Edges m of a spatial frictional cone (planar frictional cones have 2).

    Returns
    -------
    edges : (N, d) ndarray
        Edge vectors v_ij, contact by contact, j = 0..m-1 within a contact.
    contact_index : (N,) ndarray of int
        The contact each edge belongs to.

    """
    n, dimension = normals.shape
    if dimension == 3:
        angles = 2.0 * np.pi * np.arange(cone_edges) / cone_edges
        frames = tangent_frames(normals)
        # (n, m, 3): mu cos x + mu sin y + z
        local = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        edges = (friction[:, None, None] * (local @ frames[:, :, :2].transpose(0, 2, 1))
                 + normals[:, None, :])
    else:
        tangents = np.stack([-normals[:, 1], normals[:, 0]], axis=1)
        signs = np.array([1.0, -1.0])
        edges = normals[:, None, :] + (friction[:, None, None] * signs[None, :, None]
                                       * tangents[:, None, :])
    per_contact = edges.shape[1]
    frictional = friction > 0
    if frictional.all():
        return (edges.reshape(-1, dimension),
                np.repeat(np.arange(n), per_contact))
    keep = np.zeros((n, per_contact), dtype=bool)
    keep[frictional] = True
    keep[~frictional, 0] = True
    contact_index = np.broadcast_to(np.arange(n)[:, None], keep.shape)[keep]
    return edges[keep], contact_index


def torques(points: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """
    Return the moments of forces applied at points, about the frame origin.

    Parameters
    ----------
    points : (N, d) ndarray
        Application points (already relative to the reference point).
    forces : (N, d) ndarray
        Forces.

    Returns
    -------
    (N, 3) or (N, 1) ndarray
        Spatial moments, or the planar moment about z.

    """
    if points.shape[1] == 3:
        return np.cross(points, forces)
    return (points[:, 0] * forces[:, 1] - points[:, 1] * forces[:, 0])[:, None]


@dataclass(frozen=True)
class WrenchSet:
    """
    Primitive contact wrenches of a grasp.

    Attributes
    ----------
    grasp : Grasp
        The grasp they come from.
    edges : (N, d) ndarray
        Cone edge vectors v_ij.
    contact_index : (N,) ndarray of int
        Contact of each edge.
    matrix : (D, N) ndarray
        Wrench matrix W, one primitive wrench per column, torques about the torque
        origin scaled by 1/r; D = 6 (spatial) or 3 (planar).

    """

    grasp: Grasp
    edges: np.ndarray
    contact_index: np.ndarray
    matrix: np.ndarray

    @property
    def wrench_dimension(self) -> int:
        """Return D, the dimension of wrench space."""
        return self.matrix.shape[0]

    @property
    def count(self) -> int:
        """Return N, the number of primitive wrenches."""
        return self.matrix.shape[1]

    def about_contact(self, k: int) -> np.ndarray:
        """
        Return the wrench matrix with torques about contact k instead of the origin.

        This is the matrix A of LP (11)-(12) with contact k playing c_1; contact k's
        own columns have zero torque.

        Returns
        -------
        (D, N) ndarray
            ``[v_ij ; (c_i - c_k) x v_ij / r]``.

        """
        grasp = self.grasp
        offsets = (grasp.points[self.contact_index] - grasp.points[k]) / grasp.object_radius
        moments = torques(offsets, self.edges)
        moments[self.contact_index == k] = 0.0
        return np.concatenate([self.edges.T, moments.T], axis=0)


def primitive_wrenches(grasp: Grasp) -> WrenchSet:
    """
    Build the primitive wrenches w_ij of eq. (4).

    Parameters
    ----------
    grasp : Grasp
        A validated grasp.

    Returns
    -------
    WrenchSet
        Its wrenches, edges and the contact of each edge.

    """
    edges, contact_index = cone_edges(grasp.normals, grasp.friction, grasp.cone_edges)
    offsets = (grasp.points[contact_index] - grasp.torque_origin) / grasp.object_radius
    matrix = np.concatenate([edges.T, torques(offsets, edges).T], axis=0)
    return WrenchSet(grasp=grasp, edges=edges, contact_index=contact_index, matrix=matrix)
