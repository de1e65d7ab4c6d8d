"""The query service without ROS: contacts as arrays in, answer rows out, against the core."""

from dataclasses import replace

from answer_rows import untimed_bytes
from grasp_quality import evaluate_batch
from grasp_quality.core.codes import Code
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.service.answer import (FORCE_CLOSURE, INVALID, new_rows,
                                          NOT_FORCE_CLOSURE, refusal_rows)
from grasp_quality.service.contact_cloud import ContactCloud
from grasp_quality.service.evaluation import evaluate_query, QueryEvaluation
from grasp_quality.service.limits import QueryLimits
from grasp_quality.service.query_queue import QueryQueue
from grasp_quality.service.settings import EvaluationSettings
import numpy as np
import pytest

SETTINGS = EvaluationSettings(0.5, 12, ('p3',), 'outward', (0.0, 0.0, 0.0), 0.0)


def _cloud(points, normals, ids, friction=None, stamp=(1, 2)):
    """Return a cloud of B grasps of n contacts each (ids (B,)), contacts grasp after grasp."""
    n = points.shape[1]
    return ContactCloud(points.reshape(-1, 3).copy(), normals.reshape(-1, 3).copy(),
                        np.repeat(np.asarray(ids, dtype=np.int64), n),
                        None if friction is None else np.asarray(friction, dtype=np.float64),
                        'object', stamp, has_grasp_ids=True)


def _status(batch):
    return np.where(~batch.valid, INVALID,
                    np.where(batch.force_closure, FORCE_CLOSURE, NOT_FORCE_CLOSURE))


def test_rows_hold_what_the_core_gives_the_same_grasps_in_id_order():
    points, normals = spheroid_grasps(np.random.default_rng(5), 300)
    ids = np.random.default_rng(6).permutation(300) * 7 + 3       # distinct, unsorted
    outcome = evaluate_query(_cloud(points, normals, ids), SETTINGS)
    order = np.argsort(ids)
    batch = evaluate_batch(points[order], normals[order], 0.5, 12, 'p3')
    rows = outcome.rows
    assert rows['grasp_id'].tolist() == sorted(ids.tolist())
    np.testing.assert_array_equal(rows['status'], _status(batch))
    np.testing.assert_array_equal(rows['code'], batch.code)
    np.testing.assert_array_equal(rows['detail'], batch.detail)
    np.testing.assert_array_equal(rows['quality'], batch.quality)
    np.testing.assert_array_equal(rows['n_contacts'], 4)
    np.testing.assert_allclose(rows[['x', 'y', 'z']].tolist(),
                               points[order].mean(axis=1), rtol=1e-6)
    assert np.isnan(rows['epsilon']).all() and np.isnan(rows['p_force_closure']).all()
    assert (rows['status'] == FORCE_CLOSURE).sum() > 0
    assert (rows['status'] == NOT_FORCE_CLOSURE).sum() > 0


def test_per_contact_friction_gives_the_common_value_or_nan_and_the_core_verdicts():
    points, normals = spheroid_grasps(np.random.default_rng(8), 40)
    friction = np.full((40, 4), 0.4)
    friction[::2] = np.linspace(0.2, 0.8, 4)            # even grasps: contacts differ
    outcome = evaluate_query(_cloud(points, normals, np.arange(40), friction.reshape(-1)),
                             SETTINGS)
    batch = evaluate_batch(points, normals, friction, 12, 'p3')
    np.testing.assert_array_equal(outcome.rows['status'], _status(batch))
    np.testing.assert_array_equal(outcome.rows['quality'], batch.quality)
    assert np.isnan(outcome.rows['friction'][::2]).all()
    np.testing.assert_array_equal(outcome.rows['friction'][1::2], 0.4)


def test_one_grasp_with_per_contact_friction_is_answered_like_a_batch():
    points, normals = spheroid_grasps(np.random.default_rng(9), 1)
    friction = [0.5, 0.6, 0.7, 0.8]
    with_ids = evaluate_query(_cloud(points, normals, [0], friction), SETTINGS)
    alone = evaluate_query(replace(_cloud(points, normals, [0], friction), has_grasp_ids=False),
                           SETTINGS)
    assert alone.result is not None and with_ids.result is None
    for rows in (alone.rows, with_ids.rows):
        assert rows['status'].tolist() == _status(
            evaluate_batch(points, normals, [friction], 12, 'p3')).tolist()
        assert np.isnan(rows['friction']).all()


