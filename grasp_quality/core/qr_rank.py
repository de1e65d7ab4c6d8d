"""
Matrix ranks for the compiled kernels: a pivoted QR where its bounds prove the SVD's rank.

Every rank the kernels use is the one :func:`.positive_span.rank` would count from an SVD
(singular values above ``RANK_TOL * max(1, largest)``).  Numba's LAPACK SVD costs several
microseconds on these 6 x k matrices, so :func:`certain_rank` first tries a Householder QR
with column pivoting, whose bounds on the singular values settle most ranks; only what it
cannot prove goes to the SVD.
"""

import numba
import numpy as np

from .tolerances import ALIGNMENT_TOL, RANK_CERTAINTY, RANK_TOL


@numba.njit(cache=True, nogil=True)
def count_nonzero(values):
    """Count singular values above ``RANK_TOL * max(1, largest)``, as positive_span.rank."""
    limit = RANK_TOL * max(1.0, values[0])
    count = 0
    for value in values:
        if value > limit:
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def svd_rank(matrix):
    """Return the SVD rank of a (D, k) matrix, as :func:`count_nonzero` counts it."""
    if matrix.shape[1] == 0:
        return 0
    _, values, _ = np.linalg.svd(matrix, full_matrices=False)
    return count_nonzero(values)


@numba.njit(cache=True, nogil=True)
def span_basis(vectors):
    """Return (U, r): left singular vectors of ``vectors`` (full) and the rank of its span."""
    left, values, _ = np.linalg.svd(vectors)
    return left, count_nonzero(values)


@numba.njit(cache=True, nogil=True)
def certain_rank(matrix, first_row, used, complement):
    """
    Return the SVD rank of ``matrix[first_row:, used]`` where a pivoted QR proves it, else -1.

    Numba's LAPACK SVD costs several microseconds on these 6 x k matrices, most of the
    completion step.  Householder QR with column pivoting, ``S P = Q [R11 R12; 0 R22]``,
    bounds the singular values of S from both sides: ``s_r >= s_min(R11) >= 1 / ||R11^-1||_F``
    and ``s_(r+1) <= ||R22||_F``, and ``|R_00| <= s_max <= ||S||_F``.  The rank r is
    returned only when s_r is above :func:`count_nonzero`'s threshold and s_(r+1) below
    it, each by the factor ``RANK_CERTAINTY``, so the SVD would count exactly r.  When
    r is one short of the row count, ``complement`` receives ``Q e_r``, the unit normal
    of the span; it is returned only when ``s_(r+1) <= ALIGNMENT_TOL * s_r``, which bounds
    its angle to the SVD's normal, and so any change of the decisive quantity, far
    inside MARGIN_TOL.  -1 sends the caller to the SVD.

    Parameters
    ----------
    matrix : (D, N) float64 ndarray
        The rows ``first_row:`` and the columns ``used`` make up S.
    first_row : int
        First row of S.
    used : (N,) bool ndarray
        Columns of S.
    complement : (D - first_row,) float64 ndarray
        Output: the unit normal of S's span, when the rank is one short.

    Returns
    -------
    int
        rank(S), or -1 when not proven.

    """
    rows = matrix.shape[0] - first_row
    width = 0
    for j in range(matrix.shape[1]):
        if used[j]:
            width += 1
    if rows <= 0 or width == 0:
        return -1
    r_factor = np.empty((rows, width))
    total = 0.0
    k = 0
    for j in range(matrix.shape[1]):
        if used[j]:
            for a in range(rows):
                value = matrix[first_row + a, j]
                r_factor[a, k] = value
                total += value * value
            k += 1
    if not np.isfinite(total):
        return -1
    frobenius = np.sqrt(total)
    steps = min(rows, width)
    vectors = np.zeros((rows, steps))
    betas = np.zeros(steps)
    for step in range(steps):
        best, pivot = -1.0, step
        for j in range(step, width):
            norm2 = 0.0
            for a in range(step, rows):
                norm2 += r_factor[a, j] * r_factor[a, j]
            if norm2 > best:
                best, pivot = norm2, j
        if pivot != step:
            for a in range(rows):
                r_factor[a, step], r_factor[a, pivot] = r_factor[a, pivot], r_factor[a, step]
        norm = np.sqrt(best)
        if norm == 0.0:
            break                               # the rest of R is zero; reflectors stay I
        alpha = -norm if r_factor[step, step] >= 0.0 else norm
        for a in range(step, rows):
            vectors[a, step] = r_factor[a, step]
        vectors[step, step] -= alpha
        length2 = 0.0
        for a in range(step, rows):
            length2 += vectors[a, step] * vectors[a, step]
        betas[step] = 2.0 / length2
        r_factor[step, step] = alpha
        for a in range(step + 1, rows):
            r_factor[a, step] = 0.0
        for j in range(step + 1, width):
            dot = 0.0
            for a in range(step, rows):
                dot += vectors[a, step] * r_factor[a, j]
            dot *= betas[step]
            for a in range(step, rows):
                r_factor[a, j] -= dot * vectors[a, step]
    largest = abs(r_factor[0, 0])
    rank = 0
    while rank < steps and abs(r_factor[rank, rank]) > RANK_TOL * max(1.0, largest):
        rank += 1
    if rank == 0:
        return -1
    inverse = np.zeros((rank, rank))        # R11^-1, upper triangular
    inverse_norm2 = 0.0
    for c in range(rank):
        for a in range(c, -1, -1):
            value = 1.0 if a == c else 0.0
            for b in range(a + 1, c + 1):
                value -= r_factor[a, b] * inverse[b, c]
            inverse[a, c] = value / r_factor[a, a]
            inverse_norm2 += inverse[a, c] * inverse[a, c]
    lower = 1.0 / np.sqrt(inverse_norm2)      # <= s_r
    trailing2 = 0.0
    for a in range(rank, rows):
        for j in range(rank, width):
            trailing2 += r_factor[a, j] * r_factor[a, j]
    upper = np.sqrt(trailing2)                # >= s_(r+1)
    if not (lower >= RANK_CERTAINTY * RANK_TOL * max(1.0, frobenius)
            and upper * RANK_CERTAINTY <= RANK_TOL * max(1.0, largest)):
        return -1
    if rank == rows - 1:
        if not upper <= ALIGNMENT_TOL * lower:
            return -1
        complement[:] = 0.0
        complement[rank] = 1.0
        for step in range(steps - 1, -1, -1):   # Q e_r = H_0 H_1 ... e_r
            dot = 0.0
            for a in range(step, rows):
                dot += vectors[a, step] * complement[a]
            dot *= betas[step]
            for a in range(step, rows):
                complement[a] -= dot * vectors[a, step]
    return rank


