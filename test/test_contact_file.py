"""Unit tests of the contact-file loader (grasp_quality.files.contact_file)."""

import json
import math
import textwrap

from grasp_quality.core.defaults import DEFAULT_CONE_EDGES, DEFAULT_FRICTION
from grasp_quality.files.cloud_grasps import cloud_grasps
from grasp_quality.files.contact_file import (ContactFileError, evaluate_contact_file,
                                              load_contact_file, parse_contact_document)
import numpy as np
import pytest

FIG2_CONTACTS = """\
      - {point: [2.0, 0.0, 0.0], normal: [-1, 0, 0]}
      - {point: [0.0, 1.5, 0.0], normal: [0, -1, 0]}
      - {point: [0.0, 0.0, 2.0], normal: [0, 0, -1]}
      - {point: [1.2, -2.0, 0.0], normal: [0, 1, 0]}
"""


def parse(text, path='x.yaml'):
    """Parse a dedented YAML / JSON document."""
    return parse_contact_document(textwrap.dedent(text), path)


def problem(text, path='x.yaml'):
    """Return the ContactFileError raised for a document."""
    with pytest.raises(ContactFileError) as info:
        parse(text, path)
    return info.value


# --------------------------------------------------------------------------- good files

def test_full_file():
    contact_file = parse("""\
        friction: 0.4
        cone_edges: 8
        normals: inward
        torque_origin: [0, 0, 1]
        object_radius: 2.5
        grasps:
          - id: 7
            friction: 0.8
            contacts:
              - {point: [2, 0, 0], normal: [-1, 0, 0]}
              - point: [0, 1, 0]
                normal: [0, -1, 0]
          - contacts:
              - {point: [1, 0], normal: [1, 0]}
        """)
    assert contact_file.path == 'x.yaml'
    assert contact_file.friction == 0.4
    assert contact_file.cone_edges == 8
    assert contact_file.normals == 'inward'
    np.testing.assert_array_equal(contact_file.torque_origin, [0, 0, 1])
    assert contact_file.object_radius == 2.5
    first, second = contact_file.grasps
    assert first.id == 7 and first.friction == 0.8 and first.location == 'grasps[0]'
    assert first.points.dtype == np.float64 and first.points.shape == (2, 3)
    np.testing.assert_array_equal(first.normals, [[-1, 0, 0], [0, -1, 0]])
    assert first.expect is None and first.error is None
    assert second.id == 1  # the position in the list
    assert second.friction is None
    assert second.points.shape == (1, 2)


def test_defaults():
    contact_file = parse("""\
        grasps:
          - contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]
        """)
    assert contact_file.friction == DEFAULT_FRICTION == 0.5
    assert contact_file.cone_edges == DEFAULT_CONE_EDGES == 12
    assert contact_file.normals == 'outward'
    assert contact_file.torque_origin is None
    assert contact_file.object_radius is None


@pytest.mark.parametrize('radius', ['0', '0.0', 'null'])
def test_object_radius_zero_or_null_is_automatic(radius):
    contact_file = parse(f"""\
        object_radius: {radius}
        contacts: [{{point: [1, 0, 0], normal: [1, 0, 0]}}]
        """)
    assert contact_file.object_radius is None


def test_single_grasp_at_top_level():
    contact_file = parse_contact_document(
        'friction: 0.3\nid: fig2\nexpect: {status: ok, force_closure: false}\ncontacts:\n'
        + FIG2_CONTACTS, 'x.yaml')
    (grasp,) = contact_file.grasps
    assert grasp.id == 'fig2'
    assert grasp.friction is None  # the top-level friction is the file's
    assert contact_file.friction == 0.3
    assert grasp.expect == {'status': 'ok', 'force_closure': False}
    assert grasp.location == 'top level'
    assert grasp.points.shape == (4, 3)


def test_string_and_integer_ids():
    contact_file = parse("""\
        grasps:
          - {id: a, contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]}
          - {id: 5, contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]}
          - {contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]}
          - {id: '1', contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]}
        """)
    assert [g.id for g in contact_file.grasps] == ['a', 5, 2, '1']


def test_yaml_exponent_floats():
    contact_file = parse("""\
        friction: 1e-1
        object_radius: 2.5E0
        contacts: [{point: [1e0, -2e-1, .5e1], normal: [1, 0, 0]}]
        """)
    assert contact_file.friction == pytest.approx(0.1)
    assert contact_file.object_radius == 2.5
    np.testing.assert_allclose(contact_file.grasps[0].points, [[1, -0.2, 5]])


def test_yaml_nan_and_inf_pass_through():
    contact_file = parse("""\
        friction: .nan
        contacts:
          - {point: [.nan, 0, 0], normal: [.inf, 0, -.Inf]}
        """)
    assert math.isnan(contact_file.friction)
    grasp = contact_file.grasps[0]
    assert math.isnan(grasp.points[0, 0])
    assert grasp.normals[0, 0] == math.inf and grasp.normals[0, 2] == -math.inf


