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

import numpy as np

from .central_axis import too_few_wrenches
from .linprog import solve_lp
from .positive_span import rank
from .results import MethodOutcome
from .tolerances import MARGIN_TOL
from .wrenches import WrenchSet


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
    return MethodOutcome(False, t_star, marginal,
                         f'no strictly positive null vector, N t* = {normalised:.3g}')
