"""The core's public API: Fig. 2, invariances, batches, validation, purity."""

import math
import subprocess
import sys

from grasp_quality import evaluate, evaluate_batch, InvalidGraspError, METHODS
from grasp_quality.core import make_grasp, primitive_wrenches
from grasp_quality.core.codes import Code
from grasp_quality.core.linprog import ReferenceBudget
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.core.wrenches import tangent_frames
from grasp_strategies import grasps
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

FIG2_POINTS = [(2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 2.0), (1.2, -2.0, 0.0)]
FIG2_INWARD = [(-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)]
VALUES = ('q_p3', 'q_p4', 'margin', 'z_star', 'epsilon')


@pytest.mark.parametrize('cone_edges', [4, 8, 12, 20])
@pytest.mark.parametrize('friction, closure', [(0.5, True), (0.4, True), (1.0, True),
                                               (0.3, False)])
@pytest.mark.parametrize('method', METHODS)
def test_fig2_grasp(method, friction, closure, cone_edges):
    result = evaluate(FIG2_POINTS, FIG2_INWARD, friction=friction, cone_edges=cone_edges,
                      method=method, normal_direction='inward')
    assert result.force_closure is closure
    assert not result.marginal
    assert result.method == method


def test_fig2_values_are_consistent():
    result = evaluate(FIG2_POINTS, FIG2_INWARD, friction=0.5, method='all',
                      normal_direction='inward')
    assert set(result.verdicts) == set(METHODS)
    assert 0 < result.q_p3 < math.inf and 0 < result.q_p4 < math.inf
    assert result.quality == result.q_p3
    # 4 contacts x 12 edges: z* = 1 - 48 t*.
    assert result.z_star == pytest.approx(1 - 48 * result.margin, abs=1e-9)
    assert result.epsilon > 0


def test_edges_follow_the_conventions():
    grasp = make_grasp(FIG2_POINTS, FIG2_INWARD, friction=0.5, cone_edges=12,
                       normal_direction='inward')
    wrenches = primitive_wrenches(grasp)
    frames = tangent_frames(grasp.normals)
    for j in range(12):
        angle = 2 * math.pi * j / 12
        local = np.array([0.5 * math.cos(angle), 0.5 * math.sin(angle), 1.0])
        expected = frames[0] @ local
        np.testing.assert_allclose(wrenches.edges[j], expected, atol=1e-15)
        # s_j' z = 1: edges are not unit vectors.
        assert wrenches.edges[j] @ grasp.normals[0] == pytest.approx(1.0)
    radius = max(np.linalg.norm(FIG2_POINTS, axis=1))
    np.testing.assert_allclose(wrenches.matrix[3:, 0],
                               np.cross(FIG2_POINTS[0], wrenches.edges[0]) / radius)


def _all_values(grasp, **overrides):
    arguments = {'friction': grasp.friction, 'cone_edges': grasp.cone_edges, 'method': 'all'}
    arguments.update(overrides)
    points = arguments.pop('points', grasp.points)
    normals = arguments.pop('normals', grasp.normals)
    return evaluate(points, normals, **arguments)


def _assert_same(first, second, fields=VALUES, rel=1e-7):
    assert dict(first.verdicts) == dict(second.verdicts)
    for name in fields:
        a, b = getattr(first, name), getattr(second, name)
        if math.isfinite(a):
            assert b == pytest.approx(a, rel=rel, abs=1e-9), name
        else:
            assert a == b, name


