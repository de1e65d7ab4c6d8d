"""Tests of the contact cloud reader and writer."""

import struct

from cloud_helpers import cloud_to_contacts, contacts_to_cloud, grasps_to_cloud, random_contacts
from grasp_quality.core.codes import Code, describe, fields_mask
from grasp_quality.ros.contact_cloud import cdr_to_contacts, CloudFormatError, REQUIRED_FIELDS
from grasp_quality.ros.header import stamp_to_header
from grasp_quality.service.grouping import group_contacts
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

FLOAT32, FLOAT64 = PointField.FLOAT32, PointField.FLOAT64
INT_TYPES = (PointField.INT8, PointField.UINT8, PointField.INT16, PointField.UINT16,
             PointField.INT32, PointField.UINT32)
SIZES = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 8: 8}
NUMPY_CODES = {1: 'i1', 2: 'u1', 3: 'i2', 4: 'u2', 5: 'i4', 6: 'u4', 7: 'f4', 8: 'f8'}
STRUCT_CODES = {1: 'b', 2: 'B', 3: 'h', 4: 'H', 5: 'i', 6: 'I', 7: 'f', 8: 'd'}
USED = REQUIRED_FIELDS + ('grasp_id', 'friction')


def _layout_cloud(layout, values, height, width, point_step, row_step, big_endian=False,
                  extra_bytes=0, frame_id='object', stamp=(0, 0)):
    """
    Build a cloud with an arbitrary layout, independently of the module under test.

    ``layout`` is a list of (name, datatype, offset); ``values`` maps names to (P,) arrays.
    """
    order = '>' if big_endian else '<'
    dtype = np.dtype({'names': [f[0] for f in layout],
                      'formats': [order + NUMPY_CODES[f[1]] for f in layout],
                      'offsets': [f[2] for f in layout], 'itemsize': point_step})
    rows = np.zeros((height, row_step), dtype=np.uint8)
    points = np.zeros(height * width, dtype=dtype)
    for name, _, _ in layout:
        points[name] = values[name]
    raw = np.frombuffer(points.tobytes(), dtype=np.uint8).reshape(height, width * point_step)
    rows[:, :width * point_step] = raw
    msg = PointCloud2()
    msg.header = stamp_to_header(frame_id, stamp)
    msg.height, msg.width = height, width
    msg.fields = [PointField(name=n, datatype=t, offset=o, count=1) for n, t, o in layout]
    msg.is_bigendian = big_endian
    msg.point_step, msg.row_step = point_step, row_step
    msg.data = rows.tobytes() + bytes(extra_bytes)
    return msg


def _raw_cloud(fields, data, height, width, point_step, row_step, big_endian=False):
    """Build a cloud from raw parts; ``fields`` holds (name, datatype, offset, count)."""
    msg = PointCloud2()
    msg.height, msg.width = height, width
    msg.fields = [PointField(name=n, datatype=t, offset=o, count=c) for n, t, o, c in fields]
    msg.is_bigendian = big_endian
    msg.point_step, msg.row_step = point_step, row_step
    msg.data = bytes(data)
    return msg


def _reference_valid(msg, max_points):
    """Decide independently (no shared code) whether a cloud is a valid contact cloud."""
    n = msg.height * msg.width
    if n == 0 or (max_points is not None and n > max_points):
        return False
    used = [f for f in msg.fields if f.name in USED]
    names = [f.name for f in used]
    if len(set(names)) != len(names) or not set(REQUIRED_FIELDS) <= set(names):
        return False
    for f in used:
        if f.count != 1:
            return False
        allowed = INT_TYPES if f.name == 'grasp_id' else (FLOAT32, FLOAT64)
        if f.datatype not in allowed:
            return False
        if f.offset + SIZES[f.datatype] > msg.point_step:
            return False
    for i, a in enumerate(used):
        for b in used[i + 1:]:
            if (a.offset < b.offset + SIZES[b.datatype]
                    and b.offset < a.offset + SIZES[a.datatype]):
                return False
    if msg.row_step < msg.width * msg.point_step:
        return False
    return len(msg.data) == msg.height * msg.row_step


