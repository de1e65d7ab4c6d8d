"""
Ferrari-Canny epsilon from qhull: the paper's convex-hull baseline.

epsilon is the radius of the largest origin-centred ball inside the convex hull of the
primitive wrenches (the L1 grasp wrench space), from the facet equations of
``scipy.spatial.ConvexHull``.  A hull qhull cannot build (flat, rank-deficient input) is
the answer "not force closure", reported with qhull's error number, never an exception; the
input is not jittered.
"""

from .central_axis import too_few_wrenches
from .codes import Code
from .positive_span import ball_radius, boundary_is_marginal, rank, robustly_not_closure
from .results import MethodOutcome
from .tolerances import MARGIN_TOL
from .wrenches import WrenchSet


def epsilon(wrenches: WrenchSet) -> MethodOutcome:
    """
    Compute Ferrari-Canny epsilon.

    Parameters
    ----------
    wrenches : WrenchSet
        The grasp's primitive wrenches.

    Returns
    -------
    MethodOutcome
        ``value`` is epsilon (0.0 when not force closure); force closure iff epsilon
        exceeds ``MARGIN_TOL`` times the wrenches' largest absolute entry.

    """
    if too_few_wrenches(wrenches):
        return MethodOutcome(False, 0.0, False, Code.TOO_FEW, wrenches.count)
    matrix = wrenches.matrix
    wrench_rank = rank(matrix)
    if wrench_rank < wrenches.wrench_dimension:
        return MethodOutcome(False, 0.0, False, Code.EPSILON_RANK_FLAT, wrench_rank)
    radius, flat = ball_radius(matrix.T)
    if flat is not None:
        # Full rank yet qhull found the input flat: the exact margin tells whether the
        # grasp is near the boundary or the wrenches are simply all on one side.
        return MethodOutcome(False, 0.0, boundary_is_marginal(matrix),
                             Code.EPSILON_QHULL_FLAT, flat)
    scale = float(abs(matrix).max())
    tolerance = MARGIN_TOL * scale
    if radius > tolerance:
        return MethodOutcome(True, radius, False, Code.EPSILON_CLOSURE)
    marginal = abs(radius) <= tolerance
    if marginal:
        robust = robustly_not_closure(matrix)
        if robust:
            return MethodOutcome(False, 0.0, False, *robust)
    return MethodOutcome(False, 0.0, marginal, Code.EPSILON_NOT_INSIDE)
