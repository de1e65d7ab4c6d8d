"""The answer as data: rows, the result cloud that carries them, and the texts read from them."""

import math
from pathlib import Path

from grasp_quality import evaluate, evaluate_batch, Uncertainty
from grasp_quality.core.codes import Code, describe, status_text, TEXTS
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.ros.answer_auth import (AnswerAuthenticationError, MAC_FIELD_PREFIX,
                                           read_key_file, verify_answer)
from grasp_quality.ros.result_cloud import (answer_fields, answer_to_cdr, AnswerFormatError,
                                            cdr_to_answer)
from grasp_quality.service.answer import (answer_dtype, ANSWER_FIELDS, fill_results,
                                          new_rows, refusal_rows, result_row, ROW_BYTES,
                                          row_result, row_text, rows_batch)
from grasp_strategies import grasps
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

DOCUMENTATION = Path(__file__).resolve().parent.parent / 'docs' / 'result-format.md'


def _read_by_documentation(msg: PointCloud2) -> dict:
    """Read every field of a result cloud with the Python reader docs/result-format.md shows."""
    text = DOCUMENTATION.read_text()
    code = text[text.index('```python\n', text.index('## Reading an answer')) + 10:]
    namespace = {}
    exec(code[:code.index('```')].split('\nrows = ')[0], namespace)     # the reader, not its use
    points = namespace['read_answer'](msg)
    return {name: points[name] for name in points.dtype.names}


def _rows(methods='p3', measures=False, count=6, seed=0):
    points, normals = spheroid_grasps(np.random.default_rng(seed), count)
    normals[1, 2] = 0.0                                 # one invalid grasp
    friction = np.full((count, 4), 0.5)
    friction[-1] = (0.3, 0.5, 0.7, 0.9)                 # one of per-contact friction
    extra = {}
    if measures:
        extra = {'uncertainty': Uncertainty(samples=8, position_sigma=0.01, seed=3),
                 'min_friction': True, 'task_wrench': [0, 0, -1, 0, 0, 0]}
    batch = evaluate_batch(points, normals, friction, method=methods, **extra)
    rows = new_rows(count)
    rows['grasp_id'] = np.arange(count) * 10
    fill_results(rows, np.arange(len(rows)), batch)
    return rows, batch


def test_rows_are_laid_out_aligned_and_small():
    dtype = answer_dtype()
    assert dtype.itemsize == ROW_BYTES <= 160
    assert dtype.names == tuple(name for name, _, _ in ANSWER_FIELDS)
    for name in dtype.names:
        offset = dtype.fields[name][1]
        assert offset % dtype.fields[name][0].itemsize == 0, name
    assert answer_dtype(True).fields['grasp_id'][0] == np.dtype('<i4')


@pytest.mark.parametrize('methods, measures', [('p3', False), ('exact,epsilon', True),
                                               ('ray_shooting', False), ('p4', True)])
