"""The direct CDR readers and writers against rclpy's own serialization, both ways."""

import struct

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_quality.core import evaluate_batch
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.ros.cdr import (CdrError, CdrReader, read_header, read_point_cloud2,
                                   write_point_cloud2)
from grasp_quality.ros.contact_cloud import contacts_to_cdr, contacts_to_cloud
from grasp_quality.ros.diagnostic_cdr import read_diagnostic_array, write_diagnostic_array
from grasp_quality.ros.header import stamp_to_header
from grasp_quality.ros.result_message import (cdr_to_statuses, diagnostic_array_to_statuses,
                                              results_to_cdr)
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

TEXT = st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
               max_size=12)


@st.composite
def clouds(draw):
    """PointCloud2 messages with any field list, shape and payload (not only valid ones)."""
    fields = draw(st.lists(st.builds(
        PointField, name=TEXT, offset=st.integers(0, 2 ** 32 - 1),
        datatype=st.integers(0, 255), count=st.integers(0, 2 ** 32 - 1)), max_size=8))
    msg = PointCloud2(
        header=stamp_to_header(draw(TEXT), (draw(st.integers(-2 ** 31, 2 ** 31 - 1)),
                                            draw(st.integers(0, 2 ** 32 - 1)))),
        height=draw(st.integers(0, 2 ** 32 - 1)), width=draw(st.integers(0, 2 ** 32 - 1)),
        fields=fields, is_bigendian=draw(st.booleans()),
        point_step=draw(st.integers(0, 2 ** 32 - 1)), row_step=draw(st.integers(0, 2 ** 32 - 1)),
        is_dense=draw(st.booleans()))
    msg.data = draw(st.binary(max_size=64))
    return msg


def _write(layout) -> bytes:
    return write_point_cloud2(layout.stamp, layout.frame_id, layout.height, layout.width,
                              layout.fields, layout.is_bigendian, layout.point_step,
                              layout.row_step, bytes(layout.data), layout.is_dense)


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(clouds())
def test_point_cloud2_reads_what_rclpy_writes_and_writes_what_it_reads(msg):
    layout = read_point_cloud2(serialize_message(msg))
    assert layout.stamp == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert layout.frame_id == msg.header.frame_id
    assert (layout.height, layout.width) == (msg.height, msg.width)
    assert [tuple(f) for f in layout.fields] == [
        (f.name, f.offset, f.datatype, f.count) for f in msg.fields]
    assert (layout.is_bigendian, layout.point_step, layout.row_step, layout.is_dense) == (
        msg.is_bigendian, msg.point_step, msg.row_step, msg.is_dense)
    assert bytes(layout.data) == bytes(msg.data)
    assert deserialize_message(_write(layout), PointCloud2) == msg


def test_clouds_of_one_layout_are_written_exactly():
    # Stamps, data, density, frames and lengths that change come out exactly.
    fields = ((('x', 0, 7, 1), ('y', 4, 7, 1), ('z', 8, 7, 1)))
    for frame, stamp, count, dense in [('a', (1, 2), 2, True), ('a', (3, 4), 2, False),
                                       ('a', (-5, 6), 3, True), ('bcd', (1, 2), 2, True),
                                       ('a', (1, 2), 2, True)]:
        data = bytes(range(12 * count))
        written = write_point_cloud2(stamp, frame, 1, count, fields, False, 12, 12 * count,
                                     data, dense)
        msg = deserialize_message(written, PointCloud2)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (
            stamp[0], stamp[1], frame)
        assert (msg.width, msg.row_step, bytes(msg.data), msg.is_dense) == (
            count, 12 * count, data, dense)
        assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == list(fields)


def test_every_truncation_is_a_cdr_error():
    msg = contacts_to_cloud(np.eye(3), np.eye(3), grasp_ids=[0, 0, 1], friction=0.3,
                            frame_id='cup', stamp=(4, 5))
    data = _write(read_point_cloud2(serialize_message(msg)))
    for end in range(len(data)):
        with pytest.raises(CdrError):
            read_point_cloud2(data[:end])


@pytest.mark.parametrize('data, match', [
    (b'', 'encapsulation header missing'),
    (b'\x00\x02\x00\x00' + bytes(40), 'encapsulation header 00020000'),
    (b'\x00\x01\x00\x00' + struct.pack('<iII', 0, 0, 1000), r'truncated PointCloud2: '
     r'header.frame_id needs 1000 bytes at byte 16, only 0 left'),
    (b'\x00\x01\x00\x00' + struct.pack('<iII', 0, 0, 2) + b'\xff\x00', 'not UTF-8'),
])
def test_bad_bytes_say_what_is_wrong(data, match):
    with pytest.raises(CdrError, match=match):
        read_point_cloud2(data)