def _reference_decode(msg):
    """Decode a valid cloud point by point with struct (slow, obviously correct)."""
    data = bytes(msg.data)
    order = '>' if msg.is_bigendian else '<'
    fields = {f.name: f for f in msg.fields if f.name in USED}
    out = {name: [] for name in fields}
    for r in range(msg.height):
        for c in range(msg.width):
            base = r * msg.row_step + c * msg.point_step
            for name, f in fields.items():
                fmt = order + STRUCT_CODES[f.datatype]
                out[name].append(struct.unpack_from(fmt, data, base + f.offset)[0])
    return {name: np.array(v, dtype=np.float64 if name != 'grasp_id' else np.int64)
            for name, v in out.items()}


def _check_against_reference(msg, cloud):
    ref = _reference_decode(msg)
    n = msg.height * msg.width
    assert cloud.points.shape == (n, 3) and cloud.points.dtype == np.float64
    assert cloud.normals.shape == (n, 3) and cloud.normals.dtype == np.float64
    assert cloud.grasp_ids.shape == (n,) and cloud.grasp_ids.dtype == np.int64
    for k, name in enumerate(('x', 'y', 'z')):
        np.testing.assert_array_equal(cloud.points[:, k], ref[name])
    for k, name in enumerate(('normal_x', 'normal_y', 'normal_z')):
        np.testing.assert_array_equal(cloud.normals[:, k], ref[name])
    if 'grasp_id' in ref:
        np.testing.assert_array_equal(cloud.grasp_ids, ref['grasp_id'])
    else:
        assert not cloud.grasp_ids.any()
    if 'friction' in ref:
        assert cloud.friction.shape == (n,) and cloud.friction.dtype == np.float64
        np.testing.assert_array_equal(cloud.friction, ref['friction'])
    else:
        assert cloud.friction is None
    # One C-contiguous float64 layout: the kernels compile for it.
    for array in (cloud.points, cloud.normals, cloud.friction):
        assert array is None or (array.dtype == np.float64 and array.flags['C_CONTIGUOUS'])
    assert len(cloud) == n


# ---------------------------------------------------------------------------------------------
# PointCloud2 round trips


@pytest.mark.parametrize('dtype', [np.float32, np.float64])
@pytest.mark.parametrize('big_endian', [False, True])
def test_round_trip(dtype, big_endian):
    points, normals = random_contacts(17)
    ids = np.arange(17) // 4
    friction = np.linspace(0.1, 0.9, 17)
    msg = contacts_to_cloud(points, normals, grasp_ids=ids, friction=friction,
                            frame_id='mug', stamp=(12, 345), dtype=dtype,
                            big_endian=big_endian)
    assert msg.is_bigendian == big_endian
    assert (msg.height, msg.width) == (1, 17)
    assert [f.name for f in msg.fields] == list(REQUIRED_FIELDS) + ['grasp_id', 'friction']
    assert len(msg.data) == msg.row_step == 17 * msg.point_step
    cloud = cloud_to_contacts(msg)
    _check_against_reference(msg, cloud)
    np.testing.assert_array_equal(cloud.points, points.astype(dtype))
    _same_clouds(cdr_to_contacts(serialize_message(msg)), cloud)
    np.testing.assert_array_equal(cloud.normals, normals.astype(dtype))
    np.testing.assert_array_equal(cloud.friction, friction.astype(dtype))
    np.testing.assert_array_equal(cloud.grasp_ids, ids)
    assert cloud.frame_id == 'mug' and cloud.stamp == (12, 345)
    assert cloud.has_grasp_ids and len(cloud) == 17