def _rotation_about_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _random_rotation(rng, dimension):
    q, r = np.linalg.qr(rng.standard_normal((dimension, dimension)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@settings(max_examples=60)
@given(grasps(), st.integers(0, 2 ** 32 - 1))
def test_rigid_motion_leaves_everything_unchanged(grasp, seed):
    """
    Move contacts and torque origin together: verdicts and qualities stay.

    The tangent frame is fixed in the object frame (docs/conventions.md), so a general 3-D
    rotation turns each polyhedral cone about its axis and changes finite-m qualities.
    Exact invariance holds for translations, for rotations about x of contacts that all
    use e_x as helper, for frictionless grasps (no frame) and for planar grasps.
    """
    rng = np.random.default_rng(seed)
    dimension = grasp.points.shape[1]
    frame_free = dimension == 2 or grasp.friction == 0
    if frame_free:
        rotation = _random_rotation(rng, dimension)
    elif np.all(np.abs(grasp.normals[:, 0]) < 0.9):
        rotation = _rotation_about_x(rng.uniform(0, 2 * math.pi))
    else:
        rotation = np.eye(3)
    origin = rng.uniform(-0.3, 0.3, dimension)
    shift = rng.uniform(-5, 5, dimension)
    before = _all_values(grasp, torque_origin=origin)
    after = _all_values(grasp, points=grasp.points @ rotation.T + shift,
                        normals=grasp.normals @ rotation.T,
                        torque_origin=rotation @ origin + shift)
    if not before.marginal:
        _assert_same(before, after)


@settings(max_examples=60)
@given(grasps(), st.randoms(use_true_random=False))
def test_permuting_contacts_keeps_the_verdict(grasp, random):
    order = list(range(len(grasp.points)))
    random.shuffle(order)
    before = _all_values(grasp)
    after = _all_values(grasp, points=grasp.points[order], normals=grasp.normals[order])
    if not before.marginal:
        # Q_P3 depends on which contact plays c_1; the others are symmetric.
        _assert_same(before, after, fields=('q_p4', 'margin', 'z_star', 'epsilon'))


@settings(max_examples=60)
@given(grasps(), st.floats(0.1, 10.0))
def test_inward_normals_give_identical_results(grasp, length):
    outward = _all_values(grasp)
    inward = _all_values(grasp, normals=-length * grasp.normals, normal_direction='inward')
    _assert_same(outward, inward, rel=1e-12)
    assert outward.marginal == inward.marginal


def test_scaling_the_object_leaves_qualities_unchanged():
    """Torques are divided by the object radius, so qualities are scale-free."""
    result = evaluate(FIG2_POINTS, FIG2_INWARD, 0.5, method='all', normal_direction='inward')
    scaled = evaluate(np.multiply(FIG2_POINTS, 7.5), FIG2_INWARD, 0.5, method='all',
                      normal_direction='inward')
    _assert_same(result, scaled, rel=1e-9)


def test_torque_origin_changes_qualities_not_verdicts():
    base = evaluate(FIG2_POINTS, FIG2_INWARD, 0.5, method='all', normal_direction='inward')
    moved = evaluate(FIG2_POINTS, FIG2_INWARD, 0.5, method='all', normal_direction='inward',
                     torque_origin=[0.5, 0.2, -0.1], object_radius=3.0)
    assert dict(base.verdicts) == dict(moved.verdicts)
    assert moved.object_radius == 3.0 and moved.torque_origin == (0.5, 0.2, -0.1)
    assert moved.epsilon != pytest.approx(base.epsilon)


def test_batch_equals_single_including_invalid_grasps():
    rng = np.random.default_rng(3)
    from grasp_quality.core.random_grasps import spheroid_grasps
    points, normals = spheroid_grasps(rng, 12)
    points, normals = list(points), list(normals)
    friction = [0.4] * 12
    normals[2] = normals[2].copy()
    normals[2][1] = 0.0 * normals[2][1]
    normals[2][:] = 0.0                       # zero normal
    points[5] = points[5].copy()
    points[5][0, 0] = math.nan                # NaN point
    friction[7] = -0.1                        # negative friction
    points[9] = points[9][:, :2]              # shape mismatch
    batch = evaluate_batch(points, normals, friction=friction, method='p3,exact,epsilon')
    assert len(batch) == 12
    assert batch.valid.tolist() == [i not in (2, 5, 7, 9) for i in range(12)]
    for index in range(12):
        try:
            single = evaluate(points[index], normals[index], friction=friction[index],
                              method='p3,exact,epsilon')
        except InvalidGraspError as error:
            assert batch.errors[index] == str(error)
            assert not batch.force_closure[index] and math.isnan(batch.quality[index])
            assert batch[index].error == str(error)
            continue
        assert batch.errors[index] is None
        assert batch.force_closure[index] == single.force_closure
        assert batch.quality[index] == single.quality
        assert batch.verdicts['exact'][index] == single.verdicts['exact']
        for name in ('q_p3', 'margin', 'epsilon'):
            assert getattr(batch, name)[index] == getattr(single, name)
        assert math.isnan(batch.q_p4[index])   # not computed


def _batch_columns(batch):
    """Everything a BatchResult holds except the timing."""
    return {name: (value.tolist() if isinstance(value, np.ndarray) else value)
            for name, value in vars(batch).items() if name != 'eval_time_us'} | {
        'verdicts': {m: v.tolist() for m, v in batch.verdicts.items()}}


@pytest.mark.parametrize('kwargs', [
    {}, {'method': 'p4,exact', 'cone_edges': 8}, {'method': 'ray_shooting,epsilon'},
    {'normal_direction': 'inward', 'torque_origin': (0.1, 0.0, -0.2), 'object_radius': 3.0},
    {'torque_origin': np.array([0.1, 0.0, -0.2])}, {'engine': 'reference', 'method': 'p3'}])
def test_a_kept_evaluator_equals_evaluate_batch(kwargs):
    from grasp_quality import BatchEvaluator
    from grasp_quality.core.random_grasps import spheroid_grasps
    points, normals = spheroid_grasps(np.random.default_rng(5), 6)
    normals[4, 0] = 0.0                                 # one invalid grasp
    evaluator = BatchEvaluator(**kwargs)
    for rows in (slice(0, 6), slice(4, 5), slice(1, 2)):    # a batch, and batches of one
        expected = evaluate_batch(points[rows], normals[rows], friction=0.4, **kwargs)
        np.testing.assert_equal(_batch_columns(evaluator(points[rows], normals[rows], 0.4)),
                                _batch_columns(expected))     # NaN equals NaN here


def test_arguments_are_checked_by_value_and_type():
    # A bad value raises every time, and equal values of other types are told apart.
    points, normals = np.array([FIG2_POINTS]), -np.array([FIG2_INWARD])
    for _ in range(2):
        with pytest.raises(ValueError, match='unknown method'):
            evaluate_batch(points, normals, method='p5')
        with pytest.raises(InvalidGraspError, match='normal_direction'):
            evaluate_batch(points, normals, normal_direction='sideways')
    assert evaluate_batch(points, normals, cone_edges=12).valid.all()
    as_float = evaluate_batch(points, normals, cone_edges=12.5)
    assert not as_float.valid.any() and 'cone_edges' in as_float.errors[0]
    one = evaluate_batch(points, normals, cone_edges=1)     # a valid count, too few edges
    as_bool = evaluate_batch(points, normals, cone_edges=True)     # True == 1, but a bool
    assert as_bool.code[0] == Code.CONE_EDGES_INVALID
    assert one.code[0] == Code.CONE_EDGES_TOO_FEW and one.detail[0] == 1
    assert 'positive integer' in as_bool.errors[0] and as_bool.errors[0] != one.errors[0]
    assert evaluate_batch(points, normals, torque_origin=[0.0, 0.0, 0.0]).valid.all()


def test_batch_accepts_ragged_grasps():
    points = [np.array(FIG2_POINTS), np.array([(1.0, 0.0), (-1.0, 0.0)])]
    normals = [-np.array(FIG2_INWARD), np.array([(1.0, 0.0), (-1.0, 0.0)])]
    batch = evaluate_batch(points, normals, friction=[0.5, [0.3, 0.3]], method='exact')
    assert batch.valid.all() and batch.force_closure.tolist() == [True, True]
    assert [r.dimension for r in batch] == [3, 2]


def test_batch_accepts_arrays_and_reports_progress():
    rng = np.random.default_rng(4)
    from grasp_quality.core.random_grasps import spheroid_grasps
    points, normals = spheroid_grasps(rng, 30)
    calls = []
    batch = evaluate_batch(points, normals, friction=np.full(30, 0.4),
                           progress=lambda done, total: calls.append((done, total)))
    assert batch.force_closure.shape == (30,) and batch.quality.dtype == np.float64
    assert calls[-1] == (30, 30)
    assert [done for done, _ in calls] == sorted(done for done, _ in calls)
    per_contact = evaluate_batch(points, normals, friction=np.full((30, 4), 0.4))
    np.testing.assert_array_equal(per_contact.quality, batch.quality)


def _arguments(points, normals, **others):
    return {'points': points, 'normals': normals, **others}


@pytest.mark.parametrize('arguments, message', [
    (_arguments(points=[[0, 0, math.nan]], normals=[[1, 0, 0]]), 'points contain NaN'),
    (_arguments(points=[[0, 0, 0]], normals=[[math.inf, 0, 0]]), 'normals contain an infinite'),
    (_arguments(points=[[0, 0, 0], [1, 0, 0]], normals=[[1, 0, 0], [0, 0, 0]]),
     'normal of contact 1 is zero'),
    (_arguments(points=[[0, 0, 0]], normals=[[1, 0]]), 'same shape'),
    (_arguments(points=[[0, 0, 0, 0]], normals=[[1, 0, 0, 0]]), 'shape (n, 2) or (n, 3)'),
    (_arguments(points=np.zeros((0, 3)), normals=np.zeros((0, 3))), 'at least one contact'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], friction=-0.5), 'friction must be >= 0'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], friction=[0.5, 0.5]),
     'one value for each of the 1 contacts'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], cone_edges=2), 'cone_edges must be >= 3'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], cone_edges=2.5), 'positive integer'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], cone_edges='12'), 'positive integer'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], cone_edges=math.nan),
     'positive integer'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], normal_direction='up'),
     'normal_direction'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], torque_origin=[0, 0]), 'torque_origin'),
    (_arguments(points=[[1, 0, 0]], normals=[[1, 0, 0]], object_radius=-1.0), 'object_radius'),
    (_arguments(points=[['a', 0, 0]], normals=[[1, 0, 0]]), 'numeric'),
])
def test_invalid_input_raises_a_specific_error(arguments, message):
    with pytest.raises(InvalidGraspError, match=None) as info:
        evaluate(**arguments)
    assert isinstance(info.value, ValueError)
    assert message in str(info.value)


