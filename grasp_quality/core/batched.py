"""
The batched engine: thousands of grasps per call, same verdicts as the reference path.

For a group of grasps with the same shape (B, n, d) and the same cone layout, one
compiled loop per method builds each grasp's wrenches (the formulas of
:mod:`.wrenches`), solves its LPs with the simplex of :mod:`.simplex` and takes the
decisions that follow, with no numpy temporaries per grasp.  Each method reduces to
the standard form ``min 1'x, A x = b, x >= 0``:

* **p3 / p4**: LP (11) as it stands, ``A = [v ; (c_i - c_k) x v / r]``, ``b = [-z_k ; 0]``.
* **exact / ray_shooting**: substituting ``mu = lambda - t 1`` in Trinkle's LP gives
  ``min 1'mu  s.t.  (W - P 1') mu = -P,  mu >= 0`` with P the wrench centroid; its
  optimum is Liu's z* (it is the dual of the ray-shooting LP) and ``t* = (1 - z*) / N``.
  So the two methods share one LP here; the reference path solves each in its own form,
  and the tests check both against each other.

The decisions after the LPs (Prop. 5's completion for p3, the rank test for p4 and the
exact test) are compiled too.  Whatever the engine cannot decide cheaply and safely is
marked for the reference path, grasp by grasp: a decisive quantity within MARGIN_TOL of
the boundary (the reference classifies marginal grasps with extra LPs), Prop. 5's
m_ball case (a qhull hull), an LP that hit the iteration cap, and contacts mixing
frictional and frictionless cones.  Epsilon always takes the reference path (qhull).
"""

import numba
import numpy as np

from .simplex import INFEASIBLE, OPTIMAL, solve_standard_lp
from .tolerances import ALIGNMENT_TOL, MARGIN_TOL, RANK_CERTAINTY, RANK_TOL, SUPPORT_TOL

#: Outcome codes of the compiled decisions; the reference path redoes NEEDS_REFERENCE.
(NOT_CLOSURE, CLOSURE, NEEDS_REFERENCE, LP_INFEASIBLE, RANK_DEFICIENT, ONE_SIDED,
 IN_SUBSPACE, TOO_FEW, EQUILIBRIUM) = range(9)


@numba.njit(cache=True, nogil=True)
def _count_nonzero(values):
    """Count singular values above ``RANK_TOL * max(1, largest)``, as positive_span.rank."""
    limit = RANK_TOL * max(1.0, values[0])
    count = 0
    for value in values:
        if value > limit:
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def _rank(matrix):
    if matrix.shape[1] == 0:
        return 0
    _, values, _ = np.linalg.svd(matrix, full_matrices=False)
    return _count_nonzero(values)


@numba.njit(cache=True, nogil=True)
def _span_basis(vectors):
    """Return (U, r): left singular vectors of ``vectors`` (full) and the rank of its span."""
    left, values, _ = np.linalg.svd(vectors)
    return left, _count_nonzero(values)


@numba.njit(cache=True, nogil=True)
def _grasp_wrenches(points, normals, friction, cone_edges, origin, radius, edges, matrix,
                    contact_of):
    """Fill one grasp's cone edges (N, d) and wrench matrix W (D, N), as wrenches.py."""
    count, dimension = points.shape
    column = 0
    for i in range(count):
        z = normals[i]
        mu = friction[i]
        if dimension == 3:
            if mu == 0.0:
                per_contact = 1
            else:
                per_contact = cone_edges
            if abs(z[0]) < 0.9:
                ax, ay, az = 1.0, 0.0, 0.0
            else:
                ax, ay, az = 0.0, 1.0, 0.0
            # x = normalize(a x z), y = z x x
            xx = ay * z[2] - az * z[1]
            xy = az * z[0] - ax * z[2]
            xz = ax * z[1] - ay * z[0]
            length = np.sqrt(xx * xx + xy * xy + xz * xz)
            xx, xy, xz = xx / length, xy / length, xz / length
            yx = z[1] * xz - z[2] * xy
            yy = z[2] * xx - z[0] * xz
            yz = z[0] * xy - z[1] * xx
            for j in range(per_contact):
                if mu == 0.0:
                    c, s = 0.0, 0.0
                else:
                    angle = 2.0 * np.pi * j / cone_edges
                    c, s = mu * np.cos(angle), mu * np.sin(angle)
                edges[column, 0] = c * xx + s * yx + z[0]
                edges[column, 1] = c * xy + s * yy + z[1]
                edges[column, 2] = c * xz + s * yz + z[2]
                contact_of[column] = i
                column += 1
        else:
            per_contact = 1 if mu == 0.0 else 2
            for j in range(per_contact):
                sign = 1.0 if j == 0 else -1.0
                edges[column, 0] = z[0] - sign * mu * z[1]
                edges[column, 1] = z[1] + sign * mu * z[0]
                contact_of[column] = i
                column += 1
    _moments_about(points, edges, contact_of, origin, radius, matrix, -1)