def test_rows_carry_the_core_results(methods, measures):
    rows, batch = _rows(methods, measures)
    back = rows_batch(rows)
    assert back.method == batch.method and back.methods == batch.methods
    np.testing.assert_array_equal(back.valid, batch.valid)
    np.testing.assert_array_equal(back.force_closure, batch.force_closure)
    np.testing.assert_array_equal(back.code, batch.code)
    np.testing.assert_array_equal(back.detail, batch.detail)
    np.testing.assert_array_equal(back.quality, batch.quality)
    for name in ('q_p3', 'q_p4', 'margin', 'z_star', 'epsilon'):
        np.testing.assert_array_equal(getattr(back, name), getattr(batch, name), err_msg=name)
    assert back.errors == batch.errors
    assert back.reasons[batch.method] == batch.reasons[batch.method]
    for name in ('p_force_closure', 'p_force_closure_low', 'p_force_closure_high',
                 'expected_margin', 'min_friction', 'task_force'):
        expected = getattr(batch, name)
        assert (getattr(back, name) is None) == (expected is None), name
        if expected is not None:
            np.testing.assert_array_equal(getattr(back, name)[batch.valid],
                                          expected[batch.valid], err_msg=name)
    assert math.isnan(back.friction[-1]) and back.friction[0] == 0.5
    for index in range(len(rows)):
        assert row_text(rows[index]) == status_text(
            int(rows['status'][index]), batch.method, float(batch.quality[index]),
            bool(batch.marginal[index]), int(batch.code[index]), int(batch.detail[index]),
            4, 12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(drawn=grasps(planar=False),
       method=st.sampled_from(['p3', 'p4', 'exact', 'ray_shooting', 'p3,epsilon']))
def test_one_row_and_the_rows_agree_with_the_core(drawn, method):
    result = evaluate(drawn.points, -drawn.normals, drawn.friction, drawn.cone_edges,
                      method=method)
    row = result_row(result, 7, (0.0, 1.0, 2.0))
    rows = new_rows(1)
    rows['grasp_id'], rows['x'], rows['y'], rows['z'] = 7, 0.0, 1.0, 2.0
    fill_results(rows, np.arange(len(rows)), evaluate_batch(
        [drawn.points], [-drawn.normals], drawn.friction, drawn.cone_edges, method=method))
    rows['eval_time_us'] = row['eval_time_us']
    assert rows.tobytes() == row.tobytes()
    read, column = row_result(row), rows_batch(row)[0]
    for name in ('method', 'force_closure', 'marginal', 'verdicts', 'codes', 'details',
                 'q_p3', 'q_p4', 'margin', 'z_star', 'epsilon', 'n_contacts', 'dimension',
                 'cone_edges', 'torque_origin', 'error_code', 'error_detail', 'eval_time_us'):
        assert getattr(read, name) == getattr(column, name), name
    assert read.quality == column.quality or math.isnan(read.quality)
    assert (read.force_closure, read.code, read.detail) == (
        result.force_closure, result.code, result.detail)
    assert read.reasons[result.method] == result.reasons[result.method]
    assert read.quality == result.quality


def test_the_cloud_is_the_rows_and_any_reader_by_name_reads_them():
    rows, _ = _rows('p3,epsilon', measures=True)
    data = answer_to_cdr(rows, (12, 34), 'mug')
    msg = deserialize_message(data, PointCloud2)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (
        12, 34, 'mug')
    assert (msg.height, msg.width, msg.point_step, msg.is_bigendian) == (1, 6, ROW_BYTES,
                                                                         False)
    assert msg.row_step == len(msg.data) == 6 * ROW_BYTES
    assert [f.name for f in msg.fields] == [name for name, _, _ in ANSWER_FIELDS]
    by_name = _read_by_documentation(msg)
    for name in rows.dtype.names:
        np.testing.assert_array_equal(by_name[name], rows[name], err_msg=name)
    stamp, frame_id, back = cdr_to_answer(data)
    assert (stamp, frame_id) == ((12, 34), 'mug') and back.tobytes() == rows.tobytes()
    assert cdr_to_answer(serialize_message(msg))[2].tobytes() == rows.tobytes()


def test_a_cloud_of_another_layout_is_read_by_field_name():
    rows, _ = _rows()
    msg = deserialize_message(answer_to_cdr(rows, (1, 2), 'mug'), PointCloud2)
    # Big endian, fields reversed and wider, 3 bytes of padding per point, height 2.
    names = [f.name for f in msg.fields][::-1]
    kinds = {'x': '>f8', 'quality': '>f8', 'code': '>u4', 'status': '>i2'}
    dtype = np.dtype({'names': names, 'formats': [kinds.get(n, '>' + rows.dtype[n].str[1:])
                                                  for n in names]})
    spread = np.dtype({'names': names, 'formats': [dtype[n] for n in names],
                       'offsets': [dtype.fields[n][1] for n in names],
                       'itemsize': dtype.itemsize + 3})
    other = np.zeros(len(rows), dtype=spread)
    for name in names:
        other[name] = rows[name]
    datatypes = {'f4': 7, 'f8': 8, 'u4': 6, 'i4': 5, 'u2': 4, 'i2': 3, 'u1': 2}
    msg.fields = [PointField(name=n, offset=spread.fields[n][1],
                             datatype=datatypes[spread[n].str[1:]], count=1) for n in names]
    msg.is_bigendian, msg.height, msg.width = True, 2, len(rows) // 2
    msg.point_step, msg.row_step = spread.itemsize, spread.itemsize * (len(rows) // 2)
    msg.data = other.tobytes()
    _, _, back = cdr_to_answer(serialize_message(msg))
    assert back.dtype == answer_dtype() and back.tobytes() == rows.tobytes()


def test_what_is_not_a_result_cloud_says_why():
    rows, _ = _rows()
    data = answer_to_cdr(rows, (1, 2), 'mug')
    msg = deserialize_message(data, PointCloud2)
    msg.fields = [f for f in msg.fields if f.name not in ('code', 'status')]
    with pytest.raises(AnswerFormatError, match='fields code, status missing'):
        cdr_to_answer(serialize_message(msg))
    with pytest.raises(AnswerFormatError, match='not a result cloud: truncated'):
        cdr_to_answer(data[:50])
    msg = deserialize_message(data, PointCloud2)
    msg.data = bytes(msg.data)[:-1]
    with pytest.raises(AnswerFormatError, match='are not height\\*row_step'):
        cdr_to_answer(serialize_message(msg))


def test_a_refused_query_is_one_row_without_contacts():
    (row,) = refusal_rows(Code.TOO_MANY_POINTS, 3, 'exact', 12)
    assert (row['status'], row['n_contacts'], row['code'], row['detail']) == (
        2, 0, Code.TOO_MANY_POINTS, 3)
    assert row['method'] == 2 and np.isnan(row['x']) and np.isnan(row['quality'])
    assert row_text(row) == 'refused: cloud has more points than max_points_per_message = 3'
    result = row_result(row)
    assert not result.valid and result.error == describe(Code.TOO_MANY_POINTS, 3)
    data = answer_to_cdr(refusal_rows(Code.CLOUD_EMPTY, 0, 'p3', 12), (3, 4), 'mug')
    assert not deserialize_message(data, PointCloud2).is_dense


def test_signed_answers_verify_and_read_as_the_unsigned_ones():
    rows, _ = _rows()
    for answer in (rows, rows[:1], refusal_rows(Code.NODE_BUSY, 10, 'p3', 12), rows[:0]):
        plain = answer_to_cdr(answer, (5, 6), 'mug')
        signed = answer_to_cdr(answer, (5, 6), 'mug', key=b'k3y')
        verify_answer(signed, b'k3y')
        verify_answer(signed + b'\x00\x00', b'k3y')       # DDS may pad the end to 4 bytes
        assert cdr_to_answer(signed)[2].tobytes() == cdr_to_answer(plain)[2].tobytes()
        msg = deserialize_message(signed, PointCloud2)
        last = msg.fields[-1]
        assert last.name.startswith(MAC_FIELD_PREFIX) and last.count == 0
        assert len(last.name) == len(MAC_FIELD_PREFIX) + 64
        assert _read_by_documentation(msg)['quality'].tobytes() == answer['quality'].tobytes()
        with pytest.raises(AnswerAuthenticationError, match='does not match'):
            verify_answer(signed, b'other key')
        with pytest.raises(AnswerAuthenticationError, match='carries no hmac_sha256: field'):
            verify_answer(plain, b'k3y')


def test_a_frame_that_looks_like_a_mac_does_not_fool_the_signer():
    rows, _ = _rows(count=2)
    frame = MAC_FIELD_PREFIX + '0' * 64
    signed = answer_to_cdr(rows, (5, 6), frame, key=b'k3y')
    verify_answer(signed, b'k3y')
    assert cdr_to_answer(signed)[1] == frame


@settings(max_examples=200)
@given(position=st.integers(0, 10_000), flip=st.integers(1, 255))
def test_any_changed_byte_fails_verification(position, flip):
    rows, _ = _rows(count=2)
    signed = bytearray(answer_to_cdr(rows, (5, 6), 'mug', key=b'k3y'))
    signed[position % len(signed)] ^= flip
    with pytest.raises(AnswerAuthenticationError):
        verify_answer(bytes(signed), b'k3y')


def test_key_files(tmp_path):
    path = tmp_path / 'key'
    path.write_bytes(b'  s3cret\n')
    assert read_key_file(path) == b's3cret'
    path.write_bytes(b'\n')
    with pytest.raises(ValueError, match='is empty'):
        read_key_file(path)


def test_the_documentation_lists_every_field_and_every_code():
    text = DOCUMENTATION.read_text()
    fields = answer_fields()
    for name, offset, datatype, _ in fields:
        kind = {v: k for k, v in vars(PointField).items() if isinstance(v, int)
                and k.isupper()}[datatype]
        assert f'| `{name}` | {offset} | {kind} |' in text, name
    for code in Code:
        template = TEXTS[code][0].replace('|', '\\|')     # a table cell escapes its pipes
        assert f'| {int(code)} | `{code.name}` | {template} |' in text, code