def _huge(kind):
    """Return evaluate's arguments for Fig. 2 with one value too large for its wrenches."""
    points, normals = np.array(FIG2_POINTS), np.array(FIG2_INWARD)
    friction = np.full(4, 0.5)
    origin = None
    if kind == 'points':
        points[2, 1] = -1e200
    elif kind == 'normals':
        normals[2] *= 1e155
    elif kind == 'friction':
        friction[2] = 1e155
    else:
        origin = (0.0, 1e151, 0.0)
    return points, normals, friction, origin


@pytest.mark.parametrize('engine', ['fast', 'reference'])
@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('kind, message', [
    ('points', 'contact 2: point coordinates too large (|x| > 1e150)'),
    ('normals', 'contact 2: normal components too large (|x| > 1e150)'),
    ('friction', 'contact 2: friction too large (> 1e150)'),
    ('torque_origin', 'torque_origin must be 3 finite numbers of at most 1e150')])
def test_values_whose_wrenches_would_overflow_are_invalid(kind, message, method, engine):
    points, normals, friction, origin = _huge(kind)
    with pytest.raises(InvalidGraspError) as info:
        evaluate(points, normals, friction, method=method, normal_direction='inward',
                 torque_origin=origin, engine=engine)
    assert str(info.value) == message
    # In a batch the grasp is marked invalid with the same error; the others are evaluated.
    batch = evaluate_batch([points, np.array(FIG2_POINTS)], [normals, np.array(FIG2_INWARD)],
                           [friction, 0.5], method=method, normal_direction='inward',
                           torque_origin=origin, engine=engine)
    assert batch.errors[0] == message and not batch.valid[0]
    if kind == 'torque_origin':             # shared by every grasp
        assert batch.errors == [message, message]
    else:
        assert batch.valid[1] and batch.force_closure[1] and batch.errors[1] is None


