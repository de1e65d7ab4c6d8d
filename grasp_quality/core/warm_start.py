"""
Warm starts of :mod:`.simplex`'s LPs from a basis of a nearby LP, with certificates.

The perturbed samples of one grasp (:mod:`.robust_kernel`) and the friction trials of one
grasp (:mod:`.min_friction`) solve sequences of LPs ``min 1'x, A x = b, x >= 0`` whose
optimal bases rarely change from one to the next.  :func:`warm_solve` starts from such a
basis: it factors the basis matrix (LU, partial pivoting), checks that the basic values
are feasible and prices the columns; at most ``max_pivots`` revised primal simplex pivots
(Dantzig's rule) follow, each on a fresh factorisation.  It answers only what it certifies:

* phase 2 (``phase_one`` False, a basis of real columns): OPTIMAL when the basis is primal
  feasible and no reduced cost is below ``-REDUCED_COST_TOL``, the cold solver's own
  optimality test, so ``1'x*`` is the cold solver's optimum to rounding;
* phase 1 (artificial columns ``N + i`` allowed, as the cold solver's phase 1 leaves them):
  INFEASIBLE when the phase-1 optimum, bounded from below by the basis's duals (scaled to
  be dual feasible), exceeds ``CERTAIN_INFEASIBILITY * FEASIBILITY_TOL``: the cold solver's
  phase-1 value cannot be lower, so it finds the LP infeasible too.

Anything else (a singular or primal infeasible start, the pivot cap, an unbounded ray) is
FAILED, and the caller solves the LP cold; that is how the answers stay the cold solver's.
"""

import numba
import numpy as np

from .simplex import INFEASIBLE, OPTIMAL
from .tolerances import (FEASIBILITY_TOL, PIVOT_TOL,
                         REDUCED_COST_TOL)

#: The warm start proved nothing: solve cold.
FAILED = -1
#: How far beyond the cold solver's threshold a phase-1 optimum must lie to be certain.
CERTAIN_INFEASIBILITY = 1e3
#: Basic values down to ``-PRIMAL_SLACK * max(1, |b|_inf)`` count as 0 (degenerate).
PRIMAL_SLACK = 1e-12


@numba.njit(cache=True, nogil=True)
def warm_workspace(rows, columns):
    """
    Return a warm start's state for LPs of D = ``rows`` and N = ``columns``.

    Returns
    -------
    basis : (D,) int64 ndarray
        The basis to start from (a column j < N, or ``N + i`` for the artificial of row i);
        on return the final one.
    lu : (D, D) float64 ndarray
        The LU factors of the basis matrix B (:func:`factor_basis`).
    values : (D,) float64 ndarray
        Basic values ``B^-1 b``.
    duals : (D,) float64 ndarray
        ``y = B^-T c_B``.
    column, scratch : (D,) float64 ndarray
        Scratch: ``B^-1 a_q``.
    order : (D,) int64 ndarray
        The LU's row permutation.

    """
    return (np.zeros(rows, dtype=np.int64), np.empty((rows, rows)), np.empty(rows),
            np.empty(rows), np.empty(rows), np.empty(rows), np.empty(rows, dtype=np.int64))


@numba.njit(cache=True, nogil=True)
def factor_basis(matrix, target, basis, lu, order):
    """
    LU-factor the basis matrix ``B`` (partial pivoting) into ``lu``; False if it is singular.

    Column k of B is column ``basis[k]`` of ``[A | S]`` (S: the artificials, signed as b).
    ``order`` receives the row permutation: ``B[order] = L U``.
    """
    rows = basis.shape[0]
    columns = matrix.shape[1]
    for k in range(rows):
        j = basis[k]
        if j < columns:
            for a in range(rows):
                lu[a, k] = matrix[a, j]
        else:
            for a in range(rows):
                lu[a, k] = 0.0
            lu[j - columns, k] = 1.0 if target[j - columns] >= 0.0 else -1.0
    return factor_in_place(lu, order)


@numba.njit(cache=True, nogil=True)
def factor_in_place(lu, order):
    """LU-factor the square matrix in ``lu`` in place (partial pivoting); False if singular."""
    rows = lu.shape[0]
    for a in range(rows):
        order[a] = a
    for k in range(rows):
        p = k
        largest = abs(lu[k, k])
        for i in range(k + 1, rows):
            if abs(lu[i, k]) > largest:
                largest = abs(lu[i, k])
                p = i
        if not largest > PIVOT_TOL:
            return False
        if p != k:
            order[k], order[p] = order[p], order[k]
            for a in range(rows):
                lu[k, a], lu[p, a] = lu[p, a], lu[k, a]
        scale = 1.0 / lu[k, k]
        for i in range(k + 1, rows):
            factor = lu[i, k] * scale
            lu[i, k] = factor
            for a in range(k + 1, rows):
                lu[i, a] -= factor * lu[k, a]
    return True