def test_round_trip_minimal_fields():
    points, normals = random_contacts(5)
    msg = contacts_to_cloud(points, normals, dtype=np.float64)
    assert [f.name for f in msg.fields] == list(REQUIRED_FIELDS)
    assert msg.point_step == 48 and msg.is_dense
    cloud = cloud_to_contacts(msg)
    np.testing.assert_array_equal(cloud.points, points)
    np.testing.assert_array_equal(cloud.normals, normals)
    np.testing.assert_array_equal(cloud.grasp_ids, np.zeros(5, dtype=np.int64))
    assert cloud.friction is None and not cloud.has_grasp_ids
    assert cloud.stamp == (0, 0) and cloud.frame_id == 'object'


def test_round_trip_through_cdr():
    points, normals = random_contacts(9)
    msg = contacts_to_cloud(points, normals, grasp_ids=[0, 0, 0, 1, 1, 1, 2, 2, 2],
                            friction=0.3, big_endian=True)
    again = deserialize_message(serialize_message(msg), PointCloud2)
    cloud = cloud_to_contacts(again)
    np.testing.assert_array_equal(cloud.points, points.astype(np.float32))
    np.testing.assert_array_equal(cloud.grasp_ids, [0, 0, 0, 1, 1, 1, 2, 2, 2])
    np.testing.assert_array_equal(cloud.friction, np.full(9, np.float32(0.3)))


def test_non_finite_values_pass_through():
    points = np.array([[np.nan, 0.0, 1.0], [np.inf, -np.inf, 0.0]])
    normals = np.array([[0.0, 0.0, 0.0], [np.nan, 1.0, 0.0]])
    msg = contacts_to_cloud(points, normals, dtype=np.float64)
    assert not msg.is_dense
    cloud = cloud_to_contacts(msg)
    np.testing.assert_array_equal(cloud.points, points)
    np.testing.assert_array_equal(cloud.normals, normals)


@pytest.mark.parametrize('big_endian', [False, True])
def test_shuffled_fields_with_padding(big_endian):
    points, normals = random_contacts(6, seed=3)
    values = {'x': points[:, 0], 'y': points[:, 1], 'z': points[:, 2],
              'normal_x': normals[:, 0], 'normal_y': normals[:, 1], 'normal_z': normals[:, 2],
              'grasp_id': np.array([7, 7, 3, 3, 3, 9]),
              'friction': np.array([0.2, 0.3, 0.4, 0.5, 0.6, 0.7]),
              'rgb': np.arange(6)}
    layout = [('normal_z', FLOAT64, 1), ('friction', FLOAT32, 10), ('rgb', PointField.UINT32, 14),
              ('y', FLOAT32, 19), ('grasp_id', PointField.INT16, 23), ('x', FLOAT64, 27),
              ('normal_x', FLOAT32, 36), ('z', FLOAT64, 41), ('normal_y', FLOAT64, 50)]
    msg = _layout_cloud(layout, values, 1, 6, point_step=61, row_step=6 * 61,
                        big_endian=big_endian)
    cloud = cloud_to_contacts(msg)
    _check_against_reference(msg, cloud)
    np.testing.assert_array_equal(cloud.points[:, 0], points[:, 0])
    np.testing.assert_array_equal(cloud.points[:, 1], points[:, 1].astype(np.float32))
    np.testing.assert_array_equal(cloud.normals[:, 1], normals[:, 1])
    np.testing.assert_array_equal(cloud.grasp_ids, [7, 7, 3, 3, 3, 9])
    np.testing.assert_allclose(cloud.friction, values['friction'], rtol=1e-7)


def test_height_greater_than_one_with_padded_rows():
    height, width = 3, 5
    points, normals = random_contacts(height * width, seed=4)
    values = {'x': points[:, 0], 'y': points[:, 1], 'z': points[:, 2],
              'normal_x': normals[:, 0], 'normal_y': normals[:, 1], 'normal_z': normals[:, 2],
              'grasp_id': np.repeat(np.arange(height), width)}
    layout = [(name, FLOAT32, 4 * k) for k, name in enumerate(REQUIRED_FIELDS)]
    layout.append(('grasp_id', PointField.UINT8, 24))
    msg = _layout_cloud(layout, values, height, width, point_step=28, row_step=5 * 28 + 13)
    cloud = cloud_to_contacts(msg)
    _check_against_reference(msg, cloud)
    np.testing.assert_array_equal(cloud.points, points.astype(np.float32))
    np.testing.assert_array_equal(cloud.grasp_ids, values['grasp_id'])
    assert len(group_contacts(cloud)) == height


