"""The compiled epsilon: qhull's verdicts, codes, flags and values, without the whole hull."""

from grasp_quality import evaluate_batch
from grasp_quality.core import batched
from grasp_quality.core.codes import Code
from grasp_quality.core.epsilon_kernel import epsilon_kernel, first_capacity, ray_facet_support
from grasp_quality.core.kernels import (grasp_wrenches, margin_kernel, NEEDS_REFERENCE,
                                        NOT_CLOSURE, workspace)
from grasp_quality.core.random_grasps import box_contacts, spheroid_grasps
from grasp_strategies import grasps
from hypothesis import given, settings
import numpy as np
import pytest
from scipy.spatial import ConvexHull


def _assert_same_epsilon(fast, reference):
    """Every grasp: qhull's verdict, code, detail and flag, and its epsilon to 1e-9."""
    assert fast.errors == reference.errors
    for index in range(len(fast)):
        if not reference.valid[index]:
            continue
        expected = (bool(reference.verdicts['epsilon'][index]),
                    int(reference.codes['epsilon'][index]),
                    int(reference.details['epsilon'][index]), bool(reference.marginal[index]))
        got = (bool(fast.verdicts['epsilon'][index]), int(fast.codes['epsilon'][index]),
               int(fast.details['epsilon'][index]), bool(fast.marginal[index]))
        assert got == expected, (index, fast.reasons['epsilon'][index],
                                 reference.reasons['epsilon'][index])
        assert fast.epsilon[index] == pytest.approx(reference.epsilon[index], rel=1e-9,
                                                    abs=0.0), index


def _both_engines(points, normals, friction, cone_edges):
    fast = evaluate_batch(points, normals, friction=friction, cone_edges=cone_edges,
                          method='epsilon')
    reference = evaluate_batch(points, normals, friction=friction, cone_edges=cone_edges,
                               method='epsilon', engine='reference')
    _assert_same_epsilon(fast, reference)
    return fast


