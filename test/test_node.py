"""In-process tests of the node: topics, service, parameters and bad input."""

import math
import subprocess
import sys

from answer_rows import untimed_bytes
from cloud_helpers import contacts_to_cloud, grasps_to_cloud
from diagnostic_msgs.msg import DiagnosticStatus
from grasp_quality import evaluate, evaluate_batch
from grasp_quality.core.codes import Code, describe
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.ros.contact_cloud import contacts_to_cdr
from grasp_quality.ros.header import stamp_to_header
from grasp_quality.ros.node import GraspQualityNode
from grasp_quality.ros.parameters import default_settings, ParameterError, PARAMETERS
from grasp_quality.ros.query_message import read_query
from grasp_quality.ros.result_cloud import cdr_to_answer, outcome_to_cdr
from grasp_quality.service.answer import row_result, rows_batch
from grasp_quality.service.evaluation import evaluate_query
from hypothesis import given, HealthCheck, settings, strategies as st
from node_harness import Answer, Harness
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from visualization_msgs.msg import Marker

pytestmark = pytest.mark.ros

FIG2_POINTS = np.array([(2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 2.0), (1.2, -2.0, 0.0)])
FIG2_OUTWARD = np.array([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)])


@pytest.fixture
def harness():
    instance = Harness()
    yield instance
    instance.close()


def _values(status: DiagnosticStatus) -> dict:
    return {kv.key: kv.value for kv in status.values}


def test_fig2_query_gets_one_row_with_all_values(harness):
    cloud = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, friction=np.full(4, 0.5),
                              frame_id='mug', dtype=np.float64)
    answer = harness.query(cloud)
    assert answer.frame_id == 'mug'
    (row,) = answer.rows
    expected = evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5)
    assert row['status'] == 0 and row['grasp_id'] == 0 and row['n_contacts'] == 4
    assert row['quality'] == expected.quality == row['q_p3']
    assert (row['code'], row['detail']) == (expected.code, expected.detail)
    assert row['method'] == 0 and row['cone_edges'] == 12 and row['friction'] == 0.5
    assert np.isnan(row['q_p4']) and np.isnan(row['p_force_closure'])
    np.testing.assert_allclose([row['x'], row['y'], row['z']], FIG2_POINTS.mean(axis=0),
                               rtol=1e-6)


def test_not_force_closure_and_batch_ids_are_kept(harness):
    points = np.stack([FIG2_POINTS, FIG2_POINTS])
    normals = np.stack([FIG2_OUTWARD, FIG2_OUTWARD])
    rows = harness.query(grasps_to_cloud(points, normals, friction=[0.5, 0.3], grasp_ids=[7, 3],
                                         dtype=np.float64)).rows
    assert rows['grasp_id'].tolist() == [3, 7]
    assert rows['status'].tolist() == [1, 0]
    assert rows['code'][0] == Code.P3_LP_INFEASIBLE


def test_statuses_say_it_in_words_while_someone_listens(harness):
    points = np.stack([FIG2_POINTS] * 3)
    normals = np.stack([FIG2_OUTWARD] * 3)
    normals[2, 1] = 0.0
    answer = harness.query(grasps_to_cloud(points, normals, friction=[0.5, 0.3, 0.5],
                                           grasp_ids=[1, 2, 3]))
    harness.spin_until(lambda: harness.statuses)
    array = harness.statuses[-1]
    assert (array.header.stamp.sec, array.header.stamp.nanosec) == answer.stamp
    summary, *grasps = array.status
    assert summary.name == 'grasp_quality/query' and summary.level == DiagnosticStatus.ERROR
    assert summary.message == '3 grasps: 1 force closure, 1 not force closure, 1 invalid'
    assert [s.name for s in grasps] == [f'grasp_quality/grasp/{k}' for k in (1, 2, 3)]
    assert [s.level for s in grasps] == [DiagnosticStatus.OK, DiagnosticStatus.WARN,
                                         DiagnosticStatus.ERROR]
    assert grasps[0].message.startswith('force closure (p3, Q_P3=')
    assert grasps[1].message == ('not force closure: LP (11) infeasible: no pure force -z '
                                 'through contact 0')
    assert grasps[2].message == 'invalid input: normal of contact 1 is zero'
    assert _values(grasps[2])['code'] == str(int(Code.NORMAL_ZERO))


