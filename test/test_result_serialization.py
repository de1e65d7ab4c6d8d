"""The result writer and reader: bytes rclpy reads, results read back, MACs that hold."""

import dataclasses
import math

from diagnostic_msgs.msg import DiagnosticArray, KeyValue
from grasp_quality import evaluate_batch
from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.core.results import GraspResult
from grasp_quality.ros.answer_auth import (AnswerAuthenticationError, AUTH_STATUS_NAME,
                                           read_key_file, sign_result, verify_result)
from grasp_quality.ros.cdr import CdrError
from grasp_quality.ros.diagnostic_cdr import read_diagnostic_array
from grasp_quality.ros.result_message import (cdr_to_batch, cdr_to_result, cdr_to_statuses,
                                              query_error_to_cdr, QueryError, result_to_cdr,
                                              results_to_cdr)
from grasp_quality.ros.result_reader import GraspMismatchError
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

FLOAT_FIELDS = ('q_p3', 'q_p4', 'epsilon', 'margin')


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(map(_same, a, b))
    return a == b


def _assert_read_back(result, back):
    """Check that a status' result carries what the writer sent of ``result``, exactly."""
    assert (back.method, back.force_closure, back.marginal, back.error, back.n_contacts) == (
        result.method, result.force_closure, result.marginal, result.error, result.n_contacts)
    assert back.eval_time_us == result.eval_time_us
    if result.error is None:
        assert _same(back.quality, result.quality)
        assert _same(back.friction, result.friction)
        assert back.cone_edges == result.cone_edges
        assert back.verdicts == {result.method: result.force_closure}
        reason = result.reasons.get(result.method, '')
        assert back.reasons == ({result.method: reason} if reason and not result.force_closure
                                else {})
    for name in FLOAT_FIELDS:
        sent = getattr(result, name)
        assert _same(getattr(back, name), sent if result.error is None else None), name


@settings(max_examples=40)
@given(count=st.integers(0, 12), seed=st.integers(0, 2 ** 32 - 1),
       method=st.sampled_from(['p3', 'p4', 'exact', 'ray_shooting', 'p3,epsilon',
                               'epsilon,exact']),
       frame=st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
                     max_size=12),
       stamp=st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 999_999_999)),
       per_contact=st.booleans(), invalid=st.booleans())