@pytest.mark.parametrize('datatype', INT_TYPES)
@pytest.mark.parametrize('big_endian', [False, True])
def test_grasp_id_integer_types(datatype, big_endian):
    info = np.iinfo(np.dtype(NUMPY_CODES[datatype]))
    ids = np.array([info.min, 0, 1, info.max, info.max - 1, info.min + 1])
    points, normals = random_contacts(ids.size)
    values = {'x': points[:, 0], 'y': points[:, 1], 'z': points[:, 2],
              'normal_x': normals[:, 0], 'normal_y': normals[:, 1], 'normal_z': normals[:, 2],
              'grasp_id': ids}
    layout = [('grasp_id', datatype, 0)]
    layout += [(n, FLOAT64, 8 + 8 * k) for k, n in enumerate(REQUIRED_FIELDS)]
    msg = _layout_cloud(layout, values, 1, ids.size, point_step=56, row_step=56 * ids.size,
                        big_endian=big_endian)
    cloud = cloud_to_contacts(msg)
    np.testing.assert_array_equal(cloud.grasp_ids, ids.astype(np.int64))
    grouped = group_contacts(cloud)
    np.testing.assert_array_equal(grouped.ids, np.unique(ids))


def test_builder_grasp_id_types():
    points, normals = random_contacts(4)
    unsigned = contacts_to_cloud(points, normals, grasp_ids=[0, 1, 2, 4294967295])
    assert unsigned.fields[6].datatype == PointField.UINT32
    assert cloud_to_contacts(unsigned).grasp_ids[-1] == 4294967295
    signed = contacts_to_cloud(points, normals, grasp_ids=[-5, 1, 2, 2147483647])
    assert signed.fields[6].datatype == PointField.INT32
    np.testing.assert_array_equal(cloud_to_contacts(signed).grasp_ids,
                                  [-5, 1, 2, 2147483647])


@pytest.mark.parametrize('kwargs, match', [
    ({'points': np.zeros((3, 2))}, r'points must have shape \(P, 3\)'),
    ({'normals': np.zeros((2, 3))}, r'normals must have shape \(3, 3\)'),
    ({'grasp_ids': [0.5, 1.0, 2.0]}, 'grasp_ids must be integers'),
    ({'grasp_ids': [0, 1]}, r'grasp_ids must have shape \(3,\)'),
    ({'grasp_ids': [0, 1, 2 ** 32]}, 'grasp_ids must fit in uint32'),
    ({'grasp_ids': [-1, 1, 2 ** 31]}, 'grasp_ids must fit in int32'),
    ({'dtype': np.float16}, 'dtype must be float32 or float64'),
    ({'friction': [0.1, 0.2]}, r'friction must be a scalar or have shape \(3,\)'),
])
def test_builder_rejects_bad_input(kwargs, match):
    args = {'points': np.zeros((3, 3)), 'normals': np.ones((3, 3))}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        contacts_to_cloud(**args)


def test_empty_builder_cloud_is_rejected_by_parser():
    msg = contacts_to_cloud(np.empty((0, 3)), np.empty((0, 3)))
    with pytest.raises(CloudFormatError, match=r'cloud has no points') as info:
        cloud_to_contacts(msg)
    assert info.value.code == Code.CLOUD_EMPTY


# ---------------------------------------------------------------------------------------------
# Rejections


def _base_fields(datatype=FLOAT32):
    size = SIZES[datatype]
    return [(name, datatype, size * k, 1) for k, name in enumerate(REQUIRED_FIELDS)]