@settings(max_examples=60, deadline=None)
@given(grasps(), st.integers(-400, 600), st.sampled_from(['points', 'normals']),
       st.sampled_from(['fast', 'reference']))
def test_scaled_contacts_give_the_same_result_or_a_specific_error(grasp, exponent, which,
                                                                  engine):
    # A power of two scales every value exactly, so the wrenches are the same numbers
    # until they would overflow: then the grasp is refused, before any wrench is formed.
    if which == 'normals':
        exponent = abs(exponent)             # tiny normals are zero normals, tested above
    scale = 2.0 ** exponent
    points, normals = grasp.points, grasp.normals
    if which == 'points':
        points = points * scale
    else:
        normals = normals * scale
    arguments = {'friction': grasp.friction, 'cone_edges': grasp.cone_edges, 'method': 'all',
                 'engine': engine}
    scaled = points if which == 'points' else normals
    if np.abs(scaled).max() > 1e150:
        words = 'point coordinates' if which == 'points' else 'normal components'
        contact = int(np.argwhere(np.abs(scaled) > 1e150)[0][0])
        message = f'contact {contact}: {words} too large (|x| > 1e150)'
        with pytest.raises(InvalidGraspError) as info:
            evaluate(points, normals, **arguments)
        assert str(info.value) == message
        batch = evaluate_batch(points[None], normals[None], **arguments)
        assert batch.errors == [message]
        return
    result = evaluate(points, normals, **arguments)
    expected = evaluate(grasp.points, grasp.normals, **arguments)
    assert result.verdicts == expected.verdicts and result.reasons == expected.reasons
    for name in VALUES:
        assert getattr(result, name) == getattr(expected, name)
    radius = expected.object_radius * (scale if which == 'points' else 1.0)
    assert result.object_radius == radius


