"""The p3 kernel's LP solver takes the shared simplex's steps; its basis proves only true ranks."""

from grasp_quality.core.kernels import (CLOSURE, complete, cone_edges_into, cone_table,
                                        LP_INFEASIBLE, moments_about, NEEDS_REFERENCE,
                                        p3_kernel)
from grasp_quality.core.p3_lp import basis_spans, p3_tableau, solve_p3_lp
from grasp_quality.core.random_grasps import box_contacts, ellipsoid_contacts, spheroid_grasps
from grasp_quality.core.simplex import INFEASIBLE, OPTIMAL, solve_standard_lp
from grasp_quality.core.tolerances import RANK_TOL
from hypothesis import given, settings, strategies as st
import numpy as np


def _both(matrix, target):
    """Solve with both solvers; assert they agree bit for bit."""
    matrix = np.ascontiguousarray(matrix, dtype=np.float64)
    target = np.ascontiguousarray(target, dtype=np.float64)
    rows, columns = matrix.shape
    results = []
    for solve, tableau in ((solve_standard_lp, np.empty((rows + 1, columns + rows + 1))),
                           (solve_p3_lp, p3_tableau(rows, columns))):
        basis = np.full(rows, -7, dtype=np.int64)
        x = np.full(columns, np.nan)
        status, objective = solve(matrix, target, tableau, basis, x)
        results.append((status, objective, basis, x))
    (status, objective, basis, x), (status2, objective2, basis2, x2) = results
    assert status == status2
    assert np.array_equal(objective, objective2)
    assert np.array_equal(x, x2)
    if np.isfinite(objective):
        np.testing.assert_array_equal(basis, basis2)
    return status


@settings(max_examples=400)
@given(st.integers(1, 6), st.integers(1, 60), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(['random', 'duplicate_columns', 'redundant_rows', 'degenerate',
                        'zero_column', 'integer', 'tiny', 'huge']))
def test_solver_takes_the_shared_simplex_steps(rows, columns, seed, kind):
    rng = np.random.default_rng(seed)
    matrix = rng.standard_normal((rows, columns))
    if kind == 'duplicate_columns' and columns > 1:
        matrix[:, columns // 2:] = matrix[:, :columns - columns // 2]
    if kind == 'redundant_rows' and rows > 1:
        matrix[-1] = matrix[0] * 2.0
    if kind == 'zero_column':
        matrix[:, rng.integers(columns)] = 0.0
    if kind == 'integer':          # ties in pricing and in the ratio test
        matrix = rng.integers(-2, 3, (rows, columns)).astype(float)
    if kind == 'tiny':
        matrix *= 1e-10
    if kind == 'huge':
        matrix *= 1e8
    x_feasible = rng.uniform(0, 1, columns) * (rng.random(columns) < 0.5)
    target = matrix @ x_feasible if rng.random() < 0.6 else rng.standard_normal(rows)
    if kind == 'degenerate':
        target = np.zeros(rows)
    _both(matrix, target)


def _lp11(points, normals, friction, cone_edges):
    """LP (11) about contact 0 as the p3 kernel builds it."""
    count, dimension = points.shape
    frictional = friction > 0
    columns = count * (1 if not frictional else (cone_edges if dimension == 3 else 2))
    rows = 6 if dimension == 3 else 3
    edges = np.empty((columns, dimension))
    contact_of = np.empty(columns, dtype=np.int64)
    cosines, sines = cone_table(cone_edges)
    cone_edges_into(normals, np.full(count, friction), cone_edges, cosines, sines, edges,
                    contact_of)
    matrix = np.empty((rows, columns))
    radius = max(np.sqrt((points ** 2).sum(axis=1)).max(), 1e-12)
    moments_about(points, edges, contact_of, points[0], radius, matrix, 0)
    target = np.zeros(rows)
    target[:dimension] = -normals[0]
    return matrix, target


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(['sphere', 'ellipsoid', 'box', 'ellipse', 'rectangle']),
       st.integers(2, 8), st.sampled_from([0.0, 0.1, 0.4, 1.0]), st.sampled_from([3, 4, 12]),
       st.integers(0, 2 ** 32 - 1))
def test_solver_takes_the_shared_simplex_steps_on_grasp_lps(shape, count, friction,
                                                            cone_edges, seed):
    # Random, box (parallel and opposite normals, degenerate vertices), planar and
    # frictionless grasps.
    rng = np.random.default_rng(seed)
    if shape in ('sphere', 'ellipsoid', 'ellipse'):
        axes = {'sphere': (1.0, 1.0, 1.0), 'ellipsoid': (2.0, 1.0, 0.7),
                'ellipse': (1.5, 1.0)}[shape]
        points, normals = ellipsoid_contacts(rng, count, axes)
    else:
        points, normals = box_contacts(rng, count, (1.0, 0.7, 0.5) if shape == 'box'
                                       else (1.0, 0.6))
    _both(*_lp11(points[0], -normals[0], friction, cone_edges))


def test_solver_takes_the_shared_simplex_steps_on_spheroid_grasps():
    points, normals = spheroid_grasps(np.random.default_rng(2008), 3000)
    statuses = [_both(*_lp11(p, -n, 0.4, 12)) for p, n in zip(points, normals)]
    assert len(set(statuses)) >= 2          # feasible and infeasible LPs both met


def _svd_rank(matrix):
    if matrix.shape[1] == 0:
        return 0
    values = np.linalg.svd(matrix, compute_uv=False)
    return int((values > RANK_TOL * max(1.0, values[0])).sum())


@settings(max_examples=1500)
@given(st.integers(1, 6), st.integers(0, 30), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(['random', 'near_singular', 'singular', 'tiny', 'huge', 'duplicate']),
       st.floats(-14, 0))
def test_basis_spans_only_when_the_svd_rank_is_full(rows, extra, seed, kind, exponent):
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
    work = np.empty((rows + 1, 2 * rows))
    if basis_spans(np.ascontiguousarray(matrix), basis, span, work):
        assert _svd_rank(matrix[:, span]) == rows


def _p3_by_shared_simplex(points, normals, friction, cone_edges, radius):
    """Run the p3 kernel's loop as it was: the shared simplex, then the completion's QR."""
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
    status, objective = solve_standard_lp(lp, target, np.empty((rows + 1, columns + rows + 1)),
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
    # The kernel's own LP solver and its basis's rank proof change no code, Q_P3 or rank.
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