def test_results_read_back_through_rclpy(count, seed, method, frame, stamp, per_contact,
                                         invalid):
    rng = np.random.default_rng(seed)
    points, normals = spheroid_grasps(rng, max(count, 1))
    points, normals = points[:count], normals[:count]
    friction = rng.uniform(0.1, 1.0, (count, 4)) if per_contact else 0.4
    if invalid and count:
        normals[0, 1] = 0.0
    results = evaluate_batch(points, normals, friction=friction, method=method)
    ids = rng.integers(-1000, 1000, count)
    data = results_to_cdr(results, ids, stamp, frame)
    # rclpy reads the bytes, and its own bytes of that message (padding not zeroed) read the
    # same as ours.
    msg = deserialize_message(data, DiagnosticArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (
        stamp[0], stamp[1], frame)
    assert len(msg.status) == count
    read = cdr_to_statuses(data)
    assert read == cdr_to_statuses(serialize_message(msg))
    assert read[:2] == (stamp, frame)
    statuses = read[2]
    assert [s.grasp_id for s in statuses] == ids.tolist()
    assert [s.level for s in statuses] == [
        (0 if fc else 1) if ok else 2 for fc, ok in zip(results.force_closure, results.valid)]
    for index, status in enumerate(statuses):
        _assert_read_back(results[index], status.result)
    # The same answer, read column-wise.
    back_stamp, back_frame, back_ids, batch = cdr_to_batch(data)
    assert (back_stamp, back_frame) == (stamp, frame)
    assert back_ids.tolist() == ids.tolist() and len(batch) == count
    np.testing.assert_array_equal(batch.force_closure, results.force_closure)
    np.testing.assert_array_equal(batch.valid, results.valid)
    np.testing.assert_array_equal(batch.marginal, results.marginal)
    np.testing.assert_array_equal(batch.eval_time_us, results.eval_time_us)
    np.testing.assert_array_equal(batch.n_contacts, results.n_contacts)
    valid = results.valid
    np.testing.assert_array_equal(batch.quality[valid], results.quality[valid])
    assert np.isnan(batch.quality[~valid]).all()
    for name, method_name in zip(FLOAT_FIELDS, ('p3', 'p4', 'epsilon', 'exact')):
        if method_name in results.methods:
            np.testing.assert_array_equal(getattr(batch, name)[valid],
                                          getattr(results, name)[valid])
        else:
            assert np.isnan(getattr(batch, name)).all()
    assert batch.errors == results.errors
    assert batch.methods == ((results.method,) if count else ('',))
    for index in range(count):
        assert batch[index].force_closure == results[index].force_closure


def _assert_batch_is_the_statuses(batch, results, method, sent):
    """
    Check a column-wise BatchResult row by row against per-status results.

    ``sent`` is all of them in the answer's order, whose first cone_edges the batch carries.
    """
    assert len(batch) == len(results)
    nan = math.nan
    assert batch.method == method and batch.methods == (method,)
    for index, result in enumerate(results):
        assert bool(batch.force_closure[index]) == result.force_closure
        assert bool(batch.valid[index]) == (result.error is None)
        assert bool(batch.marginal[index]) == result.marginal
        assert bool(batch.verdicts[method][index]) == (result.force_closure
                                                       and result.error is None)
        assert batch.errors[index] == result.error
        assert batch.reasons[method][index] == result.reasons.get(method, '')
        assert _same(float(batch.quality[index]), float(result.quality))
        for name in FLOAT_FIELDS:
            value = getattr(result, name)
            assert _same(float(getattr(batch, name)[index]), nan if value is None else value)
        assert _same(batch.friction[index], result.friction)
        assert int(batch.n_contacts[index]) == result.n_contacts
        assert _same(float(batch.eval_time_us[index]), result.eval_time_us)
    edges = [r.cone_edges for r in sent if r.cone_edges]
    assert batch.cone_edges == (edges[0] if edges else 0)


FLOATS = st.one_of(st.floats(), st.sampled_from([math.inf, -math.inf, math.nan, 0.0, -0.0]))


@st.composite
def sent_results(draw):
    """
    Draw results as the node sends them.

    Any values, invalid and marginal grasps, friction per grasp or per contact, values of
    methods not computed left out.
    """
    method = draw(st.sampled_from(['p3', 'p4', 'exact', 'epsilon', 'ray_shooting']))
    count = draw(st.integers(0, 8))
    results = []
    for _ in range(count):
        n_contacts = draw(st.integers(1, 6))
        if draw(st.booleans()) and draw(st.booleans()):
            results.append(GraspResult.invalid(method, draw(st.text(
                st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
                min_size=1, max_size=20)), n_contacts, 3))
            continue
        friction = draw(st.one_of(FLOATS, st.tuples(*[FLOATS] * n_contacts)))
        closure = draw(st.booleans())
        values = {name: draw(st.one_of(st.none(), FLOATS)) for name in FLOAT_FIELDS}
        reason = draw(st.sampled_from(['', 'no strictly positive null vector', 'ünï']))
        results.append(GraspResult(
            method=method, force_closure=closure, quality=draw(FLOATS),
            marginal=draw(st.booleans()), verdicts={method: closure},
            reasons={method: reason} if reason and not closure else {},
            n_contacts=n_contacts, friction=friction, cone_edges=draw(st.integers(0, 40)),
            eval_time_us=draw(st.floats(0.0, 1e6)), **values))
    return method, results


@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow])
@given(sent=sent_results(), seed=st.integers(0, 2 ** 32 - 1))
def test_the_batch_read_column_wise_is_the_statuses_results(sent, seed):
    method, results = sent
    ids = np.random.default_rng(seed).permutation(len(results)) * 7 - 3
    data = results_to_cdr(results, ids, (1, 2), 'cup')
    statuses = cdr_to_statuses(data)[2]
    _, _, back_ids, batch = cdr_to_batch(data)
    assert back_ids.tolist() == [s.grasp_id for s in statuses] == ids.tolist()
    sent = [s.result for s in statuses]
    _assert_batch_is_the_statuses(batch, sent, method if results else '', sent)
    # In an order asked for: the same rows, moved.
    order = np.argsort(ids)
    _, _, sorted_ids, ordered = cdr_to_batch(data, ids[order])
    assert sorted_ids.tolist() == ids[order].tolist()
    _assert_batch_is_the_statuses(ordered, [sent[i] for i in order.tolist()],
                                  method if results else '', sent)


