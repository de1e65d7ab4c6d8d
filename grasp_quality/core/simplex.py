"""
A compiled dense simplex for the many tiny LPs of grasp analysis.

Every LP the batched engine solves has the standard form::

    min 1'x  s.t.  A x = b,  x >= 0,      A: (D, N), D <= 6, N = n m

(LP (11) of the central-axis tests, and the exact test after the substitution
``mu = lambda - t 1``, see :mod:`.batched`).  Each is so small that
``scipy.optimize.linprog`` spends almost all of its ~1 ms in set-up; this kernel solves
one in a few microseconds with a two-phase tableau method:

* phase 1 minimises the sum of D artificial variables (rows are sign-flipped so that
  ``b >= 0``); a phase-1 optimum above ``FEASIBILITY_TOL`` means infeasible;
* artificials still basic at zero are pivoted out where possible; a row where that is
  impossible is redundant (rank-deficient A) and is left alone, its artificial barred
  from re-entering;
* phase 2 minimises ``1'x``.

Pricing is Dantzig's (most negative reduced cost); after ``DEGENERATE_RUN`` consecutive
degenerate pivots the kernel switches to Bland's rule (smallest entering index, ties in
the ratio test broken by the smallest basic index), which cannot cycle.  An iteration
cap turns a pathological LP into status ``ITERATION_LIMIT``; the batched engine then
hands that grasp to the reference scipy path.

The tableau's layout is for speed (p3_grasps_per_s: LP (11) takes 1.4 us instead of 2.0):

* the artificial columns are not stored.  They never enter (pricing stops at column N), the
  pivots out of phase 1 and phase 2's reduced costs read real columns only, and each entry
  is updated independently of the others, so dropping them changes no other entry;
* each pivot first copies the scaled pivot row to a row of its own, the tableau's last:
  updating the other rows from a row they might alias kept the compiler from vectorising
  the update.
"""

import numba
import numpy as np

from .tolerances import (FEASIBILITY_TOL, PIVOT_TOL, REDUCED_COST_TOL)

OPTIMAL, INFEASIBLE, UNBOUNDED, ITERATION_LIMIT = 0, 2, 3, 1

#: Consecutive degenerate pivots after which Bland's rule takes over.
DEGENERATE_RUN = 8


@numba.njit(cache=True, nogil=True)
def tableau_workspace(rows, columns):
    """Return the ``tableau`` workspace of :func:`solve_standard_lp` for a (D, N) matrix."""
    return np.empty((rows + 2, columns + 1))


@numba.njit(cache=True, nogil=True)
def _pivot(tableau, basis, row, column):
    rows = tableau.shape[0] - 1          # the last row is the pivot row's copy
    width = tableau.shape[1]
    scale = 1.0 / tableau[row, column]
    copy = tableau[rows]
    for j in range(width):
        value = tableau[row, j] * scale
        tableau[row, j] = value
        copy[j] = value
    tableau[row, column] = 1.0
    copy[column] = 1.0
    for i in range(rows):
        if i != row:
            factor = tableau[i, column]
            if factor != 0.0:
                for j in range(width):
                    tableau[i, j] -= factor * copy[j]
                tableau[i, column] = 0.0
    basis[row] = column


@numba.njit(cache=True, nogil=True)
def _iterate(tableau, basis, columns, max_iterations):
    """Pivot until optimal; return a status."""
    rows = tableau.shape[0] - 2
    rhs = columns
    costs = tableau[rows]
    degenerate = 0
    for _ in range(max_iterations):
        bland = degenerate >= DEGENERATE_RUN
        entering = -1
        best = -REDUCED_COST_TOL
        for j in range(columns):
            reduced = costs[j]
            if reduced < best:
                entering = j
                if bland:
                    break
                best = reduced
        if entering < 0:
            return OPTIMAL
        leaving = -1
        ratio = np.inf
        for i in range(rows):
            coefficient = tableau[i, entering]
            if coefficient > PIVOT_TOL:
                candidate = tableau[i, rhs] / coefficient
                if candidate < ratio - 1e-12 or (
                        candidate <= ratio + 1e-12 and leaving >= 0
                        and basis[i] < basis[leaving]):
                    ratio = candidate
                    leaving = i
        if leaving < 0:
            return UNBOUNDED
        degenerate = degenerate + 1 if ratio <= 1e-12 else 0
        _pivot(tableau, basis, leaving, entering)
    return ITERATION_LIMIT


@numba.njit(cache=True, nogil=True)
def solve_standard_lp(matrix, target, tableau, basis, solution):
    """
    Solve ``min 1'x  s.t.  matrix x = target,  x >= 0``.

    Parameters
    ----------
    matrix : (D, N) float64 ndarray
        Constraint matrix A.
    target : (D,) float64 ndarray
        Right-hand side b.
    tableau : (D + 2, N + 1) float64 ndarray
        Workspace (:func:`tableau_workspace`), overwritten.
    basis : (D,) int64 ndarray
        Workspace, overwritten: the final basis (indices >= N are artificials).
    solution : (N,) float64 ndarray
        Output: the optimal x (zeros unless the status is OPTIMAL).

    Returns
    -------
    status : int
        OPTIMAL, INFEASIBLE, UNBOUNDED or ITERATION_LIMIT.
    objective : float
        ``1'x*`` when OPTIMAL, else inf.

    """
    rows, columns = matrix.shape
    rhs = columns
    costs = tableau[rows]
    costs[:] = 0.0          # the constraint rows are written whole, the last is scratch
    for i in range(rows):
        sign = 1.0 if target[i] >= 0.0 else -1.0
        line = tableau[i]
        for j in range(columns):
            line[j] = sign * matrix[i, j]
        line[rhs] = sign * target[i]
        basis[i] = columns + i
        # Phase-1 reduced costs: minus the column sums of the original columns.
        for j in range(columns + 1):
            costs[j] -= line[j]
    max_iterations = 50 * (columns + rows)
    status = _iterate(tableau, basis, columns, max_iterations)
    solution[:] = 0.0
    if status != OPTIMAL:
        return status, np.inf
    scale = 1.0
    for i in range(rows):
        scale = max(scale, abs(target[i]))
    if -costs[rhs] > FEASIBILITY_TOL * scale:
        return INFEASIBLE, np.inf
    # Pivot artificials out of the basis where a real column can replace them.
    for i in range(rows):
        if basis[i] >= columns:
            best = -1
            size = PIVOT_TOL
            for j in range(columns):
                if abs(tableau[i, j]) > size:
                    size = abs(tableau[i, j])
                    best = j
            if best >= 0:
                _pivot(tableau, basis, i, best)
    # Phase 2: reduced costs of min 1'x for the current basis.
    width = tableau.shape[1]
    for j in range(width):
        costs[j] = 1.0 if j < columns else 0.0
    for i in range(rows):
        if basis[i] < columns:
            line = tableau[i]
            for j in range(width):
                costs[j] -= line[j]
    status = _iterate(tableau, basis, columns, max_iterations)
    if status != OPTIMAL:
        return status, np.inf
    objective = 0.0
    for i in range(rows):
        if basis[i] < columns:
            value = max(tableau[i, rhs], 0.0)
            solution[basis[i]] = value
            objective += value
    return OPTIMAL, objective
