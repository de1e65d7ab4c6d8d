"""The PointCloud2 codec against rclpy's own serialization, both ways."""

import struct

from grasp_quality.core.codes import Code
from grasp_quality.ros.cdr import (CdrError, encode_fields, known_fields, read_header,
                                   read_point_cloud2, write_point_cloud2)
from grasp_quality.ros.cloud_writer import WRITTEN_FIELDS
from grasp_quality.ros.contact_cloud import contacts_to_cdr
from grasp_quality.ros.header import stamp_to_header
from grasp_quality.ros.result_cloud import answer_fields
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
                              encode_fields(layout.fields), layout.is_bigendian,
                              layout.point_step, layout.row_step, bytes(layout.data),
                              layout.is_dense)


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
        written = write_point_cloud2(stamp, frame, 1, count, encode_fields(fields), False, 12,
                                     12 * count, data, dense)
        msg = deserialize_message(written, PointCloud2)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (
            stamp[0], stamp[1], frame)
        assert (msg.width, msg.row_step, bytes(msg.data), msg.is_dense) == (
            count, 12 * count, data, dense)
        assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == list(fields)


def test_every_truncation_is_a_cdr_error():
    data = contacts_to_cdr(np.eye(3), np.eye(3), grasp_ids=[0, 0, 1], friction=0.3,
                           frame_id='cup', stamp=(4, 5))
    for end in range(len(data)):
        with pytest.raises(CdrError) as info:
            read_point_cloud2(data[:end])
        assert info.value.code in (Code.CLOUD_NOT_CDR, Code.CLOUD_TRUNCATED)


@pytest.mark.parametrize('data, code, detail', [
    (b'', Code.CLOUD_NOT_CDR, 0),
    (b'\x00\x02\x00\x00' + bytes(40), Code.CLOUD_NOT_CDR, 0),
    (b'\x00\x01\x00\x00' + struct.pack('<iII', 0, 0, 1000), Code.CLOUD_TRUNCATED, 16),
    (b'\x00\x01\x00\x00' + struct.pack('<iII', 0, 0, 2) + b'\xff\x00', Code.CLOUD_BAD_STRING,
     16),
])
def test_bad_bytes_say_what_is_wrong(data, code, detail):
    with pytest.raises(CdrError) as info:
        read_point_cloud2(data)
    assert (info.value.code, info.value.detail) == (code, detail)


def test_big_endian_cdr_is_read():
    payload = (struct.pack('>iII', -3, 7, 2) + b'a\x00' + b'\x00\x00'
               + struct.pack('>III', 1, 2, 1) + struct.pack('>I', 2) + b'x\x00\x00\x00'
               + struct.pack('>IB3xI', 4, 7, 1) + b'\x01\x00\x00\x00'
               + struct.pack('>III', 8, 16, 3) + b'abc' + b'\x01')
    layout = read_point_cloud2(b'\x00\x00\x00\x00' + payload)
    assert (layout.stamp, layout.frame_id, layout.height, layout.width) == ((-3, 7), 'a', 1, 2)
    assert layout.fields == (('x', 4, 7, 1),) and layout.is_bigendian
    assert (layout.point_step, layout.row_step, bytes(layout.data), layout.is_dense) == (
        8, 16, b'abc', True)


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


@pytest.mark.parametrize('frame_id', ['object', '', 'tool0/Becher_ü', 'x' * 300])
def test_a_header_is_read_from_the_raw_bytes(frame_id):
    header = stamp_to_header(frame_id, (1797000000, 999999999))
    data = serialize_message(PointCloud2(header=header))
    assert read_header(data) == (1797000000, 999999999, frame_id)
    assert read_header(b'\x00\x07junk') is None


