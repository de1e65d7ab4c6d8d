"""Planner measures: robustness under uncertainty, minimum friction, task force (issue 14)."""

import json
import math
import re

import grasp_quality
from grasp_quality.core import evaluate, InvalidGraspError, make_grasp, primitive_wrenches
from grasp_quality.core.min_friction import min_friction, MU_MAX
from grasp_quality.core.random_grasps import ellipsoid_contacts, spheroid_grasps
from grasp_quality.core.results import MEASURE_FIELDS
from grasp_quality.core.robustness import robustness, wilson_interval
from grasp_quality.core.task_force import task_force
from grasp_quality.core.uncertainty import perturb, Uncertainty
from grasp_quality.core.wrenches import tangent_frames
from grasp_quality.files.report import result_to_dict
from grasp_strategies import grasps
from hypothesis import assume, given, settings, strategies as st
import numpy as np
import pytest
from scipy.optimize import linprog

NOISE = Uncertainty(samples=12, position_sigma=0.05, normal_sigma_deg=6.0, friction_sigma=0.3,
                    seed=11)


def _batch(drawn):
    return drawn.points[None], drawn.normals[None]


# --------------------------------------------------------------------------- uncertainty


@pytest.mark.parametrize('arguments, message', [
    ({'samples': 0}, 'samples must be a positive integer'),
    ({'samples': -3}, 'samples must be a positive integer'),
    ({'samples': 2.5}, 'samples must be a positive integer'),
    ({'position_sigma': -0.1}, 'position_sigma must be a finite number >= 0'),
    ({'normal_sigma_deg': math.nan}, 'normal_sigma_deg must be a finite number >= 0'),
    ({'friction_sigma': 'a lot'}, 'friction_sigma must be a number'),
    ({'seed': -1}, 'seed must be an integer in [0, 2**64)'),
])
def test_invalid_uncertainty_says_what_is_wrong(arguments, message):
    with pytest.raises(InvalidGraspError, match=re.escape(message)):
        Uncertainty(**arguments)


def test_uncertainty_takes_keywords_only_and_defaults_to_no_noise():
    with pytest.raises(TypeError):
        Uncertainty(10, 0.1)                # noqa: the positional call is the point
    model = Uncertainty(samples=10)
    assert (model.position_sigma, model.normal_sigma_deg, model.friction_sigma) == (0, 0, 0)


def test_perturbation_follows_its_formulas():
    points, normals = spheroid_grasps(np.random.default_rng(3), 2)
    friction = np.full((2, 4), 0.5)
    inward = -normals
    frames = tangent_frames(inward.reshape(-1, 3)).reshape(2, 4, 3, 3)   # the cones' frames
    x_axis, y_axis = frames[..., 0], frames[..., 1]
    model = Uncertainty(samples=3000, position_sigma=0.02, seed=5)
    moved, tilted, scaled = perturb(points, normals, friction, -1.0, model)
    shift = moved - points[:, None]
    # Tangential, isotropic, of the given sigma per tangent coordinate.
    assert np.abs(np.einsum('gsnd,gnd->gsn', shift, inward)).max() < 1e-12
    assert np.array_equal(tilted, np.broadcast_to(normals[:, None], tilted.shape))
    for axis in (x_axis, y_axis):
        along = np.einsum('gsnd,gnd->gsn', shift, axis)
        assert abs(along.std() / 0.02 - 1) < 0.03
    model = Uncertainty(samples=3000, normal_sigma_deg=4.0, friction_sigma=0.25, seed=5)
    moved, tilted, scaled = perturb(points, normals, friction, -1.0, model)
    assert np.array_equal(moved, np.broadcast_to(points[:, None], moved.shape))
    assert np.allclose(np.linalg.norm(tilted, axis=-1), 1.0)
    angle = np.degrees(np.arccos(np.clip(np.einsum('gsnd,gnd->gsn', tilted, normals), -1, 1)))
    assert abs(np.sqrt((angle ** 2).mean()) / 4.0 - 1) < 0.03     # |theta|, theta ~ N(0, 4 deg)
    axis = np.cross(normals[:, None], tilted)                        # the tilt axis: tangent
    assert np.abs(np.einsum('gsnd,gnd->gsn', axis, normals)).max() < 1e-12
    logs = np.log(scaled / 0.5)
    assert abs(logs.mean()) < 0.01 and abs(logs.std() / 0.25 - 1) < 0.03


