"""
The central-axis force-closure tests: Alg. 1 (Q_P3) and Alg. 2 (Q_P4).

Both solve LP (11)-(12): with contact k playing c_1, find the cheapest non-negative
combination of cone edges that is a pure force ``-z_k`` through ``c_k``::

    min 1'x  s.t.  [v_ij ; (c_i - c_k) x v_ij / r] x = [-z_k ; 0],  x >= 0.

Why the completion steps are exact
----------------------------------
If LP_k is feasible, the columns of its support together with contact k's own edges
(which sum to ``m z_k``, a pure force through ``c_k``) have a strictly positive null
combination, so their cone is the linear subspace U_k they span, and U_k lies inside the
grasp's wrench cone C.  Hence C = R^D iff the projections of all wrenches onto the
orthogonal complement of U_k positively span it.

* Alg. 1 (Prop. 3 and 5): for spatial frictional grasps U_1 contains every pure force
  through c_1 plus the span of the support torques M, so the complement has dimension
  ``3 - rank(M)``: rank 3 means force closure; rank 2 means the other torques must give
  moments of both signs about the plane's normal N_P; rank < 2 is decided by m_ball, the
  largest ball in the projected torques' hull.  The same projection also decides
  frictionless and planar grasps, where the paper's rank rule alone would not.
* Alg. 2 (Prop. 4): if every LP_k is feasible, every contact's edges lie in some U_k, so
  C is the linear span of all wrenches, and the grasp is force closure iff
  ``rank(W) = D`` (for spatial frictional grasps: iff three contacts are not collinear).
"""

import math

import numpy as np

from .codes import Code
from .linprog import solve_lp, STATUS_NUMBERS
from .positive_span import positively_span_quotient, rank
from .results import MethodOutcome
from .tolerances import SUPPORT_TOL
from .wrenches import WrenchSet


def too_few_wrenches(wrenches: WrenchSet) -> bool:
    """
    Tell whether a grasp is trivially not force closure (:data:`~.codes.Code.TOO_FEW`).

    Positively spanning R^D needs at least D + 1 vectors.
    """
    return wrenches.count < wrenches.wrench_dimension + 1


def central_axis_lp(wrenches: WrenchSet, k: int):
    """
    Solve LP (11)-(12) with contact k as the reference contact.

    Parameters
    ----------
    wrenches : WrenchSet
        The grasp's primitive wrenches.
    k : int
        Index of the reference contact (c_1 in the paper).

    Returns
    -------
    matrix : (D, N) ndarray
        The LP matrix A (torques about c_k).
    solution : LPSolution
        The LP outcome.

    """
    grasp = wrenches.grasp
    matrix = wrenches.about_contact(k)
    target = np.zeros(wrenches.wrench_dimension)
    target[:grasp.dimension] = -grasp.normals[k]
    return matrix, solve_lp(np.ones(wrenches.count), matrix, target)


def _not_closure(code: int, detail: int = 0, marginal: bool = False) -> MethodOutcome:
    return MethodOutcome(False, math.inf, marginal, code, detail)


def p3(wrenches: WrenchSet, reference: int = 0) -> MethodOutcome:
    """
    Run Alg. 1: one LP at a reference contact, then Prop. 5 on its solution's torques.

    Parameters
    ----------
    wrenches : WrenchSet
        The grasp's primitive wrenches.
    reference : int
        The contact playing c_1 (the first by default).

    Returns
    -------
    MethodOutcome
        ``value`` is Q_P3 = 1'x* for a force-closure grasp, ``math.inf`` otherwise.

    """
    if too_few_wrenches(wrenches):
        return _not_closure(Code.TOO_FEW, wrenches.count)
    matrix, solution = central_axis_lp(wrenches, reference)
    if solution.status == 'infeasible':
        return _not_closure(Code.P3_LP_INFEASIBLE, reference)
    if solution.status != 'optimal':
        return _not_closure(Code.P3_LP_FAILED, STATUS_NUMBERS[solution.status], marginal=True)
    x = solution.x
    support = x > SUPPORT_TOL * max(float(x.max()), 1.0)
    dimension = wrenches.grasp.dimension
    torque_rank = rank(matrix[dimension:, support])
    span = (support | (wrenches.contact_index == reference))
    test = positively_span_quotient(matrix, matrix[:, span])
    if not test.spans:
        return _not_closure(test.code, torque_rank, test.marginal)
    return MethodOutcome(True, solution.objective, test.marginal, Code.P3_SPANS, torque_rank)


def p4(wrenches: WrenchSet) -> MethodOutcome:
    """
    Run Alg. 2: LP (11) at every contact in turn.

    Parameters
    ----------
    wrenches : WrenchSet
        The grasp's primitive wrenches.

    Returns
    -------
    MethodOutcome
        ``value`` is Q_P4 = sum_k 1'x_k* / n for a force-closure grasp, ``math.inf``
        otherwise.

    """
    if too_few_wrenches(wrenches):
        return _not_closure(Code.TOO_FEW, wrenches.count)
    total = 0.0
    n = wrenches.grasp.n_contacts
    for k in range(n):
        _, solution = central_axis_lp(wrenches, k)
        if solution.status == 'infeasible':
            return _not_closure(Code.P4_LP_INFEASIBLE, k)
        if solution.status != 'optimal':
            return _not_closure(Code.P4_LP_FAILED, k, marginal=True)
        total += solution.objective
    wrench_rank = rank(wrenches.matrix)
    if wrench_rank < wrenches.wrench_dimension:
        return _not_closure(Code.P4_RANK_DEFICIENT, wrench_rank)
    return MethodOutcome(True, total / n, False, Code.P4_CLOSURE, wrench_rank)
