"""Warm starts of the compiled simplex: what they certify is what the cold solver finds."""

from grasp_quality.core import batched
from grasp_quality.core.kernels import grasp_wrenches, moments_about
from grasp_quality.core.min_friction import min_friction
from grasp_quality.core.qr_rank import basis_proves_full_rank, fast_rank
from grasp_quality.core.random_grasps import box_contacts, ellipsoid_contacts
from grasp_quality.core.simplex import INFEASIBLE, OPTIMAL, solve_standard_lp, tableau_workspace
from grasp_quality.core.warm_start import FAILED, warm_solve, warm_workspace
from grasp_strategies import grasps
from hypothesis import given, settings
import numpy as np
import pytest

SHAPES = {
    'spheroid': lambda rng, n: ellipsoid_contacts(rng, n, (2.0, 1.0, 1.0)),
    'box': lambda rng, n: box_contacts(rng, n, (1.0, 0.7, 0.5)),
    'rectangle': lambda rng, n: box_contacts(rng, n, (1.0, 0.6)),
    'ellipse': lambda rng, n: ellipsoid_contacts(rng, n, (1.5, 1.0)),
}


def _lps(points, normals, mu, cone_edges):
    """Return LP (11) about contact 0 and the exact test's LP of one grasp, as A, b, W."""
    count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    friction = np.full(count, float(mu))
    per_contact = 1 if mu == 0 else (cone_edges if dimension == 3 else 2)
    columns = count * per_contact
    good, unit, radius = batched.prepare_group(points[None], normals[None], friction[None],
                                               cone_edges, -1.0, np.zeros(dimension), 0.0)
    assert good[0]
    edges = np.empty((columns, dimension))
    matrix = np.empty((rows, columns))
    contact_of = np.empty(columns, dtype=np.int64)
    grasp_wrenches(points, unit[0], friction, cone_edges, np.zeros(dimension), radius[0], edges,
                   matrix, contact_of)
    lp11 = np.empty((rows, columns))
    moments_about(points, edges, contact_of, points[0], radius[0], lp11, 0)
    target11 = np.zeros(rows)
    target11[:dimension] = -unit[0, 0]
    centroid = matrix.mean(axis=1)
    return [(lp11, target11, matrix), (matrix - centroid[:, None], -centroid, matrix)]


def _cold(matrix, target):
    rows, columns = matrix.shape
    tableau = tableau_workspace(rows, columns)
    basis = np.empty(rows, dtype=np.int64)
    status, objective = solve_standard_lp(matrix, target, tableau, basis, np.empty(columns))
    return status, objective, basis


@pytest.mark.parametrize('shape', sorted(SHAPES))
@pytest.mark.parametrize('count, mu, cone_edges', [(3, 0.4, 4), (4, 0.4, 12), (4, 0.8, 24),
                                                   (6, 0.2, 8), (8, 0.5, 6), (8, 0.0, 4)])
def test_a_certified_warm_start_is_the_cold_solution(shape, count, mu, cone_edges):
    # Pairs of nearby grasps: the cold basis of one starts the other, as a grasp's samples
    # and a friction search's trials do.
    rng = np.random.default_rng(count * 100 + cone_edges)
    outcomes = {OPTIMAL: 0, INFEASIBLE: 0, FAILED: 0}
    for _ in range(40):
        points, normals = SHAPES[shape](rng, count)
        points, normals = points[0], normals[0]
        moved = points + 0.01 * rng.standard_normal(points.shape)
        tilted = normals + 0.03 * rng.standard_normal(normals.shape)
        scale = 1.0 + 0.05 * rng.standard_normal()
        start = _lps(points, normals, mu, cone_edges)
        end = _lps(moved, tilted, mu * scale, cone_edges)
        for (a0, b0, _), (a1, b1, wrenches) in zip(start, end):
            status0, _, basis0 = _cold(a0, b0)
            status1, objective1, _ = _cold(a1, b1)
            if status0 not in (OPTIMAL, INFEASIBLE):
                continue
            work = warm_workspace(*a1.shape)
            work[0][:] = basis0
            status, objective, _ = warm_solve(a1, b1, status0 == INFEASIBLE, 6, work)
            outcomes[status] += 1
            if status == FAILED:
                continue
            assert status == status1
            if status == OPTIMAL:
                assert objective == pytest.approx(objective1, rel=1e-10, abs=1e-12)
                frobenius = np.sqrt((wrenches ** 2).sum())
                if basis_proves_full_rank(a1, work[0], frobenius):
                    assert fast_rank(np.ascontiguousarray(wrenches)) == a1.shape[0]
    assert outcomes[OPTIMAL] + outcomes[INFEASIBLE] > 0


def test_a_warm_start_from_a_singular_basis_fails_and_leaves_the_lp_to_the_cold_solver():
    matrix = np.array([[1.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]])
    work = warm_workspace(2, 4)
    work[0][:] = [0, 1]                    # two equal columns
    assert warm_solve(matrix, np.array([1.0, 1.0]), False, 6, work)[0] == FAILED
    work[0][:] = [0, 2]
    status, objective, _ = warm_solve(matrix, np.array([1.0, 1.0]), False, 6, work)
    assert status == OPTIMAL and objective == pytest.approx(1.0)     # column 3 enters
    assert 3 in work[0]


@settings(max_examples=12, deadline=None)
@given(grasps(frictionless=False))
def test_warm_started_min_friction_is_the_reference_bisections(drawn):
    points, normals = drawn.points[None], drawn.normals[None]
    fast = min_friction(points, normals, cone_edges=drawn.cone_edges)
    reference = min_friction(points, normals, cone_edges=drawn.cone_edges, engine='reference')
    assert np.isinf(fast[0]) == np.isinf(reference[0])
    if np.isfinite(fast[0]):
        assert fast[0] == pytest.approx(reference[0], rel=1e-6, abs=1e-12)