@numba.njit(cache=True, nogil=True)
def solve_basis(lu, order, right, out):
    """``out = B^-1 right``."""
    rows = out.shape[0]
    for i in range(rows):
        total = right[order[i]]
        for a in range(i):
            total -= lu[i, a] * out[a]
        out[i] = total
    for i in range(rows - 1, -1, -1):
        total = out[i]
        for a in range(i + 1, rows):
            total -= lu[i, a] * out[a]
        out[i] = total / lu[i, i]


@numba.njit(cache=True, nogil=True)
def _solve_transposed(lu, order, right, scratch, out):
    """``out = B^-T right``."""
    rows = out.shape[0]
    for i in range(rows):                       # U' v = right
        total = right[i]
        for a in range(i):
            total -= lu[a, i] * scratch[a]
        scratch[i] = total / lu[i, i]
    for i in range(rows - 1, -1, -1):           # L' w = v, then undo the permutation
        total = scratch[i]
        for a in range(i + 1, rows):
            total -= lu[a, i] * scratch[a]
        scratch[i] = total
    for i in range(rows):
        out[order[i]] = scratch[i]


@numba.njit(cache=True, nogil=True)
def warm_solve(matrix, target, phase_one, max_pivots, work):
    """
    Solve ``min c'x, A x = b, x >= 0`` from the basis in ``work``, where it certifies.

    Parameters
    ----------
    matrix : (D, N) float64 ndarray
        A.
    target : (D,) float64 ndarray
        b.
    phase_one : bool
        Minimise the artificials' sum (the cold solver's phase 1) instead of ``1'x``.
    max_pivots : int
        Pivots allowed before giving up.
    work : tuple
        :func:`warm_workspace`'s arrays, the start basis in ``work[0]``.

    Returns
    -------
    status : int
        OPTIMAL (phase 2), INFEASIBLE (phase 1) or FAILED.
    objective : float
        ``1'x*`` when OPTIMAL.
    pivots : int
        Pivots taken.

    """
    basis, lu, values, duals, column, scratch, order = work
    rows, columns = matrix.shape
    scale = 1.0
    for a in range(rows):
        scale = max(scale, abs(target[a]))
    for k in range(rows):
        if basis[k] >= columns and not phase_one:
            return FAILED, np.inf, 0
    pivots = 0
    while True:
        if not factor_basis(matrix, target, basis, lu, order):
            return FAILED, np.inf, pivots
        solve_basis(lu, order, target, values)
        for k in range(rows):
            if not values[k] >= -PRIMAL_SLACK * scale:
                return FAILED, np.inf, pivots
        for k in range(rows):
            column[k] = 1.0 if (basis[k] >= columns) == phase_one else 0.0
        _solve_transposed(lu, order, column, scratch, duals)
        cost = 0.0 if phase_one else 1.0
        least = -REDUCED_COST_TOL
        entering = -1
        for j in range(columns):
            reduced = cost
            for a in range(rows):
                reduced -= duals[a] * matrix[a, j]
            if reduced < least:
                least = reduced
                entering = j
        if entering < 0:
            objective = 0.0
            for k in range(rows):
                if (basis[k] >= columns) == phase_one:
                    objective += max(values[k], 0.0)
            if not phase_one:
                return OPTIMAL, objective, pivots
            # y / t is dual feasible for the phase-1 LP (S_i y_i <= 1), so the phase-1
            # optimum is at least b'y / t = objective / t.
            bound = 1.0
            for a in range(rows):
                sign = 1.0 if target[a] >= 0.0 else -1.0
                bound = max(bound, sign * duals[a])
            if objective / bound > CERTAIN_INFEASIBILITY * FEASIBILITY_TOL * scale:
                return INFEASIBLE, np.inf, pivots
            return FAILED, np.inf, pivots
        if pivots == max_pivots:
            return FAILED, np.inf, pivots
        for a in range(rows):
            scratch[a] = matrix[a, entering]
        solve_basis(lu, order, scratch, column)
        leaving = -1
        ratio = np.inf
        for k in range(rows):
            if column[k] > PIVOT_TOL:
                candidate = max(values[k], 0.0) / column[k]
                if candidate < ratio:
                    ratio = candidate
                    leaving = k
        if leaving < 0:
            return FAILED, np.inf, pivots
        basis[leaving] = entering
        pivots += 1