def test_statuses_are_capped_and_not_built_without_subscribers():
    capped = Harness(max_status_grasps=2)
    try:
        points, normals = spheroid_grasps(np.random.default_rng(3), 5)
        capped.query(grasps_to_cloud(points, normals))
        capped.spin_until(lambda: capped.statuses)
        assert len(capped.statuses[-1].status) == 1 + 2
        assert capped.grasp_node.count_subscribers('/grasp_quality/statuses') == 1
    finally:
        capped.close()


def test_markers_follow_the_verdict(harness):
    harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64))
    harness.spin_until(lambda: harness.markers)
    markers = harness.markers[-1].markers
    assert markers[0].action == Marker.DELETEALL
    drawn = markers[1:]
    assert drawn and all(m.color.g > m.color.r for m in drawn)   # green: force closure


def test_service_before_any_query_says_so_with_every_key(harness):
    success, answer = harness.trigger()
    assert success is False
    assert 'no contacts query' in answer['error']
    assert set(answer) == {'stamp', 'frame_id', 'sequence', 'code', 'detail', 'error',
                           'parameters', 'results'}
    assert answer['sequence'] == 0 and answer['results'] == []


def test_service_answers_latest_query_and_reevaluates_on_parameter_change(harness):
    harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64))
    success, answer = harness.trigger()
    assert success is True and answer['sequence'] == 1
    first = answer['results'][0]
    assert first['force_closure'] is True and first['id'] == 0
    assert first['code'] == Code.P3_SPANS and first['detail'] == 2
    assert answer['parameters']['friction'] == 0.5
    count = len(harness.results)
    harness.grasp_node.set_parameters([Parameter('friction_coefficient', value=0.3)])
    success, answer = harness.trigger()
    assert success is False and answer['results'][0]['force_closure'] is False
    assert answer['parameters']['friction'] == 0.3
    harness.spin_until(lambda: len(harness.results) > count)   # re-evaluation published
    assert harness.latest().rows['status'].tolist() == [1]


def test_a_large_querys_service_answer_is_written_off_the_executor(harness):
    from grasp_quality.ros.node import JSON_WORK_PER_GRASP
    from grasp_quality.service.evaluation import STEP_WORK
    count = int(STEP_WORK / JSON_WORK_PER_GRASP) + 10        # written on the node's thread
    points, normals = spheroid_grasps(np.random.default_rng(9), count)
    rows = harness.query(grasps_to_cloud(points, normals, dtype=np.float64), timeout=60.0).rows
    success, answer = harness.trigger(timeout=60.0)
    assert success is bool((rows['status'] == 0).all())
    assert [entry['id'] for entry in answer['results']] == rows['grasp_id'].tolist()
    assert [entry['code'] for entry in answer['results']] == rows['code'].tolist()


@pytest.mark.parametrize('name, value, reason', [
    ('method', 'p5', 'method must be one of'),
    ('normal_direction', 'sideways', 'normal_direction'),
    ('torque_origin', [0.0, 1.0], 'torque_origin must be 3'),
    ('friction_coefficient', -0.1, ''),
    ('cone_edges', 2, ''),
    ('qos_depth', 5, ''),
    ('max_points_per_message', 10 ** 8, 'read-only'),
    ('max_query_work', 2 ** 31, 'read-only'),
    ('max_status_grasps', 10, 'read-only'),
    ('lock_parameters', True, 'read-only'),
])
def test_bad_parameter_is_refused_and_changes_nothing(harness, name, value, reason):
    before = harness.grasp_node.get_parameter(name).value
    (outcome,) = harness.grasp_node.set_parameters([Parameter(name, value=value)])
    assert not outcome.successful
    assert reason in outcome.reason
    assert harness.grasp_node.get_parameter(name).value == before


