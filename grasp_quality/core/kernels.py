"""
The compiled kernels of the batched engine: one loop per method over a group of grasps.

For a group of grasps with the same shape (B, n, d) and the same cone layout, each kernel
builds every grasp's wrenches (the formulas of :mod:`.wrenches`), solves its LPs with the
simplex of :mod:`.simplex` and takes the decisions that follow, with no numpy temporaries
per grasp.  Each method reduces to the standard form ``min 1'x, A x = b, x >= 0``:

* **p3 / p4**: LP (11) as it stands, ``A = [v ; (c_i - c_k) x v / r]``, ``b = [-z_k ; 0]``.
* **exact / ray_shooting**: substituting ``mu = lambda - t 1`` in Trinkle's LP gives
  ``min 1'mu  s.t.  (W - P 1') mu = -P,  mu >= 0`` with P the wrench centroid; its
  optimum is Liu's z* (it is the dual of the ray-shooting LP) and ``t* = (1 - z*) / N``.
  So the two methods share one LP here; the reference path solves each in its own form,
  and the tests check both against each other.

The decisions after the LPs (Prop. 5's completion for p3, the rank test for p4 and the
exact test) are compiled too.  Whatever a kernel cannot decide cheaply and safely it marks
NEEDS_REFERENCE, for the reference path to redo grasp by grasp: a decisive quantity within
MARGIN_TOL of the boundary (the reference classifies marginal grasps with extra LPs),
Prop. 5's m_ball case (a qhull hull) and an LP that hit the iteration cap.
"""

import numba
import numpy as np

from .qr_rank import basis_proves_full_rank, certain_rank, fast_rank, frobenius, span_basis
from .simplex import INFEASIBLE, OPTIMAL, solve_standard_lp, tableau_workspace
from .tolerances import MARGIN_TOL, RANK_TOL, SUPPORT_TOL

#: Outcome codes of the compiled decisions; the reference path redoes NEEDS_REFERENCE.
(NOT_CLOSURE, CLOSURE, NEEDS_REFERENCE, LP_INFEASIBLE, RANK_DEFICIENT, ONE_SIDED,
 IN_SUBSPACE, TOO_FEW, EQUILIBRIUM) = range(9)


@numba.njit(cache=True, nogil=True)
def cone_table(cone_edges):
    """Return (cosines, sines) of the edge angles ``2 pi j / m``, j < m, of a spatial cone."""
    cosines = np.empty(max(cone_edges, 1))
    sines = np.empty(max(cone_edges, 1))
    for j in range(cone_edges):
        angle = 2.0 * np.pi * j / cone_edges
        cosines[j], sines[j] = np.cos(angle), np.sin(angle)
    return cosines, sines


@numba.njit(cache=True, nogil=True)
def cone_edges_into(normals, friction, cone_edges, cosines, sines, edges, contact_of):
    """
    Fill one grasp's cone edges (N, d) and their contacts (N,), as wrenches.py.

    ``cosines`` and ``sines`` are :func:`cone_table`'s, computed once for every grasp of a
    slice: per grasp, the sines and cosines would be a quarter of a p3 grasp's time
    (``p3_grasps_per_s``).
    """
    count, dimension = normals.shape
    column = 0
    for i in range(count):
        z = normals[i]
        mu = friction[i]
        if dimension == 3:
            per_contact = 1 if mu == 0.0 else cone_edges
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
                    c, s = mu * cosines[j], mu * sines[j]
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


@numba.njit(cache=True, nogil=True)
def grasp_wrenches(points, normals, friction, cone_edges, origin, radius, edges, matrix,
                   contact_of):
    """Fill one grasp's cone edges (N, d) and wrench matrix W (D, N), as wrenches.py."""
    cosines, sines = cone_table(cone_edges)
    cone_edges_into(normals, friction, cone_edges, cosines, sines, edges, contact_of)
    moments_about(points, edges, contact_of, origin, radius, matrix, -1)


