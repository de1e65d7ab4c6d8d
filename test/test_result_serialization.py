"""The direct CDR serializer writes exactly the message the object builder makes."""

from diagnostic_msgs.msg import DiagnosticArray
from grasp_quality import evaluate_batch
from grasp_quality.random_grasps import spheroid_grasps
from grasp_quality.ros_conversion import (make_header, results_to_diagnostic_array,
                                          results_to_diagnostic_cdr)
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message


@settings(max_examples=40)
@given(count=st.integers(1, 12), seed=st.integers(0, 2 ** 32 - 1),
       method=st.sampled_from(['p3', 'p4', 'exact', 'ray_shooting', 'p3,epsilon',
                               'epsilon,exact']),
       frame=st.text(max_size=12),
       stamp=st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 999_999_999)),
       per_contact=st.booleans(), invalid=st.booleans())
def test_cdr_decodes_to_the_built_message(count, seed, method, frame, stamp, per_contact,
                                          invalid):
    rng = np.random.default_rng(seed)
    points, normals = spheroid_grasps(rng, count)
    friction = rng.uniform(0.1, 1.0, (count, 4)) if per_contact else 0.4
    if invalid:
        normals[0, 1] = 0.0
    results = evaluate_batch(points, normals, friction=friction, method=method)
    ids = rng.integers(-1000, 1000, count)
    header = make_header(frame, stamp)
    built = results_to_diagnostic_array(results, ids, header)
    decoded = deserialize_message(results_to_diagnostic_cdr(results, ids, header),
                                  DiagnosticArray)
    assert decoded == built


def test_cdr_checks_lengths():
    points, normals = spheroid_grasps(np.random.default_rng(0), 2)
    with pytest.raises(ValueError, match='2 results but 1 grasp ids'):
        results_to_diagnostic_cdr(evaluate_batch(points, normals), [0], make_header())
