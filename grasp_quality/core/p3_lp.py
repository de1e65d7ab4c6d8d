"""
LP (11) of the p3 kernel: :mod:`.simplex`'s tableau method, laid out for speed.

The iterates are :func:`.simplex.solve_standard_lp`'s, operation for operation, so the
status, the basis, x and the objective are the same bits (the tests compare them):
the same pivots in the same order, each entry updated by the same expression.  What
differs is the layout:

* the artificial columns are not stored.  They never enter (pricing stops at column N),
  the pivots out of phase 1 and phase 2's reduced costs read real columns only, and each
  tableau entry is updated independently of the others, so dropping them changes no
  other entry;
* each pivot first copies the scaled pivot row to a row of its own, the tableau's last:
  updating the other rows from a row they might alias kept the compiler from vectorising
  the update (LP (11) of ``p3_grasps_per_s``: 2.0 -> 1.4 us).
"""

import numba
import numpy as np

from .simplex import DEGENERATE_RUN, INFEASIBLE, ITERATION_LIMIT, OPTIMAL, UNBOUNDED
from .tolerances import (FEASIBILITY_TOL, PIVOT_TOL, RANK_CERTAINTY, RANK_TOL,
                         REDUCED_COST_TOL)


@numba.njit(cache=True, nogil=True)
def p3_tableau(rows, columns):
    """Return the workspace of :func:`solve_p3_lp` for a (D, N) matrix."""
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
    """Pivot until optimal; return a status (:func:`.simplex._iterate`'s rules)."""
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
def solve_p3_lp(matrix, target, tableau, basis, solution):
    """
    Solve ``min 1'x  s.t.  matrix x = target,  x >= 0`` as :func:`.simplex.solve_standard_lp`.

    Parameters
    ----------
    matrix : (D, N) float64 ndarray
        Constraint matrix A.
    target : (D,) float64 ndarray
        Right-hand side b.
    tableau : (D + 2, N + 1) float64 ndarray
        Workspace (:func:`p3_tableau`), overwritten.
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


@numba.njit(cache=True, nogil=True)
def basis_spans(matrix, basis, span, work):
    """
    Return True when the final basis proves that ``matrix[:, span]`` has full row rank.

    A basis of real columns, all in ``span``, is a nonsingular D x D submatrix B of
    S = ``matrix[:, span]``, so ``s_D(S) >= s_D(B) >= 1 / ||B^-1||_F``.  True only when that
    bound clears the SVD's threshold ``RANK_TOL * max(1, ||S||_F)`` by the factor
    ``RANK_CERTAINTY`` of :func:`.qr_rank.certain_rank` and ten more for the rounding of
    B^-1 (its relative error is below ``1e-9`` at the condition numbers accepted), so the
    SVD's rank is D, as :func:`.qr_rank.certain_rank` would return or decline.  Prop. 5's
    completion then needs no QR of S: 1.9 -> 0.8 us a feasible grasp, the p3 kernel
    2.2 -> 1.97 us a grasp (``p3_grasps_per_s``; nine bases in ten qualify).

    Parameters
    ----------
    matrix : (D, N) float64 ndarray
        LP (11)'s matrix A.
    basis : (D,) int64 ndarray
        The final basis of :func:`solve_p3_lp` (indices >= N are artificials).
    span : (N,) bool ndarray
        The columns of S.
    work : (D + 1, 2 D) float64 ndarray
        Workspace, overwritten.

    Returns
    -------
    bool

    """
    rows, columns = matrix.shape
    for i in range(rows):
        if basis[i] >= columns or not span[basis[i]]:
            return False
    # ||A||_F >= ||S||_F: a threshold at least the SVD's.  Four partial sums, as one sum's
    # additions wait on each other (a third of this function's time).
    sum0 = sum1 = sum2 = sum3 = 0.0
    quads = columns // 4 * 4
    for a in range(rows):
        line = matrix[a]
        for j in range(0, quads, 4):
            sum0 += line[j] * line[j]
            sum1 += line[j + 1] * line[j + 1]
            sum2 += line[j + 2] * line[j + 2]
            sum3 += line[j + 3] * line[j + 3]
        for j in range(quads, columns):
            sum0 += line[j] * line[j]
    total = (sum0 + sum1) + (sum2 + sum3)
    # Gauss-Jordan elimination with partial pivoting on [B | I]; the last row holds a copy
    # of the pivot row, as in _pivot.
    width = 2 * rows
    for a in range(rows):
        for i in range(rows):
            work[a, i] = matrix[a, basis[i]]
            work[a, rows + i] = 1.0 if a == i else 0.0
    copy = work[rows]
    for step in range(rows):
        pivot, size = step, abs(work[step, step])
        for a in range(step + 1, rows):
            if abs(work[a, step]) > size:
                pivot, size = a, abs(work[a, step])
        if not size > 0.0:
            return False
        scale = 1.0 / work[pivot, step]
        for k in range(width):
            copy[k] = work[pivot, k] * scale
        for k in range(width):
            work[pivot, k] = work[step, k]
            work[step, k] = copy[k]
        for a in range(rows):
            if a != step:
                factor = work[a, step]
                for k in range(width):
                    work[a, k] -= factor * copy[k]
    inverse2 = 0.0
    for a in range(rows):
        for k in range(rows, width):
            inverse2 += work[a, k] * work[a, k]
    if not (np.isfinite(inverse2) and np.isfinite(total)):
        return False
    return 1.0 >= (10.0 * RANK_CERTAINTY * RANK_TOL * max(1.0, np.sqrt(total))
                   * np.sqrt(inverse2))
