"""An LP's final basis proves only true ranks, and sparing the rank changes no p3 answer."""

from grasp_quality.core import batched
from grasp_quality.core.kernels import (CLOSURE, complete, cone_edges_into, cone_table,
                                        grasp_wrenches, LP_INFEASIBLE, moments_about,
                                        NEEDS_REFERENCE, p3_kernel)
from grasp_quality.core.qr_rank import basis_proves_full_rank, fast_rank, frobenius
from grasp_quality.core.random_grasps import box_contacts, ellipsoid_contacts, spheroid_grasps
from grasp_quality.core.simplex import (INFEASIBLE, OPTIMAL, solve_standard_lp,
                                        tableau_workspace)
from grasp_quality.core.tolerances import RANK_TOL
from hypothesis import given, settings, strategies as st
import numpy as np


def _svd_rank(matrix):
    if matrix.shape[1] == 0:
        return 0
    values = np.linalg.svd(matrix, compute_uv=False)
    return int((values > RANK_TOL * max(1.0, values[0])).sum())


@settings(max_examples=1500)
@given(st.integers(1, 6), st.integers(0, 30), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(['random', 'near_singular', 'singular', 'tiny', 'huge', 'duplicate']),
       st.floats(-14, 0))
def test_a_basis_proves_full_rank_only_when_the_svd_agrees(rows, extra, seed, kind, exponent):
    # A basis that proves full rank must be one the SVD of the whole span agrees with,
    # however close to singular; declining is always allowed.
    rng = np.random.default_rng(seed)
    columns = rows + extra
    matrix = rng.standard_normal((rows, columns))
    chosen = rng.permutation(columns)[:rows]
    if kind in ('near_singular', 'singular'):
        left = np.linalg.qr(rng.standard_normal((rows, rows)))[0]
        right = np.linalg.qr(rng.standard_normal((rows, rows)))[0]
        values = np.sort(rng.uniform(0.5, 5.0, rows))[::-1]
        values[-1] = 10.0 ** exponent if kind == 'near_singular' else 0.0
        matrix[:, chosen] = left @ np.diag(values) @ right
        others = np.setdiff1d(np.arange(columns), chosen)
        # The other columns lie in the basis's near-degenerate span too, at times.
        if others.size and rng.random() < 0.5:
            matrix[:, others] = matrix[:, chosen] @ rng.standard_normal((rows, others.size))
    if kind == 'tiny':
        matrix *= 10.0 ** (4 * exponent)
    if kind == 'huge':
        matrix *= 10.0 ** (-exponent)
    if kind == 'duplicate' and rows > 1:
        matrix[:, chosen[1]] = matrix[:, chosen[0]]
    span = rng.random(columns) < 0.5
    span[chosen] = True
    basis = chosen.astype(np.int64)
    if rng.random() < 0.1:
        basis[0] = columns + 1               # an artificial: no proof
    matrix = np.ascontiguousarray(matrix)
    if basis_proves_full_rank(matrix, basis, frobenius(matrix)):
        assert _svd_rank(matrix[:, span]) == rows
        assert _svd_rank(matrix) == rows


def _p3_by_shared_simplex(points, normals, friction, cone_edges, radius):
    """Run the p3 kernel's loop with the completion's QR, not the basis's proof."""
    count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    columns = count * (1 if friction == 0 else (cone_edges if dimension == 3 else 2))
    edges = np.empty((columns, dimension))
    contact_of = np.empty(columns, dtype=np.int64)
    cosines, sines = cone_table(cone_edges)
    cone_edges_into(normals, np.full(count, friction), cone_edges, cosines, sines, edges,
                    contact_of)
    lp = np.empty((rows, columns))
    moments_about(points, edges, contact_of, points[0], radius, lp, 0)
    target = np.zeros(rows)
    target[:dimension] = -normals[0]
    x = np.empty(columns)
    status, objective = solve_standard_lp(lp, target, tableau_workspace(rows, columns),
                                          np.empty(rows, dtype=np.int64), x)
    if status == INFEASIBLE:
        return LP_INFEASIBLE, np.inf, 0
    if status != OPTIMAL:
        return NEEDS_REFERENCE, np.inf, 0
    code, rank = complete(lp, x, 0, contact_of, dimension, friction > 0)
    return code, objective if code == CLOSURE else np.inf, rank


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(['sphere', 'ellipsoid', 'box', 'ellipse', 'rectangle']),
       st.integers(2, 8), st.sampled_from([0.0, 0.1, 0.4, 1.0]), st.sampled_from([3, 4, 12]),
       st.integers(0, 2 ** 32 - 1))
def test_p3_kernel_gives_the_shared_simplex_results_bit_for_bit(shape, count, friction,
                                                                cone_edges, seed):
    # The basis's rank proof changes no code, Q_P3 or rank.
    rng = np.random.default_rng(seed)
    batch = 16
    if shape in ('sphere', 'ellipsoid', 'ellipse'):
        axes = {'sphere': (1.0, 1.0, 1.0), 'ellipsoid': (2.0, 1.0, 0.7),
                'ellipse': (1.5, 1.0)}[shape]
        points, normals = ellipsoid_contacts(rng, count, axes, batch)
    else:
        points, normals = box_contacts(rng, count, (1.0, 0.7, 0.5) if shape == 'box'
                                       else (1.0, 0.6), batch)
    unit = np.ascontiguousarray(-normals)
    dimension = points.shape[2]
    columns = count * (1 if friction == 0 else (cone_edges if dimension == 3 else 2))
    radius = np.sqrt((points ** 2).sum(axis=2)).max(axis=1)
    code, value, rank = p3_kernel(points, unit, np.full((batch, count), friction), cone_edges,
                                  np.zeros(dimension), radius, columns)
    for b in range(batch):
        expected = _p3_by_shared_simplex(points[b], unit[b], friction, cone_edges, radius[b])
        assert (code[b], rank[b]) == (expected[0], expected[2])
        assert np.array_equal(value[b], expected[1])


def test_the_exact_tests_basis_proves_only_what_the_rank_of_w_says():
    # The robustness sampler and min_friction take rank(W) = D from the centred LP's basis.
    points, normals = spheroid_grasps(np.random.default_rng(11), 3000)
    friction = np.full(4, 0.4)
    good, unit, radius = batched.prepare_group(points, normals, np.full((3000, 4), 0.4), 12,
                                               -1.0, np.zeros(3), 0.0)
    proved = 0
    for b in range(3000):
        edges, matrix = np.empty((48, 3)), np.empty((6, 48))
        grasp_wrenches(points[b], unit[b], friction, 12, np.zeros(3), radius[b], edges, matrix,
                       np.empty(48, dtype=np.int64))
        centroid = matrix.mean(axis=1)
        lp = np.ascontiguousarray(matrix - centroid[:, None])
        basis = np.empty(6, dtype=np.int64)
        status, _ = solve_standard_lp(lp, -centroid, tableau_workspace(6, 48), basis,
                                      np.empty(48))
        if status == OPTIMAL and basis_proves_full_rank(lp, basis, frobenius(matrix)):
            proved += 1
            assert fast_rank(matrix) == 6
    assert proved > 100