@numba.njit(cache=True, nogil=True)
def _moments_about(points, edges, contact_of, reference, radius, matrix, skip):
    """Fill ``matrix = [v ; (c - reference) x v / r]``; columns of contact ``skip`` get 0."""
    columns, dimension = edges.shape
    for j in range(columns):
        i = contact_of[j]
        for a in range(dimension):
            matrix[a, j] = edges[j, a]
        if i == skip:
            for a in range(dimension, matrix.shape[0]):
                matrix[a, j] = 0.0
            continue
        if dimension == 3:
            dx = (points[i, 0] - reference[0]) / radius
            dy = (points[i, 1] - reference[1]) / radius
            dz = (points[i, 2] - reference[2]) / radius
            matrix[3, j] = dy * edges[j, 2] - dz * edges[j, 1]
            matrix[4, j] = dz * edges[j, 0] - dx * edges[j, 2]
            matrix[5, j] = dx * edges[j, 1] - dy * edges[j, 0]
        else:
            dx = (points[i, 0] - reference[0]) / radius
            dy = (points[i, 1] - reference[1]) / radius
            matrix[2, j] = dx * edges[j, 1] - dy * edges[j, 0]


@numba.njit(cache=True, nogil=True)
def _certain_rank(matrix, first_row, used, complement):
    """
    Return the SVD rank of ``matrix[first_row:, used]`` where a pivoted QR proves it, else -1.

    Numba's LAPACK SVD costs several microseconds on these 6 x k matrices, most of the
    completion step.  Householder QR with column pivoting, ``S P = Q [R11 R12; 0 R22]``,
    bounds the singular values of S from both sides: ``s_r >= s_min(R11) >= 1 / ||R11^-1||_F``
    and ``s_(r+1) <= ||R22||_F``, and ``|R_00| <= s_max <= ||S||_F``.  The rank r is
    returned only when s_r is above :func:`_count_nonzero`'s threshold and s_(r+1) below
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
def _fast_rank(matrix):
    """Numerical rank as :func:`.positive_span.rank`: singular values via QR of W'."""
    rows, columns = matrix.shape
    if columns == 0:
        return 0
    certain = _certain_rank(matrix, 0, np.ones(columns, np.bool_), np.empty(rows))
    if certain >= 0:
        return certain
    if columns <= rows:
        return _rank(np.ascontiguousarray(matrix))
    _, triangular = np.linalg.qr(np.ascontiguousarray(matrix.T))
    return _rank(np.ascontiguousarray(triangular))


