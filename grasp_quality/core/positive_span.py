"""
Linear-algebra helpers: ranks, subspaces and positive spanning in small dimensions.

The central-axis tests reduce force closure to "do these vectors positively span the
space left over once a known subspace is removed?".  Prop. 5 of the paper answers it by
cases on the rank of the torques in the LP solution; :func:`positively_span_quotient`
answers it in general, and the cases of Prop. 5 are its dimensions 0, 1 and >= 2.
"""

from dataclasses import dataclass
import math
import re
from typing import Optional, Tuple

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .codes import Code
from .linprog import solve_lp
from .tolerances import MARGIN_TOL, RANK_TOL


def singular_values(matrix: np.ndarray) -> np.ndarray:
    """Return the singular values of a (D, k) ``matrix``, largest first: (min(D, k),)."""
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
    code : Code
        What decided, as Alg. 1 reports it: P3_SPANS, P3_ONE_SIDED (1-D, all on one
        side), P3_IN_SUBSPACE (nothing left outside the subspace), P3_NOT_INSIDE (the
        origin not strictly inside the hull) or P3_FLAT (qhull found the vectors flat).

    """

    spans: bool
    dimension: int
    value: float
    marginal: bool
    code: Code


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
    flat : int or None
        None when the hull was built; else qhull's error number (``QH6154`` gives 6154), 0
        when there are too few points for a hull.

    """
    count, dimension = points.shape
    if count <= dimension:
        return -np.inf, 0
    try:
        hull = ConvexHull(points)
    except QhullError as error:
        # Symmetric grasps (parallel faces of a box, say) can make qhull merge duplicate
        # ridges and stop with a topology error (QH6271) on a full-dimensional hull; its
        # documented remedy is option Q12.  The input is never jittered or rescaled.
        try:
            hull = ConvexHull(points, qhull_options='Qx Q12')
        except QhullError:
            number = re.search(r'QH(\d+)', str(error))
            return -np.inf, int(number.group(1)) if number else 0
    # Facet equations are n.x + offset <= 0 inside, with unit normals n.
    return float(np.min(-hull.equations[:, -1])), None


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
        return SpanTest(True, 0, np.inf, False, Code.P3_SPANS)
    if scale is None:
        scale = float(np.linalg.norm(vectors, axis=0).max()) if count else 0.0
    if scale == 0.0:
        return SpanTest(False, dimension, 0.0, False, Code.P3_IN_SUBSPACE)
    vectors = np.where(np.abs(vectors) > RANK_TOL * scale, vectors, 0.0)
    if dimension == 1:
        # Zero components lie in the subspace already spanned: they decide nothing.
        components = vectors[0][vectors[0] != 0] / scale
        if components.size == 0:
            return SpanTest(False, 1, 0.0, False, Code.P3_IN_SUBSPACE)
        largest, smallest = float(components.max()), float(components.min())
        if largest > 0 > smallest:
            value = min(largest, -smallest)
        else:
            # All on one side: how far the nearest one is from crossing over.
            value = -min(abs(largest), abs(smallest))
        spans = value > MARGIN_TOL
        code = Code.P3_SPANS if spans else Code.P3_ONE_SIDED
        return SpanTest(spans, 1, value, abs(value) <= MARGIN_TOL, code)
    normalised = vectors / scale
    radius, flat = ball_radius(normalised.T)
    if flat is not None:
        return SpanTest(False, dimension, radius, boundary_is_marginal(normalised),
                        Code.P3_FLAT)
    spans = radius > MARGIN_TOL
    marginal = abs(radius) <= MARGIN_TOL and (spans or boundary_is_marginal(normalised))
    return SpanTest(spans, dimension, radius, marginal,
                    Code.P3_SPANS if spans else Code.P3_NOT_INSIDE)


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