def test_method_and_epsilon_parameters_apply(harness):
    harness.grasp_node.set_parameters([Parameter('method', value='exact'),
                                       Parameter('compute_epsilon', value=True)])
    rows = harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64)).rows
    result = row_result(rows)
    expected = evaluate(FIG2_POINTS, FIG2_OUTWARD, method='exact,epsilon')
    assert result.method == 'exact' and result.epsilon == expected.epsilon > 0
    assert result.quality == expected.margin == rows['margin'][0]
    assert result.reasons['exact'] == expected.reasons['exact']


def test_inward_normal_parameter(harness):
    harness.grasp_node.set_parameters([Parameter('normal_direction', value='inward')])
    rows = harness.query(contacts_to_cloud(FIG2_POINTS, -FIG2_OUTWARD, dtype=np.float64)).rows
    assert rows['status'].tolist() == [0]


def test_health_is_published_on_diagnostics(harness):
    harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64))
    harness.spin_until(lambda: any(a.status and a.status[0].name == 'grasp_quality: node'
                                   and _values(a.status[0])['queries'] == '1'
                                   for a in harness.health), timeout=3.0)
    values = _values(harness.health[-1].status[0])
    assert values['grasps'] == '1' and float(values['max_eval_time_us']) > 0


def test_invalid_grasps_get_their_code_and_valid_ones_still_answered(harness):
    points = np.stack([FIG2_POINTS] * 3)
    normals = np.stack([FIG2_OUTWARD] * 3)
    normals[0, 1] = 0.0                      # zero normal
    points[1, 2, 0] = math.nan               # NaN point
    rows = harness.query(grasps_to_cloud(points, normals, dtype=np.float64)).rows
    assert rows['status'].tolist() == [2, 2, 0]
    assert rows['code'][:2].tolist() == [Code.NORMAL_ZERO, Code.POINTS_NAN]
    assert rows['detail'][:2].tolist() == [1, 2]
    assert np.isnan(rows['quality'][:2]).all() and rows['n_contacts'].tolist() == [4, 4, 4]


def test_too_many_points_is_refused_in_one_row():
    limited = Harness(max_points_per_message=3)
    try:
        (row,) = limited.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)).rows
        assert (row['status'], row['n_contacts']) == (2, 0)
        assert (row['code'], row['detail']) == (Code.TOO_MANY_POINTS, 3)
        assert describe(row['code'], row['detail']) == (
            'cloud has more points than max_points_per_message = 3')
    finally:
        limited.close()


def _malformed_clouds():
    valid = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)

    def mutate(kind, amount):
        cloud = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)
        if kind == 'truncate':
            cloud.data = bytes(valid.data)[:max(0, len(valid.data) - 1 - amount)]
        elif kind == 'drop_field':
            cloud.fields = [f for i, f in enumerate(valid.fields) if i != amount % 6]
        elif kind == 'retype':
            field = cloud.fields[amount % 6]
            cloud.fields[amount % 6] = PointField(name=field.name, offset=field.offset,
                                                  datatype=PointField.INT16, count=1)
        elif kind == 'step':
            cloud.point_step = max(0, valid.point_step - 1 - amount % valid.point_step)
        elif kind == 'row_step':
            cloud.row_step = max(0, valid.row_step - 1 - amount)
        elif kind == 'count':
            field = cloud.fields[amount % 6]
            cloud.fields[amount % 6] = PointField(name=field.name, offset=field.offset,
                                                  datatype=field.datatype, count=2)
        elif kind == 'empty':
            cloud.width = 0
            cloud.row_step = 0
            cloud.data = b''
        return cloud

    kinds = ['truncate', 'drop_field', 'retype', 'step', 'row_step', 'count', 'empty']
    return st.builds(mutate, st.sampled_from(kinds), st.integers(0, 50))