@numba.njit(cache=True, nogil=True)
def _complete(matrix, x, reference, contact_of, force_rows, frictional):
    """Prop. 5 on one solved LP (11); return (code, rank(M))."""
    rows, columns = matrix.shape
    limit = SUPPORT_TOL * max(x.max(), 1.0)
    span = np.empty(columns, dtype=np.bool_)
    support = np.empty(columns, dtype=np.bool_)
    count = 0
    for j in range(columns):
        support[j] = x[j] > limit
        span[j] = support[j] or contact_of[j] == reference
        if span[j]:
            count += 1
    if frictional:
        torque_rank = -1       # known once span_rank is
    else:
        torque_rank = _fast_rank(np.ascontiguousarray(matrix[force_rows:][:, support]))
    normal = np.empty(rows)
    span_rank = _certain_rank(matrix, 0, span, normal)
    if span_rank < 0:
        spanned = np.empty((rows, count))
        k = 0
        for j in range(columns):
            if span[j]:
                spanned[:, k] = matrix[:, j]
                k += 1
        left, span_rank = _span_basis(spanned)
        if span_rank < rows:
            normal[:] = left[:, span_rank]
    if frictional:
        # The reference contact's edges span every force: U = F + span(support torques).
        torque_rank = span_rank - force_rows
    remaining = rows - span_rank
    if remaining == 0:
        return CLOSURE, torque_rank
    if remaining > 1:
        return NEEDS_REFERENCE, torque_rank      # m_ball: a qhull hull
    scale = 0.0
    for j in range(columns):
        total = 0.0
        for a in range(rows):
            total += matrix[a, j] ** 2
        scale = max(scale, np.sqrt(total))
    largest, smallest, seen = -np.inf, np.inf, False
    for j in range(columns):
        moment = 0.0
        for a in range(rows):
            moment += normal[a] * matrix[a, j]
        if abs(moment) > RANK_TOL * scale:
            seen = True
            largest = max(largest, moment / scale)
            smallest = min(smallest, moment / scale)
    if not seen:
        return IN_SUBSPACE, torque_rank
    if largest > 0.0 > smallest:
        value = min(largest, -smallest)
    else:
        value = -min(abs(largest), abs(smallest))
    if abs(value) <= MARGIN_TOL:
        return NEEDS_REFERENCE, torque_rank
    if value > 0:
        return CLOSURE, torque_rank
    return ONE_SIDED, torque_rank


@numba.njit(cache=True, nogil=True)
def _workspace(rows, columns, dimension):
    return (np.empty((columns, dimension)), np.empty((rows, columns)),
            np.empty((rows, columns)), np.empty(columns, dtype=np.int64),
            np.empty((rows + 1, columns + rows + 1)), np.empty(rows, dtype=np.int64),
            np.empty(columns), np.empty(rows))


@numba.njit(cache=True, nogil=True)
def p3_kernel(points, normals, friction, cone_edges, origin, radius, columns):
    """
    Run Alg. 1 (contact 0 as c_1) on every grasp of a group.

    Parameters
    ----------
    points, normals : (B, n, d) float64 ndarray
        Contact points and unit inward normals.
    friction : (B, n) float64 ndarray
        Friction, all positive or all zero within the group.
    cone_edges : int
        Edges of a spatial frictional cone.
    origin : (d,) float64 ndarray
        Torque origin.
    radius : (B,) float64 ndarray
        Torque scale of each grasp.
    columns : int
        N, the number of primitive wrenches of each grasp.

    Returns
    -------
    code, value, torque_rank : (B,) ndarrays
        Outcome code, Q_P3 (inf unless CLOSURE) and rank(M).

    """
    batch, count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    edges, matrix, lp, contact_of, tableau, basis, x, target = _workspace(rows, columns,
                                                                          dimension)
    code = np.empty(batch, dtype=np.int64)
    value = np.full(batch, np.inf)
    torque_rank = np.zeros(batch, dtype=np.int64)
    for b in range(batch):
        _grasp_wrenches(points[b], normals[b], friction[b], cone_edges, origin, radius[b],
                        edges, matrix, contact_of)
        _moments_about(points[b], edges, contact_of, points[b, 0], radius[b], lp, 0)
        target[:] = 0.0
        for a in range(dimension):
            target[a] = -normals[b, 0, a]
        status, objective = solve_standard_lp(lp, target, tableau, basis, x)
        if status == INFEASIBLE:
            code[b] = LP_INFEASIBLE
            continue
        if status != OPTIMAL:
            code[b] = NEEDS_REFERENCE
            continue
        code[b], torque_rank[b] = _complete(lp, x, 0, contact_of, dimension,
                                            friction[b, 0] > 0.0)
        if code[b] == CLOSURE:
            value[b] = objective
    return code, value, torque_rank


