"""
Linear-algebra helpers: ranks, subspaces and positive spanning in small dimensions.

The central-axis tests reduce force closure to "do these vectors positively span the
space left over once a known subspace is removed?".  Prop. 5 of the paper answers it by
cases on the rank of the torques in the LP solution; :func:`positively_span_quotient`
answers it in general, and the cases of Prop. 5 are its dimensions 0, 1 and >= 2.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .tolerances import MARGIN_TOL, RANK_TOL


def singular_values(matrix: np.ndarray) -> np.ndarray:
    """Return the singular values of ``matrix``, largest first."""
    if matrix.size == 0:
        return np.zeros(0)
    return np.linalg.svd(matrix, compute_uv=False)


def rank(matrix: np.ndarray) -> int:
    """
    Return the numerical rank of ``matrix``.

    Singular values below ``RANK_TOL * max(1, s_max)`` count as zero.
    """
    values = singular_values(matrix)
    if values.size == 0:
        return 0
    return int(np.count_nonzero(values > RANK_TOL * max(1.0, values[0])))


def orthogonal_complement(vectors: np.ndarray) -> np.ndarray:
    """
    Return an orthonormal basis of the complement of the span of ``vectors``.

    Parameters
    ----------
    vectors : (D, k) ndarray
        Columns spanning a subspace U of R^D.

    Returns
    -------
    (D, D - dim U) ndarray
        Orthonormal columns spanning U's orthogonal complement.

    """
    dimension = vectors.shape[0]
    if vectors.shape[1] == 0:
        return np.eye(dimension)
    left, values, _ = np.linalg.svd(vectors, full_matrices=True)
    span_rank = int(np.count_nonzero(values > RANK_TOL * max(1.0, values[0])))
    return left[:, span_rank:]


@dataclass(frozen=True)
class SpanTest:
    """
    Outcome of a positive-spanning test.

    Attributes
    ----------
    spans : bool
        Whether the vectors positively span the space (beyond tolerance).
    dimension : int
        Dimension of the space tested (0 means trivially spanned).
    value : float
        The decisive quantity, normalised by the vectors' scale: in 1-D the smaller of
        the largest positive and largest negative component; in >= 2-D the radius of the
        largest origin-centred ball in their convex hull (m_ball); negative or zero when
        they do not span.
    marginal : bool
        ``|value| <= MARGIN_TOL``.
    reason : str
        Human explanation.

    """

    spans: bool
    dimension: int
    value: float
    marginal: bool
    reason: str


def ball_radius(points: np.ndarray) -> tuple:
    """
    Return the radius of the largest origin-centred ball inside ``conv(points)``.

    Parameters
    ----------
    points : (N, k) ndarray
        Points in R^k, k >= 2.

    Returns
    -------
    radius : float
        Signed distance from the origin to the nearest facet (negative when the origin is
        outside the hull); ``-inf`` when qhull cannot build a full-dimensional hull.
    reason : str
        Empty, or why the hull could not be built.

    """
    count, dimension = points.shape
    if count <= dimension:
        return -np.inf, f'{count} points cannot enclose the origin in R^{dimension}'
    try:
        hull = ConvexHull(points)
    except QhullError as error:
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else 'error'
        return -np.inf, f'qhull found the wrenches flat ({first_line})'
    # Facet equations are n.x + offset <= 0 inside, with unit normals n.
    return float(np.min(-hull.equations[:, -1])), ''


def positively_span(vectors: np.ndarray, scale: Optional[float] = None) -> SpanTest:
    """
    Test whether vectors positively span the space they live in.

    Parameters
    ----------
    vectors : (k, N) ndarray
        N vectors of R^k as columns.
    scale : float, optional
        Length that normalises the decisive quantity; the largest vector norm by default.
        Components below ``RANK_TOL * scale`` are treated as zero.

    Returns
    -------
    SpanTest
        The verdict, with the decisive quantity divided by ``scale``.

    """
    dimension, count = vectors.shape
    if dimension == 0:
        return SpanTest(True, 0, np.inf, False, 'nothing left to span')
    if scale is None:
        scale = float(np.linalg.norm(vectors, axis=0).max()) if count else 0.0
    if scale == 0.0:
        return SpanTest(False, dimension, 0.0, True, 'all vectors vanish')
    vectors = np.where(np.abs(vectors) > RANK_TOL * scale, vectors, 0.0)
    if dimension == 1:
        components = vectors[0] / scale
        value = float(min(components.max(), -components.min()))
        spans = value > MARGIN_TOL
        reason = ('both signs present' if spans
                  else 'all components on one side of the plane')
        return SpanTest(spans, 1, value, abs(value) <= MARGIN_TOL, reason)
    radius, why = ball_radius((vectors / scale).T)
    if why:
        return SpanTest(False, dimension, radius, False, why)
    spans = radius > MARGIN_TOL
    reason = (f'm_ball = {radius:.6g} > 0' if spans
              else f'origin not strictly inside the hull (m_ball = {radius:.3g})')
    return SpanTest(spans, dimension, radius, abs(radius) <= MARGIN_TOL, reason)


def positively_span_quotient(vectors: np.ndarray, subspace: np.ndarray) -> SpanTest:
    """
    Test whether vectors positively span R^D modulo a subspace already in their cone.

    If the cone generated by ``vectors`` contains the linear subspace U spanned by
    ``subspace``, the cone is all of R^D iff the projections of the vectors onto U's
    orthogonal complement positively span that complement.

    Parameters
    ----------
    vectors : (D, N) ndarray
        Generators of the cone.
    subspace : (D, k) ndarray
        Vectors spanning U (must lie in the cone, as a linear subspace).

    Returns
    -------
    SpanTest
        Tested in the complement, whose dimension is ``SpanTest.dimension``.

    """
    complement = orthogonal_complement(subspace)
    scale = float(np.linalg.norm(vectors, axis=0).max()) if vectors.size else 0.0
    return positively_span(complement.T @ vectors, scale)