def _with(fields, name, **changes):
    out = []
    for n, t, o, c in fields:
        if n == name:
            t, o, c = changes.get('datatype', t), changes.get('offset', o), changes.get('count', c)
        out.append((n, t, o, c))
    return out


def _cloud_from(fields, width=4, height=1, point_step=24, row_step=None, length=None):
    row_step = width * point_step if row_step is None else row_step
    length = height * row_step if length is None else length
    return _raw_cloud(fields, bytes(length), height, width, point_step, row_step)


_FIELD = {name: k for k, name in enumerate(REQUIRED_FIELDS + ('grasp_id', 'friction'))}
REJECTIONS = [
    (lambda: _cloud_from(_base_fields(), width=0), None, Code.CLOUD_EMPTY, 0),
    (lambda: _cloud_from(_base_fields(), height=0, width=3), None, Code.CLOUD_EMPTY, 0),
    (lambda: _cloud_from(_base_fields(), width=5, height=3), 14, Code.TOO_MANY_POINTS, 14),
    (lambda: _cloud_from(_base_fields()[:5]), None, Code.FIELDS_MISSING,
     fields_mask(['normal_z'])),
    (lambda: _cloud_from(_base_fields()[:3]), None, Code.FIELDS_MISSING,
     fields_mask(['normal_x', 'normal_y', 'normal_z'])),
    (lambda: _cloud_from([]), None, Code.FIELDS_MISSING, fields_mask(REQUIRED_FIELDS)),
    (lambda: _cloud_from(_with(_base_fields(), 'normal_y', datatype=PointField.INT16)), None,
     Code.FIELD_DATATYPE, _FIELD['normal_y']),
    (lambda: _cloud_from(_with(_base_fields(), 'x', datatype=0)), None, Code.FIELD_DATATYPE,
     _FIELD['x']),
    (lambda: _cloud_from(_with(_base_fields(), 'z', datatype=9)), None, Code.FIELD_DATATYPE,
     _FIELD['z']),
    (lambda: _cloud_from(_with(_base_fields(), 'y', count=3)), None, Code.FIELD_COUNT,
     _FIELD['y']),
    (lambda: _cloud_from(_with(_base_fields(), 'y', count=0)), None, Code.FIELD_COUNT,
     _FIELD['y']),
    (lambda: _cloud_from(_base_fields() + [('x', FLOAT32, 24, 1)], point_step=28), None,
     Code.FIELD_REPEATED, _FIELD['x']),
    (lambda: _cloud_from(_base_fields() + [('grasp_id', FLOAT32, 24, 1)], point_step=28),
     None, Code.GRASP_ID_DATATYPE, FLOAT32),
    (lambda: _cloud_from(_base_fields() + [('friction', PointField.UINT8, 24, 1)],
                         point_step=28), None, Code.FIELD_DATATYPE, _FIELD['friction']),
    (lambda: _cloud_from(_base_fields(), point_step=20), None, Code.POINT_STEP_SMALL, 20),
    (lambda: _cloud_from(_base_fields(), point_step=0), None, Code.POINT_STEP_SMALL, 0),
    (lambda: _cloud_from(_with(_base_fields(), 'normal_z', offset=28), point_step=30), None,
     Code.FIELD_BEYOND_STEP, _FIELD['normal_z']),
    (lambda: _cloud_from(_with(_base_fields(), 'y', offset=2), point_step=24), None,
     Code.FIELDS_OVERLAP, _FIELD['y']),
    (lambda: _cloud_from(_with(_base_fields(FLOAT64), 'normal_x', datatype=FLOAT32,
                               offset=20), point_step=48), None, Code.FIELDS_OVERLAP,
     _FIELD['normal_x']),
    (lambda: _cloud_from(_base_fields(), width=5, row_step=100), None, Code.ROW_STEP_SMALL,
     100),
    (lambda: _cloud_from(_base_fields(), height=2, width=5, row_step=120, length=200), None,
     Code.DATA_SHORT, 200),
    (lambda: _cloud_from(_base_fields(), height=1, width=5, length=0), None, Code.DATA_SHORT,
     0),
    (lambda: _cloud_from(_base_fields(), height=2, width=5, row_step=130, length=261), None,
     Code.DATA_LONG, 261),
    # Values that fit the message but overflow C integers or 64-bit products.
    (lambda: _cloud_from(_base_fields(), width=1, point_step=2 ** 31, length=96), None,
     Code.DATA_SHORT, 96),
    (lambda: _cloud_from(_base_fields(), width=1, point_step=2 ** 32 - 1, length=24), None,
     Code.DATA_SHORT, 24),
    (lambda: _cloud_from(_base_fields(), height=2 ** 32 - 1, width=1, point_step=2 ** 32 - 1,
                         length=24), 2 ** 64, Code.DATA_SHORT, 24),
    (lambda: _cloud_from(_base_fields(), height=1, width=2 ** 32 - 1, point_step=2 ** 32 - 1,
                         row_step=2 ** 32 - 1, length=24), 2 ** 64, Code.ROW_STEP_SMALL,
     2 ** 32 - 1),
    (lambda: _cloud_from(_base_fields(), height=2 ** 32 - 1, width=2 ** 32 - 1, length=24), None,
     Code.TOO_MANY_POINTS, 1_000_000),
    (lambda: _cloud_from(_with(_base_fields(), 'x', offset=2 ** 32 - 1)), None,
     Code.FIELD_BEYOND_STEP, _FIELD['x']),
]