def test_big_endian_cdr_is_read():
    payload = struct.pack('>iII', -3, 7, 2) + b'a\x00' + b'\x00\x00' + struct.pack('>I', 0)
    reader = CdrReader(b'\x00\x00\x00\x00' + payload, 'DiagnosticArray')
    assert reader.big_endian
    assert reader.header() == ((-3, 7), 'a')
    array = read_diagnostic_array(b'\x00\x00\x00\x00' + payload)
    assert (array.stamp, array.frame_id, array.status) == ((-3, 7), 'a', [])


@st.composite
def diagnostic_arrays(draw):
    statuses = draw(st.lists(st.builds(
        DiagnosticStatus, level=st.sampled_from([b'\x00', b'\x01', b'\x02', b'\x03']),
        name=TEXT, message=TEXT, hardware_id=TEXT,
        values=st.lists(st.builds(KeyValue, key=TEXT, value=TEXT), max_size=5)), max_size=4))
    return DiagnosticArray(header=stamp_to_header(draw(TEXT), (draw(st.integers(0, 99)), 1)),
                           status=statuses)


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(diagnostic_arrays())
def test_diagnostic_array_reads_what_rclpy_writes(msg):
    array = read_diagnostic_array(serialize_message(msg))
    assert (array.stamp, array.frame_id) == ((msg.header.stamp.sec, 1), msg.header.frame_id)
    assert [(s.level, s.name, s.message, s.hardware_id, s.values) for s in array.status] == [
        (s.level[0], s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
        for s in msg.status]


@pytest.mark.parametrize('methods', [('p3',), ('exact', 'p4', 'ray_shooting', 'epsilon')])
def test_result_statuses_from_bytes_equal_those_from_the_message(methods):
    rng = np.random.default_rng(3)
    points, normals = spheroid_grasps(rng, 12)
    normals[2, 1] = 0.0                             # one invalid grasp
    results = evaluate_batch(points, normals, friction=0.4, method=methods)
    data = results_to_cdr(results, np.arange(12) * 3, (8, 9), 'mug')
    stamp, frame_id, statuses = cdr_to_statuses(data)
    assert (stamp, frame_id) == ((8, 9), 'mug')
    assert statuses == diagnostic_array_to_statuses(deserialize_message(data, DiagnosticArray))
    assert [s.grasp_id for s in statuses] == list(range(0, 36, 3))


@pytest.mark.parametrize('kwargs', [
    {}, {'friction': 0.7}, {'friction': [0.1, 0.2, 0.3, 0.4]}, {'grasp_ids': [5, 5, 6, 6]},
    {'grasp_ids': [-1, 0, 1, 2], 'friction': 0.2, 'dtype': np.float64},
    {'dtype': np.float64, 'big_endian': True}, {'frame_id': 'ünïcode'},
])
def test_contact_cloud_bytes_decode_to_the_arrays(kwargs):
    rng = np.random.default_rng(4)
    points, normals = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    points[1, 2] = np.nan
    msg = deserialize_message(contacts_to_cdr(points, normals, stamp=(11, 12), **kwargs),
                              PointCloud2)
    order = '>' if kwargs.get('big_endian') else '<'
    code = 'f8' if kwargs.get('dtype') is np.float64 else 'f4'
    names = ['x', 'y', 'z', 'normal_x', 'normal_y', 'normal_z']
    types = {'x': order + code}
    grasp_ids, friction = kwargs.get('grasp_ids'), kwargs.get('friction')
    if grasp_ids is not None:
        names.append('grasp_id')
    if friction is not None:
        names.append('friction')
    assert [f.name for f in msg.fields] == names
    assert (msg.height, msg.width, msg.row_step, msg.is_dense) == (
        1, 4, 4 * msg.point_step, False)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (11, 12)
    assert msg.header.frame_id == kwargs.get('frame_id', 'object')
    dtype = np.dtype({'names': [f.name for f in msg.fields],
                      'formats': [types['x'] if f.datatype in (7, 8) else
                                  order + ('i4' if f.datatype == 5 else 'u4')
                                  for f in msg.fields],
                      'offsets': [f.offset for f in msg.fields], 'itemsize': msg.point_step})
    records = np.frombuffer(bytes(msg.data), dtype=dtype)
    columns = np.stack([records[n] for n in names[:6]], axis=1)
    np.testing.assert_array_equal(columns, np.hstack([points, normals]).astype(code))
    if grasp_ids is not None:
        assert records['grasp_id'].tolist() == grasp_ids
    if friction is not None:
        np.testing.assert_array_equal(records['friction'],
                                      np.broadcast_to(friction, (4,)).astype(code))


@st.composite
def column_arrays(draw):
    """Result-like messages: statuses of one hardware_id and one key list, any texts."""
    count = draw(st.integers(0, 5))
    keys = draw(st.lists(TEXT, max_size=4))

    def texts():
        return draw(st.lists(TEXT, min_size=count, max_size=count))
    return (draw(st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 2 ** 32 - 1))),
            draw(TEXT), draw(st.lists(st.integers(0, 255), min_size=count, max_size=count)),
            texts(), texts(), draw(TEXT), keys, [texts() for _ in keys])


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(column_arrays())
def test_diagnostic_array_writes_what_rclpy_reads(case):
    stamp, frame, levels, names, messages, hardware_id, keys, columns = case
    data = write_diagnostic_array(stamp, frame, levels, names, messages, hardware_id, keys,
                                  columns)
    msg = deserialize_message(data, DiagnosticArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (
        stamp[0], stamp[1], frame)
    assert [(s.level[0], s.name, s.message, s.hardware_id,
             [(kv.key, kv.value) for kv in s.values]) for s in msg.status] == [
        (levels[i], names[i], messages[i], hardware_id,
         [(key, column[i]) for key, column in zip(keys, columns)]) for i in range(len(levels))]
    assert read_diagnostic_array(serialize_message(msg)) == read_diagnostic_array(data)
    assert read_header(data) == (stamp[0], stamp[1], frame)


def test_diagnostic_array_writer_checks_its_columns():
    with pytest.raises(ValueError, match='do not fit'):
        write_diagnostic_array((0, 0), '', [0, 1], ['a'], ['m', 'm'], '', ['k'], [['v', 'v']])


def test_every_truncated_diagnostic_array_is_a_cdr_error():
    msg = DiagnosticArray(header=stamp_to_header('cup', (1, 2)), status=[DiagnosticStatus(
        level=b'\x01', name='g/1', message='m', hardware_id='cup',
        values=[KeyValue(key='k', value='v'), KeyValue(key='key2', value='')])])
    data = serialize_message(msg)
    assert read_diagnostic_array(data).status[0].values == [('k', 'v'), ('key2', '')]
    for end in range(len(data) - 3):         # DDS may pad the end to 4 bytes
        with pytest.raises(CdrError, match='truncated DiagnosticArray: |encapsulation'):
            read_diagnostic_array(data[:end])


@pytest.mark.parametrize('frame_id', ['object', '', 'tool0/Becher_ü', 'x' * 300])
def test_a_header_is_read_from_the_raw_bytes(frame_id):
    header = stamp_to_header(frame_id, (1797000000, 999999999))
    data = serialize_message(DiagnosticArray(header=header))
    assert read_header(data) == (1797000000, 999999999, frame_id)
    assert read_header(b'\x00\x07junk') is None


@settings(max_examples=300)
@given(msg=diagnostic_arrays(), position=st.integers(0, 10_000), value=st.integers(0, 255))
def test_damaged_diagnostic_arrays_read_as_rclpy_reads_them_or_raise(msg, position, value):
    data = bytearray(serialize_message(msg))
    data[position % len(data)] = value
    try:
        array = read_diagnostic_array(bytes(data))
    except CdrError:
        return
    # What the scan accepts, rclpy decodes to the same message.
    back = deserialize_message(bytes(data), DiagnosticArray)
    assert [(s.level, s.name, s.message, s.hardware_id, s.values) for s in array.status] == [
        (s.level[0], s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
        for s in back.status]


@pytest.mark.parametrize('text, what', [
    (b'\xff\x00', 'not UTF-8'), (b'\xed\xa0\x80\x00', 'not UTF-8'),
    (b'\xc0\xaf\x00', 'not UTF-8'), (b'a\x00b\x00', 'NUL'), (b'ab', 'NUL')])
def test_a_bad_status_string_is_a_cdr_error_naming_it(text, what):
    data = (b'\x00\x01\x00\x00' + struct.pack('<iII', 0, 0, 1) + b'\x00' + b'\x00' * 3
            + struct.pack('<I', 1) + b'\x02\x00\x00\x00' + struct.pack('<I', len(text)) + text)
    data += bytes(16)
    with pytest.raises(CdrError, match=f'status.name of status 0 .*{what}'):
        read_diagnostic_array(data)


def test_the_writer_refuses_a_nul_in_a_text():
    with pytest.raises(ValueError, match='NUL'):
        write_diagnostic_array((0, 0), '', [0], ['a\x00b'], ['m'], '', [], [])
