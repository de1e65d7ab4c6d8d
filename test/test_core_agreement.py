"""Every method agrees with the exact LP test, the ground truth, on non-marginal grasps."""

import collections
import math
import re

from grasp_quality import evaluate
from grasp_quality.core import make_grasp, primitive_wrenches
from grasp_quality.core.central_axis import central_axis_lp
from grasp_quality.core.codes import Code
from grasp_quality.core.positive_span import rank
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_strategies import grasps
from hypothesis import given, settings
import numpy as np
import pytest

QUALITATIVE = ('p3', 'p4', 'ray_shooting', 'epsilon')


def _evaluate_all(grasp):
    """Return every method by the compiled engine, and the ground truth: scipy's exact LP."""
    arrays = (grasp.points, grasp.normals)
    options = {'friction': grasp.friction, 'cone_edges': grasp.cone_edges}
    return (evaluate(*arrays, method=('exact',) + QUALITATIVE, **options),
            evaluate(*arrays, method='exact', engine='reference', **options))


def _check_agreement(result, truth):
    exact_says = truth.verdicts['exact']
    for method in ('exact',) + QUALITATIVE:
        assert result.verdicts[method] == exact_says, (method, result.reasons, truth.reasons)
    if exact_says:
        assert result.epsilon > 0 and math.isfinite(result.q_p3)
        assert math.isfinite(result.q_p4) and result.z_star < 1
    else:
        assert result.epsilon == 0 and result.q_p3 == math.inf and result.q_p4 == math.inf


@settings(max_examples=300)
@given(grasps())
def test_methods_agree_with_exact(grasp):
    result, truth = _evaluate_all(grasp)
    if not truth.marginal:
        _check_agreement(result, truth)


@settings(max_examples=150)
@given(grasps(planar=True))
def test_planar_methods_agree_with_exact(grasp):
    result, truth = _evaluate_all(grasp)
    if not truth.marginal:
        _check_agreement(result, truth)


@settings(max_examples=100)
@given(grasps(frictionless=True))
def test_frictionless_methods_agree_with_exact(grasp):
    result, truth = _evaluate_all(grasp)
    if not truth.marginal:
        _check_agreement(result, truth)


@settings(max_examples=200)
@given(grasps())
def test_ray_shooting_is_dual_of_exact(grasp):
    result = evaluate(grasp.points, grasp.normals, friction=grasp.friction,
                      cone_edges=grasp.cone_edges, method='exact,ray_shooting')
    count = primitive_wrenches(make_grasp(grasp.points, grasp.normals, grasp.friction,
                                          grasp.cone_edges)).count
    if result.margin == -math.inf:
        assert result.z_star == math.inf
    else:
        assert result.z_star == pytest.approx(1.0 - count * result.margin, abs=1e-9)


def test_spheroid_data_set_has_both_verdicts_and_full_agreement():
    """Fig. 3's data set: a fixed sample must contain both classes and agree everywhere."""
    points, normals = spheroid_grasps(np.random.default_rng(2008), 200)
    verdicts = collections.Counter()
    for p, n in zip(points, normals):
        result = evaluate(p, n, friction=0.4, cone_edges=12,
                          method=('exact',) + QUALITATIVE)
        truth = evaluate(p, n, friction=0.4, cone_edges=12, method='exact', engine='reference')
        assert not truth.marginal
        _check_agreement(result, truth)
        verdicts[result.force_closure] += 1
    assert verdicts[True] >= 40 and verdicts[False] >= 40, verdicts


def _antipodal_grasp(third_point, third_normal):
    points = [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), third_point]
    normals = [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), third_normal]
    return points, normals


# Contacts 0 and 1 squeeze along the x axis.  The third finger decides: (0, 1, 0) with a
# sideways cone resists rotation about x; a cone tilted 45 degrees beyond a 0.3 friction
# cone (half-angle 16.7 degrees) can only push one way about x, so it does not.
ANTIPODAL_CASES = [
    ((0.0, 1.0, 0.0), (0.0, 1.0, 0.0), True),
    ((0.0, 0.6, 0.8), (0.0, 0.6, 0.8), True),
    ((0.6, 0.8, 0.0), (0.6, 0.8, 0.0), True),
    ((0.0, 1.0, 0.0), (0.0, 0.7071, -0.7071), False),
]


@pytest.mark.parametrize('third_point, third_normal, closure', ANTIPODAL_CASES)
@pytest.mark.parametrize('friction, cone_edges', [
    (0.3, 4),                 # only opposite edge pairs balance: rank(M) = 1
    ([0.3, 0.0, 0.3], 12),    # frictionless contact 1, a single edge: rank(M) = 0
])
def test_m_ball_branch_decides_antipodal_grasps(third_point, third_normal, closure,
                                                friction, cone_edges):
    """Contact 1 pushes straight at contact 0: the LP support torques have rank < 2."""
    points, normals = _antipodal_grasp(third_point, third_normal)
    result = evaluate(points, normals, friction=friction, cone_edges=cone_edges,
                      method='p3,exact,p4,ray_shooting,epsilon')
    torque_rank = result.details['p3']
    assert torque_rank < 2, result.reasons['p3']
    assert f'rank(M) = {torque_rank}' in result.reasons['p3']
    truth = evaluate(points, normals, friction=friction, cone_edges=cone_edges,
                     method='exact', engine='reference')
    assert not truth.marginal
    _check_agreement(result, truth)
    if np.ndim(friction) == 0:
        # rank(M) < 2 leaves a complement of dimension 2 or more: m_ball decides.
        assert result.codes['p3'] == (Code.P3_SPANS if closure else Code.P3_NOT_INSIDE)
        assert result.force_closure is closure
    else:
        # Contact 1 is frictionless and on the squeeze axis: nothing resists rotation
        # about the line from contact 0 to contact 2, so the torques are flat.
        assert result.codes['p3'] == Code.P3_FLAT
        assert 'flat' in result.reasons['p3']
        assert not result.force_closure


def _naive_p3(points, normals, friction):
    """Alg. 1 with M built from all torques, the variant docs/conventions.md warns against."""
    wrenches = primitive_wrenches(make_grasp(points, normals, friction, 12))
    matrix, solution = central_axis_lp(wrenches, 0)
    return solution.status == 'optimal' and rank(matrix[3:]) == 3


def test_support_torques_avoid_the_false_positives_of_all_torques():
    """With 3 contacts, ranking all torques accepts non-FC grasps; our P3 does not."""
    points, normals = spheroid_grasps(np.random.default_rng(5), 300, count=3)
    naive_false_positives = 0
    for p, n in zip(points, normals):
        result = evaluate(p, n, friction=0.4, method='p3,exact')
        if result.marginal:
            continue
        assert result.verdicts['p3'] == result.verdicts['exact']
        naive_false_positives += _naive_p3(p, n, 0.4) and not result.verdicts['exact']
    assert naive_false_positives > 0


def test_rank_two_branch_is_exercised():
    """Prop. 5's rank-2 case (moments about N_P) must occur and agree with exact."""
    points, normals = spheroid_grasps(np.random.default_rng(11), 400)
    seen = collections.Counter()
    for p, n in zip(points, normals):
        result = evaluate(p, n, friction=0.4, method='p3,exact')
        match = re.search(r'rank\(M\) = (\d)', result.reasons['p3'])
        if match and not result.marginal:
            seen[(match.group(1), result.force_closure)] += 1
            assert result.verdicts['p3'] == result.verdicts['exact']
    assert seen[('2', True)] + seen[('2', False)] > 0, seen
