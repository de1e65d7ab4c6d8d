"""The compiled batched engine gives the reference path's answers."""

import math

from grasp_quality import evaluate, evaluate_batch
from grasp_quality.core import BatchEvaluator
from grasp_quality.core import make_grasp, primitive_wrenches, wrenches
from grasp_quality.core.central_axis import central_axis_lp
from grasp_quality.core.kernels import cone_edges_into, cone_table
from grasp_quality.core.linprog import solve_lp
from grasp_quality.core.qr_rank import certain_rank
from grasp_quality.core.random_grasps import box_contacts, spheroid_grasps
from grasp_quality.core.simplex import INFEASIBLE, OPTIMAL, solve_standard_lp, tableau_workspace
from grasp_quality.core.tolerances import RANK_TOL
from grasp_strategies import grasps
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

LP_METHODS = ('p3', 'p4', 'exact', 'ray_shooting')
VALUES = {'p3': 'q_p3', 'p4': 'q_p4', 'exact': 'margin', 'ray_shooting': 'z_star'}


def _solve(matrix, target):
    rows, columns = matrix.shape
    tableau = tableau_workspace(rows, columns)
    basis = np.empty(rows, dtype=np.int64)
    x = np.empty(columns)
    status, objective = solve_standard_lp(np.ascontiguousarray(matrix),
                                          np.ascontiguousarray(target), tableau, basis, x)
    return status, objective, x


