"""The direct CDR readers and writers against rclpy's own serialization, both ways."""

import struct

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_quality.core import evaluate_batch
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.ros.cdr import (CdrError, CdrReader, read_diagnostic_array, read_point_cloud2,
                                   write_point_cloud2)
from grasp_quality.ros.conversion import (contact_cloud_cdr, diagnostic_array_to_statuses,
                                          diagnostic_cdr_to_statuses, make_contact_cloud,
                                          make_header, results_to_diagnostic_cdr)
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
        header=make_header(draw(TEXT), (draw(st.integers(-2 ** 31, 2 ** 31 - 1)),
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
    # Read again, its layout is remembered bytes; the data, the tail and the values are not.
    assert read_point_cloud2(serialize_message(msg)) == layout


def test_a_repeated_layout_writes_each_cloud_exactly():
    # The bytes between stamp and data are kept per layout; stamps, data, density, frames
    # and lengths that change must still come out exactly (rclpy decodes the bytes).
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
    msg = make_contact_cloud(np.eye(3), np.eye(3), grasp_ids=[0, 0, 1], friction=0.3,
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
    return DiagnosticArray(header=make_header(draw(TEXT), (draw(st.integers(0, 99)), 1)),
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
    data = results_to_diagnostic_cdr(results, np.arange(12) * 3, make_header('mug', (8, 9)))
    stamp, frame_id, statuses = diagnostic_cdr_to_statuses(data)
    assert (stamp, frame_id) == ((8, 9), 'mug')
    assert statuses == diagnostic_array_to_statuses(deserialize_message(data, DiagnosticArray))
    assert [s.grasp_id for s in statuses] == list(range(0, 36, 3))


@pytest.mark.parametrize('kwargs', [
    {}, {'friction': 0.7}, {'friction': [0.1, 0.2, 0.3, 0.4]}, {'grasp_ids': [5, 5, 6, 6]},
    {'grasp_ids': [-1, 0, 1, 2], 'friction': 0.2, 'dtype': np.float64},
    {'dtype': np.float64, 'big_endian': True}, {'frame_id': 'ünïcode'},
])
def test_contact_cloud_bytes_decode_to_the_built_message(kwargs):
    rng = np.random.default_rng(4)
    points, normals = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    points[1, 2] = np.nan
    data = contact_cloud_cdr(points, normals, stamp=(11, 12), **kwargs)
    expected = make_contact_cloud(points, normals, stamp=(11, 12), **kwargs)
    assert deserialize_message(data, PointCloud2) == expected


PLAIN_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(-0.0),
                         st.integers(-2 ** 70, 2 ** 70),
                         st.sampled_from([float('nan'), float('inf'), float('-inf')]))


@st.composite
def plain_queries(draw):
    """Small float64 queries as lists or arrays, some of a shape or type numpy must judge."""
    count = draw(st.integers(0, 6))
    width = draw(st.sampled_from([3, 3, 3, 2]))
    rows = draw(st.lists(st.lists(PLAIN_FLOATS, min_size=width, max_size=width),
                         min_size=count, max_size=count))
    normals = draw(st.lists(st.lists(PLAIN_FLOATS, min_size=3, max_size=3),
                            min_size=count, max_size=count + draw(st.sampled_from([0, 0, 1]))))
    friction = draw(st.one_of(
        st.none(), PLAIN_FLOATS, st.lists(PLAIN_FLOATS, min_size=count, max_size=count),
        st.lists(PLAIN_FLOATS, min_size=count + 1, max_size=count + 1), st.just(True)))
    as_array = draw(st.sampled_from(['lists', 'arrays', 'tuples', 'float32 arrays']))
    if as_array != 'lists':
        def convert(value):
            if as_array == 'tuples':
                return tuple(tuple(row) for row in value)
            dtype = np.float64 if as_array == 'arrays' else np.float32
            with np.errstate(over='ignore'):
                return np.array(value, dtype=dtype).reshape(len(value), len(value[0]) if value
                                                            else 3)
        try:
            rows, normals = convert(rows), convert(normals)
        except OverflowError:
            pass
    return rows, normals, friction


@settings(max_examples=400, suppress_health_check=[HealthCheck.too_slow])
@given(plain_queries())
def test_small_float64_queries_pack_as_numpy_packs_them(query):
    # The client packs its small queries without numpy; bytes, errors and all, must not
    # change.  _pack_contacts is the numpy packer, the one every other query takes.
    from grasp_quality.ros.conversion import _pack_contacts
    points, normals, friction = query

    def numpy_bytes():
        with np.errstate(over='ignore', invalid='ignore'):
            packed = _pack_contacts(points, normals, None, friction, np.float64, False)
        return write_point_cloud2((11, 12), 'obj', 1, packed.width, packed.fields, False,
                                  packed.point_step, packed.point_step * packed.width,
                                  packed.data, packed.is_dense)
    try:
        expected = numpy_bytes()
    except (ValueError, TypeError, OverflowError) as error:
        with pytest.raises(type(error)):
            contact_cloud_cdr(points, normals, friction=friction, frame_id='obj',
                              stamp=(11, 12), dtype=np.float64)
        return
    assert contact_cloud_cdr(points, normals, friction=friction, frame_id='obj',
                             stamp=(11, 12), dtype=np.float64) == expected


def test_the_plain_packer_takes_the_usual_queries():
    from grasp_quality.ros.conversion import _pack_plain_float64
    points, normals = np.random.default_rng(2).normal(size=(2, 4, 3))
    for friction in (None, 0.5, 1, [0.1, 0.2, 0.3, 0.4]):
        assert _pack_plain_float64(points, normals, friction) is not None
        assert _pack_plain_float64(points.tolist(), normals.tolist(), friction) is not None
    # Left to numpy: other dtypes, shapes, sizes and scalar types.
    assert _pack_plain_float64(points.astype(np.float32), normals, None) is None
    assert _pack_plain_float64(points[:, :2], normals, None) is None
    assert _pack_plain_float64(np.zeros((65, 3)), np.zeros((65, 3)), None) is None
    assert _pack_plain_float64(points, normals, np.float64(0.5)) is None
    assert _pack_plain_float64([], [], None) is None


def test_a_repeated_field_layout_reads_the_same_from_its_remembered_bytes():
    rng = np.random.default_rng(5)
    first = serialize_message(make_contact_cloud(rng.normal(size=(4, 3)), rng.normal(size=(4, 3)),
                                                 friction=0.5, frame_id='a', stamp=(1, 2)))
    again = serialize_message(make_contact_cloud(rng.normal(size=(6, 3)), rng.normal(size=(6, 3)),
                                                 friction=0.5, frame_id='abcde', stamp=(3, 4)))
    cold = read_point_cloud2(first)
    for data in (first, again, first):      # the layout is remembered after the first read
        warm = read_point_cloud2(data)
        assert deserialize_message(_write(warm), PointCloud2) == deserialize_message(
            data, PointCloud2)
    assert read_point_cloud2(first) == cold
    with pytest.raises(CdrError, match='truncated PointCloud2: data needs'):
        read_point_cloud2(first[:-10])       # a remembered layout, but data cut short
    # Same field names and types at other offsets: not the remembered bytes.
    other = make_contact_cloud(np.eye(3), np.eye(3), friction=0.5, dtype=np.float64)
    assert read_point_cloud2(serialize_message(other)).fields == tuple(
        (f.name, f.offset, f.datatype, f.count) for f in other.fields)


def test_every_truncated_diagnostic_array_is_a_cdr_error():
    msg = DiagnosticArray(header=make_header('cup', (1, 2)), status=[DiagnosticStatus(
        level=b'\x01', name='g/1', message='m', hardware_id='cup',
        values=[KeyValue(key='k', value='v'), KeyValue(key='key2', value='')])])
    data = serialize_message(msg)
    assert read_diagnostic_array(data).status[0].values == [('k', 'v'), ('key2', '')]
    for end in range(len(data) - 3):         # DDS may pad the end to 4 bytes
        with pytest.raises(CdrError):
            read_diagnostic_array(data[:end])
