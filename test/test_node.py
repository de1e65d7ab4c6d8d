"""In-process tests of the node: topics, service, parameters and bad input."""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from grasp_quality import evaluate
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.ros.contact_cloud import contacts_to_cloud, grasps_to_cloud
from grasp_quality.ros.header import stamp_to_header
from grasp_quality.ros.node import GraspQualityNode
from grasp_quality.ros.result_message import cdr_to_statuses, diagnostic_array_to_statuses
from hypothesis import given, HealthCheck, settings, strategies as st
from node_harness import Harness
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import PointCloud2, PointField
from visualization_msgs.msg import Marker

pytestmark = pytest.mark.ros

# Levels as GraspStatus reports them (ints); raw DiagnosticStatus levels are bytes.
OK, WARN, ERROR = (int.from_bytes(level, 'little') for level in (
    DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR))
FIG2_POINTS = np.array([(2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 2.0), (1.2, -2.0, 0.0)])
FIG2_OUTWARD = np.array([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)])


@pytest.fixture
def harness():
    instance = Harness()
    yield instance
    instance.close()


def _values(status: DiagnosticStatus) -> dict:
    return {kv.key: kv.value for kv in status.values}


def test_fig2_query_gets_ok_status_with_all_values(harness):
    cloud = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, friction=np.full(4, 0.5),
                              frame_id='mug', dtype=np.float64)
    result = harness.query(cloud)
    assert result.header.frame_id == 'mug'
    (status,) = result.status
    assert status.level == DiagnosticStatus.OK and status.name == 'grasp_quality/grasp/0'
    assert status.hardware_id == 'mug'
    values = _values(status)
    assert list(values) == ['grasp_id', 'force_closure', 'method', 'quality', 'q_p3', 'q_p4',
                            'epsilon', 'margin', 'marginal', 'n_contacts', 'friction',
                            'cone_edges', 'eval_time_us', 'error']
    expected = evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5)
    assert float(values['quality']) == expected.quality
    assert values['force_closure'] == 'true' and values['method'] == 'p3'
    assert values['q_p4'] == '' and values['error'] == ''


def test_not_force_closure_is_warn_and_batch_ids_are_kept(harness):
    points = np.stack([FIG2_POINTS, FIG2_POINTS])
    normals = np.stack([FIG2_OUTWARD, FIG2_OUTWARD])
    cloud = grasps_to_cloud(points, normals, friction=[0.5, 0.3], grasp_ids=[7, 3],
                            dtype=np.float64)
    statuses = diagnostic_array_to_statuses(harness.query(cloud))
    assert [s.grasp_id for s in statuses] == [3, 7]
    assert [s.level for s in statuses] == [WARN, OK]
    assert statuses[0].result.force_closure is False
    assert statuses[1].result.force_closure is True


def test_markers_follow_the_verdict(harness):
    harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64))
    harness.spin_until(lambda: harness.markers)
    markers = harness.markers[-1].markers
    assert markers[0].action == Marker.DELETEALL
    drawn = markers[1:]
    assert drawn and all(m.color.g > m.color.r for m in drawn)   # green: force closure


def test_service_before_any_query_says_so(harness):
    success, answer = harness.trigger()
    assert success is False
    assert 'no contacts query' in answer['error']


def test_service_answers_latest_query_and_reevaluates_on_parameter_change(harness):
    harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64))
    success, answer = harness.trigger()
    assert success is True and answer['sequence'] == 1
    assert answer['results'][0]['force_closure'] is True
    assert answer['results'][0]['id'] == 0
    assert answer['parameters']['friction'] == 0.5
    count = len(harness.results)
    harness.grasp_node.set_parameters([Parameter('friction_coefficient', value=0.3)])
    success, answer = harness.trigger()
    assert success is False and answer['results'][0]['force_closure'] is False
    assert answer['parameters']['friction'] == 0.3
    harness.spin_until(lambda: len(harness.results) > count)   # re-evaluation published
    assert harness.results[-1].status[0].level == DiagnosticStatus.WARN