def test_json_with_nan():
    document = """{"friction": 0.5, "grasps": [{"id": "g", "friction": NaN, "contacts": [
        {"point": [NaN, 0, 0], "normal": [1, 0, 0]},
        {"point": [0, 1, 0], "normal": [-Infinity, 0, 0]}]}]}"""
    contact_file = parse_contact_document(document, 'x.json')
    grasp = contact_file.grasps[0]
    assert grasp.id == 'g' and math.isnan(grasp.friction)
    assert math.isnan(grasp.points[0, 0]) and grasp.normals[1, 0] == -math.inf


def test_extension_chooses_the_parser(tmp_path):
    data = {'contacts': [{'point': [1, 0, 0], 'normal': [1, 0, 0]}]}
    (tmp_path / 'a.JSON').write_text(json.dumps(data))
    (tmp_path / 'a.yml').write_text(json.dumps(data))  # JSON is YAML too
    (tmp_path / 'a.txt').write_text('contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]')
    for name in ('a.JSON', 'a.yml', 'a.txt'):
        assert load_contact_file(tmp_path / name).grasps[0].points.shape == (1, 3)
    (tmp_path / 'b.json').write_text('contacts: []')  # YAML in a .json file
    with pytest.raises(ContactFileError, match='JSON syntax error'):
        load_contact_file(tmp_path / 'b.json')


def test_utf8_bom_and_path_in_result(tmp_path):
    path = tmp_path / 'bom.yaml'
    path.write_bytes(b'\xef\xbb\xbfcontacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]\n')
    contact_file = load_contact_file(str(path))
    assert contact_file.path == str(path)
    assert len(contact_file.grasps) == 1


def test_expect_block_is_kept_as_is():
    contact_file = parse("""\
        grasps:
          - expect: {status: invalid, error_contains: zero, anything: [1, 2]}
            contacts: [{point: [1, 0, 0], normal: [0, 0, 0]}]
        """)
    assert contact_file.grasps[0].expect == {'status': 'invalid', 'error_contains': 'zero',
                                             'anything': [1, 2]}


# --------------------------------------------------------------------------- core-judged values

def test_core_validated_values_are_not_file_errors():
    contact_file = parse("""\
        cone_edges: 2
        grasps:
          - contacts: [{point: [1, 0, 0], normal: [0, 0, 0]}]        # zero normal
          - friction: -1                                             # negative friction
            contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]
          - contacts: [{point: [1, 0, 0], normal: [1, 0]}]           # point 3-D, normal 2-D
          - contacts: []                                             # no contacts
          - contacts:                                                # mixed dimensions
              - {point: [1, 0, 0], normal: [1, 0, 0]}
              - {point: [1, 0], normal: [1, 0]}
        """)
    zero, negative, mismatch, empty, mixed = contact_file.grasps
    assert contact_file.cone_edges == 2
    np.testing.assert_array_equal(zero.normals, [[0, 0, 0]])
    assert negative.friction == -1
    assert mismatch.points.shape == (1, 3) and mismatch.normals.shape == (1, 2)
    assert empty.points.shape[0] == 0 and empty.error is None
    assert mixed.error is not None and 'different dimensions' in mixed.error
    assert all(g.error is None for g in (zero, negative, mismatch, empty))


# --------------------------------------------------------------------------- malformed files

def test_wrong_normal_type_message():
    error = problem("""\
        grasps:
          - contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]
          - contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]
          - contacts:
              - {point: [1, 0, 0], normal: [1, 0, 0]}
              - {point: [1, 0, 0], normal: up}
        """, 'examples/x.yaml')
    assert str(error) == ('examples/x.yaml: line 6: grasps[2].contacts[1].normal: '
                          "expected a list of 2 or 3 numbers, got 'up'")
    assert error.location == 'grasps[2].contacts[1].normal'
    assert error.line == 6
    assert error.path == 'examples/x.yaml'


def test_yaml_syntax_error_has_line_and_column():
    error = problem("""\
        friction: 0.5
        grasps:
          - contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}
        """)
    assert 'YAML syntax error' in str(error)
    assert str(error).startswith('x.yaml: line ')
    assert error.line is not None and error.column is not None


def test_json_syntax_error_has_line_and_column():
    with pytest.raises(ContactFileError) as info:
        parse_contact_document('{"contacts": [\n  {"point": [1, 0, 0],}\n]}', 'x.json')
    assert str(info.value).startswith('x.json: line 2, column ')
    assert 'JSON syntax error' in str(info.value)