@pytest.mark.parametrize('build, max_points, code, detail', REJECTIONS)
def test_rejections_have_specific_codes(build, max_points, code, detail):
    msg = build()
    kwargs = {} if max_points is None else {'max_points': max_points}
    with pytest.raises(CloudFormatError) as info:
        cdr_to_contacts(serialize_message(msg), **kwargs)
    assert (info.value.code, info.value.detail) == (code, detail)
    assert str(info.value) == describe(code, detail)
    assert isinstance(info.value, ValueError)
    assert not _reference_valid(msg, max_points)


def test_overlap_message_exact():
    fields = _with(_base_fields(FLOAT64), 'normal_x', datatype=FLOAT32, offset=20)
    msg = _cloud_from(fields, point_step=48)
    with pytest.raises(CloudFormatError, match=r"^field 'normal_x' overlaps the field before "
                                               r'it$'):
        cloud_to_contacts(msg)


def test_unknown_fields_are_ignored():
    fields = _base_fields() + [('rgb', 42, 2, 7), ('rgb', 42, 2, 7)]
    cloud = cloud_to_contacts(_cloud_from(fields))
    assert cloud.points.shape == (4, 3)


def test_max_points_none_and_boundary():
    msg = _cloud_from(_base_fields(), width=5, height=3)
    assert len(cloud_to_contacts(msg, max_points=15)) == 15
    assert len(cloud_to_contacts(msg, max_points=None)) == 15


# ---------------------------------------------------------------------------------------------
# Hypothesis: malformed clouds either parse correctly or raise CloudFormatError

MUTATIONS = ('drop', 'retype', 'recount', 'duplicate', 'shift', 'point_step', 'row_step',
             'truncate', 'extend', 'empty', 'max_points', 'endian')