@pytest.mark.parametrize('name, value, reason', [
    ('method', 'p5', 'method must be one of'),
    ('normal_direction', 'sideways', 'normal_direction'),
    ('torque_origin', [0.0, 1.0], 'torque_origin must be 3'),
    ('friction_coefficient', -0.1, ''),
    ('cone_edges', 2, ''),
    ('qos_depth', 5, ''),
    ('max_points_per_message', 10 ** 8, 'read-only'),
    ('max_query_work', 2 ** 62, 'read-only'),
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
    statuses = diagnostic_array_to_statuses(
        harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64)))
    result = statuses[0].result
    assert result.method == 'exact' and result.epsilon > 0
    assert result.quality == pytest.approx(
        evaluate(FIG2_POINTS, FIG2_OUTWARD, method='exact').margin, rel=1e-12)


def test_inward_normal_parameter(harness):
    harness.grasp_node.set_parameters([Parameter('normal_direction', value='inward')])
    statuses = diagnostic_array_to_statuses(
        harness.query(contacts_to_cloud(FIG2_POINTS, -FIG2_OUTWARD, dtype=np.float64)))
    assert statuses[0].result.force_closure


def test_health_is_published_on_diagnostics(harness):
    harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64))
    harness.spin_until(lambda: any(a.status and a.status[0].name == 'grasp_quality: node'
                                   and _values(a.status[0])['queries'] == '1'
                                   for a in harness.health), timeout=3.0)
    values = _values(harness.health[-1].status[0])
    assert values['grasps'] == '1' and float(values['max_eval_time_us']) > 0


def test_invalid_grasps_get_error_and_valid_ones_still_answered(harness):
    points = np.stack([FIG2_POINTS] * 3)
    normals = np.stack([FIG2_OUTWARD] * 3)
    normals[0, 1] = 0.0                      # zero normal
    points[1, 2, 0] = math.nan               # NaN point
    statuses = diagnostic_array_to_statuses(
        harness.query(grasps_to_cloud(points, normals, dtype=np.float64)))
    assert [s.level for s in statuses] == [ERROR, ERROR, OK]
    assert 'zero' in statuses[0].values['error'] and 'NaN' in statuses[1].values['error']


def test_too_many_points_is_an_error():
    limited = Harness(max_points_per_message=3)
    try:
        (status,) = limited.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)).status
        assert status.level == DiagnosticStatus.ERROR
        assert _values(status)['error'] == ('cloud has 4 points (height*width = 1*4), more '
                                            'than max_points_per_message = 3')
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
        elif kind == 'nan_normals':
            cloud = contacts_to_cloud(FIG2_POINTS, np.full((4, 3), math.nan))
        return cloud

    kinds = ['truncate', 'drop_field', 'retype', 'step', 'row_step', 'count', 'empty',
             'nan_normals']
    return st.builds(mutate, st.sampled_from(kinds), st.integers(0, 50))


@pytest.fixture(scope='module')
def shared_harness():
    instance = Harness()
    yield instance
    instance.close()


@settings(max_examples=40, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cloud=_malformed_clouds())
def test_malformed_clouds_get_error_and_node_keeps_answering(shared_harness, cloud):
    statuses = diagnostic_array_to_statuses(shared_harness.query(cloud))
    assert statuses and all(s.level == ERROR for s in statuses)
    assert all(s.message for s in statuses)
    good = diagnostic_array_to_statuses(
        shared_harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)))
    assert good[0].level == OK


def test_undecodable_bytes_are_answered(harness):
    harness.spin_until(lambda: harness.grasp_node.count_publishers('/grasp_quality/contacts') >= 0)
    raw_publisher = harness.node.create_publisher(
        PointCloud2, '/grasp_quality/contacts', QoSProfile(depth=10))
    harness.spin_until(lambda: raw_publisher.get_subscription_count() > 0)
    count = len(harness.results)
    raw_publisher.publish(b'\x00\x01\x00\x00garbage')
    harness.spin_until(lambda: len(harness.results) > count)
    (status,) = harness.results[-1].status
    assert status.level == DiagnosticStatus.ERROR and 'decode' in status.message
    success, answer = harness.trigger()
    assert success is False and 'decode' in answer['error']


def test_many_grasps_in_one_message(harness):
    points, normals = spheroid_grasps(np.random.default_rng(1), 50)
    statuses = diagnostic_array_to_statuses(
        harness.query(grasps_to_cloud(points, normals, friction=0.4, dtype=np.float64)))
    assert [s.grasp_id for s in statuses] == list(range(50))
    for status, p, n in zip(statuses[:10], points, normals):
        assert status.result.force_closure == evaluate(p, n, friction=0.4).force_closure


