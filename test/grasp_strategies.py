"""Hypothesis strategies that draw random grasps on spheres, ellipsoids and boxes."""

from dataclasses import dataclass

from grasp_quality.core.random_grasps import box_contacts, ellipsoid_contacts
from hypothesis import strategies as st
import numpy as np


@dataclass(frozen=True)
class DrawnGrasp:
    """A random grasp and the parameters to evaluate it with."""

    shape: str
    points: np.ndarray
    normals: np.ndarray
    friction: float
    cone_edges: int

    def __repr__(self) -> str:
        return (f'DrawnGrasp({self.shape}, n={len(self.points)}, mu={self.friction}, '
                f'm={self.cone_edges}, points={self.points.tolist()}, '
                f'normals={self.normals.tolist()})')


def _sample(shape: str, seed: int, count: int):
    rng = np.random.default_rng(seed)
    if shape == 'sphere':
        points, normals = ellipsoid_contacts(rng, count, (1.0, 1.0, 1.0))
    elif shape == 'ellipsoid':
        points, normals = ellipsoid_contacts(rng, count, (2.0, 1.0, 0.7))
    elif shape == 'box':
        points, normals = box_contacts(rng, count, (1.0, 0.7, 0.5))
    elif shape == 'ellipse':
        points, normals = ellipsoid_contacts(rng, count, (1.5, 1.0))
    else:
        points, normals = box_contacts(rng, count, (1.0, 0.6))
    return points[0], normals[0]


@st.composite
def grasps(draw, planar: bool = None, frictionless: bool = None) -> DrawnGrasp:
    """
    Draw a grasp: 3-6 contacts (7-10 for frictionless spatial ones, which need 7).

    Shapes are spheres, ellipsoids and boxes (ellipses and rectangles when planar);
    friction coefficients and cone sizes span the values a planner uses.
    """
    if planar is None:
        planar = draw(st.booleans())
    if frictionless is None:
        frictionless = draw(st.integers(0, 4)) == 0
    shapes = ('ellipse', 'rectangle') if planar else ('sphere', 'ellipsoid', 'box')
    shape = draw(st.sampled_from(shapes))
    low, high = (7, 10) if frictionless and not planar else (3, 6)
    count = draw(st.integers(low, high))
    friction = 0.0 if frictionless else draw(st.sampled_from([0.1, 0.2, 0.4, 0.5, 1.0]))
    cone_edges = draw(st.sampled_from([3, 4, 6, 8, 12, 20]))
    points, normals = _sample(shape, draw(st.integers(0, 2 ** 32 - 1)), count)
    return DrawnGrasp(shape, points, normals, friction, cone_edges)