@numba.njit(cache=True, nogil=True)
def p4_kernel(points, normals, friction, cone_edges, origin, radius, columns):
    """
    Run Alg. 2 on every grasp of a group: LP (11) at each contact, then rank(W) = D.

    Parameters are those of :func:`p3_kernel`.

    Returns
    -------
    code, value, detail : (B,) ndarrays
        Outcome code, Q_P4 (inf unless CLOSURE), and the infeasible contact or rank(W).

    """
    batch, count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    edges, matrix, lp, contact_of, tableau, basis, x, target = _workspace(rows, columns,
                                                                          dimension)
    code = np.full(batch, CLOSURE, dtype=np.int64)
    value = np.full(batch, np.inf)
    detail = np.zeros(batch, dtype=np.int64)
    for b in range(batch):
        _grasp_wrenches(points[b], normals[b], friction[b], cone_edges, origin, radius[b],
                        edges, matrix, contact_of)
        total = 0.0
        for k in range(count):
            _moments_about(points[b], edges, contact_of, points[b, k], radius[b], lp, k)
            target[:] = 0.0
            for a in range(dimension):
                target[a] = -normals[b, k, a]
            status, objective = solve_standard_lp(lp, target, tableau, basis, x)
            if status == INFEASIBLE:
                code[b] = LP_INFEASIBLE
                detail[b] = k
                break
            if status != OPTIMAL:
                code[b] = NEEDS_REFERENCE
                break
            total += objective
        if code[b] != CLOSURE:
            continue
        detail[b] = _fast_rank(matrix)
        if detail[b] < rows:
            code[b] = RANK_DEFICIENT
        else:
            value[b] = total / count
    return code, value, detail


@numba.njit(cache=True, nogil=True)
def _equilibrium_dimension(matrix, lp, tableau, basis, x, target):
    """
    Classify a grasp whose exact margin is ~0, as :func:`.positive_span.robustly_not_closure`.

    Wrench j lies in the cone's lineality space L iff ``W x = -w_j, x >= 0`` is feasible,
    and then so does every wrench in the support of x.  If the other wrenches, projected
    off L, lie strictly on one side (their own margin below ``-MARGIN_TOL``), the grasp is
    robustly in equilibrium only: return dim L.  Otherwise it is marginal: return -1.
    """
    rows, columns = matrix.shape
    member = np.zeros(columns, dtype=np.int64)   # 0 unknown, 1 in L, -1 not in L
    for j in range(columns):
        if member[j] != 0:
            continue
        for a in range(rows):
            target[a] = -matrix[a, j]
        status, _ = solve_standard_lp(matrix, target, tableau, basis, x)
        if status == OPTIMAL:
            member[j] = 1
            limit = SUPPORT_TOL * max(x.max(), 1.0)
            for k in range(columns):
                if x[k] > limit:
                    member[k] = 1
        elif status == INFEASIBLE:
            member[j] = -1
        else:
            return -1
    inside = 0
    for j in range(columns):
        if member[j] == 1:
            inside += 1
    if inside == 0 or inside == columns:
        return -1
    spanned = np.empty((rows, inside))
    others = np.empty((rows, columns - inside))
    p, q = 0, 0
    scale = 0.0
    for j in range(columns):
        scale = max(scale, np.sqrt((matrix[:, j] ** 2).sum()))
        if member[j] == 1:
            spanned[:, p] = matrix[:, j]
            p += 1
        else:
            others[:, q] = matrix[:, j]
            q += 1
    left, span_rank = _span_basis(spanned)
    if span_rank == rows:
        return -1
    projected = (np.ascontiguousarray(left[:, span_rank:].T) @ others) / scale
    reduced_rows, reduced_columns = projected.shape
    centred = np.empty((reduced_rows, reduced_columns))
    centre = np.empty(reduced_rows)
    for a in range(reduced_rows):
        mean = projected[a].mean()
        centre[a] = -mean
        for j in range(reduced_columns):
            centred[a, j] = projected[a, j] - mean
    status, objective = solve_standard_lp(
        centred, centre, np.empty((reduced_rows + 1, reduced_columns + reduced_rows + 1)),
        np.empty(reduced_rows, dtype=np.int64), np.empty(reduced_columns))
    if status == INFEASIBLE or (status == OPTIMAL and 1.0 - objective < -MARGIN_TOL):
        return span_rank
    return -1