def margin_lp(matrix: np.ndarray):
    """
    Solve the exact test's LP for a wrench matrix.

    Parameters
    ----------
    matrix : (D, N) ndarray
        Wrench matrix W.

    Returns
    -------
    float
        t*, or ``-inf`` when the LP is infeasible, NaN on solver failure.
    LPSolution
        The raw LP outcome.

    """
    dimension, count = matrix.shape
    cost = np.zeros(count + 1)
    cost[-1] = -1.0
    a_eq = np.zeros((dimension + 1, count + 1))
    a_eq[:dimension, :count] = matrix
    a_eq[dimension, :count] = 1.0
    b_eq = np.zeros(dimension + 1)
    b_eq[dimension] = 1.0
    a_ub = np.hstack([-np.eye(count), np.ones((count, 1))])
    solution = solve_lp(cost, a_eq, b_eq, a_ub, np.zeros(count), bounds=(None, None))
    if solution.status == 'optimal':
        return -solution.objective, solution
    if solution.status == 'infeasible':
        return -math.inf, solution
    return math.nan, solution


def lineality_support(matrix: np.ndarray) -> np.ndarray:
    """
    Find the wrenches that take part in some non-negative balancing combination.

    Solves ``max 1's  s.t.  W lambda = 0,  0 <= s <= 1,  s <= lambda`` (lambda >= 0 is
    unbounded above, so every wrench that can carry weight in a balancing combination
    gets ``s_j = 1``).  Their span is the lineality space of the wrench cone.

    Parameters
    ----------
    matrix : (D, N) ndarray
        Wrench matrix W.

    Returns
    -------
    (N,) ndarray of bool
        Membership of each wrench in the lineality space's support.

    """
    dimension, count = matrix.shape
    cost = np.concatenate([np.zeros(count), -np.ones(count)])
    a_eq = np.hstack([matrix, np.zeros((dimension, count))])
    a_ub = np.hstack([-np.eye(count), np.eye(count)])
    bounds = [(0, None)] * count + [(0, 1)] * count
    solution = solve_lp(cost, a_eq, np.zeros(dimension), a_ub, np.zeros(count), bounds)
    if solution.status != 'optimal':
        return np.zeros(count, dtype=bool)
    return solution.x[count:] > 0.5


def robustly_not_closure(matrix: np.ndarray) -> Optional[Tuple[Code, int]]:
    """
    Tell whether a grasp whose margin is ~0 is nonetheless robustly not force closure.

    A margin of zero has two causes: the origin is near the boundary of the wrench hull
    (a marginal grasp), or the wrench cone contains a proper linear subspace L - two
    fingers squeezing each other, say - so the grasp is in equilibrium, t* = 0 exactly,
    but the remaining wrenches, seen modulo L, are far from positively spanning.  Only
    the first is marginal.

    Parameters
    ----------
    matrix : (D, N) ndarray
        Wrench matrix W.

    Returns
    -------
    (Code, int) or None
        Why the grasp is robustly not force closure (EQUILIBRIUM_SPAN or
        EQUILIBRIUM_BALANCE, and the dimension of L), or None if it is marginal.

    """
    support = lineality_support(matrix)
    if not support.any():
        return None
    complement = orthogonal_complement(matrix[:, support])
    if complement.shape[1] == 0:
        return None
    balanced = matrix.shape[0] - complement.shape[1]
    if support.all():
        return Code.EQUILIBRIUM_SPAN, balanced
    projected = complement.T @ matrix[:, ~support]
    scale = float(np.linalg.norm(matrix, axis=0).max())
    quotient_margin, _ = margin_lp(projected / scale)
    if projected.shape[1] * quotient_margin < -MARGIN_TOL:
        return Code.EQUILIBRIUM_BALANCE, balanced
    return None


def boundary_is_marginal(matrix: np.ndarray) -> bool:
    """
    Tell whether the grasp with wrench matrix W lies within tolerance of the boundary.

    Parameters
    ----------
    matrix : (D, N) ndarray
        Wrench matrix W.

    Returns
    -------
    bool
        True when ``|N t*| <= MARGIN_TOL`` and the grasp is not robustly outside force
        closure (see :func:`robustly_not_closure`), or when the LP fails.

    """
    t_star, _ = margin_lp(matrix)
    if math.isnan(t_star):
        return True
    if abs(matrix.shape[1] * t_star) > MARGIN_TOL:
        return False
    return robustly_not_closure(matrix) is None