def test_unknown_method_is_a_value_error():
    with pytest.raises(ValueError, match='unknown method'):
        evaluate(FIG2_POINTS, FIG2_INWARD, method='p5')


def test_frictionless_cone_edges_are_not_checked():
    result = evaluate(FIG2_POINTS, FIG2_INWARD, friction=0.0, cone_edges=1,
                      normal_direction='inward', method='all')
    assert not result.force_closure     # 4 frictionless contacts: 4 wrenches < 7


@pytest.mark.parametrize('count', [1, 2])
@pytest.mark.parametrize('method', METHODS)
def test_too_few_contacts_is_a_verdict(count, method):
    points = [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)][:count]
    normals = [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)][:count]
    result = evaluate(points, normals, friction=0.5, method=method)
    assert result.valid and not result.force_closure and not result.marginal


def test_planar_two_finger_antipodal_grasp_is_force_closure():
    """In the plane, two opposed frictional fingers suffice (paper, Sec. II-B)."""
    result = evaluate([(1.0, 0.0), (-1.0, 0.0)], [(1.0, 0.0), (-1.0, 0.0)], friction=0.3,
                      method='all')
    assert all(result.verdicts.values()), result.reasons


def test_collinear_spatial_contacts_are_not_force_closure():
    points = [(-1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)]
    normals = [(-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)]
    result = evaluate(points, normals, friction=1.0, method='all')
    assert not any(result.verdicts.values())
    assert 'rank(W) = 5' in result.reasons['exact']


def test_core_imports_no_ros():
    code = ('import sys, grasp_quality, grasp_quality.core, grasp_quality.core.random_grasps; '
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rosidl_runtime_py", "sensor_msgs", "std_msgs")]; '
            'assert not bad, bad')
    subprocess.run([sys.executable, '-c', code], check=True)


def test_epsilon_survives_qhull_duplicate_ridges():
    """A Table I cube grasp on which plain qhull stops with QH6271 (dupridge)."""
    points = [[-0.03499999999991151, 0.015308691108188596, -0.035],
              [-0.034999999999847806, 0.035, 0.027102010828256112],
              [-0.03499999999973487, -0.035, 0.014025650575592276]]
    normals = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]
    result = evaluate(points, normals, friction=1.0, method='epsilon,exact')
    assert result.verdicts == {'epsilon': True, 'exact': True}, result.reasons
    reference = evaluate(points, normals, friction=1.0, method='epsilon', engine='reference')
    assert result.epsilon == pytest.approx(reference.epsilon, rel=1e-9) and reference.epsilon > 0


def test_construct_builds_what_init_builds_and_wants_every_field():
    from dataclasses import fields
    from grasp_quality.core.results import BatchResult, construct, GraspResult
    batch = evaluate_batch(np.array([FIG2_POINTS]), -np.array([FIG2_INWARD]), method='p3,exact')
    for value in (batch, batch[0]):
        cls = type(value)
        values = {f.name: getattr(value, f.name) for f in fields(cls)}
        built = construct(cls, values)
        assert type(built) is cls and repr(built) == repr(cls(**values))
        assert vars(built).keys() == vars(cls(**values)).keys()
        with pytest.raises(TypeError, match='needs a value for each of its fields'):
            construct(cls, {k: v for k, v in values.items() if k != 'method'})
    assert isinstance(batch, BatchResult) and isinstance(batch[0], GraspResult)


def test_a_reference_budget_bounds_the_reference_lps_and_nothing_else():
    points, normals = spheroid_grasps(np.random.default_rng(23), 8)
    friction = np.full((8, 4), 0.5)
    friction[:4, 0] = 0.0                  # the first four go to the reference functions
    free = evaluate_batch(points, normals, friction)
    with ReferenceBudget(1e6).applied() as budget:
        ample = evaluate_batch(points, normals, friction)
    assert 0.0 < 1e6 - budget.seconds < 1e6
    np.testing.assert_array_equal(ample.code, free.code)
    np.testing.assert_array_equal(ample.quality, free.quality)
    with ReferenceBudget(0.0).applied():
        spent = evaluate_batch(points, normals, friction)
    assert (spent.code[:4] == Code.P3_LP_FAILED).all() and spent.marginal[:4].all()
    assert not spent.force_closure[:4].any()
    np.testing.assert_array_equal(spent.code[4:], free.code[4:])
    again = evaluate_batch(points, normals, friction)       # outside the block: no budget
    np.testing.assert_array_equal(again.code, free.code)