@numba.njit(cache=True, nogil=True)
def margin_kernel(points, normals, friction, cone_edges, origin, radius, columns):
    """
    Solve the exact test (and ray shooting, its dual) on every grasp of a group.

    Parameters are those of :func:`p3_kernel`.

    Returns
    -------
    code : (B,) int64 ndarray
        CLOSURE, NOT_CLOSURE, RANK_DEFICIENT, EQUILIBRIUM (robustly not force closure,
        margin 0) or NEEDS_REFERENCE (TOO_FEW is the caller's).
    z_star, t_star : (B,) float64 ndarrays
        Liu's z* (inf when infeasible) and the margin ``t* = (1 - z*) / N``.
    wrench_rank : (B,) int64 ndarray
        rank(W) where it was needed (dim L for EQUILIBRIUM), else -1.

    """
    batch, count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    edges, matrix, lp, contact_of, tableau, basis, x, target = _workspace(rows, columns,
                                                                          dimension)
    code = np.empty(batch, dtype=np.int64)
    z_star = np.full(batch, np.inf)
    t_star = np.full(batch, -np.inf)
    wrench_rank = np.full(batch, -1, dtype=np.int64)
    for b in range(batch):
        _grasp_wrenches(points[b], normals[b], friction[b], cone_edges, origin, radius[b],
                        edges, matrix, contact_of)
        for a in range(rows):
            centroid = matrix[a].mean()
            target[a] = -centroid
            for j in range(columns):
                lp[a, j] = matrix[a, j] - centroid
        status, objective = solve_standard_lp(lp, target, tableau, basis, x)
        if status == OPTIMAL:
            z_star[b] = objective
            t_star[b] = (1.0 - objective) / columns
        elif status != INFEASIBLE:
            code[b] = NEEDS_REFERENCE
            continue
        gap = 1.0 - z_star[b]
        if gap < -MARGIN_TOL:
            code[b] = NOT_CLOSURE
            continue
        wrench_rank[b] = _fast_rank(matrix)
        if wrench_rank[b] < rows:
            code[b] = RANK_DEFICIENT
        elif gap > MARGIN_TOL:
            code[b] = CLOSURE
        else:
            balanced = _equilibrium_dimension(matrix, lp, tableau, basis, x, target)
            if balanced >= 0:
                code[b] = EQUILIBRIUM
                wrench_rank[b] = balanced
            else:
                code[b] = NEEDS_REFERENCE
    return code, z_star, t_star, wrench_rank