def test_a_header_is_read_as_the_cloud_reader_reads_it():
    stamp = struct.pack('<iII', 5, 6, 0)              # an empty frame id written as length 0
    cloud = b'\x00\x01\x00\x00' + stamp + bytes(64)
    assert read_header(cloud) == (5, 6, '') == (*read_point_cloud2(cloud).stamp, '')
    unterminated = b'\x00\x01\x00\x00' + struct.pack('<iII', 5, 6, 3) + b'abc' + bytes(64)
    assert read_header(unterminated) is None
    with pytest.raises(CdrError):
        read_point_cloud2(unterminated)
    assert read_header(b'\x00\x01\x00\x00' + struct.pack('<iII', 5, 6, 9) + b'ab') is None


@settings(max_examples=300)
@given(msg=clouds(), position=st.integers(0, 10_000), value=st.integers(0, 255))
def test_damaged_clouds_read_as_rclpy_reads_them_or_raise(msg, position, value):
    data = bytearray(serialize_message(msg))
    data[position % len(data)] = value
    try:
        layout = read_point_cloud2(bytes(data))
    except CdrError as error:
        assert 400 <= error.code < 500 and str(error)
        return
    # What the codec accepts, rclpy decodes to the same message.
    back = deserialize_message(bytes(data), PointCloud2)
    assert [tuple(f) for f in layout.fields] == [
        (f.name, f.offset, f.datatype, f.count) for f in back.fields]
    assert (layout.stamp, layout.frame_id, layout.height, layout.width, bytes(layout.data)) == (
        (back.header.stamp.sec, back.header.stamp.nanosec), back.header.frame_id, back.height,
        back.width, bytes(back.data))


@pytest.mark.parametrize('text', [b'\xff\x00', b'\xed\xa0\x80\x00', b'\xc0\xaf\x00', b'a\x00b\x00',
                                  b'ab'])
def test_a_bad_string_is_a_cdr_error_naming_where(text):
    data = b'\x00\x01\x00\x00' + struct.pack('<iI', 0, 0) + struct.pack('<I', len(text)) + text
    data += bytes(40)
    with pytest.raises(CdrError, match='string at byte 16 is not NUL-terminated UTF-8') as info:
        read_point_cloud2(data)
    assert (info.value.code, info.value.detail) == (Code.CLOUD_BAD_STRING, 16)


KNOWN = known_fields(WRITTEN_FIELDS + tuple(encode_fields(answer_fields(signed))
                                            for signed in (False, True)))


def _read(data, known):
    try:
        return read_point_cloud2(data, known)
    except CdrError as error:
        return error.code, error.detail


@settings(max_examples=300)
@given(dtype=st.sampled_from([np.float32, np.float64]),
       ids=st.sampled_from([None, [0, 0, 1], [-1, -1, 2]]),
       friction=st.sampled_from([None, 0.3]), big_endian=st.booleans(),
       position=st.integers(0, 10_000), value=st.integers(0, 255), damage=st.booleans())
def test_a_known_field_list_reads_as_it_parses(dtype, ids, friction, big_endian, position,
                                               value, damage):
    # Every layout the writer writes, whole or with one byte changed: recognised or not,
    # the same fields, or the same error.
    data = bytearray(contacts_to_cdr(np.eye(3), np.eye(3), grasp_ids=ids, friction=friction,
                                     stamp=(4, 5), dtype=dtype, big_endian=big_endian))
    if damage:
        data[position % len(data)] = value
    assert _read(bytes(data), KNOWN) == _read(bytes(data), ())


def test_every_written_layout_is_known():
    for encoded, fields in KNOWN[:len(WRITTEN_FIELDS)]:
        data = write_point_cloud2((1, 2), 'o', 1, 0, encoded, False, 0, 0, b'', True)
        assert read_point_cloud2(data, KNOWN).fields is fields      # taken, not parsed
    data = write_point_cloud2((1, 2), 'o', 1, 0, encode_fields([('x', 4, 7, 1)]), False, 0,
                              0, b'', True)
    assert all(read_point_cloud2(data, KNOWN).fields is not fields for _, fields in KNOWN)
