"""
The exact force-closure test (Trinkle's positive null vector LP), the ground truth.

A grasp is force closure iff ``rank(W) = D`` and W has a strictly positive null vector.
The LP::

    t* = max t  s.t.  W lambda = 0,  1' lambda = 1,  lambda >= t

measures how strictly positive the best null vector can be: ``N t*`` is 1 when the
uniform combination balances (the best case) and <= 0 when no strictly positive
null vector exists.  ``t* = -inf`` when no null vector sums to one at all.
"""

import math

from .central_axis import too_few_wrenches
from .codes import Code
from .linprog import STATUS_NUMBERS
from .positive_span import margin_lp, rank, robustly_not_closure
from .results import MethodOutcome
from .tolerances import MARGIN_TOL
from .wrenches import WrenchSet


def exact(wrenches: WrenchSet) -> MethodOutcome:
    """
    Decide force closure exactly.

    Parameters
    ----------
    wrenches : WrenchSet
        The grasp's primitive wrenches.

    Returns
    -------
    MethodOutcome
        ``value`` is t*; force closure iff ``rank(W) = D`` and ``N t* > MARGIN_TOL``;
        marginal iff ``|N t*| <= MARGIN_TOL``.

    """
    t_star, solution = margin_lp(wrenches.matrix)
    if math.isnan(t_star):
        return MethodOutcome(False, t_star, True, Code.MARGIN_LP_FAILED,
                             STATUS_NUMBERS[solution.status])
    count = wrenches.count
    normalised = count * t_star
    marginal = abs(normalised) <= MARGIN_TOL
    wrench_rank = rank(wrenches.matrix)
    if too_few_wrenches(wrenches):
        return MethodOutcome(False, t_star, False, Code.TOO_FEW, count)
    if wrench_rank < wrenches.wrench_dimension:
        return MethodOutcome(False, t_star, False, Code.RANK_DEFICIENT, wrench_rank)
    if t_star == -math.inf:
        return MethodOutcome(False, t_star, False, Code.NO_NULL_VECTOR)
    if normalised > MARGIN_TOL:
        return MethodOutcome(True, t_star, False, Code.EXACT_CLOSURE, count)
    if marginal:
        robust = robustly_not_closure(wrenches.matrix)
        if robust:
            return MethodOutcome(False, t_star, False, *robust)
    return MethodOutcome(False, t_star, marginal, Code.EXACT_NOT_CLOSURE, count)