def test_a_grasp_over_a_limit_is_refused_and_the_others_evaluated():
    points, normals = spheroid_grasps(np.random.default_rng(10), 6)
    settings = replace(SETTINGS, limits=QueryLimits(max_contacts=3))
    cloud = _cloud(points, normals, np.arange(6))
    # Grasp 2 loses a contact: it alone is under the limit of 3.
    keep = np.ones(24, dtype=bool)
    keep[2 * 4] = False
    cloud = replace(cloud, points=cloud.points[keep], normals=cloud.normals[keep],
                    grasp_ids=cloud.grasp_ids[keep])
    rows = evaluate_query(cloud, settings).rows
    refused = np.flatnonzero(rows['code'] == Code.TOO_MANY_CONTACTS).tolist()
    assert refused == [0, 1, 3, 4, 5]
    assert (rows['status'][refused] == INVALID).all() and (rows['detail'][refused] == 3).all()
    assert rows['n_contacts'].tolist() == [4, 4, 3, 4, 4, 4]
    three = evaluate_batch(points[2:3, 1:], normals[2:3, 1:], 0.5, 12, 'p3')
    assert rows['code'][2] == three.code[0] and rows['quality'][2] == three.quality[0]


def test_a_query_over_its_work_limit_is_one_refused_row():
    points, normals = spheroid_grasps(np.random.default_rng(11), 50)
    settings = replace(SETTINGS, limits=QueryLimits(max_work=100))
    outcome = evaluate_query(_cloud(points, normals, np.arange(50)), settings)
    assert outcome.refusal is not None
    row, = outcome.rows
    assert (row['status'], row['code'], row['detail'], row['n_contacts']) == (
        INVALID, Code.QUERY_TOO_COSTLY, 100, 0)


def test_a_query_in_small_steps_has_the_outcome_of_one_in_one_step():
    points, normals = spheroid_grasps(np.random.default_rng(12), 200)
    cloud = _cloud(points, normals, np.arange(200))
    evaluation = QueryEvaluation(cloud, SETTINGS)
    steps = 1
    while not evaluation.step(budget=200):
        steps += 1
    at_once = evaluate_query(cloud, SETTINGS)
    assert steps > 20

    assert untimed_bytes(evaluation.outcome.rows) == untimed_bytes(at_once.rows)


@pytest.mark.parametrize('interrupt_after', [0, 1])
def test_the_queue_answers_in_arrival_order_refuses_beyond_its_depth_and_interrupts(
        interrupt_after):
    points, normals = spheroid_grasps(np.random.default_rng(13), 2)
    queue = QueryQueue(2)
    assert queue.add(_cloud(points, normals, [0, 1], stamp=(1, 0)), SETTINGS, 'first')
    assert queue.add(_cloud(points, normals, [0, 1], stamp=(2, 0)), SETTINGS, 'second')
    assert not queue.add(_cloud(points, normals, [0, 1], stamp=(3, 0)), SETTINGS, 'third')
    answered = []
    for _ in range(interrupt_after):
        answered += queue.work()
    answered += queue.interrupt()
    assert [job.tag for job in answered] == ['first', 'second'] and not queue.pending
    assert [job.interrupted for job in answered] == [False] * interrupt_after + [True] * (
        2 - interrupt_after)
    for job in answered:
        codes = job.outcome.rows['code'].tolist()
        assert (codes == [Code.INTERRUPTED]) == job.interrupted
        assert job.outcome.stamp == ((1, 0) if job.tag == 'first' else (2, 0))