@pytest.fixture(scope='module')
def shared_harness():
    instance = Harness()
    yield instance
    instance.close()


@settings(max_examples=40, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cloud=_malformed_clouds())
def test_malformed_clouds_are_refused_and_node_keeps_answering(shared_harness, cloud):
    (row,) = shared_harness.query(cloud).rows
    assert (row['status'], row['n_contacts']) == (2, 0)
    assert 400 <= row['code'] < 500 and describe(row['code'], row['detail'])
    good = shared_harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)).rows
    assert good['status'].tolist() == [0]


def test_undecodable_bytes_are_answered(harness):
    raw_publisher = harness.node.create_publisher(
        PointCloud2, '/grasp_quality/contacts', QoSProfile(depth=10))
    harness.spin_until(lambda: raw_publisher.get_subscription_count() > 0)
    count = len(harness.results)
    raw_publisher.publish(b'\x00\x01\x00\x00garbage')
    harness.spin_until(lambda: len(harness.results) > count)
    (row,) = harness.latest().rows
    assert row['status'] == 2 and row['code'] == Code.CLOUD_TRUNCATED
    success, answer = harness.trigger()
    assert success is False and answer['code'] == Code.CLOUD_TRUNCATED
    assert answer['error'].startswith('truncated PointCloud2')


def test_many_grasps_in_one_message(harness):
    points, normals = spheroid_grasps(np.random.default_rng(1), 50)
    rows = harness.query(grasps_to_cloud(points, normals, friction=0.4, dtype=np.float64)).rows
    assert rows['grasp_id'].tolist() == list(range(50))
    for row, p, n in zip(rows[:10], points, normals):
        expected = evaluate(p, n, friction=0.4)
        assert (row['status'] == 0) == expected.force_closure
        assert (row['code'], row['detail']) == (expected.code, expected.detail)


def test_a_burst_is_answered_once_each_in_order(harness):
    # The callback takes the messages waiting behind its query itself: none may be lost,
    # answered twice or out of order.
    rng = np.random.default_rng(7)
    grasps = [spheroid_grasps(rng, 20) for _ in range(8)]  # within qos_depth (10)
    harness.query(grasps_to_cloud(*grasps[0], friction=0.4, dtype=np.float64))
    before = len(harness.results)
    stamps = [harness.send(grasps_to_cloud(p, n, friction=0.4, dtype=np.float64))
              for p, n in grasps]
    harness.spin_until(lambda: len(harness.results) - before >= len(stamps), timeout=30)
    answers = [Answer.read(data) for data in harness.results[before:]]
    assert [a.stamp[0] for a in answers] == stamps
    for answer, (points, normals) in zip(answers, grasps):
        expected = evaluate_batch(points, normals, friction=0.4)
        assert answer.rows['grasp_id'].tolist() == list(range(20))
        assert ((answer.rows['status'] == 0) == expected.force_closure).all()


def test_params_file_is_accepted(tmp_path):
    from grasp_quality.ros.node_main import main  # noqa: F401 - the entry point exists
    params = tmp_path / 'params.yaml'
    params.write_text('grasp_quality:\n  ros__parameters:\n    method: p4\n    cone_edges: 8\n')
    context = Context()
    rclpy.init(context=context, args=['node', '--ros-args', '--params-file', str(params)])
    try:
        node = GraspQualityNode(context=context)
        assert node.get_parameter('method').value == 'p4'
        assert node.get_parameter('cone_edges').value == 8
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_shipped_params_file_matches_the_declared_defaults():
    import pathlib
    import yaml
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'grasp_quality.yaml'
    shipped = yaml.safe_load(path.read_text())['grasp_quality']['ros__parameters']
    # A params file cannot hold an empty list: task_wrench (empty = off) is left out.
    assert shipped == {name: default for name, (default, _) in PARAMETERS.items()
                       if default != []}
    assert PARAMETERS['task_wrench'][0] == []


def test_header_helper_round_trip():
    header = stamp_to_header('obj', (5, 7))
    assert (header.frame_id, header.stamp.sec, header.stamp.nanosec) == ('obj', 5, 7)