@numba.njit(cache=True, nogil=True)
def moments_about(points, edges, contact_of, reference, radius, matrix, skip):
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
def _basis_in(basis, span):
    """Tell whether every basic column is a real column inside ``span``."""
    for i in range(basis.size):
        if basis[i] >= span.size or not span[basis[i]]:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def complete(matrix, x, reference, contact_of, force_rows, frictional, basis=None):
    """
    Prop. 5 on one solved LP (11); return (code, rank(M)).

    Given the LP's final basis, a basis inside the span that proves it full
    (:func:`.qr_rank.basis_proves_full_rank`) spares the span's QR.
    """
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
        torque_rank = fast_rank(np.ascontiguousarray(matrix[force_rows:][:, support]))
    normal = np.empty(rows)
    if basis is not None and _basis_in(basis, span) and basis_proves_full_rank(
            matrix, basis, frobenius(matrix)):     # ||A||_F >= ||A[:, span]||_F
        span_rank = rows
    else:
        span_rank = certain_rank(matrix, 0, span, normal)
    if span_rank < 0:
        spanned = np.empty((rows, count))
        k = 0
        for j in range(columns):
            if span[j]:
                spanned[:, k] = matrix[:, j]
                k += 1
        left, span_rank = span_basis(spanned)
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
def workspace(rows, columns, dimension):
    """
    Return the arrays one grasp's tests write into, for D = ``rows``, N = ``columns``.

    (edges (N, d), wrench matrix (D, N), LP matrix (D, N), contact of each column (N,) int,
    simplex tableau (D + 2, N + 1), basis (D,) int, solution (N,), right-hand side (D,)),
    uninitialised; d = ``dimension``.
    """
    return (np.empty((columns, dimension)), np.empty((rows, columns)),
            np.empty((rows, columns)), np.empty(columns, dtype=np.int64),
            tableau_workspace(rows, columns), np.empty(rows, dtype=np.int64),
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
    edges, _, lp, contact_of, tableau, basis, x, target = workspace(rows, columns, dimension)
    cosines, sines = cone_table(cone_edges)
    code = np.empty(batch, dtype=np.int64)
    value = np.full(batch, np.inf)
    torque_rank = np.zeros(batch, dtype=np.int64)
    for b in range(batch):
        # Alg. 1 needs the moments about contact 0 only, not the origin's W.
        cone_edges_into(normals[b], friction[b], cone_edges, cosines, sines, edges,
                        contact_of)
        moments_about(points[b], edges, contact_of, points[b, 0], radius[b], lp, 0)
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
        code[b], torque_rank[b] = complete(lp, x, 0, contact_of, dimension,
                                           friction[b, 0] > 0.0, basis)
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
    edges, matrix, lp, contact_of, tableau, basis, x, target = workspace(rows, columns,
                                                                         dimension)
    cosines, sines = cone_table(cone_edges)
    code = np.full(batch, CLOSURE, dtype=np.int64)
    value = np.full(batch, np.inf)
    detail = np.zeros(batch, dtype=np.int64)
    for b in range(batch):
        cone_edges_into(normals[b], friction[b], cone_edges, cosines, sines, edges,
                        contact_of)
        moments_about(points[b], edges, contact_of, origin, radius[b], matrix, -1)
        total = 0.0
        for k in range(count):
            moments_about(points[b], edges, contact_of, points[b, k], radius[b], lp, k)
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
        detail[b] = fast_rank(matrix)
        if detail[b] < rows:
            code[b] = RANK_DEFICIENT
        else:
            value[b] = total / count
    return code, value, detail


@numba.njit(cache=True, nogil=True)
def equilibrium_dimension(matrix, lp, tableau, basis, x, target):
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
    left, span_rank = span_basis(spanned)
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
        centred, centre, tableau_workspace(reduced_rows, reduced_columns),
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
    edges, matrix, lp, contact_of, tableau, basis, x, target = workspace(rows, columns,
                                                                         dimension)
    cosines, sines = cone_table(cone_edges)
    code = np.empty(batch, dtype=np.int64)
    z_star = np.full(batch, np.inf)
    t_star = np.full(batch, -np.inf)
    wrench_rank = np.full(batch, -1, dtype=np.int64)
    for b in range(batch):
        cone_edges_into(normals[b], friction[b], cone_edges, cosines, sines, edges,
                        contact_of)
        moments_about(points[b], edges, contact_of, origin, radius[b], matrix, -1)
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
        wrench_rank[b] = fast_rank(matrix)
        if wrench_rank[b] < rows:
            code[b] = RANK_DEFICIENT
        elif gap > MARGIN_TOL:
            code[b] = CLOSURE
        else:
            balanced = equilibrium_dimension(matrix, lp, tableau, basis, x, target)
            if balanced >= 0:
                code[b] = EQUILIBRIUM
                wrench_rank[b] = balanced
            else:
                code[b] = NEEDS_REFERENCE
    return code, z_star, t_star, wrench_rank