def test_wilson_interval_is_the_score_interval():
    trials, z = 20, 1.959963984540054
    low, high = wilson_interval(np.arange(trials + 1), trials)
    for k in range(trials + 1):
        # The interval is {p : (k/n - p)^2 <= z^2 p (1 - p) / n}: the roots of a quadratic.
        a, b, c = 1 + z * z / trials, -(2 * k / trials + z * z / trials), (k / trials) ** 2
        roots = sorted(np.roots([a, b, c]).real)
        assert low[k] == pytest.approx(max(roots[0], 0.0), abs=1e-12)
        assert high[k] == pytest.approx(min(roots[1], 1.0), abs=1e-12)
    assert low[0] == 0.0 and high[-1] == 1.0 and 0 < high[0] < 0.2


@settings(max_examples=40)
@given(grasps(frictionless=False), st.sampled_from(['p3', 'exact', 'ray_shooting']))
def test_zero_noise_gives_the_nominal_verdict(drawn, method):
    points, normals = _batch(drawn)
    result = robustness(points, normals, drawn.friction, Uncertainty(samples=3), method,
                        drawn.cone_edges)
    nominal = evaluate(drawn.points, drawn.normals, drawn.friction, drawn.cone_edges, method)
    assert result.p_force_closure[0] == float(nominal.force_closure)
    assert result.verdicts.all() == nominal.force_closure


@settings(max_examples=15)
@given(grasps(frictionless=False), st.sampled_from(['p3', 'p3', 'exact', 'ray_shooting']))
def test_batched_samples_have_the_reference_verdicts(drawn, method):
    points, normals = _batch(drawn)
    fast = robustness(points, normals, drawn.friction, NOISE, method, drawn.cone_edges)
    reference = robustness(points, normals, drawn.friction, NOISE, method, drawn.cone_edges,
                           engine='reference')
    assert np.array_equal(fast.verdicts, reference.verdicts)
    assert np.allclose(fast.margins, reference.margins, rtol=0, atol=1e-8)
    assert fast.p_force_closure[0] == reference.p_force_closure[0]


def test_a_grasp_draws_the_same_samples_alone_and_anywhere_in_a_batch():
    points, normals = spheroid_grasps(np.random.default_rng(8), 12)
    batch = robustness(points, normals, 0.4, NOISE)
    shuffled = np.random.default_rng(0).permutation(12)
    again = robustness(points[shuffled], normals[shuffled], 0.4, NOISE)
    assert np.array_equal(again.verdicts, batch.verdicts[shuffled])
    for index in (0, 5, 11):
        alone = robustness(points[index:index + 1], normals[index:index + 1], 0.4, NOISE)
        assert np.array_equal(alone.verdicts[0], batch.verdicts[index])
        assert alone.expected_margin[0] == batch.expected_margin[index]
    other_seed = robustness(points, normals, 0.4, Uncertainty(
        samples=12, position_sigma=0.05, normal_sigma_deg=6.0, friction_sigma=0.3, seed=12))
    assert not np.array_equal(other_seed.verdicts, batch.verdicts)
    assert 0 < batch.p_force_closure.mean() < 1
    # expected_margin: the mean of N t* over the force-closure samples, 0 elsewhere.
    assert np.all(batch.margins[~batch.verdicts] == 0)
    assert np.all(batch.margins[batch.verdicts] > 0)
    assert np.allclose(batch.expected_margin, batch.margins.mean(axis=1))


# --------------------------------------------------------------------------- min friction


def _exact(drawn, mu):
    return evaluate(drawn.points, drawn.normals, mu, drawn.cone_edges, 'exact',
                    engine='reference')


@settings(max_examples=40)
@given(grasps(frictionless=False))
def test_min_friction_is_the_force_closure_threshold(drawn):
    value = min_friction(*_batch(drawn), cone_edges=drawn.cone_edges)[0]
    if value == 0.0:
        assert _exact(drawn, 0.0).force_closure
        return
    if math.isinf(value):
        at_max = _exact(drawn, MU_MAX)
        assume(not at_max.marginal)
        assert not at_max.force_closure
        return
    above, below = _exact(drawn, value * (1 + 1e-5)), _exact(drawn, value * (1 - 1e-5))
    assume(not above.marginal and not below.marginal)
    assert above.force_closure and not below.force_closure