def test_bad_start_up_parameters_are_refused_with_a_reason():
    context = Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ParameterError, match='method must be one of'):
            GraspQualityNode(context=context,
                             parameter_overrides=[Parameter('method', value='p5')])
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('setting, reason', [
    ('method:=p5', 'method must be one of'), ('cone_edges:=2', 'out of range')])
def test_node_process_exits_2_on_bad_start_up_parameters(setting, reason):
    import os
    node = os.path.join(os.path.dirname(sys.executable), 'grasp_quality_node')
    done = subprocess.run([node, '--ros-args', '-p', setting], capture_output=True,
                          text=True, timeout=30)
    assert done.returncode == 2
    assert 'refusing to start' in done.stderr and reason in done.stderr
    assert 'Traceback' not in done.stderr


def test_truncated_message_is_answered_with_its_own_header(harness):
    cloud = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, frame_id='cup')
    cloud.header.stamp.sec, cloud.header.stamp.nanosec = 4242, 17
    data = serialize_message(cloud)[:40]             # header intact, the rest cut off
    raw_publisher = harness.node.create_publisher(
        PointCloud2, '/grasp_quality/contacts', QoSProfile(depth=10))
    harness.spin_until(lambda: raw_publisher.get_subscription_count() > 0)
    raw_publisher.publish(data)
    answer = harness.answer(4242)
    assert answer.frame_id == 'cup' and answer.stamp == (4242, 17)
    assert answer.rows['code'].tolist() == [Code.CLOUD_TRUNCATED]


@pytest.mark.parametrize('kind', ['closure', 'not closure', 'invalid', 'per contact',
                                  'all methods', 'limit'])
def test_a_one_grasp_query_is_answered_as_its_grasp_with_id_0(kind):
    # A cloud without grasp ids is answered from one GraspResult (no batch columns); it
    # must give what the general path gives the same contacts with grasp_id 0.
    from dataclasses import replace
    from grasp_quality.service.limits import QueryLimits
    settings = default_settings()
    points, normals = FIG2_POINTS.copy(), FIG2_OUTWARD.copy()
    friction = {'not closure': 0.3, 'per contact': [0.5, 0.6, 0.7, 0.8]}.get(kind)
    if kind == 'invalid':
        normals[1] = 0.0
    if kind == 'all methods':
        settings = replace(settings, methods=('exact', 'p3', 'p4', 'ray_shooting', 'epsilon'))
    if kind == 'limit':
        settings = replace(settings, limits=QueryLimits(max_contacts=3))
    one, general = (evaluate_query(read_query(contacts_to_cdr(
        points, normals, grasp_ids=ids, friction=friction, frame_id='mug', stamp=(7, 8),
        dtype=np.float64), settings), settings) for ids in (None, [0, 0, 0, 0]))
    assert one.result is not None and general.result is None

    assert untimed_bytes(one.rows) == untimed_bytes(general.rows)
    assert cdr_to_answer(outcome_to_cdr(one))[:2] == ((7, 8), 'mug')
    # Built on demand, after the answer: the grouped contacts.
    assert one.grasps.ids.tolist() == general.grasps.ids.tolist() == [0]
    np.testing.assert_array_equal(one.grasps.points[0], general.grasps.points[0])
    assert one.result.code == general.results.code[0]
    assert one.all_force_closure == general.all_force_closure == (kind in (
        'closure', 'per contact', 'all methods'))


def test_unreadable_query_bytes_are_answered_with_a_stamp():
    settings = default_settings()
    outcome = evaluate_query(read_query(b'\x00\x01\x00\x00\x07', settings,
                                        clock_ns=lambda: 5_000_000_001), settings)
    assert outcome.results is None and outcome.refusal == (Code.CLOUD_TRUNCATED, 5)
    assert outcome.error.startswith('truncated PointCloud2')
    assert (outcome.stamp, outcome.frame_id) == ((5, 1), '')
    assert rows_batch(outcome.rows)[0].error == outcome.error