@st.composite
def mutated_clouds(draw):
    names = list(REQUIRED_FIELDS)
    if draw(st.booleans()):
        names.append('grasp_id')
    if draw(st.booleans()):
        names.append('friction')
    if draw(st.booleans()):
        names.append('rgb')
    names = draw(st.permutations(names))
    fields, offset = [], 0
    for name in names:
        if name == 'grasp_id':
            datatype = draw(st.sampled_from(INT_TYPES))
        elif name == 'rgb':
            datatype = draw(st.integers(1, 8))
        else:
            datatype = draw(st.sampled_from((FLOAT32, FLOAT64)))
        offset += draw(st.integers(0, 3))
        fields.append([name, datatype, offset, 1])
        offset += SIZES[datatype]
    point_step = offset + draw(st.integers(0, 4))
    height, width = draw(st.integers(1, 3)), draw(st.integers(1, 4))
    row_step = width * point_step + draw(st.integers(0, 5))
    length = height * row_step
    big_endian = draw(st.booleans())
    max_points = draw(st.sampled_from((None, 12)))
    for mutation in draw(st.lists(st.sampled_from(MUTATIONS), max_size=3)):
        k = draw(st.integers(0, len(fields) - 1)) if fields else None
        if mutation == 'drop' and fields:
            fields.pop(k)
        elif mutation == 'retype' and fields:
            fields[k][1] = draw(st.integers(0, 12))
        elif mutation == 'recount' and fields:
            fields[k][3] = draw(st.integers(0, 3))
        elif mutation == 'duplicate' and fields:
            fields.append(list(fields[k]))
        elif mutation == 'shift' and fields:
            fields[k][2] = max(0, fields[k][2] + draw(st.integers(-6, 6)))
        elif mutation == 'point_step':
            point_step = max(0, point_step + draw(st.integers(-8, 8)))
        elif mutation == 'row_step':
            row_step = max(0, row_step + draw(st.integers(-10, 10)))
        elif mutation == 'truncate':
            length = max(0, length - draw(st.integers(1, 10)))
        elif mutation == 'extend':
            length += draw(st.integers(1, 10))
        elif mutation == 'empty':
            height, width = draw(st.sampled_from(((0, width), (height, 0), (0, 0))))
        elif mutation == 'max_points':
            max_points = draw(st.integers(1, 12))
        elif mutation == 'endian':
            big_endian = not big_endian
    data = draw(st.binary(min_size=length, max_size=length))
    msg = _raw_cloud([tuple(f) for f in fields], data, height, width, point_step, row_step,
                     big_endian)
    return msg, max_points


@st.composite
def random_clouds(draw):
    names = USED + ('rgb', 'intensity')
    fields = draw(st.lists(st.tuples(st.sampled_from(names), st.integers(0, 10),
                                     st.integers(0, 60), st.integers(0, 2)), max_size=10))
    height, width = draw(st.integers(0, 3)), draw(st.integers(0, 4))
    point_step, row_step = draw(st.integers(0, 64)), draw(st.integers(0, 300))
    length = draw(st.one_of(st.just(height * row_step), st.integers(0, 400)))
    data = draw(st.binary(min_size=length, max_size=length))
    msg = _raw_cloud(fields, data, height, width, point_step, row_step, draw(st.booleans()))
    return msg, draw(st.sampled_from((None, 5, 12)))


def _same_clouds(a, b):
    for name in ('points', 'normals', 'grasp_ids', 'friction'):
        left, right = getattr(a, name), getattr(b, name)
        assert (left is None) == (right is None), name
        if left is not None:
            np.testing.assert_array_equal(left, right, err_msg=name)
    assert (a.frame_id, a.stamp, a.has_grasp_ids) == (b.frame_id, b.stamp, b.has_grasp_ids)


def _check_malformed(msg, max_points):
    valid = _reference_valid(msg, max_points)
    data = serialize_message(msg)
    try:
        cloud = cdr_to_contacts(data, max_points=max_points)
    except CloudFormatError as error:
        assert str(error) == describe(error.code, error.detail)
        assert 400 <= error.code < 500 or error.code == Code.TOO_MANY_POINTS
        assert not valid, f'valid cloud rejected: {error}'
        return
    assert valid, 'invalid cloud accepted'
    _check_against_reference(msg, cloud)
    grouped = group_contacts(cloud)
    assert int(grouped.counts.sum()) == len(cloud)
    assert np.all(np.diff(grouped.ids) > 0)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_clouds())
def test_mutated_clouds_parse_or_raise(case):
    _check_malformed(*case)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_clouds())
def test_random_clouds_parse_or_raise(case):
    _check_malformed(*case)


