"""
Ferrari-Canny epsilon in the compiled engine: the exact test decides, the inner hull measures.

:func:`epsilon_kernel` takes each grasp of a slice to the outcome :func:`.epsilon.epsilon`
gives it, without qhull where it can prove that outcome, from the exact test's decision on
the same grasp (:func:`.kernels.margin_kernel`, whose outcome codes it receives):

* **force closure** (``N t* > MARGIN_TOL``, full rank): epsilon is the distance to the
  nearest facet, from :func:`.inner_hull.nearest_facet_distance`, bracketed from both sides
  to ``NEAREST_FACET_TOL``; epsilon's own rule (``epsilon > MARGIN_TOL * max |w|``) then
  gives the verdict;
* **clearly not force closure** (``N t* < -MARGIN_TOL``): epsilon is 0, but qhull's signed
  radius, the largest distance of the origin beyond a facet, decides whether the reference
  calls the grasp marginal.  The exact test's LP is the dual of Liu's ray shooting from the
  centroid, so its optimal basis names D wrenches whose hyperplane is a facet of the hull
  that the origin lies beyond (:func:`ray_facet_support`): beyond by more than the margin,
  the grasp is not marginal;
* **rank-deficient** or **in equilibrium only**: the exact test's rank (an SVD's), or the
  dimension of the subspace its wrenches balance in, is epsilon's.  The reference tests
  rank(W) first; an equilibrium-only grasp has the origin on the hull's boundary, so its
  radius is 0 and epsilon classifies it by the same test as the exact method (whose
  compiled form :func:`.kernels.equilibrium_dimension` is).

Everything else is NEEDS_REFERENCE, for qhull: the exact test's own undecided grasps, a
decisive distance within ``DECISION_CLEARANCE`` of the margin, wrenches whose centroid
LP is infeasible at full rank (flat for qhull, which names its error), and a search that
could not certify its answer; that includes an epsilon a few times the margin, too small
for the rounding of the facets' offsets (1e-16 of the scale) to be bracketed to
``NEAREST_FACET_TOL`` of it (3 of 100,000 Fig. 3 grasps, epsilon 4e-7 to 7e-7).
"""

import numba
import numpy as np

from .inner_hull import (facet_normal, FOUND, hull_workspace, nearest_facet_distance,
                         WORKSPACE_FULL)
from .kernels import (CLOSURE, cone_edges_into, cone_table, EQUILIBRIUM, moments_about,
                      NEEDS_REFERENCE, NOT_CLOSURE, RANK_DEFICIENT, workspace)
from .qr_rank import fast_rank
from .simplex import OPTIMAL, solve_standard_lp
from .tolerances import DECISION_CLEARANCE, MARGIN_TOL, VISIBLE_TOL

#: Facets of the first inner-hull workspace per wrench, and at least; a search that needs
#: more retries with twice as many.  The search's largest hull on spheroid grasps of 3 to 64
#: contacts and 12 to 256 cone edges held at most 16 facets per wrench (8 contacts x 12
#: edges), and at most 3,900 facets.
FACETS_PER_WRENCH = 16
FACETS_AT_LEAST = 1024
#: ... up to this many per wrench (360 bytes a facet in 6-D: 92 kB a wrench); a search that
#: needs more goes to qhull, whose hull would be larger still.
MOST_FACETS_PER_WRENCH = 256


@numba.njit(cache=True, nogil=True)
def first_capacity(columns):
    """Return the facets of the first inner-hull workspace for grasps of N wrenches."""
    return max(FACETS_AT_LEAST, FACETS_PER_WRENCH * columns)