@settings(max_examples=80, suppress_health_check=[HealthCheck.too_slow])
@given(sent=sent_results(), grasp_id=st.integers(-2 ** 31, 2 ** 31 - 1))
def test_the_one_grasp_answer_is_written_and_read_as_the_general_path_does(sent, grasp_id):
    # result_to_cdr writes the bytes of the batch of one; cdr_to_result reads them as the
    # column reader does (it raises, rather than hand over, an answer it cannot read alone).
    _, results = sent
    for result in results:
        data = results_to_cdr([result], [grasp_id], (1, 2), 'cup')
        assert result_to_cdr(result, grasp_id, (1, 2), 'cup') == data
        stamp, frame_id, back = cdr_to_result(data)
        expected = cdr_to_statuses(data)[2][0].result
        assert (stamp, frame_id) == ((1, 2), 'cup')
        for field in dataclasses.fields(GraspResult):
            assert _same(getattr(back, field.name), getattr(expected, field.name)), field.name
    if len(results) != 1:
        with pytest.raises(GraspMismatchError, match=f'got {len(results)}'):
            cdr_to_result(results_to_cdr(results, range(len(results)), (1, 2), 'cup'))


@settings(max_examples=60)
@given(values=st.lists(FLOATS, min_size=1, max_size=12), seed=st.integers(0, 2 ** 32 - 1))
def test_floats_are_written_as_python_repr(values, seed):
    # Repeated values, -0.0 beside 0.0, NaN and inf: each text is repr of its value.
    values = np.random.default_rng(seed).choice(np.array(values, dtype=np.float64), 12)
    results = [GraspResult(method='p3', force_closure=False, quality=float(v), q_p3=float(v),
                           n_contacts=4, friction=float(v), cone_edges=12,
                           eval_time_us=float(abs(v)) if v == v else 0.0) for v in values]
    array = read_diagnostic_array(results_to_cdr(results, range(12), (0, 0), ''))
    for status, value in zip(array.status, values.tolist()):
        texts = dict(status.values)
        assert texts['quality'] == texts['q_p3'] == repr(value)
        assert texts['friction'] == ('' if value != value else repr(value))


def test_a_batch_asked_for_other_grasps_says_which():
    points, normals = spheroid_grasps(np.random.default_rng(5), 3)
    data = results_to_cdr(evaluate_batch(points, normals), [4, 5, 6], (0, 0), '')
    with pytest.raises(GraspMismatchError,
                       match=r'missing grasps \[7\], unexpected or repeated grasps \[6\]'):
        cdr_to_batch(data, [4, 5, 7])