@settings(max_examples=300)
@given(st.integers(1, 6), st.integers(1, 40), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(['random', 'duplicate_columns', 'redundant_rows', 'degenerate']))
def test_simplex_matches_highs(rows, columns, seed, kind):
    rng = np.random.default_rng(seed)
    matrix = rng.standard_normal((rows, columns))
    if kind == 'duplicate_columns' and columns > 1:
        matrix[:, columns // 2:] = matrix[:, :columns - columns // 2]
    if kind == 'redundant_rows' and rows > 1:
        matrix[-1] = matrix[0] * 2.0
    x_feasible = rng.uniform(0, 1, columns) * (rng.random(columns) < 0.5)
    target = matrix @ x_feasible if rng.random() < 0.7 else rng.standard_normal(rows)
    if kind == 'degenerate':
        target = np.zeros(rows)
    status, objective, x = _solve(matrix, target)
    reference = solve_lp(np.ones(columns), matrix, target)
    if reference.status == 'optimal':
        assert status == OPTIMAL
        assert objective == pytest.approx(reference.objective, rel=1e-7, abs=1e-9)
        assert (x >= 0).all()
        np.testing.assert_allclose(matrix @ x, target, atol=1e-8)
    else:
        assert reference.status == 'infeasible'
        assert status == INFEASIBLE


def _matrix_with_spectrum(rng, rows, columns, values):
    left = np.linalg.qr(rng.standard_normal((rows, rows)))[0]
    right = np.linalg.qr(rng.standard_normal((columns, columns)))[0]
    spectrum = np.zeros((rows, columns))
    spectrum[np.arange(len(values)), np.arange(len(values))] = values
    return left @ spectrum @ right.T


@settings(max_examples=1000)
@given(st.integers(1, 6), st.integers(1, 20), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(['random', 'low_rank', 'near_threshold', 'at_threshold', 'tiny', 'huge',
                        'gap', 'two_gaps']),
       st.integers(0, 5))
def test_certain_rank_is_the_svd_rank_or_declines(rows, columns, seed, kind, drop):
    # The QR rank replaces the SVD's only when provably equal, and its normal of a span
    # one short of full must be the SVD's (up to sign) within ALIGNMENT_TOL.
    rng = np.random.default_rng(seed)
    size = min(rows, columns)
    values = np.sort(rng.uniform(0.1, 10.0, size))[::-1]
    if kind == 'low_rank':
        values[max(0, size - 1 - drop):] = 0.0
    elif kind == 'near_threshold':
        values[-1] = RANK_TOL * max(1.0, values[0]) * 10.0 ** rng.uniform(-4, 4)
    elif kind == 'at_threshold':
        values[-1] = RANK_TOL * max(1.0, values[0]) * 10.0 ** rng.uniform(-0.3, 0.3)
    elif kind == 'tiny':
        values *= 1e-12
    elif kind == 'huge':
        values *= 1e12
    elif kind == 'gap':
        values[-1] = values[0] * 10.0 ** rng.uniform(-16, -8)
    elif kind == 'two_gaps' and size > 1:
        values[-2] = values[0] * 10.0 ** rng.uniform(-6, -3)
        values[-1] = values[0] * 10.0 ** rng.uniform(-16, -11)
    base = _matrix_with_spectrum(rng, rows, columns, values)
    matrix = np.vstack([rng.standard_normal((2, columns)), base])   # rows 2: are S
    used = np.ones(columns, dtype=bool)
    if columns > 2:
        extra = np.hstack([matrix, rng.standard_normal((rows + 2, 3))])
        used = np.concatenate([used, np.zeros(3, dtype=bool)])
        matrix = extra
    normal = np.full(rows, np.nan)
    certain = certain_rank(np.ascontiguousarray(matrix), 2, used, normal)
    singular = np.linalg.svd(base, compute_uv=False)
    svd_rank = int(np.count_nonzero(singular > RANK_TOL * max(1.0, singular[0])))
    if certain < 0:
        # It may only decline; it must not decline a clear full-rank matrix.
        assert not (kind == 'random' and values[-1] > 1e-3 * values[0] and values[0] > 1e-3)
        return
    assert certain == svd_rank
    if certain == rows - 1:
        left = np.linalg.svd(base)[0][:, -1]
        assert np.linalg.norm(normal) == pytest.approx(1.0, abs=1e-12)
        # ALIGNMENT_TOL bounds the angle; the SVD's own vector is good to ~1e-10 here.
        assert min(np.linalg.norm(normal - left), np.linalg.norm(normal + left)) <= 1e-9
        assert np.abs(normal @ base).max() <= 1e-9 * max(1.0, values[0])


def test_certain_rank_declines_a_rank_the_qr_diagonal_misjudges():
    # Every entry of rows 1 and 2 is below the threshold, their norms are above it: QR's
    # diagonal says rank 1, the SVD says 3.  Only the bound on ||R22|| catches it.
    small = 0.7 * RANK_TOL
    matrix = np.zeros((3, 9))
    matrix[0, 0] = 1.0
    matrix[1, 1:5] = small
    matrix[2, 5:9] = small
    singular = np.linalg.svd(matrix, compute_uv=False)
    assert np.count_nonzero(singular > RANK_TOL) == 3
    assert certain_rank(matrix, 0, np.ones(9, dtype=bool), np.empty(3)) == -1


def test_certain_rank_declines_non_finite_and_empty():
    normal = np.empty(6)
    matrix = np.ones((6, 8))
    assert certain_rank(matrix, 0, np.zeros(8, dtype=bool), normal) == -1
    matrix[2, 3] = np.nan
    assert certain_rank(matrix, 0, np.ones(8, dtype=bool), normal) == -1
    assert certain_rank(np.eye(6), 0, np.ones(6, dtype=bool), normal) == 6


def test_simplex_matches_highs_on_grasp_lps():
    points, normals = spheroid_grasps(np.random.default_rng(9), 300)
    for p, n in zip(points, normals):
        wrenches = primitive_wrenches(make_grasp(p, n, 0.4, 12))
        matrix, reference = central_axis_lp(wrenches, 0)
        target = np.zeros(6)
        target[:3] = -wrenches.grasp.normals[0]
        status, objective, _ = _solve(matrix, target)
        assert (status == OPTIMAL) == (reference.status == 'optimal')
        if status == OPTIMAL:
            assert objective == pytest.approx(reference.objective, rel=1e-9)


@pytest.mark.parametrize('dimension', [2, 3])
def test_kernel_cone_edges_are_the_reference_cones(dimension):
    """One cone table serves every grasp of a slice; each grasp gets wrenches.py's edges."""
    rng = np.random.default_rng(11)
    for edges_per_cone in (3, 4, 7, 12):
        cosines, sines = cone_table(edges_per_cone)
        for _ in range(20):
            normals = rng.standard_normal((5, dimension))
            normals /= np.linalg.norm(normals, axis=1, keepdims=True)
            friction = rng.uniform(0.1, 1.5, 5)
            friction[rng.random(5) < 0.3] = 0.0
            expected, contact_index = wrenches.cone_edges(normals, friction, edges_per_cone)
            edges = np.full(expected.shape, np.nan)
            contact_of = np.full(len(expected), -1, dtype=np.int64)
            cone_edges_into(normals, friction, edges_per_cone, cosines, sines, edges,
                            contact_of)
            np.testing.assert_allclose(edges, expected, rtol=0, atol=1e-14)
            np.testing.assert_array_equal(contact_of, contact_index)


def _assert_engines_agree(points, normals, friction, cone_edges, methods=LP_METHODS):
    fast = evaluate_batch(points, normals, friction=friction, cone_edges=cone_edges,
                          method=methods)
    reference = evaluate_batch(points, normals, friction=friction, cone_edges=cone_edges,
                               method=methods + ('exact',), engine='reference')
    assert fast.errors == reference.errors
    for index in range(len(fast)):
        if not reference.valid[index]:
            continue
        marginal = reference.marginal[index]
        for method in methods:
            if not marginal:
                assert fast.verdicts[method][index] == reference.verdicts[method][index], (
                    index, method, fast.reasons[method][index],
                    reference.reasons[method][index])
            a = getattr(fast, VALUES[method])[index]
            b = getattr(reference, VALUES[method])[index]
            if math.isfinite(b) and not marginal:
                assert a == pytest.approx(b, rel=1e-9, abs=1e-9), (index, method)
        assert fast.marginal[index] == marginal
    return fast


@settings(max_examples=80)
@given(grasps())
def test_fast_engine_matches_reference_on_random_grasps(grasp):
    _assert_engines_agree(grasp.points[None], grasp.normals[None], grasp.friction,
                          grasp.cone_edges)


def test_fast_engine_matches_reference_on_spheroid_batch():
    points, normals = spheroid_grasps(np.random.default_rng(2008), 400)
    fast = _assert_engines_agree(points, normals, 0.4, 12)
    assert 50 < fast.force_closure.sum() < 350


def test_fast_engine_matches_reference_on_marginal_box_grasps():
    """Box grasps often sit exactly on the boundary (t* = 0): the flags must agree too."""
    points, normals = box_contacts(np.random.default_rng(4), 4, batch=300)
    fast = _assert_engines_agree(points, normals, 0.5, 6)
    reference = evaluate_batch(points, normals, friction=0.5, cone_edges=6, method='exact',
                               engine='reference')
    boundary = np.abs(reference.margin * 24) <= 1e-7
    assert boundary.any()            # the data set does exercise the boundary
    np.testing.assert_array_equal(fast.marginal, reference.marginal)


def test_mixed_friction_and_invalid_grasps_in_one_batch():
    points, normals = spheroid_grasps(np.random.default_rng(6), 6)
    friction = np.full((6, 4), 0.4)
    friction[1, 2] = 0.0                     # mixed cone layout: reference path
    normals = normals.copy()
    normals[3, 0] = 0.0                      # invalid
    fast = _assert_engines_agree(points, normals, friction, 12)
    assert not fast.valid[3] and 'zero' in fast.errors[3]


def _untimed(result):
    return result.__class__(**{**result.__dict__, 'eval_time_us': 0.0})


def _row(batch, index):
    return _untimed(batch[index])


@settings(max_examples=150, deadline=None)
@given(grasps(), st.sampled_from(['p3', 'p4', 'exact', 'ray_shooting', 'epsilon', 'p4,p3,exact',
                                  'epsilon,exact']),
       st.sampled_from(['outward', 'inward']))
def test_evaluate_one_equals_a_batch_of_one(grasp, methods, direction):
    points, normals, friction = grasp.points, grasp.normals, grasp.friction
    evaluator = BatchEvaluator(cone_edges=grasp.cone_edges, method=methods,
                               normal_direction=direction)
    alone = evaluator.evaluate_one(points, normals, friction)
    assert _untimed(alone) == _row(evaluator([points], [normals], [friction]), 0)
    # ... and the grasp's row in a batch of two, which takes the general path.
    assert _untimed(alone) == _row(evaluator([points] * 2, [normals] * 2, [friction] * 2), 1)
    assert _untimed(alone) == _untimed(evaluate(points, normals, friction, grasp.cone_edges,
                                                methods, direction))


@settings(max_examples=150, deadline=None)
@given(grasps(), st.sampled_from(['p3', 'p4', 'exact', 'ray_shooting', 'p3,epsilon']),
       st.sampled_from(['column', 'per contact', 'none', 'nan', 'negative']),
       st.sampled_from(['plain', 'float32', 'strided', 'zero normal']))
def test_evaluate_one_of_cloud_columns_equals_the_general_path(grasp, methods, friction_kind,
                                                               layout):
    # The node's path for a cloud of one grasp: the columns of the rows the cloud stores,
    # as the one-grasp path gets them, against the same grasp inside a larger batch.
    points, normals = grasp.points, grasp.normals.copy()
    count, dimension = points.shape
    friction = np.full(count, grasp.friction)
    if friction_kind == 'per contact':
        friction = np.linspace(0.2, 0.9, count) * (grasp.friction > 0)
    elif friction_kind in ('nan', 'negative'):
        friction[-1] = np.nan if friction_kind == 'nan' else -0.1
    if layout == 'zero normal':
        normals[0] = 0.0
    columns = [points, normals] + ([] if friction_kind == 'none' else [friction[:, None]])
    rows = np.hstack(columns)
    if layout == 'float32':
        rows = rows.astype(np.float32)
    elif layout == 'strided':
        rows = np.repeat(rows, 2, axis=1)[:, ::2]
    evaluator = BatchEvaluator(cone_edges=grasp.cone_edges, method=methods)
    own = grasp.friction if friction_kind == 'none' else rows[:, -1]
    point_columns, normal_columns = rows[:, :dimension], rows[:, dimension:2 * dimension]
    alone = evaluator.evaluate_one(point_columns, normal_columns, own)
    batch = evaluator([point_columns] * 2, [normal_columns] * 2, [own] * 2)
    assert _untimed(alone) == _row(batch, 0) == _row(batch, 1)


def test_contacts_that_are_not_numbers_are_a_grasps_error():
    # As in a batch: a result with the error, not an exception.
    points = np.array([[1, 0, 0]] * 3, dtype=object)
    points[1, 2] = 'a'
    normals = np.array([[1.0, 0.0, 0.0]] * 3)
    result = BatchEvaluator().evaluate_one(points, normals)
    assert not result.valid and 'numeric' in result.error
    assert BatchEvaluator()([points], [normals]).errors == [result.error]


@pytest.mark.parametrize('methods', ['p3', 'p4,exact,ray_shooting', 'exact,p3,epsilon'])
def test_a_batch_of_one_equals_its_row_in_a_larger_batch(methods):
    """A batch of one takes its own shortcut; it must give exactly the group path's result."""
    rng = np.random.default_rng(9)
    points, normals = spheroid_grasps(rng, 40)
    friction = np.full((40, 4), 0.4)
    friction[3] = 0.0                        # frictionless
    friction[5, 1] = 0.0                     # mixed cone layout
    normals = normals.copy()
    normals[7, 2] = 0.0                      # invalid
    points[9, 0, 1] = np.nan                 # invalid
    box_points, box_normals = box_contacts(np.random.default_rng(4), 4, batch=20)
    points = np.concatenate([points, box_points])
    normals = np.concatenate([normals, box_normals])
    friction = np.concatenate([friction, np.full((20, 4), 0.5)])
    whole = evaluate_batch(points, normals, friction=friction, cone_edges=6, method=methods,
                           torque_origin=(0.1, 0.0, -0.2))
    evaluator = BatchEvaluator(cone_edges=6, method=methods, torque_origin=(0.1, 0.0, -0.2))
    alone_results = []
    for index in range(len(points)):
        one = evaluate_batch(points[index:index + 1], normals[index:index + 1],
                             friction=friction[index:index + 1], cone_edges=6,
                             method=methods, torque_origin=(0.1, 0.0, -0.2))
        assert len(one) == 1
        assert _row(one, 0) == _row(whole, index), index
        # The single-result shortcut, straight from the kernels into a GraspResult.
        alone = evaluator.evaluate_one(points[index], normals[index], friction[index])
        assert _untimed(alone) == _row(whole, index), index
        assert alone.eval_time_us >= 0.0
        alone_results.append(alone)
    stacked = evaluator.stack(alone_results)
    assert len(stacked) == len(whole)
    assert [_untimed(r) for r in stacked] == [_untimed(r) for r in whole]
    assert (stacked.cone_edges, stacked.torque_origin) == (whole.cone_edges, whole.torque_origin)
    np.testing.assert_array_equal(stacked.valid, whole.valid)
    np.testing.assert_array_equal(stacked.quality, whole.quality)
    assert not whole.valid[7] and not whole.valid[9]


def test_slices_do_not_change_results():
    points, normals = spheroid_grasps(np.random.default_rng(7), 100)
    whole = evaluate_batch(points, normals, friction=0.4, method='p3,exact')
    calls = []
    sliced = evaluate_batch(points, normals, friction=0.4, method='p3,exact', slice_size=7,
                            progress=lambda done, total: calls.append(done))
    np.testing.assert_array_equal(whole.quality, sliced.quality)
    np.testing.assert_array_equal(whole.margin, sliced.margin)
    assert calls[-1] == 100 and len(calls) >= 15


def test_single_evaluate_equals_reference_engine():
    points, normals = spheroid_grasps(np.random.default_rng(8), 30)
    for p, n in zip(points, normals):
        fast = evaluate(p, n, friction=0.4, method='all')
        reference = evaluate(p, n, friction=0.4, method='all', engine='reference')
        assert dict(fast.verdicts) == dict(reference.verdicts)
        assert dict(fast.codes) == dict(reference.codes)
        # Epsilon from the inner hull is qhull's to 1e-9 relative, not to the last bit.
        assert fast.epsilon == pytest.approx(reference.epsilon, rel=1e-9, abs=0.0)
        for name in ('q_p3', 'q_p4', 'margin', 'z_star'):
            a, b = getattr(fast, name), getattr(reference, name)
            assert a == b or a == pytest.approx(b, rel=1e-7)


def test_unknown_engine_is_refused():
    with pytest.raises(ValueError, match='engine'):
        evaluate([[1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]], engine='gpu')
