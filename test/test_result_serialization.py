"""The direct CDR serializer writes exactly the message the object builder makes."""

from diagnostic_msgs.msg import DiagnosticArray
from grasp_quality import evaluate_batch
from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.ros.conversion import (diagnostic_cdr_to_results,
                                          diagnostic_cdr_to_statuses, grasp_result_cdr,
                                          make_header,
                                          query_error_to_diagnostic_array,
                                          results_to_diagnostic_array,
                                          results_to_diagnostic_cdr, stamped_results_cdr)
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message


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


def _general_pairs(data):
    """Read a result as the client does in general: statuses, then their results."""
    return [(s.grasp_id, s.result) for s in diagnostic_cdr_to_statuses(data)[2]]


def _marginal_pinch():
    """
    Return a planar pinch a hair inside force closure: ``N t* = 2e-8``, marginal.

    The line between the fingers makes atan(1/2) with the normals; friction 0.5 + 1e-8
    puts it just inside both cones (msg_examples/planar.yaml has the same pinch).
    """
    points = np.array([[[-1.0, 0.5], [1.0, -0.5]]])
    normals = np.array([[[-1.0, 0.0], [1.0, 0.0]]])
    return points, normals, 0.5 + 1e-8


def _results_kinds(seed, kind):
    """Evaluate one grasp of the given kind (checked to be what the kind says)."""
    rng = np.random.default_rng(seed)
    points, normals = FIG2_POINTS[None], FIG2_OUTWARD[None]
    friction, method, cone_edges = 0.5, 'p3', 12
    if kind == 'not closure':
        friction = 0.3
    elif kind == 'invalid':
        normals = normals.copy()
        normals[0, 1] = 0.0
    elif kind == 'frictionless':
        friction = 0.0
    elif kind == 'per contact':
        points, normals = spheroid_grasps(rng, 1)
        friction = rng.uniform(0.1, 1.0, (1, 4))
    elif kind == 'all methods':
        method = 'exact,p4,ray_shooting,p3,epsilon'
    elif kind == 'marginal':
        points, normals, friction = _marginal_pinch()
        method = 'exact'
    results = evaluate_batch(points, normals, friction=friction, method=method,
                             cone_edges=cone_edges)
    expected = {'closure': (True, True, False), 'not closure': (False, True, False),
                'invalid': (False, False, False), 'frictionless': (False, True, False),
                'all methods': (True, True, False), 'marginal': (False, True, True)}
    if kind in expected:
        assert (results.force_closure[0], results.valid[0], results.marginal[0]) == \
            expected[kind], kind
    return results


KINDS = ['closure', 'not closure', 'invalid', 'frictionless', 'per contact', 'all methods',
         'marginal']


# Each kind is a parameter, not a drawn value: derandomized draws once left one out for good.
@pytest.mark.parametrize('kind', KINDS)
@settings(max_examples=12)
@given(seed=st.integers(0, 2 ** 32 - 1),
       grasp_id=st.integers(-2 ** 31, 2 ** 31 - 1),
       frame=st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
                     max_size=12),
       stamp=st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 999_999_999)))
def test_one_result_is_serialized_as_the_built_message(seed, kind, grasp_id, frame, stamp):
    # A batch of one takes its own text path (no column bookkeeping); it must write the
    # message the object builder makes, and the one-pass reader must read it back.
    results = _results_kinds(seed, kind)
    header = make_header(frame, stamp)
    data = results_to_diagnostic_cdr(results, [grasp_id], header)
    assert deserialize_message(data, DiagnosticArray) == results_to_diagnostic_array(
        results, [grasp_id], header)
    assert stamped_results_cdr(results, [grasp_id], stamp, frame) == data
    assert grasp_result_cdr(results[0], grasp_id, stamp, frame) == data
    fast = diagnostic_cdr_to_results(data)
    assert fast is not None and fast == _general_pairs(data)


@settings(max_examples=40)
@given(count=st.integers(0, 9), seed=st.integers(0, 2 ** 32 - 1),
       method=st.sampled_from(['p3', 'p4,exact', 'ray_shooting,epsilon']),
       per_contact=st.booleans(), invalid=st.booleans(), through_rclpy=st.booleans())
def test_one_pass_reader_equals_the_general_reader(count, seed, method, per_contact, invalid,
                                                   through_rclpy):
    rng = np.random.default_rng(seed)
    points, normals = spheroid_grasps(rng, max(count, 1))
    points, normals = points[:count], normals[:count]
    friction = rng.uniform(0.1, 1.0, (count, 4)) if per_contact else 0.4
    if invalid and count:
        normals[0, 1] = 0.0
    results = evaluate_batch(points, normals, friction=friction, method=method)
    header = make_header('mug', (3, 4))
    data = results_to_diagnostic_cdr(results, rng.integers(-9, 9, count), header)
    if through_rclpy:       # rclpy's own bytes (its padding need not be zero)
        data = serialize_message(deserialize_message(data, DiagnosticArray))
    fast = diagnostic_cdr_to_results(data)
    assert fast is not None and fast == _general_pairs(data)


def test_one_pass_reader_leaves_everything_unusual_to_the_general_reader():
    points, normals = spheroid_grasps(np.random.default_rng(1), 1)
    data = results_to_diagnostic_cdr(evaluate_batch(points, normals), [7], make_header())
    error = serialize_message(query_error_to_diagnostic_array('no points', make_header(),
                                                              'p3'))
    assert diagnostic_cdr_to_results(error) is None            # a query-level error
    big_endian = b'\x00\x00' + data[2:]
    assert diagnostic_cdr_to_results(big_endian) is None
    for end in range(len(data)):                # every truncation
        fast = diagnostic_cdr_to_results(data[:end])
        try:
            general = _general_pairs(data[:end])
        except ValueError:
            assert fast is None
        else:
            assert fast is None or fast == general


@settings(max_examples=300)
@given(position=st.integers(0, 10_000), value=st.integers(0, 255))
def test_damaged_bytes_read_as_the_general_reader_reads_them(position, value):
    points, normals = spheroid_grasps(np.random.default_rng(2), 1)
    data = bytearray(results_to_diagnostic_cdr(
        evaluate_batch(points, normals, method='p3,exact'), [7], make_header('cup', (1, 2))))
    data[position % len(data)] = value
    data = bytes(data)
    fast = diagnostic_cdr_to_results(data)
    try:
        general = _general_pairs(data)
    except ValueError:
        assert fast is None
    else:
        assert fast is None or fast == general


def test_encoded_texts_kept_between_messages_stay_bounded():
    from grasp_quality import ros_conversion
    points, normals = spheroid_grasps(np.random.default_rng(6), 6000)
    for start in range(0, 6000, 500):     # ~6,000 distinct qualities in 12 messages
        rows = slice(start, start + 500)
        results = evaluate_batch(points[rows], normals[rows], friction=1.0)
        data = results_to_diagnostic_cdr(results, np.arange(500), make_header())
        assert deserialize_message(data, DiagnosticArray) == results_to_diagnostic_array(
            results, np.arange(500), make_header())
    sizes = [len(cache) for cache in ros_conversion._CHUNK_CACHES]
    assert max(sizes) <= ros_conversion._MAX_TEXT_CHUNKS + 500, sizes