# Run in a fresh process, so that nothing else has loaded the kernels: queries of every
# layout (one grasp or many, float32 or float64, friction or not, invalid grasps) and the
# signatures the kernels of some modules have compiled (or loaded).
_KERNEL_PROBE = """
import numpy as np
from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from grasp_quality.ros.contact_cloud import contacts_to_cdr, grasps_to_cdr
from grasp_quality.ros.query_message import read_query
from grasp_quality.service.evaluation import evaluate_query

def compiled(modules):
    return {(module.__name__, name): len(kernel.signatures) for module in modules
            for name, kernel in vars(module).items() if hasattr(kernel, 'signatures')}

def answer_every_layout(settings):
    for query in queries:
        assert evaluate_query(read_query(query, settings), settings).refusal is None

def report(before, after):
    print(sum(before.values()), sorted(name for name, count in after.items()
                                       if count != before[name]))

bad = FIG2_OUTWARD.copy()
bad[1] = 0.0
queries = [contacts_to_cdr(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, dtype=np.float64),
           contacts_to_cdr(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float32),
           contacts_to_cdr(FIG2_POINTS, bad, friction=[0.5, 0.4, 0.5, 0.5], dtype=np.float64),
           grasps_to_cdr(np.stack([FIG2_POINTS] * 3),
                         np.stack([FIG2_OUTWARD, bad, FIG2_OUTWARD]), friction=0.5)]
"""


def _probe_kernels(body):
    """Run _KERNEL_PROBE then ``body``; return (signatures first, those added later)."""
    done = subprocess.run([sys.executable, '-c', _KERNEL_PROBE + body], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    first, later = done.stdout.strip().splitlines()[-1].split(' ', 1)
    return int(first), later


def test_the_kernels_are_ready_before_the_first_query():
    # Compiling (or loading) the numba kernels takes seconds the first time; the node does
    # it while starting, not in its first queries: whatever they hold, they compile nothing
    # more.
    compiled_at_start, compiled_later = _probe_kernels("""
import rclpy
from grasp_quality.core import batched, simplex
from grasp_quality.ros.node import GraspQualityNode
from grasp_quality.ros.parameters import default_settings
assert not any(compiled((batched, simplex)).values())
rclpy.init()
node = GraspQualityNode()
after_start = compiled((batched, simplex))
answer_every_layout(default_settings())     # the node's: it runs with its defaults
report(after_start, compiled((batched, simplex)))
node.destroy_node()
rclpy.shutdown()
""")
    assert compiled_at_start >= 5 and compiled_later == '[]'


def test_after_grasp_quality_compile_no_parameter_compiles_a_kernel():
    # make install runs `grasp-quality compile`, so that a parameter changed at run time
    # does not make a query wait for numba: after it, no method, measure or friction
    # compiles anything more for any query.
    compiled_by_compile, compiled_later = _probe_kernels("""
import importlib
import pkgutil
import grasp_quality.core
from grasp_quality.cli import main
from grasp_quality.core import METHODS
from grasp_quality.ros.parameters import settings_from_parameters
modules = [importlib.import_module(f'grasp_quality.core.{info.name}')
           for info in pkgutil.iter_modules(grasp_quality.core.__path__)]
assert not any(compiled(modules).values())
assert main(['compile']) == 0
after_compile = compiled(modules)
measures = [{}, {'compute_epsilon': True}, {'compute_min_friction': True},
            {'task_wrench': [0.0, 0.0, -1.0, 0.0, 0.0, 0.5]},
            {'uncertainty_samples': 3, 'normal_sigma_deg': 3.0, 'uncertainty_seed': 7}]
for method in METHODS:
    for measure in measures:
        for friction in (0.3, 0.0):
            answer_every_layout(settings_from_parameters(
                {'method': method, 'friction_coefficient': friction, **measure}))
report(after_compile, compiled(modules))
""")
    assert compiled_by_compile >= 20 and compiled_later == '[]'