def test_min_friction_agrees_with_reference_bisection():
    points, normals = spheroid_grasps(np.random.default_rng(4), 6)
    fast = min_friction(points, normals)
    reference = min_friction(points, normals, engine='reference')
    assert np.isfinite(fast).all()
    # 1e-6, not the search's 1e-7: HiGHS's default feasibility tolerance leaves the
    # reference's N t* up to ~1e-7 off near its zero, which moves the bisection's threshold
    # by up to 1.6e-6 relative where N t* grows slowly with mu (with tight HiGHS tolerances
    # its N t* there agrees with the compiled LP's to 1e-15).
    assert np.allclose(fast, reference, rtol=1e-6, atol=0)


def test_min_friction_is_zero_for_frictionless_closure_and_inf_without_closure():
    # Ten contacts on an ellipsoid, the first draw that closes it without friction.
    points, normals = ellipsoid_contacts(np.random.default_rng(1), 10, (2.0, 1.0, 0.7), 50)
    closure = [evaluate(p, q, 0.0, method='exact', engine='reference').force_closure
               for p, q in zip(points, normals)]
    assert any(closure) and not all(closure)
    values = min_friction(points, normals)
    assert np.array_equal(values == 0.0, closure)
    one_face = np.array([[[0.2, 0.1, 1.0], [-0.3, 0.2, 1.0], [0.1, -0.3, 1.0]]])
    assert min_friction(one_face, np.tile([0, 0, 1.0], (1, 3, 1)))[0] == math.inf


# --------------------------------------------------------------------------- task force


def _linprog_task_force(drawn, wrench):
    grasp = make_grasp(drawn.points, drawn.normals, drawn.friction, drawn.cone_edges)
    matrix = primitive_wrenches(grasp).matrix.copy()
    matrix[drawn.points.shape[1]:] *= grasp.object_radius      # unscaled torques
    # HiGHS's feasibility tolerance is absolute (1e-7): for a wrench of norm 1e-5 its optimum
    # was 0.5 % off (and up to 100 % at 1e-7).  The optimum is positively homogeneous in the
    # wrench, so HiGHS solves for the unit wrench and the optimum is scaled back.
    size = float(np.linalg.norm(wrench))
    result = linprog(np.ones(matrix.shape[1]), A_eq=matrix,
                     b_eq=-np.asarray(wrench) / (size or 1.0), bounds=(0, None),
                     method='highs')
    result.fun = None if result.fun is None else result.fun * size
    return result


@settings(max_examples=60)
@given(grasps(), st.lists(st.floats(-2, 2), min_size=6, max_size=6))
def test_task_force_is_linprogs_optimum(drawn, components):
    wrench = components if drawn.points.shape[1] == 3 else components[:3]
    value = task_force(*_batch(drawn), drawn.friction, wrench, drawn.cone_edges)[0]
    solved = _linprog_task_force(drawn, wrench)
    assert solved.status in (0, 2)
    if solved.status == 2:
        assert value == math.inf
    else:
        assert value == pytest.approx(solved.fun, rel=1e-6, abs=1e-9)


def test_a_grasp_from_below_holds_its_weight_with_its_weight():
    # One contact under the centre of mass, a cup standing on a finger: not force closure.
    points, normals = np.array([[[0.0, 0.0, -0.05]]]), np.array([[[0.0, 0.0, -1.0]]])
    gravity = [0, 0, -1, 0, 0, 0]
    assert task_force(points, normals, 0.5, gravity)[0] == pytest.approx(1.0)
    assert task_force(points, normals, 0.5, [0, 0, 1, 0, 0, 0])[0] == math.inf
    # Off the centre of mass the torque cannot be balanced; with torque_origin there it can.
    shifted = points + [0.1, 0, 0]
    assert task_force(shifted, normals, 0.5, gravity)[0] == math.inf
    assert task_force(shifted, normals, 0.5, gravity,
                      torque_origin=[0.1, 0, 0])[0] == pytest.approx(1.0)
    reference = task_force(shifted, normals, 0.5, gravity, torque_origin=[0.1, 0, 0],
                           engine='reference')
    assert reference[0] == pytest.approx(1.0)