def _left_to_qhull(points, normals, friction, cone_edges):
    """Return the kernel's NEEDS_REFERENCE rows for valid grasps of one cone layout."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    friction_array = np.full(points.shape[:2], float(friction))
    origin = np.zeros(points.shape[2])
    good, unit, radius = batched.prepare_group(
        points, np.ascontiguousarray(normals, dtype=np.float64), friction_array, cone_edges,
        -1.0, origin, 0.0)
    assert good.all()
    code, _, _, _ = batched.run_group('epsilon', points, unit, friction_array, cone_edges,
                                      origin, radius)
    return code == NEEDS_REFERENCE


@settings(max_examples=300, deadline=None)
@given(grasps())
def test_fast_epsilon_is_qhulls_on_random_grasps(grasp):
    # Spatial and planar, frictional and frictionless, spheres, ellipsoids and boxes.
    _both_engines(grasp.points[None], grasp.normals[None], grasp.friction, grasp.cone_edges)


@pytest.mark.parametrize('cone_edges, count', [(12, 300), (24, 60)])
def test_fig3_grasps_need_no_qhull(cone_edges, count):
    points, normals = spheroid_grasps(np.random.default_rng(2008), count)
    fast = _both_engines(points, normals, 0.4, cone_edges)
    assert 0 < fast.force_closure.sum() < count
    assert not _left_to_qhull(points, normals, 0.4, cone_edges).any()


@pytest.mark.parametrize('count, friction, cone_edges', [(3, 1.0, 4), (4, 0.5, 6)])
def test_box_grasps_match_qhull_where_the_kernel_defers_to_it(count, friction, cone_edges):
    # Contacts on the faces of a box: the origin on the hull's boundary (equilibrium only)
    # and all contacts on one face (wrenches flat for qhull, full rank for the SVD) occur.
    points, normals = box_contacts(np.random.default_rng(4), count, batch=300)
    fast = _both_engines(points, normals, friction, cone_edges)
    codes = fast.codes['epsilon']
    assert {Code.EPSILON_CLOSURE, Code.EPSILON_NOT_INSIDE} <= set(codes.tolist())
    assert Code.EQUILIBRIUM_BALANCE in set(codes.tolist())
    deferred = _left_to_qhull(points, normals, friction, cone_edges)
    # The kernel proves every other outcome; qhull's own error numbers are left to qhull.
    np.testing.assert_array_equal(deferred, codes == Code.EPSILON_QHULL_FLAT)


def test_grasps_within_the_margin_are_qhulls():
    # Four fingers around a disc with almost no friction: the exact test finds a clear
    # margin (the uniform combination balances), epsilon is mu (the torques' reach), inside
    # the marginal band up to mu = 1e-7.
    angles = np.array([0.0, 0.5, 1.0, 1.5]) * np.pi
    points = np.stack([np.cos(angles), np.sin(angles)], axis=1)[None]
    for friction, inside in ((1e-8, False), (5e-8, False), (2e-7, True)):
        fast = _both_engines(points, points, friction, 12)
        assert fast.verdicts['epsilon'][0] is np.bool_(inside)
        assert fast.marginal[0] is np.bool_(not inside)
        assert _left_to_qhull(points, points, friction, 12)[0] is np.bool_(not inside)


def test_collinear_contacts_are_rank_flat_without_qhull():
    points = np.array([[[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    normals = np.array([[[0.0, 0.0, 1.0]] * 3])
    fast = _both_engines(points, normals, 0.5, 8)
    assert fast.codes['epsilon'][0] == Code.EPSILON_RANK_FLAT and fast.details['epsilon'][0] == 5
    assert not _left_to_qhull(points, normals, 0.5, 8)[0]


def _margin_inputs(points, normals, friction, cone_edges):
    points = np.ascontiguousarray(points)
    friction_array = np.full(points.shape[:2], friction)
    origin = np.zeros(3)
    _, unit, radius = batched.prepare_group(points, np.ascontiguousarray(normals),
                                            friction_array, cone_edges, -1.0, origin, 0.0)
    columns = points.shape[1] * cone_edges
    return (points, unit, friction_array, cone_edges, origin, radius, columns)


def test_epsilon_kernel_grows_its_workspace():
    # 8 contacts: the inner hull needs more facets than a tiny first workspace holds.
    points, normals = spheroid_grasps(np.random.default_rng(12), 40, count=8)
    arguments = _margin_inputs(points, normals, 0.4, 12)
    margin_code, _, _, margin_detail = margin_kernel(*arguments)
    roomy = epsilon_kernel(*arguments, margin_code, margin_detail,
                           first_capacity(arguments[-1]))
    cramped = epsilon_kernel(*arguments, margin_code, margin_detail, 8)
    assert (roomy[0] != NEEDS_REFERENCE).all() and (roomy[1] > 0).sum() > 20
    for a, b in zip(roomy, cramped):
        np.testing.assert_array_equal(a, b)


def test_ray_facet_is_a_hull_facet_the_origin_lies_beyond():
    points, normals = spheroid_grasps(np.random.default_rng(21), 120)
    arguments = _margin_inputs(points, normals, 0.4, 12)
    margin_code, _, _, _ = margin_kernel(*arguments)
    columns = arguments[-1]
    edges, matrix, lp, contact_of, tableau, basis, x, target = workspace(6, columns, 3)
    checked = 0
    for b in np.flatnonzero(margin_code == NOT_CLOSURE):
        grasp_wrenches(points[b], arguments[1][b], arguments[2][b], 12, arguments[4],
                       arguments[5][b], edges, matrix, contact_of)
        hull_points = np.ascontiguousarray(matrix.T)
        scale = float(np.abs(matrix).max())
        support = ray_facet_support(matrix, hull_points, scale, lp, target, tableau, basis,
                                    x, np.empty((1, 6), dtype=np.int64), np.empty((6, 6)),
                                    np.empty(6, dtype=np.int64), np.empty((1, 6)))
        hull = ConvexHull(hull_points)
        facet_supports = -hull.equations[:, -1]
        # It is one of qhull's facets, and the origin lies beyond it ...
        assert np.abs(facet_supports - support).min() <= 1e-9 * scale
        assert support < 0.0
        # ... so qhull's radius (minus the farthest the origin lies beyond a facet) is at
        # most its support.
        assert facet_supports.min() <= support + 1e-12 * scale
        checked += 1
    assert checked > 50