def test_grasps_the_reference_evaluates_whole_are_charged_its_cost():
    # Contacts mixing frictionless and frictional cones take the reference functions
    # (about 4 ms a grasp here against 5 us): a query of them is refused at its true cost.
    points, normals = spheroid_grasps(np.random.default_rng(14), 300)
    friction = np.full((300, 4), 0.5)
    assert evaluate_query(_cloud(points, normals, np.arange(300), friction.reshape(-1)),
                          SETTINGS).refusal is None
    friction[:, 0] = 0.0
    refused = evaluate_query(_cloud(points, normals, np.arange(300), friction.reshape(-1)),
                             SETTINGS)
    assert refused.rows['code'].tolist() == [Code.QUERY_TOO_COSTLY]
    few = evaluate_query(_cloud(points[:20], normals[:20], np.arange(20),
                                friction[:20].reshape(-1)), SETTINGS)
    batch = evaluate_batch(points[:20], normals[:20], friction[:20], 12, 'p3')
    np.testing.assert_array_equal(few.rows['status'], _status(batch))
    alone = replace(_cloud(points[:1], normals[:1], [0], friction[0]), has_grasp_ids=False)
    small = replace(SETTINGS, limits=QueryLimits(max_work=10_000))
    assert evaluate_query(alone, small).result.code == Code.QUERY_TOO_COSTLY
    assert evaluate_query(replace(alone, friction=None), small).result.valid


def _mixed_query(count):
    """Return a cloud of 4-contact grasps whose first contact is frictionless (the reference's)."""
    points, normals = spheroid_grasps(np.random.default_rng(21), count)
    friction = np.full((count, 4), 0.5)
    friction[:, 0] = 0.0
    return points, normals, friction, _cloud(points, normals, np.arange(count),
                                             friction.reshape(-1))


def test_a_spent_reference_budget_answers_the_reference_grasps_as_lps_that_did_not_finish():
    points, normals, friction, cloud = _mixed_query(6)
    ample = evaluate_query(cloud, replace(SETTINGS, limits=QueryLimits(
        max_reference_seconds=1e6))).rows
    batch = evaluate_batch(points, normals, friction, 12, 'p3')
    np.testing.assert_array_equal(ample['code'], batch.code)
    np.testing.assert_array_equal(ample['quality'], batch.quality)
    assert (ample['code'] != Code.P3_LP_FAILED).all()
    spent = evaluate_query(cloud, replace(SETTINGS, limits=QueryLimits(
        max_reference_seconds=0.0))).rows
    assert (spent['code'] == Code.P3_LP_FAILED).all() and (spent['detail'] == 1).all()
    assert (spent['status'] == NOT_FORCE_CLOSURE).all() and spent['marginal'].all()


def test_the_reference_budget_leaves_compiled_grasps_alone_and_is_per_query():
    points, normals = spheroid_grasps(np.random.default_rng(22), 50)
    cloud = _cloud(points, normals, np.arange(50))
    settings = replace(SETTINGS, limits=QueryLimits(max_reference_seconds=0.0))
    rows = evaluate_query(cloud, settings).rows
    batch = evaluate_batch(points, normals, 0.5, 12, 'p3')
    decided = batch.code != Code.P3_LP_FAILED
    np.testing.assert_array_equal(rows['code'][decided], batch.code[decided])
    np.testing.assert_array_equal(rows['quality'][decided], batch.quality[decided])
    # A budget spends only the LPs of its own query: the next query has its own.
    _, _, _, mixed = _mixed_query(2)
    fresh = replace(SETTINGS, limits=QueryLimits(max_reference_seconds=60.0))
    assert (evaluate_query(mixed, fresh).rows['code'] != Code.P3_LP_FAILED).all()
    assert (evaluate_query(mixed, fresh).rows['code'] != Code.P3_LP_FAILED).all()


def test_the_rows_padding_bytes_are_zero():
    # The answer's bytes go out as they are: nothing of the process's memory may ride along.
    points, normals = spheroid_grasps(np.random.default_rng(24), 300)
    ids = np.random.default_rng(25).permutation(300)
    rows = evaluate_query(_cloud(points, normals, ids), SETTINGS).rows
    covered = np.zeros(rows.dtype.itemsize, dtype=bool)
    for name in rows.dtype.names:
        field, offset = rows.dtype.fields[name][:2]
        covered[offset:offset + field.itemsize] = True
    assert not covered.all()
    for rows in (rows, new_rows(5000), refusal_rows(Code.QUERY_TOO_COSTLY, 1, 'p3', 12)):
        raw = np.frombuffer(rows.tobytes(), np.uint8).reshape(len(rows), -1)
        assert not raw[:, ~covered].any()