@pytest.mark.parametrize('key, text, match', [
    ('quality', 'fast', "value 'quality' of status 0 is 'fast'; expected a number"),
    ('n_contacts', '4.5', "value 'n_contacts' of status 0 is '4.5'"),
    ('force_closure', 'yes', "value 'force_closure' of status 0 is 'yes'; expected 'true'"),
    ('quality', '1' * 65, 'is 65 bytes long'),
    ('friction', '[0.5, x]', 'expected a number or a list of numbers'),
])
def test_a_value_that_does_not_parse_says_which(key, text, match):
    points, normals = spheroid_grasps(np.random.default_rng(6), 1)
    msg = deserialize_message(results_to_cdr(evaluate_batch(points, normals), [1], (0, 0), ''),
                              DiagnosticArray)
    for pair in msg.status[0].values:
        if pair.key == key:
            pair.value = text
    data = serialize_message(msg)
    for read in (cdr_to_statuses, cdr_to_batch, cdr_to_result):
        with pytest.raises(ValueError, match=match.replace('[', r'\[')):
            read(data)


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
        # A planar pinch a hair inside force closure (N t* = 2e-8): the line between the
        # fingers makes atan(1/2) with the normals, friction 0.5 + 1e-8 puts it just inside.
        points = np.array([[[-1.0, 0.5], [1.0, -0.5]]])
        normals = np.array([[[-1.0, 0.0], [1.0, 0.0]]])
        friction, method = 0.5 + 1e-8, 'exact'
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
@given(seed=st.integers(0, 2 ** 32 - 1), grasp_id=st.integers(-2 ** 31, 2 ** 31 - 1),
       stamp=st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 999_999_999)))
def test_one_result_writes_as_a_batch_of_one(seed, kind, grasp_id, stamp):
    # The node answers a query of one grasp from its GraspResult: the same bytes as the
    # batch of one, read back as that result.
    results = _results_kinds(seed, kind)
    data = results_to_cdr(results, [grasp_id], stamp, 'cup')
    assert results_to_cdr([results[0]], [grasp_id], stamp, 'cup') == data
    (status,) = cdr_to_statuses(data)[2]
    assert status.grasp_id == grasp_id
    _assert_read_back(results[0], status.result)


def test_writer_checks_lengths():
    points, normals = spheroid_grasps(np.random.default_rng(0), 2)
    with pytest.raises(ValueError, match='2 results but 1 grasp ids'):
        results_to_cdr(evaluate_batch(points, normals), [0], (0, 0), '')


def test_every_truncated_answer_is_a_cdr_error_saying_where():
    points, normals = spheroid_grasps(np.random.default_rng(1), 2)
    data = results_to_cdr(evaluate_batch(points, normals), [7, 8], (1, 2), 'cup')
    for end in range(len(data)):
        with pytest.raises(CdrError, match=r'truncated DiagnosticArray: \S+ (length )?'
                                           r'(of status \d|needs)|encapsulation header'):
            cdr_to_statuses(data[:end])


@settings(max_examples=300)
@given(position=st.integers(0, 10_000), value=st.integers(0, 255))
def test_damaged_bytes_read_as_rclpy_reads_them_or_raise(position, value):
    points, normals = spheroid_grasps(np.random.default_rng(2), 1)
    data = bytearray(results_to_cdr(evaluate_batch(points, normals, method='p3,exact'), [7],
                                    (1, 2), 'cup'))
    data[position % len(data)] = value
    data = bytes(data)
    try:
        statuses = cdr_to_statuses(data)
    except ValueError:
        with pytest.raises(ValueError):
            cdr_to_result(data)
        return
    # What we read, rclpy reads the same way (its bytes of the message read equal).
    assert cdr_to_statuses(serialize_message(deserialize_message(data, DiagnosticArray))) == \
        statuses
    # The one-grasp reader reads what the column reader reads, or raises what it would.
    grasps = [status for status in statuses[2] if not status.is_query_error]
    if len(grasps) == 1 and len(grasps) == len(statuses[2]):
        back = cdr_to_result(data)
        assert back[:2] == statuses[:2]
        for field in dataclasses.fields(GraspResult):
            assert _same(getattr(back[2], field.name), getattr(grasps[0].result, field.name))
    else:
        with pytest.raises(ValueError):
            cdr_to_result(data)