# Two contacts 1e-9 apart with one normal: HiGHS's default method ends with an unknown model
# status (HiGHS status 15) on this grasp's task-force LP.
NEAR_DUPLICATE_POINTS = np.array([[0.9821360096902945, -0.3880463059983272, -0.5],
                                  [0.9821360106902944, -0.38804630499832715, -0.499999999],
                                  [0.605699803746272, 0.3707460078174434, 0.5],
                                  [1.0, -0.5200490355073003, -0.4539338281491162]])
NEAR_DUPLICATE_NORMALS = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0],
                                   [1.0, 0.0, 0.0]])


@pytest.mark.parametrize('engine', ['fast', 'reference'])
def test_an_lp_the_default_highs_method_leaves_undecided_is_decided_per_grasp(engine):
    wrench = [0, 0, -1, 0, 0.1, 0]
    grasp = make_grasp(NEAR_DUPLICATE_POINTS, NEAR_DUPLICATE_NORMALS, 1.5, 12)
    matrix = primitive_wrenches(grasp).matrix.copy()
    matrix[4:] *= grasp.object_radius      # unscaled torques
    statuses = {method: linprog(np.ones(matrix.shape[1]), A_eq=matrix, b_eq=-np.asarray(wrench),
                                bounds=(0, None), method=method).status
                for method in ('highs', 'highs-ipm', 'highs-ds')}
    decided = {status for status in statuses.values() if status in (0, 2)}
    assert decided == {2}, statuses          # whichever method decides: infeasible
    other_points, other_normals = spheroid_grasps(np.random.default_rng(5), 1)
    points = np.stack([NEAR_DUPLICATE_POINTS, other_points[0]])
    normals = np.stack([NEAR_DUPLICATE_NORMALS, other_normals[0]])
    result = grasp_quality.evaluate_batch(points, normals, friction=1.5, task_wrench=wrench,
                                          engine=engine)
    assert result.valid.all()
    assert result.task_force[0] == math.inf
    alone = grasp_quality.evaluate(points[1], normals[1], friction=1.5, task_wrench=wrench,
                                   engine=engine)
    assert result.task_force[1] == pytest.approx(alone.task_force, rel=1e-6)
    values, errors = task_force(NEAR_DUPLICATE_POINTS[None], NEAR_DUPLICATE_NORMALS[None], 1.5,
                                wrench, engine=engine, return_errors=True)
    assert values[0] == math.inf and errors == ['']


@pytest.mark.parametrize('wrench, dimension, message', [
    ([0, 0, -1, 0, 0], 3, 'task_wrench must have 6 components'),
    ([0, 0, -1, 0, 0, 0], 2, 'task_wrench must have 3 components'),
    ([0, 0, math.inf, 0, 0, 0], 3, 'task_wrench must be finite'),
])
def test_invalid_task_wrench_says_what_is_wrong(wrench, dimension, message):
    points = np.zeros((1, 3, dimension)) + np.eye(3)[:, :dimension]
    with pytest.raises(InvalidGraspError, match=message):
        task_force(points, points, 0.5, wrench)


# --------------------------------------------------------------------------- integration


MEASURES = {'uncertainty': NOISE, 'min_friction': True, 'task_wrench': [0, 0, -1, 0, 0, 0]}


def test_nominal_results_carry_no_measures():
    points, normals = spheroid_grasps(np.random.default_rng(2), 3)
    single = grasp_quality.evaluate(points[0], normals[0], 0.4)
    batch = grasp_quality.evaluate_batch(points, normals, 0.4)
    for name in MEASURE_FIELDS:
        assert getattr(single, name) is None and getattr(batch, name) is None
        assert getattr(batch[1], name) is None
    assert 'p_force_closure' not in result_to_dict(0, single)