@numba.njit(cache=True, nogil=True)
def prepare_group(points, normals, friction, cone_edges, sign, origin, object_radius):
    """
    Validate, normalise and scale a group of grasps, as :func:`.contacts.make_grasp` does.

    Parameters
    ----------
    points, normals : (B, n, d) float64 ndarray
        Contact points and normals as given.
    friction : (B, n) float64 ndarray
        Friction coefficients.
    cone_edges : int
        Edges of a spatial frictional cone.
    sign : float
        -1 for outward normals (they are flipped), +1 for inward ones.
    origin : (d,) float64 ndarray
        Torque origin (already validated).
    object_radius : float
        Torque scale, or 0 for the largest contact distance from the origin.

    Returns
    -------
    valid : (B,) bool ndarray
        Whether each grasp passes every check of make_grasp.
    unit : (B, n, d) float64 ndarray
        Unit inward normals.
    radius : (B,) float64 ndarray
        Torque scale of each grasp.

    """
    batch, count, dimension = points.shape
    valid = np.ones(batch, dtype=np.bool_)
    unit = np.empty_like(normals)
    radius = np.empty(batch)
    for b in range(batch):
        largest = 0.0
        frictional = False
        for i in range(count):
            length = 0.0
            distance = 0.0
            for a in range(dimension):
                if not (np.isfinite(points[b, i, a]) and np.isfinite(normals[b, i, a])):
                    valid[b] = False
                length += normals[b, i, a] * normals[b, i, a]
                offset = points[b, i, a] - origin[a]
                distance += offset * offset
            length = np.sqrt(length)
            if not length >= 1e-12:
                valid[b] = False
                length = 1.0         # the row is rejected; avoid dividing by zero
            mu = friction[b, i]
            if not (np.isfinite(mu) and mu >= 0.0):
                valid[b] = False
            frictional = frictional or mu > 0.0
            for a in range(dimension):
                unit[b, i, a] = sign * (normals[b, i, a] / length)
            largest = max(largest, distance)
        if dimension == 3 and cone_edges < 3 and frictional:
            valid[b] = False
        if object_radius > 0.0:
            radius[b] = object_radius
        else:
            radius[b] = np.sqrt(largest) if largest > 0.0 else 1.0
    return valid, unit, radius


@numba.njit(cache=True, nogil=True)
def edge_count(count: int, dimension: int, frictional: bool, cone_edges: int) -> int:
    """Return N, the primitive wrenches of a grasp of ``count`` contacts."""
    if not frictional:
        return count
    return count * (cone_edges if dimension == 3 else 2)


def run_group(method: str, points: np.ndarray, normals: np.ndarray, friction: np.ndarray,
              cone_edges: int, origin: np.ndarray, radius: np.ndarray):
    """
    Run one method's kernel on a group of grasps with one cone layout.

    Parameters
    ----------
    method : {'p3', 'p4', 'exact', 'ray_shooting'}
        The method.
    points, normals : (B, n, d) ndarray
        Contact points and unit inward normals.
    friction : (B, n) ndarray
        Friction, all positive or all zero.
    cone_edges : int
        Edges of a spatial frictional cone.
    origin : (d,) ndarray
        Torque origin.
    radius : (B,) ndarray
        Torque scale of each grasp.

    Returns
    -------
    code : (B,) int64 ndarray
        Outcome codes; NEEDS_REFERENCE rows are the caller's to redo.
    value : (B,) float64 ndarray
        The method's own value.
    detail : (B,) int64 ndarray
        rank(M), the infeasible contact, or rank(W), for the explanation.
    z_star : (B,) float64 ndarray
        z* (exact and ray shooting), else zeros.

    """
    batch, count, dimension = points.shape
    frictional = bool(friction.size) and bool(friction[0, 0] > 0)
    columns = edge_count(count, dimension, frictional, int(cone_edges))
    arguments = (np.ascontiguousarray(points), np.ascontiguousarray(normals),
                 np.ascontiguousarray(friction), int(cone_edges),
                 np.ascontiguousarray(origin, dtype=np.float64), radius, columns)
    rows = 6 if dimension == 3 else 3
    if method in ('exact', 'ray_shooting'):
        code, z_star, t_star, detail = margin_kernel(*arguments)
        value = t_star if method == 'exact' else z_star
    else:
        kernel = p3_kernel if method == 'p3' else p4_kernel
        code, value, detail = kernel(*arguments)
        z_star = np.zeros(batch)
    if columns < rows + 1:
        code[:] = TOO_FEW
        if method in ('p3', 'p4'):
            value[:] = np.inf
    return code, value, detail, z_star


#: Method codes of :func:`one_grasp`.
METHOD_CODES = {'p3': 0, 'p4': 1, 'exact': 2, 'ray_shooting': 3}
#: What :func:`one_grasp` returns for a grasp it leaves to the general path.
UNPREPARED = -1