@pytest.mark.parametrize('text, expected', [
    ('', "the file is empty; the top level must be a mapping containing 'grasps' or "
         "'contacts'"),
    ('# only a comment\n', 'the file is empty'),
    ('- 1\n- 2\n', "the top level must be a mapping containing 'grasps' or 'contacts', "
                   'got a list of 2 items'),
    ('friction: 0.5\n', "x.yaml: the top level must contain 'grasps' or 'contacts'"),
    ('grasps: []\ncontacts: []\n', 'not both'),
    ('grasps: 3\n', 'grasps: expected a list of grasps, got 3'),
    ('grasps: [[1, 2]]\n', "grasps[0]: expected a mapping with key 'contacts', got a list"),
    ('grasps: [{id: 1}]\n', "grasps[0]: missing 'contacts'"),
    ('contacts: [{normal: [1, 0, 0]}]\n', "contacts[0]: missing 'point'"),
    ('contacts: [{point: [1, 0, 0]}]\n', "contacts[0]: missing 'normal'"),
    ('contacts: [[1, 0, 0]]\n', "contacts[0]: expected a mapping with keys 'point' and "
                                "'normal', got a list of 3 items"),
    ('contacts: {point: [1, 0, 0]}\n', 'contacts: expected a list of contacts, got a mapping'),
    ('contacts: [{point: [1, 0, x], normal: [1, 0, 0]}]\n',
     "contacts[0].point[2]: expected a number, got 'x'"),
    ('contacts: [{point: [1, 0, true], normal: [1, 0, 0]}]\n',
     'contacts[0].point[2]: expected a number, got true'),
    ('contacts: [{point: [1, 0, nan], normal: [1, 0, 0]}]\n', 'write .nan / .inf in YAML'),
    ('contacts: [{point: [1, 0, 0, 0], normal: [1, 0, 0]}]\n',
     'contacts[0].point: expected a list of 2 or 3 numbers, got a list of 4 items'),
    ('contacts: [{point: 1, normal: [1, 0, 0]}]\n',
     'contacts[0].point: expected a list of 2 or 3 numbers, got 1'),
    ('contacts: [{point: [1, 0, 0], normal: [1, 0, 0], force: 2}]\n',
     "contacts[0].force: unknown key 'force' in a contact; allowed keys: point, normal"),
    ('frcition: 0.5\ncontacts: []\n',
     "frcition: unknown key 'frcition' in the top level (did you mean 'friction'?)"),
    ('grasps: [{contacts: [], frction: 1}]\n',
     "grasps[0].frction: unknown key 'frction' in a grasp (did you mean 'friction'?)"),
    ('grasps: [{contacts: []}]\nid: 3\n', "id: unknown key 'id' in the top level"),
    ('friction: high\ncontacts: []\n', "friction: expected a number, got 'high'"),
    ('grasps: [{friction: [1], contacts: []}]\n',
     'grasps[0].friction: expected a number, got a list of 1 item'),
    ('cone_edges: 12.5\ncontacts: []\n', 'cone_edges: expected an integer, got 12.5'),
    ('normals: sideways\ncontacts: []\n',
     "normals: expected 'outward' or 'inward', got 'sideways'"),
    ('torque_origin: [0, 0]\ntorque_origin: [1, 1]\ncontacts: []\n', 'duplicate key'),
    ('object_radius: big\ncontacts: []\n', "object_radius: expected a number, got 'big'"),
    ('grasps: [{id: [1], contacts: []}]\n',
     'grasps[0].id: expected an integer or a string, got a list of 1 item'),
    ('grasps: [{id: 1, contacts: []}, {id: 1, contacts: []}]\n',
     'grasps[1].id: id 1 is also the id of grasps[0]'),
    ('grasps: [{contacts: []}, {id: 0, contacts: []}]\n',
     'grasps[1].id: id 0 is also the id of grasps[0]'),
    ('grasps: [{id: 1, contacts: []}, {contacts: []}]\n',
     'grasps[1]: id 1 (its position, as it has no id) is also the id of grasps[0]'),
    ('grasps: [{expect: yes, contacts: []}]\n', 'grasps[0].expect: expected a mapping'),
    ('contacts: !!python/object:os.system [ls]\n', 'YAML error'),
])
def test_malformed_yaml(text, expected):
    assert expected in str(problem(text))


def test_malformed_yaml_location_has_line():
    error = problem("""\
        friction: 0.5
        grasps:
          - id: 0
            contacts:
              - point: [1, 0, 0]
                normal: [1, 0, 0]
              - point: [0, 1, 0]
                nromal: [0, 1, 0]
        """)
    assert error.line == 8
    assert error.location == 'grasps[0].contacts[1].nromal'
    assert "(did you mean 'normal'?)" in str(error)


def test_duplicate_yaml_key_is_located():
    error = problem('friction: 0.5\ncontacts: []\nfriction: 0.6\n')
    assert error.line == 3
    assert 'duplicate key' in str(error) and 'first at line 1' in str(error)