@numba.njit(cache=True, nogil=True)
def fast_rank(matrix):
    """Numerical rank as :func:`.positive_span.rank`: singular values via QR of W'."""
    rows, columns = matrix.shape
    if columns == 0:
        return 0
    certain = certain_rank(matrix, 0, np.ones(columns, np.bool_), np.empty(rows))
    if certain >= 0:
        return certain
    if columns <= rows:
        return svd_rank(np.ascontiguousarray(matrix))
    _, triangular = np.linalg.qr(np.ascontiguousarray(matrix.T))
    return svd_rank(np.ascontiguousarray(triangular))


@numba.njit(cache=True, nogil=True)
def frobenius(matrix):
    """Return ``||matrix||_F`` of a (D, N) matrix."""
    # Four partial sums, as one sum's additions wait on each other (a third of
    # basis_proves_full_rank's time in the p3 kernel).
    rows, columns = matrix.shape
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
    return np.sqrt((sum0 + sum1) + (sum2 + sum3))


@numba.njit(cache=True, nogil=True)
def basis_inverse_norm(matrix, basis):
    """
    Return ``||B^-1||_F`` of D columns of a (D, N) matrix, or inf where B proves nothing.

    B = ``matrix[:, basis]`` (an LP's final basis; an index >= N is an artificial: inf).
    Any matrix M holding B's columns, or B's columns times signs, or those of a matrix
    ``W P`` with P a projector (``W - c 1'`` is ``W (I - 1 1' / N)``), has
    ``s_D(M) >= s_D(B) >= 1 / ||B^-1||_F``.
    """
    rows, columns = matrix.shape
    for i in range(rows):
        if basis[i] >= columns:
            return np.inf
    # Gauss-Jordan elimination with partial pivoting on [B | I]; the last row holds a copy
    # of the pivot row, as the simplex's pivots do.
    width = 2 * rows
    work = np.empty((rows + 1, width))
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
            return np.inf
        factor = 1.0 / work[pivot, step]
        for k in range(width):
            copy[k] = work[pivot, k] * factor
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
    if not np.isfinite(inverse2):
        return np.inf
    return np.sqrt(inverse2)


@numba.njit(cache=True, nogil=True)
def norm_proves_full_rank(inverse_norm, scale):
    """
    Tell whether a basis with ``||B^-1||_F`` = ``inverse_norm`` proves the SVD rank D.

    True only when ``1 / ||B^-1||_F`` (:func:`basis_inverse_norm`) clears the SVD's threshold
    ``RANK_TOL * max(1, scale)`` (``scale`` at least ``||M||_F``) by the factor
    ``RANK_CERTAINTY`` of :func:`certain_rank` and ten more for the rounding of B^-1 (its
    relative error is below 1e-9 at the condition numbers accepted), so the SVD counts D.
    """
    if not np.isfinite(scale):
        return False
    return 1.0 >= (10.0 * RANK_CERTAINTY * RANK_TOL * max(1.0, scale) * inverse_norm)


@numba.njit(cache=True, nogil=True)
def basis_proves_full_rank(matrix, basis, scale):
    """
    Tell whether D columns of a (D, N) matrix prove the SVD rank D of any matrix holding them.

    :func:`basis_inverse_norm` judged by :func:`norm_proves_full_rank`.  The rank (a QR and
    an SVD) is then not computed, which buys 12 % of p3_grasps_per_s (Prop. 5's completion
    takes 0.8 us a feasible grasp instead of 1.9) and about 20 % of robust_p3_grasps_per_s
    (its exact test's rank).
    """
    return norm_proves_full_rank(basis_inverse_norm(matrix, basis), scale)