@numba.njit(cache=True, nogil=True)
def one_grasp(method, points, normals, friction, cone_edges, sign, origin, object_radius):
    """
    Validate and decide one grasp in one compiled call, as :func:`run_group` would.

    The planner's one-grasp query: one dispatch instead of one per step, and no (B, ...)
    bookkeeping in Python.  A grasp :func:`prepare_group` rejects, or one mixing frictional
    and frictionless contacts, is not decided (code UNPREPARED): the general path explains
    or routes it.

    Parameters
    ----------
    method : int
        A :data:`METHOD_CODES` value.
    points, normals : (n, d) float64 ndarray
        Contact points and normals as given, C-contiguous.
    friction : (n,) float64 ndarray
        Friction coefficients.
    cone_edges, sign, origin, object_radius
        As for :func:`prepare_group`.

    Returns
    -------
    code : int
        The outcome code, or UNPREPARED.
    value : float
        The method's own value (t* for exact, z* for ray shooting).
    detail : int
        As :func:`run_group`'s.
    z_star : float
        z* for exact and ray shooting, else 0.
    radius : float
        The torque scale used.
    first_friction : float
        The first contact's friction coefficient.
    same_friction : bool
        Whether every contact has that coefficient (compared as a list's ``count`` compares
        floats: NaN equals nothing, not even itself).

    """
    count, dimension = points.shape
    same = True
    for i in range(1, count):
        same = same and friction[i] == friction[0]
    good, unit, radius = prepare_group(points.reshape((1, count, dimension)),
                                       normals.reshape((1, count, dimension)),
                                       friction.reshape((1, count)), cone_edges, sign,
                                       origin, object_radius)
    frictional = 0
    for i in range(count):
        if friction[i] > 0.0:
            frictional += 1
    if not good[0] or (frictional != 0 and frictional != count):
        return UNPREPARED, 0.0, 0, 0.0, radius[0], friction[0], same
    columns = edge_count(count, dimension, frictional != 0, cone_edges)
    p = points.reshape((1, count, dimension))
    f = friction.reshape((1, count))
    z_star = 0.0
    if method == 0:
        codes, values, details = p3_kernel(p, unit, f, cone_edges, origin, radius, columns)
        value = values[0]
    elif method == 1:
        codes, values, details = p4_kernel(p, unit, f, cone_edges, origin, radius, columns)
        value = values[0]
    else:
        codes, z_values, t_values, details = margin_kernel(p, unit, f, cone_edges, origin,
                                                           radius, columns)
        z_star = z_values[0]
        value = t_values[0] if method == 2 else z_star
    code = codes[0]
    if columns < (6 if dimension == 3 else 3) + 1:
        code = TOO_FEW
        if method <= 1:
            value = np.inf
    return code, value, details[0], z_star, radius[0], friction[0], same


@numba.njit(cache=True, nogil=True)
def one_grasp_rows(method, rows, friction, cone_edges, sign, origin, object_radius):
    """
    :func:`one_grasp` for a grasp given as contact rows, as a cloud of contacts stores them.

    Parameters
    ----------
    method : int
        A :data:`METHOD_CODES` value.
    rows : (n, 2 d) or (n, 2 d + 1) float64 ndarray
        One row per contact: the point, the normal, then its friction coefficient if the
        row has an odd length (d = 3: 6 or 7 columns; d = 2: 4 or 5), C-contiguous.
    friction : float
        The coefficient of every contact when the rows carry none.
    cone_edges, sign, origin, object_radius
        As for :func:`prepare_group`.

    Returns
    -------
    tuple
        As :func:`one_grasp`'s.

    """
    count, width = rows.shape
    dimension = width // 2
    points = np.empty((count, dimension))
    normals = np.empty((count, dimension))
    coefficients = np.empty(count)
    for i in range(count):
        for a in range(dimension):
            points[i, a] = rows[i, a]
            normals[i, a] = rows[i, dimension + a]
        coefficients[i] = rows[i, 2 * dimension] if width % 2 else friction
    return one_grasp(method, points, normals, coefficients, cone_edges, sign, origin,
                     object_radius)