def test_evaluate_of_a_grasp_equals_that_grasp_in_any_batch_on_either_engine():
    points, normals = spheroid_grasps(np.random.default_rng(5), 4)
    five = spheroid_grasps(np.random.default_rng(6), 1, count=5)
    ragged_points = [points[0], five[0][0], points[1], points[2], points[3]]
    ragged_normals = [normals[0], five[1][0], normals[1], normals[2], normals[3]]
    batch = grasp_quality.evaluate_batch(points, normals, 0.4, **MEASURES)
    ragged = grasp_quality.evaluate_batch(ragged_points, ragged_normals, 0.4, **MEASURES)
    evaluator = grasp_quality.BatchEvaluator(**MEASURES)
    stacked = evaluator.stack([evaluator.evaluate_one(p, q, 0.4) for p, q in zip(points, normals)])
    for name in MEASURE_FIELDS:
        assert np.array_equal(getattr(stacked, name), getattr(batch, name))
    for index in range(4):
        single = grasp_quality.evaluate(points[index], normals[index], 0.4, **MEASURES)
        for other in (batch[index], ragged[index + (index > 0)],
                      evaluator.evaluate_one(points[index], normals[index], 0.4)):
            assert [getattr(other, n) for n in MEASURE_FIELDS] == [
                getattr(single, n) for n in MEASURE_FIELDS]
        assert single.force_closure == grasp_quality.evaluate(points[index], normals[index],
                                                              0.4).force_closure
    reference = grasp_quality.evaluate(points[1], normals[1], 0.4, engine='reference',
                                       **MEASURES)
    fast = batch[1]
    assert reference.p_force_closure == fast.p_force_closure
    assert reference.p_force_closure_low == fast.p_force_closure_low
    assert reference.expected_margin == pytest.approx(fast.expected_margin, abs=1e-9)
    assert reference.min_friction == pytest.approx(fast.min_friction, rel=1e-6)
    assert reference.task_force == pytest.approx(fast.task_force, rel=1e-6)


def test_measures_reach_the_json_report_and_invalid_grasps_get_none():
    points, normals = spheroid_grasps(np.random.default_rng(5), 2)
    bad = normals.copy()
    bad[1, 0] = 0.0
    batch = grasp_quality.evaluate_batch(points, bad, 0.4, uncertainty=NOISE,
                                         task_wrench=[0, 0, 50, 0, 0, 0])
    good = result_to_dict(0, batch[0])
    assert set(MEASURE_FIELDS) - set(good) == {'min_friction'}
    assert 0 <= good['p_force_closure_low'] <= good['p_force_closure'] <= 1
    assert np.isnan(batch.p_force_closure[1]) and batch[1].p_force_closure is None
    assert 'p_force_closure' not in result_to_dict(1, batch[1])
    json.dumps(good, allow_nan=False)
    assert grasp_quality.Uncertainty is Uncertainty


def test_invalid_measure_arguments_say_what_is_wrong():
    points, normals = spheroid_grasps(np.random.default_rng(5), 1)
    with pytest.raises(InvalidGraspError, match='task_wrench must be 6 finite numbers'):
        grasp_quality.evaluate(points[0], normals[0], task_wrench=[0, 0, 1, 0])
    with pytest.raises(InvalidGraspError, match='uncertainty must be an Uncertainty'):
        grasp_quality.evaluate_batch(points, normals, uncertainty=100)
    with pytest.raises(InvalidGraspError, match='task_wrench must have 3 components'):
        grasp_quality.evaluate(points[0, :, :2], normals[0, :, :2],
                               task_wrench=[0, 0, 1, 0, 0, 0])


def test_min_friction_on_hand_grasps_with_few_contacts():
    # Three- to five-contact grasps of the Table I hand on the cube: rank-deficient and flat
    # cases (N t* = 0 over a range of mu) the spheroid grasps rarely give.
    from grasp_quality.bench.barrett import generate_grasps
    from grasp_quality.bench.objects import paper_objects
    cube = paper_objects()[1]
    grasps = generate_grasps(cube, 12, seed=2010, backoffs=1)
    checked = 0
    for grasp in grasps:
        value = min_friction(grasp.points[None], grasp.normals[None])[0]
        if not 0 < value < math.inf:
            continue
        above = evaluate(grasp.points, grasp.normals, value * (1 + 1e-5), method='exact',
                         engine='reference')
        below = evaluate(grasp.points, grasp.normals, value * (1 - 1e-5), method='exact',
                         engine='reference')
        if above.marginal or below.marginal:
            continue
        assert above.force_closure and not below.force_closure
        checked += 1
    assert checked >= 5
