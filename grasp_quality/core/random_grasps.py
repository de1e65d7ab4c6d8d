"""
Random contact sets on simple analytic objects, for tests and benchmarks.

Every sampler takes a ``numpy.random.Generator`` and returns contact points with their
*outward* unit normals, so results are reproducible from a seed.  The paper's Fig. 3 data
set is :func:`spheroid_grasps` with semi-axes (2, 1, 1) and 4 contacts.
"""

from typing import Tuple

import numpy as np


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


def ellipsoid_contacts(rng: np.random.Generator, count: int, semi_axes=(2.0, 1.0, 1.0),
                       batch: int = 1) -> Tuple[np.ndarray, np.ndarray]:
    """
    Sample contacts on an ellipsoid (a sphere when the semi-axes are equal).

    Directions are uniform on the unit sphere, mapped onto the surface.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    count : int
        Contacts per grasp n.
    semi_axes : sequence of 3 float, or of 2 for an ellipse
        Semi-axes of the ellipsoid (planar ellipse when two are given).
    batch : int
        Number of grasps B.

    Returns
    -------
    points : (B, n, d) ndarray
    normals : (B, n, d) ndarray
        Outward unit normals.

    """
    axes = np.asarray(semi_axes, dtype=np.float64)
    directions = _unit(rng.standard_normal((batch, count, axes.size)))
    points = directions * axes
    normals = _unit(points / axes ** 2)
    return points, normals


def spheroid_grasps(rng: np.random.Generator, batch: int, count: int = 4
                    ) -> Tuple[np.ndarray, np.ndarray]:
    """Sample the paper's Fig. 3 grasps on the spheroid of semi-axes 2, 1, 1: (B, n, 3) twice."""
    return ellipsoid_contacts(rng, count, (2.0, 1.0, 1.0), batch)


def box_contacts(rng: np.random.Generator, count: int, half_extents=(1.0, 0.7, 0.5),
                 batch: int = 1) -> Tuple[np.ndarray, np.ndarray]:
    """
    Sample contacts on the faces of an axis-aligned box centred at the origin.

    Faces are chosen with probability proportional to their area; points are uniform on
    the chosen face.  Two half-extents give a planar rectangle.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    count : int
        Contacts per grasp n.
    half_extents : sequence of 3 (or 2) float
        Half side lengths.
    batch : int
        Number of grasps B.

    Returns
    -------
    points : (B, n, d) ndarray
    normals : (B, n, d) ndarray
        Outward unit face normals.

    """
    half = np.asarray(half_extents, dtype=np.float64)
    dimension = half.size
    areas = np.array([np.prod(np.delete(half, axis)) for axis in range(dimension)])
    axis = rng.choice(dimension, size=(batch, count), p=areas / areas.sum())
    sign = rng.choice([-1.0, 1.0], size=(batch, count))
    points = rng.uniform(-1.0, 1.0, size=(batch, count, dimension)) * half
    normals = np.zeros_like(points)
    rows, cols = np.indices((batch, count))
    points[rows, cols, axis] = sign * half[axis]
    normals[rows, cols, axis] = sign
    return points, normals