def test_params_file_is_accepted(tmp_path):
    from grasp_quality.ros.node import main  # noqa: F401 - the entry point exists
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
    from grasp_quality.ros.parameters import PARAMETERS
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
        from grasp_quality.ros.parameters import ParameterError
        with pytest.raises(ParameterError, match='method must be one of'):
            GraspQualityNode(context=context,
                             parameter_overrides=[Parameter('method', value='p5')])
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('setting, reason', [
    ('method:=p5', 'method must be one of'), ('cone_edges:=2', 'out of range')])
def test_node_process_exits_2_on_bad_start_up_parameters(setting, reason):
    import os
    import subprocess
    import sys
    node = os.path.join(os.path.dirname(sys.executable), 'grasp_quality_node')
    done = subprocess.run([node, '--ros-args', '-p', setting], capture_output=True,
                          text=True, timeout=30)
    assert done.returncode == 2
    assert 'refusing to start' in done.stderr and reason in done.stderr
    assert 'Traceback' not in done.stderr


def test_truncated_message_is_answered_with_its_own_header(harness):
    from rclpy.serialization import serialize_message
    cloud = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, frame_id='cup')
    cloud.header.stamp.sec, cloud.header.stamp.nanosec = 4242, 17
    data = serialize_message(cloud)[:40]             # header intact, the rest cut off
    raw_publisher = harness.node.create_publisher(
        PointCloud2, '/grasp_quality/contacts', QoSProfile(depth=10))
    harness.spin_until(lambda: raw_publisher.get_subscription_count() > 0)
    raw_publisher.publish(data)
    harness.spin_until(lambda: any(r.header.stamp.sec == 4242 for r in harness.results))
    result = next(r for r in harness.results if r.header.stamp.sec == 4242)
    assert result.header.frame_id == 'cup' and result.header.stamp.nanosec == 17
    assert result.status[0].level == DiagnosticStatus.ERROR


def test_service_answer_before_any_query_has_every_key(harness):
    success, answer = harness.trigger()
    assert not success
    assert set(answer) == {'stamp', 'frame_id', 'sequence', 'error', 'parameters',
                           'results'}
    assert answer['sequence'] == 0 and answer['results'] == []


@pytest.mark.parametrize('kwargs', [{'friction': 0.5}, {}, {'grasp_ids': [4, 4, 4, 4]},
                                    {'grasp_ids': [1, 1, 2, 2]}])
def test_query_bytes_and_message_give_one_outcome(kwargs):
    from grasp_quality.ros.parameters import default_settings
    from grasp_quality.ros.query import (evaluate_message, evaluate_query, outcome_to_cdr,
                                         outcome_to_diagnostic_array)
    from rclpy.serialization import deserialize_message, serialize_message
    msg = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, frame_id='mug', stamp=(7, 8),
                            **kwargs)
    settings = default_settings()
    from_bytes = evaluate_query(serialize_message(msg), settings)
    from_message = evaluate_message(msg, settings)
    assert (from_bytes.stamp, from_bytes.frame_id) == (from_message.stamp, 'mug') == \
        ((7, 8), 'mug')
    assert from_bytes.header == stamp_to_header('mug', (7, 8))
    assert from_bytes.grasps.ids.tolist() == sorted(set(kwargs.get('grasp_ids', [0])))
    built = outcome_to_diagnostic_array(from_bytes)
    assert deserialize_message(outcome_to_cdr(from_bytes), DiagnosticArray) == built
    # Equal up to the measured time: the same verdicts, values and reasons.
    assert [(s.grasp_id, s.result.force_closure, s.result.quality, s.message)
            for s in diagnostic_array_to_statuses(built)] == [
        (s.grasp_id, s.result.force_closure, s.result.quality, s.message)
        for s in diagnostic_array_to_statuses(outcome_to_diagnostic_array(from_message))]


@pytest.mark.parametrize('kind', ['closure', 'not closure', 'invalid', 'per contact',
                                  'all methods'])
