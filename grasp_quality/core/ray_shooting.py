"""
Liu's ray-shooting force-closure test (the paper's qualitative baseline [13]).

With P the centroid of the primitive wrenches (an interior point of their hull when the
grasp is force closure), the LP::

    z* = max (-P)'y  s.t.  (w_ij - P)'y <= 1

shoots a ray from P through the origin; the origin is strictly inside the hull iff
``z* < 1`` (and W has full rank).  An unbounded LP means the origin is outside.  By LP
duality ``z* = 1 - N t*`` with t* the exact test's margin.
"""

import math

import numpy as np

from .central_axis import too_few_wrenches
from .codes import Code
from .linprog import solve_lp, STATUS_NUMBERS
from .positive_span import rank, robustly_not_closure
from .results import MethodOutcome
from .tolerances import MARGIN_TOL
from .wrenches import WrenchSet


def ray_shooting(wrenches: WrenchSet) -> MethodOutcome:
    """
    Decide force closure by ray shooting.

    Parameters
    ----------
    wrenches : WrenchSet
        The grasp's primitive wrenches.

    Returns
    -------
    MethodOutcome
        ``value`` is z* (``math.inf`` when unbounded); force closure iff rank(W) = D and
        ``1 - z* > MARGIN_TOL``; marginal iff ``|1 - z*| <= MARGIN_TOL``.

    """
    matrix = wrenches.matrix
    centroid = matrix.mean(axis=1)
    solution = solve_lp(centroid, a_ub=(matrix - centroid[:, None]).T,
                        b_ub=np.ones(wrenches.count), bounds=(None, None))
    # y = 0 is always feasible, so HiGHS's "infeasible" (its presolve does not always tell
    # primal from dual infeasibility) can only mean the LP is unbounded.
    if solution.status in ('unbounded', 'infeasible'):
        z_star = math.inf
    elif solution.status == 'optimal':
        z_star = -solution.objective
    else:
        return MethodOutcome(False, math.nan, True, Code.RAY_LP_FAILED,
                             STATUS_NUMBERS[solution.status])
    gap = 1.0 - z_star
    marginal = abs(gap) <= MARGIN_TOL
    if too_few_wrenches(wrenches):
        return MethodOutcome(False, z_star, False, Code.TOO_FEW, wrenches.count)
    wrench_rank = rank(matrix)
    if wrench_rank < wrenches.wrench_dimension:
        return MethodOutcome(False, z_star, False, Code.RANK_DEFICIENT, wrench_rank)
    if z_star == math.inf:
        return MethodOutcome(False, z_star, False, Code.RAY_UNBOUNDED)
    if gap > MARGIN_TOL:
        return MethodOutcome(True, z_star, False, Code.RAY_CLOSURE)
    if marginal:
        robust = robustly_not_closure(matrix)
        if robust:
            return MethodOutcome(False, z_star, False, *robust)
    return MethodOutcome(False, z_star, marginal, Code.RAY_NOT_CLOSURE)
