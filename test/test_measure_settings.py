"""Test the node's planner measure parameters: settings, records, limits, answers."""

import dataclasses

from grasp_quality import Uncertainty
from grasp_quality.core import BatchEvaluator
from grasp_quality.core.codes import Code
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.core.results import MEASURE_FIELDS
from grasp_quality.ros.contact_cloud import grasps_to_cdr
from grasp_quality.ros.parameters import (default_settings, PARAMETERS,
                                          settings_from_parameters, validate_parameter)
from grasp_quality.ros.query_message import read_query
from grasp_quality.ros.result_cloud import cdr_to_answer, outcome_to_cdr
from grasp_quality.service.answer import row_result, rows_batch
from grasp_quality.service.evaluation import evaluate_query
from grasp_quality.service.limits import QueryLimits
from grasp_quality.service.settings import EvaluationSettings
import numpy as np
import pytest
from rclpy.parameter import Parameter

MEASURED = {'uncertainty_samples': 25, 'position_sigma': 0.05, 'normal_sigma_deg': 4.0,
            'friction_sigma': 0.1, 'uncertainty_seed': 11, 'compute_min_friction': True,
            'task_wrench': [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]}


def test_defaults_are_off_and_older_records_mean_off():
    settings = default_settings()
    assert (settings.uncertainty_samples, settings.compute_min_friction,
            settings.task_wrench) == (0, False, ())
    assert {name: PARAMETERS[name][0] for name in MEASURED} == {
        'uncertainty_samples': 0, 'position_sigma': 0.0, 'normal_sigma_deg': 0.0,
        'friction_sigma': 0.0, 'uncertainty_seed': 0, 'compute_min_friction': False,
        'task_wrench': []}
    measured = settings_from_parameters(MEASURED)
    assert EvaluationSettings.from_record(measured.to_record()) == measured
    older = {k: v for k, v in measured.to_record().items() if k not in MEASURED}
    assert EvaluationSettings.from_record(older) == settings


@pytest.mark.parametrize('value, refused', [
    ([], False), ([0.0, 0.0, -9.81, 0.0, 0.0, 0.0], False), ([0, 0, -9, 0, 0, 0], False),
    ([1.0, 2.0], True), ([0.0, 0.0, float('inf'), 0.0, 0.0, 0.0], True), ('gravity', True)])
def test_task_wrench_is_empty_or_six_finite_numbers(value, refused):
    reason = validate_parameter(Parameter('task_wrench', value=value))
    assert bool(reason) == refused and (not refused or 'task_wrench must be' in reason)


def _answer(query, settings):
    return cdr_to_answer(outcome_to_cdr(evaluate_query(read_query(query, settings),
                                                       settings)))[2]


def test_answers_carry_the_measures_of_the_core():
    points, normals = spheroid_grasps(np.random.default_rng(5), 12)
    settings = settings_from_parameters(MEASURED)
    query = grasps_to_cdr(points, normals, friction=0.5, dtype=np.float64)
    rows = _answer(query, settings)
    expected = BatchEvaluator(
        uncertainty=Uncertainty(samples=25, position_sigma=0.05, normal_sigma_deg=4.0,
                                friction_sigma=0.1, seed=11),
        min_friction=True, task_wrench=MEASURED['task_wrench'])(points, normals, 0.5)
    batch = rows_batch(rows)
    for key in MEASURE_FIELDS:
        np.testing.assert_array_equal(rows[key], getattr(expected, key))
        np.testing.assert_array_equal(getattr(batch, key), getattr(expected, key))
        assert [getattr(row_result(row), key) for row in rows] == getattr(expected,
                                                                          key).tolist()
    plain = _answer(query, default_settings())
    assert all(np.isnan(plain[key]).all() for key in MEASURE_FIELDS)
    assert all(getattr(rows_batch(plain), key) is None for key in MEASURE_FIELDS)


def test_the_work_limit_counts_the_measures():
    points, normals = spheroid_grasps(np.random.default_rng(6), 50)
    query = grasps_to_cdr(points, normals, friction=0.5, dtype=np.float64)
    limits = QueryLimits(max_work=20_000)
    nominal = dataclasses.replace(default_settings(), limits=limits)
    assert len(_answer(query, nominal)) == 50
    for measured in (dataclasses.replace(nominal, uncertainty_samples=100),
                     dataclasses.replace(nominal, compute_min_friction=True)):
        (row,) = _answer(query, measured)
        assert (row['n_contacts'], row['code'], row['detail']) == (
            0, Code.QUERY_TOO_COSTLY, 20_000)