def test_query_error_reads_back_as_one_query_status():
    data = query_error_to_cdr('no points', (3, 4), 'bin', 'p4')
    (status,) = cdr_to_statuses(data)[2]
    assert status.is_query_error and status.grasp_id is None and status.level == 2
    assert status.message == 'invalid input: no points'
    assert status.values['method'] == 'p4' and status.values['error'] == 'no points'
    for read in (cdr_to_batch, cdr_to_result):
        with pytest.raises(QueryError, match='no points') as raised:
            read(data)
        assert raised.value.status == status and raised.value.stamp == (3, 4)


# ---------------------------------------------------------------------------------------------
# Signed answers


def _answers():
    points, normals = spheroid_grasps(np.random.default_rng(3), 3)
    batch = evaluate_batch(points, normals, friction=0.4)
    return [results_to_cdr(batch, [1, 2, 3], (5, 6), 'mug'),
            results_to_cdr([batch[0]], [0], (5, 7), 'ab'),
            query_error_to_cdr('bad cloud', (5, 8), 'abc', 'p3'),
            results_to_cdr([], [], (5, 9), '')]


@pytest.mark.parametrize('index', range(4))
def test_a_signed_answer_verifies_and_reads_as_the_unsigned_one(index):
    data = _answers()[index]
    signed = sign_result(data, b'k3y')
    verify_result(signed, b'k3y')
    verify_result(signed + b'\x00\x00', b'k3y')       # DDS may pad the end to 4 bytes
    assert cdr_to_statuses(signed) == cdr_to_statuses(data)
    # rclpy reads it too (its own bytes of the message need not verify: it leaves padding
    # bytes as they come, and the MAC is over the bytes sent, which DDS passes unchanged).
    assert deserialize_message(signed, DiagnosticArray).status[-1].name == AUTH_STATUS_NAME
    with pytest.raises(AnswerAuthenticationError, match='does not match'):
        verify_result(signed, b'other key')
    with pytest.raises(AnswerAuthenticationError, match='carries no hmac_sha256'):
        verify_result(data, b'k3y')


@settings(max_examples=200)
@given(position=st.integers(0, 10_000), flip=st.integers(1, 255))
def test_any_changed_byte_fails_verification(position, flip):
    signed = bytearray(sign_result(_answers()[0], b'k3y'))
    position %= len(signed)
    signed[position] ^= flip
    try:
        verify_result(bytes(signed), b'k3y')
    except AnswerAuthenticationError:
        return
    # Only a padding byte may change unnoticed: what the answer says is then unchanged.
    assert cdr_to_statuses(bytes(signed)) == cdr_to_statuses(_answers()[0])


def test_key_files(tmp_path):
    path = tmp_path / 'key'
    path.write_bytes(b'  s3cret\n')
    assert read_key_file(path) == b's3cret'
    path.write_bytes(b'\n')
    with pytest.raises(ValueError, match='is empty'):
        read_key_file(path)


def test_a_repeated_key_counts_by_its_last_value_in_every_reader():
    # The column reader takes a key's last value; so does the one-grasp reader, even when an
    # earlier one does not parse.
    points, normals = spheroid_grasps(np.random.default_rng(8), 1)
    msg = deserialize_message(results_to_cdr(evaluate_batch(points, normals), [1], (0, 0), ''),
                              DiagnosticArray)
    values = list(msg.status[0].values)
    quality = next(pair for pair in values if pair.key == 'quality')
    msg.status[0].values = values + [KeyValue(key='quality', value=quality.value)]
    quality.value = 'not a number'
    data = serialize_message(msg)
    expected = cdr_to_statuses(data)[2][0].result
    assert expected.quality == float(msg.status[0].values[-1].value)
    assert cdr_to_result(data)[2] == expected