@numba.njit(cache=True, nogil=True)
def ray_facet_support(matrix, hull_points, scale, lp, target, tableau, basis, x, facet,
                      work, order, normal):
    """
    Return the support of the wrenches along the facet the centroid's ray leaves them by.

    The exact test's LP ``min 1'mu  s.t.  (W - P 1') mu = -P,  mu >= 0`` (P the centroid) is
    the dual of Liu's ``max -P'y  s.t.  (w_j - P)'y <= 1``; its optimal basis names D
    wrenches whose hyperplane has every wrench on its side: a facet of their hull.  When the
    grasp is not force closure the origin lies beyond it.

    Parameters
    ----------
    matrix : (D, N) float64 ndarray
        Wrench matrix W.
    hull_points : (N, D) float64 ndarray
        The same wrenches as rows.
    scale : float
        Their largest absolute entry.
    lp, target, tableau, basis, x
        :func:`.kernels.workspace`'s LP arrays.
    facet, work, order, normal
        Workspace of :func:`.inner_hull.facet_normal`: (1, D) int64, (D, D), (D,) int64,
        (1, D).

    Returns
    -------
    float
        ``max_j a . w_j`` for the facet's unit normal a (away from P): minus the distance
        of the origin beyond the facet's hyperplane; ``inf`` when the LP or the facet
        cannot be used (not optimal, an artificial in the basis, a wrench beyond the
        hyperplane by more than ``VISIBLE_TOL * scale``, a degenerate facet).

    """
    rows, columns = matrix.shape
    for a in range(rows):
        centroid = matrix[a].mean()
        target[a] = -centroid
        for j in range(columns):
            lp[a, j] = matrix[a, j] - centroid
    status, _ = solve_standard_lp(lp, target, tableau, basis, x)
    if status != OPTIMAL:
        return np.inf
    for i in range(rows):
        if basis[i] >= columns:
            return np.inf
        facet[0, i] = basis[i]
    if not facet_normal(hull_points, facet, 0, work, order, normal):
        return np.inf
    away = 0.0
    for a in range(rows):
        away += normal[0, a] * (hull_points[facet[0, 0], a] + target[a])
    sign = 1.0 if away >= 0.0 else -1.0
    lowest = np.inf
    for i in range(rows):
        offset = 0.0
        for a in range(rows):
            offset += sign * normal[0, a] * hull_points[facet[0, i], a]
        lowest = min(lowest, offset)
    support = -np.inf
    for j in range(columns):
        offset = 0.0
        for a in range(rows):
            offset += sign * normal[0, a] * hull_points[j, a]
        support = max(support, offset)
    if support - lowest > VISIBLE_TOL * scale:
        return np.inf
    return support


@numba.njit(cache=True, nogil=True)
def epsilon_kernel(points, normals, friction, cone_edges, origin, radius, columns,
                   margin_code, margin_detail, capacity):
    """
    Decide Ferrari-Canny epsilon on every grasp of a group, after the exact test.

    Parameters
    ----------
    points, normals, friction, cone_edges, origin, radius, columns
        As for :func:`.kernels.margin_kernel`.
    margin_code, margin_detail : (B,) int64 ndarray
        :func:`.kernels.margin_kernel`'s outcome codes and ranks on the same grasps.
    capacity : int
        Facets of the first inner-hull workspace (:func:`first_capacity`); it doubles
        when a search needs more, up to ``MOST_FACETS_PER_WRENCH * N``.

    Returns
    -------
    code : (B,) int64 ndarray
        CLOSURE, NOT_CLOSURE (origin not inside), RANK_DEFICIENT, EQUILIBRIUM or
        NEEDS_REFERENCE (TOO_FEW is the caller's).
    value : (B,) float64 ndarray
        Epsilon (0 unless CLOSURE).
    detail : (B,) int64 ndarray
        rank(W) for RANK_DEFICIENT, the subspace's dimension for EQUILIBRIUM, else 0.

    """
    batch, count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    edges, matrix, lp, contact_of, tableau, basis, x, target = workspace(rows, columns,
                                                                         dimension)
    cosines, sines = cone_table(cone_edges)
    hull_points = np.empty((columns, rows))
    hull = hull_workspace(columns, rows, capacity)
    facet, work = np.empty((1, rows), dtype=np.int64), np.empty((rows, rows))
    order, normal = np.empty(rows, dtype=np.int64), np.empty((1, rows))
    code = np.full(batch, NEEDS_REFERENCE, dtype=np.int64)
    value = np.zeros(batch)
    detail = np.zeros(batch, dtype=np.int64)
    if columns < rows + 1:
        return code, value, detail
    for b in range(batch):
        outcome = margin_code[b]
        if outcome == RANK_DEFICIENT or outcome == EQUILIBRIUM:
            code[b], detail[b] = outcome, margin_detail[b]
            continue
        if outcome != CLOSURE and outcome != NOT_CLOSURE:
            continue
        cone_edges_into(normals[b], friction[b], cone_edges, cosines, sines, edges,
                        contact_of)
        moments_about(points[b], edges, contact_of, origin, radius[b], matrix, -1)
        scale = 0.0
        for a in range(rows):
            for j in range(columns):
                hull_points[j, a] = matrix[a, j]
                scale = max(scale, abs(matrix[a, j]))
        clear = MARGIN_TOL * scale * (1.0 + DECISION_CLEARANCE)
        if outcome == NOT_CLOSURE:
            wrench_rank = fast_rank(matrix)
            if wrench_rank < rows:
                code[b], detail[b] = RANK_DEFICIENT, wrench_rank
            elif ray_facet_support(matrix, hull_points, scale, lp, target, tableau, basis,
                                   x, facet, work, order, normal) < -clear:
                code[b] = NOT_CLOSURE
            continue
        status, distance, _, _ = nearest_facet_distance(hull_points, scale, hull)
        while status == WORKSPACE_FULL and capacity < MOST_FACETS_PER_WRENCH * columns:
            capacity *= 2
            hull = hull_workspace(columns, rows, capacity)
            status, distance, _, _ = nearest_facet_distance(hull_points, scale, hull)
        if status == FOUND and distance > clear:
            code[b], value[b] = CLOSURE, distance
    return code, value, detail
