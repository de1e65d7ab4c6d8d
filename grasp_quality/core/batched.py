"""
The batched engine: thousands of grasps per call, same verdicts as the reference path.

For a group of grasps with the same shape (B, n, d) and the same cone layout, wrenches
are built with vectorised numpy and every LP is solved by the compiled simplex of
:mod:`.simplex`.  Each method reduces to the standard form ``min 1'x, A x = b, x >= 0``:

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
from .tolerances import MARGIN_TOL, RANK_TOL, SUPPORT_TOL
from .wrenches import tangent_frames

#: Outcome codes of the compiled decisions; the reference path redoes NEEDS_REFERENCE.
(NOT_CLOSURE, CLOSURE, NEEDS_REFERENCE, LP_INFEASIBLE, RANK_DEFICIENT, ONE_SIDED,
 IN_SUBSPACE, TOO_FEW) = range(8)


def group_wrenches(points: np.ndarray, normals: np.ndarray, friction: np.ndarray,
                   cone_edges: int, origin: np.ndarray, radius: np.ndarray):
    """
    Build the primitive wrenches of a group of grasps with one cone layout.

    Parameters
    ----------
    points : (B, n, d) ndarray
        Contact points.
    normals : (B, n, d) ndarray
        Unit inward normals.
    friction : (B, n) ndarray
        Friction coefficients, all positive or all zero.
    cone_edges : int
        Edges of a spatial frictional cone.
    origin : (d,) ndarray
        Torque origin.
    radius : (B,) ndarray
        Torque scale of each grasp.

    Returns
    -------
    edges : (B, N, d) ndarray
        Cone edges, contact by contact.
    contact_index : (N,) ndarray of int
        Contact of each edge.
    matrix : (B, D, N) ndarray
        Wrench matrices W.

    """
    batch, count, dimension = points.shape
    if not friction.any():
        edges = normals[:, :, None, :]
    elif dimension == 3:
        angles = 2.0 * np.pi * np.arange(cone_edges) / cone_edges
        frames = tangent_frames(normals.reshape(-1, 3)).reshape(batch, count, 3, 3)
        tangential = (np.cos(angles)[:, None] * frames[:, :, None, :, 0]
                      + np.sin(angles)[:, None] * frames[:, :, None, :, 1])
        edges = friction[:, :, None, None] * tangential + normals[:, :, None, :]
    else:
        tangents = np.stack([-normals[..., 1], normals[..., 0]], axis=-1)
        signs = np.array([1.0, -1.0])[:, None]
        edges = (normals[:, :, None, :]
                 + friction[:, :, None, None] * signs * tangents[:, :, None, :])
    per_contact = edges.shape[2]
    edges = edges.reshape(batch, count * per_contact, dimension)
    contact_index = np.repeat(np.arange(count), per_contact)
    offsets = (points[:, contact_index] - origin) / radius[:, None, None]
    matrix = np.concatenate([edges, _moments(offsets, edges)], axis=2).transpose(0, 2, 1)
    return edges, contact_index, np.ascontiguousarray(matrix)


def _moments(offsets: np.ndarray, forces: np.ndarray) -> np.ndarray:
    if offsets.shape[-1] == 3:
        return np.cross(offsets, forces)
    return (offsets[..., 0] * forces[..., 1] - offsets[..., 1] * forces[..., 0])[..., None]


def about_contact(points: np.ndarray, edges: np.ndarray, contact_index: np.ndarray,
                  radius: np.ndarray, k: int) -> np.ndarray:
    """
    Return LP (11)'s matrices, torques about contact k, for a group.

    Returns
    -------
    (B, D, N) ndarray
        ``[v_ij ; (c_i - c_k) x v_ij / r]``.

    """
    offsets = (points[:, contact_index] - points[:, k:k + 1]) / radius[:, None, None]
    moments = _moments(offsets, edges)
    return np.ascontiguousarray(np.concatenate([edges, moments], axis=2).transpose(0, 2, 1))


@numba.njit(cache=True, nogil=True)
def solve_batch(matrices, targets):
    """
    Solve ``min 1'x, A_b x = t_b, x >= 0`` for every b.

    Parameters
    ----------
    matrices : (B, D, N) float64 ndarray
        Constraint matrices.
    targets : (B, D) float64 ndarray
        Right-hand sides.

    Returns
    -------
    status : (B,) int64 ndarray
    objective : (B,) float64 ndarray
    solution : (B, N) float64 ndarray

    """
    batch, rows, columns = matrices.shape
    status = np.empty(batch, dtype=np.int64)
    objective = np.empty(batch)
    solution = np.zeros((batch, columns))
    tableau = np.empty((rows + 1, columns + rows + 1))
    basis = np.empty(rows, dtype=np.int64)
    x = np.empty(columns)
    for b in range(batch):
        status[b], objective[b] = solve_standard_lp(matrices[b], targets[b], tableau,
                                                    basis, x)
        solution[b] = x
    return status, objective, solution


@numba.njit(cache=True, nogil=True)
def _rank(matrix):
    if matrix.shape[1] == 0:
        return 0
    _, values, _ = np.linalg.svd(matrix, full_matrices=False)
    limit = RANK_TOL * max(1.0, values[0])
    count = 0
    for value in values:
        if value > limit:
            count += 1
    return count


@numba.njit(cache=True, nogil=True)
def ranks(matrices):
    """Return the numerical rank of each (D, N) matrix, as :func:`.positive_span.rank`."""
    result = np.empty(matrices.shape[0], dtype=np.int64)
    for b in range(matrices.shape[0]):
        result[b] = _rank(matrices[b])
    return result


@numba.njit(cache=True, nogil=True)
def p3_completion(matrices, status, solution, reference_columns, force_rows):
    """
    Decide Prop. 5 for every grasp whose LP (11) was solved.

    Parameters
    ----------
    matrices : (B, D, N) ndarray
        LP (11) matrices (torques about the reference contact).
    status, solution : (B,) and (B, N) ndarray
        Outcome of :func:`solve_batch`.
    reference_columns : (N,) ndarray of bool
        The reference contact's own edges.
    force_rows : int
        d, the number of force rows.

    Returns
    -------
    code : (B,) int64 ndarray
        CLOSURE, ONE_SIDED, IN_SUBSPACE, LP_INFEASIBLE or NEEDS_REFERENCE.
    torque_rank : (B,) int64 ndarray
        rank(M) of the support torques (for the explanation).

    """
    batch, rows, columns = matrices.shape
    code = np.empty(batch, dtype=np.int64)
    torque_rank = np.zeros(batch, dtype=np.int64)
    for b in range(batch):
        if status[b] == INFEASIBLE:
            code[b] = LP_INFEASIBLE
            continue
        if status[b] != OPTIMAL:
            code[b] = NEEDS_REFERENCE
            continue
        x = solution[b]
        limit = SUPPORT_TOL * max(x.max(), 1.0)
        support = x > limit
        matrix = matrices[b]
        torque_rank[b] = _rank(np.ascontiguousarray(matrix[force_rows:][:, support]))
        spanned = np.ascontiguousarray(matrix[:, support | reference_columns])
        left, values, _ = np.linalg.svd(spanned)
        limit = RANK_TOL * max(1.0, values[0])
        span_rank = 0
        for value in values:
            if value > limit:
                span_rank += 1
        remaining = rows - span_rank
        if remaining == 0:
            code[b] = CLOSURE
            continue
        if remaining > 1:
            code[b] = NEEDS_REFERENCE      # m_ball: a qhull hull on the reference path
            continue
        scale = 0.0
        for j in range(columns):
            scale = max(scale, np.sqrt((matrix[:, j] ** 2).sum()))
        moments = left[:, span_rank] @ matrix
        largest, smallest, seen = -np.inf, np.inf, False
        for j in range(columns):
            if abs(moments[j]) > RANK_TOL * scale:
                seen = True
                largest = max(largest, moments[j] / scale)
                smallest = min(smallest, moments[j] / scale)
        if not seen:
            code[b] = IN_SUBSPACE
            continue
        if largest > 0.0 > smallest:
            value = min(largest, -smallest)
        else:
            value = -min(abs(largest), abs(smallest))
        if abs(value) <= MARGIN_TOL:
            code[b] = NEEDS_REFERENCE
        elif value > 0:
            code[b] = CLOSURE
        else:
            code[b] = ONE_SIDED
    return code, torque_rank


def _too_few(matrix: np.ndarray) -> bool:
    return matrix.shape[2] < matrix.shape[1] + 1


def p3_group(points: np.ndarray, normals: np.ndarray, edges: np.ndarray,
             contact_index: np.ndarray, matrix: np.ndarray, radius: np.ndarray):
    """
    Run Alg. 1 on a group; contact 0 plays c_1.

    Returns
    -------
    code : (B,) int64 ndarray
        Outcome code (CLOSURE means force closure).
    value : (B,) float64 ndarray
        Q_P3 where force closure, inf elsewhere.
    torque_rank : (B,) int64 ndarray
        rank(M) of the LP support torques.

    """
    batch, rows, _ = matrix.shape
    dimension = points.shape[2]
    lp_matrices = about_contact(points, edges, contact_index, radius, 0)
    targets = np.zeros((batch, rows))
    targets[:, :dimension] = -normals[:, 0]
    status, objective, solution = solve_batch(lp_matrices, targets)
    code, torque_rank = p3_completion(lp_matrices, status, solution, contact_index == 0,
                                      dimension)
    if _too_few(matrix):
        code[:] = TOO_FEW
    value = np.where(code == CLOSURE, objective, np.inf)
    return code, value, torque_rank


def p4_group(points: np.ndarray, normals: np.ndarray, edges: np.ndarray,
             contact_index: np.ndarray, matrix: np.ndarray, radius: np.ndarray):
    """
    Run Alg. 2 on a group: LP (11) at every contact, then rank(W) = D.

    Returns
    -------
    code : (B,) int64 ndarray
        CLOSURE, LP_INFEASIBLE, RANK_DEFICIENT, TOO_FEW or NEEDS_REFERENCE.
    value : (B,) float64 ndarray
        Q_P4 where force closure, inf elsewhere.
    detail : (B,) int64 ndarray
        The contact whose LP was infeasible, or rank(W).

    """
    batch, rows, _ = matrix.shape
    count, dimension = points.shape[1], points.shape[2]
    code = np.full(batch, CLOSURE, dtype=np.int64)
    detail = np.zeros(batch, dtype=np.int64)
    total = np.zeros(batch)
    if _too_few(matrix):
        code[:] = TOO_FEW
        return code, np.full(batch, np.inf), detail
    for k in range(count):
        alive = np.flatnonzero(code == CLOSURE)
        if alive.size == 0:
            break
        lp_matrices = about_contact(points[alive], edges[alive], contact_index,
                                    radius[alive], k)
        targets = np.zeros((alive.size, rows))
        targets[:, :dimension] = -normals[alive, k]
        status, objective, _ = solve_batch(lp_matrices, targets)
        infeasible = status == INFEASIBLE
        code[alive[infeasible]] = LP_INFEASIBLE
        detail[alive[infeasible]] = k
        code[alive[(status != OPTIMAL) & ~infeasible]] = NEEDS_REFERENCE
        total[alive] += np.where(status == OPTIMAL, objective, 0.0)
    alive = np.flatnonzero(code == CLOSURE)
    wrench_rank = ranks(matrix[alive])
    detail[alive] = wrench_rank
    code[alive[wrench_rank < rows]] = RANK_DEFICIENT
    value = np.where(code == CLOSURE, total / count, np.inf)
    return code, value, detail


def margin_group(matrix: np.ndarray):
    """
    Solve the exact test (and ray shooting, its dual) for a group.

    Returns
    -------
    code : (B,) int64 ndarray
        CLOSURE, NOT_CLOSURE, RANK_DEFICIENT, TOO_FEW or NEEDS_REFERENCE.
    z_star : (B,) float64 ndarray
        Liu's z* (inf when the exact LP is infeasible).
    t_star : (B,) float64 ndarray
        The exact test's margin, ``(1 - z*) / N``.
    wrench_rank : (B,) int64 ndarray
        rank(W) where it was needed, else -1.

    """
    batch, rows, columns = matrix.shape
    centroid = matrix.mean(axis=2)
    status, objective, _ = solve_batch(
        np.ascontiguousarray(matrix - centroid[:, :, None]), -centroid)
    z_star = np.where(status == OPTIMAL, objective, np.inf)
    t_star = np.where(status == OPTIMAL, (1.0 - objective) / columns, -np.inf)
    gap = 1.0 - z_star
    code = np.where(gap > MARGIN_TOL, CLOSURE, NOT_CLOSURE).astype(np.int64)
    wrench_rank = np.full(batch, -1, dtype=np.int64)
    candidates = np.flatnonzero(gap >= -MARGIN_TOL)
    wrench_rank[candidates] = ranks(matrix[candidates])
    code[np.abs(gap) <= MARGIN_TOL] = NEEDS_REFERENCE
    code[(status != OPTIMAL) & (status != INFEASIBLE)] = NEEDS_REFERENCE
    code[(wrench_rank >= 0) & (wrench_rank < rows)] = RANK_DEFICIENT
    if _too_few(matrix):
        code[:] = TOO_FEW
    return code, z_star, t_star, wrench_rank