# ---------------------------------------------------------------------------------------------
# ---------------------------------------------------------------------------------------------
# Batch clouds


def test_batch_cloud_ragged_list_and_friction_forms():
    rng = np.random.default_rng(2)
    sizes = [3, 5, 4]
    points = [rng.normal(size=(n, 3)) for n in sizes]
    normals = [rng.normal(size=(n, 3)) for n in sizes]
    frictions = {
        'scalar': (0.7, [np.full(n, 0.7) for n in sizes]),
        'per grasp': (np.array([0.1, 0.2, 0.3]), [np.full(n, f) for n, f in
                                                  zip(sizes, (0.1, 0.2, 0.3))]),
        'per contact': ([np.linspace(0, 1, n) for n in sizes],
                        [np.linspace(0, 1, n) for n in sizes]),
        'mixed list': ([0.4, np.array([0.1, 0.2, 0.3, 0.4, 0.5]), 0.6],
                       [np.full(3, 0.4), np.array([0.1, 0.2, 0.3, 0.4, 0.5]), np.full(4, 0.6)]),
    }
    for given_friction, expected in frictions.values():
        msg = grasps_to_cloud(points, normals, friction=given_friction,
                              grasp_ids=[10, 20, 30], dtype=np.float64)
        grouped = group_contacts(cloud_to_contacts(msg))
        np.testing.assert_array_equal(grouped.ids, [10, 20, 30])
        for g in range(3):
            np.testing.assert_array_equal(grouped.points[g], points[g])
            np.testing.assert_array_equal(grouped.normals[g], normals[g])
            np.testing.assert_array_equal(grouped.friction[g], expected[g])
    grouped = group_contacts(cloud_to_contacts(grasps_to_cloud(points, normals)))
    np.testing.assert_array_equal(grouped.ids, [0, 1, 2])
    assert grouped.friction is None


def test_batch_cloud_per_contact_array():
    points, normals = np.ones((2, 3, 3)), np.ones((2, 3, 3))
    friction = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    cloud = cloud_to_contacts(grasps_to_cloud(points, normals, friction=friction,
                                              dtype=np.float64))
    np.testing.assert_array_equal(cloud.friction, friction.ravel())


@pytest.mark.parametrize('kwargs, match', [
    ({'points': np.zeros((4, 3))}, r'points must be a \(B, n, 3\) array'),
    ({'normals': np.zeros((3, 3, 3))}, '2 grasps of points but 3 of normals'),
    ({'normals': [np.zeros((3, 3)), np.zeros((2, 3))]}, 'grasp 1: 2 normals for 3 points'),
    ({'points': [np.zeros((3, 3)), np.zeros((3, 2))]},
     r'grasp 1: points must have shape \(n_b, 3\), not \(3, 2\)'),
    ({'grasp_ids': [1, 2, 3]}, r'grasp_ids must have shape \(2,\)'),
    ({'friction': np.zeros(5)}, r'friction of shape \(5,\) does not fit 2 grasps'),
    ({'friction': [np.zeros(3), np.zeros(2)]},
     r'grasp 1: friction of shape \(2,\) does not fit 3 contacts'),
])
def test_batch_cloud_rejects_bad_input(kwargs, match):
    args = {'points': np.zeros((2, 3, 3)), 'normals': np.ones((2, 3, 3))}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        grasps_to_cloud(**args)


def test_large_cloud_is_vectorised():
    """Parse and group 100,000 contacts (25,000 grasps): only runs, no timing assertion."""
    rng = np.random.default_rng(5)
    points, normals = rng.normal(size=(25_000, 4, 3)), rng.normal(size=(25_000, 4, 3))
    msg = grasps_to_cloud(points, normals, friction=0.5)
    cloud = cloud_to_contacts(msg)
    assert cloud.points.shape == (100_000, 3)
    grouped = group_contacts(cloud)
    assert len(grouped) == 25_000 and grouped.uniform
    np.testing.assert_array_equal(grouped.points[-1], points[-1].astype(np.float32))
