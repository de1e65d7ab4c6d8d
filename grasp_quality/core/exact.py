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
        return MethodOutcome(False, t_star, True,
                             f'margin LP ended {solution.status}: {solution.message}')
    normalised = wrenches.count * t_star
    marginal = abs(normalised) <= MARGIN_TOL
    wrench_rank = rank(wrenches.matrix)
    trivial = too_few_wrenches(wrenches)
    if trivial:
        return MethodOutcome(False, t_star, False, trivial)
    if wrench_rank < wrenches.wrench_dimension:
        return MethodOutcome(False, t_star, False,
                             f'rank(W) = {wrench_rank} < {wrenches.wrench_dimension}')
    if t_star == -math.inf:
        return MethodOutcome(False, t_star, False,
                             'no null vector of W sums to 1 (wrenches on one side)')
    if normalised > MARGIN_TOL:
        return MethodOutcome(True, t_star, False,
                             f'strictly positive null vector, N t* = {normalised:.6g}')
    reason = f'no strictly positive null vector, N t* = {normalised:.3g}'
    if marginal:
        robust = robustly_not_closure(wrenches.matrix)
        if robust:
            return MethodOutcome(False, t_star, False, robust)
    return MethodOutcome(False, t_star, marginal, reason)