def test_duplicate_json_key():
    with pytest.raises(ContactFileError, match="duplicate key 'friction'"):
        parse_contact_document('{"friction": 1, "friction": 2, "contacts": []}', 'x.json')


def test_malformed_json_is_located():
    with pytest.raises(ContactFileError) as info:
        parse_contact_document('{"grasps": [{"contacts": [{"point": [1, 0, "a"], '
                               '"normal": [1, 0, 0]}]}]}', 'x.json')
    assert str(info.value) == ('x.json: grasps[0].contacts[0].point[2]: expected a number, '
                               "got 'a'")


def test_unreadable_files(tmp_path):
    with pytest.raises(ContactFileError, match='no such file') as info:
        load_contact_file(tmp_path / 'missing.yaml')
    assert str(info.value).startswith(str(tmp_path / 'missing.yaml') + ': ')
    with pytest.raises(ContactFileError, match='is a directory'):
        load_contact_file(tmp_path)
    (tmp_path / 'latin1.yaml').write_bytes(b'friction: 0.5 # \xe9\ncontacts: []\n')
    with pytest.raises(ContactFileError, match='not UTF-8'):
        load_contact_file(tmp_path / 'latin1.yaml')


def test_error_is_a_value_error():
    assert issubclass(ContactFileError, ValueError)


# --------------------------------------------------------------------------- evaluation

MIXED = """\
friction: 0.3
normals: inward
grasps:
  - id: own_friction
    friction: 0.5
    contacts:
""" + FIG2_CONTACTS + """\
  - id: file_friction
    contacts:
""" + FIG2_CONTACTS + """\
  - id: planar
    contacts:
      - {point: [-1, 0], normal: [1, 0]}
      - {point: [1, 0], normal: [-1, 0]}
  - id: mixed
    contacts:
      - {point: [-1, 0], normal: [1, 0]}
      - {point: [1, 0, 0], normal: [-1, 0, 0]}
  - id: zero
    contacts:
      - {point: [1, 0, 0], normal: [0, 0, 0]}
"""


def test_evaluate_contact_file_override_order():
    contact_file = parse_contact_document(MIXED, 'mixed.yaml')
    results = dict(evaluate_contact_file(contact_file, 'p3'))
    assert list(results) == ['own_friction', 'file_friction', 'planar', 'mixed', 'zero']
    assert results['own_friction'].friction == 0.5  # the grasp's own friction
    assert results['own_friction'].force_closure
    assert results['file_friction'].friction == 0.3  # the file's
    assert not results['file_friction'].force_closure
    assert results['planar'].dimension == 2 and results['planar'].force_closure
    assert 'different dimensions' in results['mixed'].error
    assert 'zero' in results['zero'].error

    forced = dict(evaluate_contact_file(contact_file, ['exact', 'p3'], friction=1.0,
                                        cone_edges=4))
    for grasp_id in ('own_friction', 'file_friction', 'planar'):
        assert forced[grasp_id].friction == 1.0  # the override beats both
        assert forced[grasp_id].method == 'exact'
        assert list(forced[grasp_id].verdicts) == ['exact', 'p3']
    assert forced['own_friction'].cone_edges == 4
    assert forced['mixed'].method == 'exact' and not forced['mixed'].valid


def test_evaluate_contact_file_progress_counts_every_valid_grasp():
    contact_file = parse_contact_document(MIXED, 'mixed.yaml')
    calls = []
    evaluate_contact_file(contact_file, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (4, 4)  # 'mixed' is rejected before the core
    assert [done for done, _ in calls] == sorted(done for done, _ in calls)


def test_cloud_grasps_carry_3d_grasps_outward_with_friction_per_contact():
    contact_file = parse_contact_document(textwrap.dedent("""\
        friction: 0.7
        normals: inward
        grasps:
          - id: own
            friction: 0.2
            contacts:
              - {point: [1, 0, 0], normal: [-1, 0, 0]}
              - {point: [-1, 0, 0], normal: [1, 0, 0]}
          - id: flat
            contacts:
              - {point: [1, 0], normal: [-1, 0]}
          - id: filed
            contacts:
              - {point: [0, 1, 0], normal: [0, -2, 0]}
        """))
    carried = cloud_grasps(contact_file)
    assert carried.positions == [0, 2]
    np.testing.assert_array_equal(carried.normals[0], [[1, 0, 0], [-1, 0, 0]])
    np.testing.assert_array_equal(carried.normals[1], [[0, 2, 0]])   # negated, not normalised
    np.testing.assert_array_equal(carried.points[1], [[0, 1, 0]])
    np.testing.assert_array_equal(carried.friction[0], [0.2, 0.2])
    np.testing.assert_array_equal(carried.friction[1], [0.7])
    ((position, why),) = carried.skipped
    assert position == 1 and why.startswith('is planar (2-D contacts)')