def test_a_one_grasp_query_is_answered_as_its_grasp_with_id_0(kind):
    # A cloud without grasp ids is answered from one GraspResult (no batch columns); it
    # must give what the general path gives the same contacts with grasp_id 0.
    from dataclasses import replace
    from grasp_quality.ros.parameters import default_settings
    from grasp_quality.ros.query import evaluate_query, outcome_to_cdr
    from rclpy.serialization import serialize_message
    settings = default_settings()
    points, normals = FIG2_POINTS.copy(), FIG2_OUTWARD.copy()
    friction = {'not closure': 0.3, 'per contact': [0.5, 0.6, 0.7, 0.8]}.get(kind)
    if kind == 'invalid':
        normals[1] = 0.0
    if kind == 'all methods':
        settings = replace(settings, methods=('exact', 'p3', 'p4', 'ray_shooting', 'epsilon'))
    one, general = (evaluate_query(serialize_message(contacts_to_cloud(
        points, normals, grasp_ids=ids, friction=friction, frame_id='mug', stamp=(7, 8),
        dtype=np.float64)), settings) for ids in (None, [0, 0, 0, 0]))
    assert one.result is not None and general.result is None

    def untimed(statuses):
        return [(s.grasp_id, s.level, s.message, {k: v for k, v in s.values.items()
                                                  if k != 'eval_time_us'})
                for s in statuses]
    assert untimed(cdr_to_statuses(outcome_to_cdr(one))[2]) == untimed(
        cdr_to_statuses(outcome_to_cdr(general))[2])
    # Built on demand, after the answer: the grouped contacts and the batch of one.
    assert one.grasps.ids.tolist() == general.grasps.ids.tolist() == [0]
    np.testing.assert_array_equal(one.grasps.points[0], general.grasps.points[0])
    assert [replace(r, eval_time_us=0.0) for r in one.results] == [
        replace(r, eval_time_us=0.0) for r in general.results]
    assert one.all_force_closure == general.all_force_closure == (kind in (
        'closure', 'per contact', 'all methods'))


def test_unreadable_query_bytes_are_answered_with_a_stamp():
    from grasp_quality.ros.parameters import default_settings
    from grasp_quality.ros.query import evaluate_query
    outcome = evaluate_query(b'\x00\x01\x00\x00\x07', default_settings(),
                             clock_ns=lambda: 5_000_000_001)
    assert outcome.results is None and outcome.error.startswith('cannot decode PointCloud2')
    assert (outcome.stamp, outcome.frame_id) == ((5, 1), '')


def test_the_kernels_are_ready_before_the_first_query():
    # Compiling (or loading) the numba kernels takes seconds the first time; the node does
    # it while starting, not in its first queries: whatever they hold (one grasp or many,
    # float32 or float64, friction or not, invalid grasps), they compile nothing more.  A
    # fresh process, so that nothing else has loaded them.
    import subprocess
    import sys
    script = """
import numpy as np
import rclpy
from rclpy.serialization import serialize_message
from grasp_quality.core import batched, simplex
from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from grasp_quality.ros.contact_cloud import contacts_to_cdr, grasps_to_cloud
from grasp_quality.ros.node import GraspQualityNode
from grasp_quality.ros.query import evaluate_query

def compiled():
    return {name: len(kernel.signatures) for module in (batched, simplex)
            for name, kernel in vars(module).items() if hasattr(kernel, 'signatures')}

assert not any(compiled().values())
rclpy.init()
node = GraspQualityNode()
after_start = compiled()
bad = FIG2_OUTWARD.copy()
bad[1] = 0.0
queries = [contacts_to_cdr(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, dtype=np.float64),
           contacts_to_cdr(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float32),
           contacts_to_cdr(FIG2_POINTS, bad, friction=[0.5, 0.4, 0.5, 0.5], dtype=np.float64),
           serialize_message(grasps_to_cloud(np.stack([FIG2_POINTS] * 3),
                                              np.stack([FIG2_OUTWARD, bad, FIG2_OUTWARD]),
                                              friction=0.5))]
for query in queries:
    assert evaluate_query(query, node._settings).error is None
print(sum(after_start.values()), sorted(name for name, count in compiled().items()
                                        if count != after_start[name]))
node.destroy_node()
rclpy.shutdown()
"""
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    compiled_at_start, compiled_later = done.stdout.strip().split(' ', 1)
    assert int(compiled_at_start) >= 5 and compiled_later == '[]', done.stdout
