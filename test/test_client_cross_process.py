"""
Cross-process tests: the node as a subprocess, GraspQualityClient and ``send`` against it.

DDS stays on localhost; every node (:class:`node_harness.NodeProcess`) and every no-node
test gets a domain of its own (:func:`node_harness.fresh_domain`), so no test sees another's
node.
"""

import json
import math
import os
from pathlib import Path
import subprocess
import sys
import time

from cloud_helpers import contacts_to_cloud
from grasp_quality import cli, evaluate
from grasp_quality.core.codes import Code, fields_mask
from grasp_quality.files.cloud_grasps import cloud_grasps
from grasp_quality.files.contact_file import load_contact_file
from grasp_quality.files.report import result_to_dict
from grasp_quality.ros import GraspQualityClient
from grasp_quality.ros.client import (AnswerAuthenticationError, ClientTimeoutError,
                                      ForeignPublisherError, NodeNotFoundError, QueryError,
                                      ResultTimeoutError)
from grasp_quality.ros.node_process import console_command
from grasp_quality.ros.result_cloud import answer_to_cdr
from grasp_quality.service.answer import new_rows
from node_harness import fresh_domain, NodeProcess
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.time import Time
from sensor_msgs.msg import PointCloud2, PointField

pytestmark = pytest.mark.ros

REPO_ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((REPO_ROOT / 'msg_examples').glob('*.yaml'))
FIG2_MU05 = REPO_ROOT / 'msg_examples' / 'fig2_mu05.yaml'
PLANAR = REPO_ROOT / 'msg_examples' / 'planar.yaml'
CONFIG = REPO_ROOT / 'config' / 'grasp_quality.yaml'

FIG2_POINTS = np.array([(2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 2.0), (1.2, -2.0, 0.0)])
FIG2_OUTWARD = np.array([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)])

FLOAT_KEYS = ('quality', 'q_p3', 'q_p4', 'margin', 'z_star', 'epsilon')
EXACT_KEYS = ('id', 'status', 'force_closure', 'verdicts', 'marginal')
START_TIMEOUT = 90.0
TIMEOUT = 10.0


# --------------------------------------------------------------------------- helpers

def _env(domain):
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get('PYTHONPATH')]))
    return env


def _send(*argv, domain, timeout=120):
    command = console_command('grasp-quality', 'grasp_quality.cli') + ['send', *map(str, argv)]
    return subprocess.run(command, cwd=REPO_ROOT, env=_env(domain), capture_output=True,
                          text=True, timeout=timeout)


class ClientOfNode:
    """A node process (:class:`node_harness.NodeProcess`) and a client in its domain."""

    def __init__(self, tmp_dir, *parameters, **options):
        self.process = NodeProcess(*parameters, log_dir=tmp_dir, **options)
        self.domain = self.process.domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.client = GraspQualityClient(context=self.context, timeout=TIMEOUT)
        deadline = time.monotonic() + START_TIMEOUT
        while not self.client.wait_for_node(timeout=0.2):
            if self.process.process.poll() is not None or time.monotonic() > deadline:
                log = self.process.log()
                self.close()
                pytest.fail(f'the node did not come up ({self.process.process.returncode}):'
                            f'\n{log}')

    def stop(self):
        """Stop the node with SIGINT; return (exit status, stderr)."""
        try:
            return self.process.stop(timeout=15)
        except subprocess.TimeoutExpired:
            self.process.close()
            return self.process.process.returncode, self.process.log()

    def close(self):
        self.client.close()
        rclpy.try_shutdown(context=self.context)
        self.process.close()


def _assert_clean_stop(node):
    status, log = node.stop()
    node.close()
    assert status == 0, log
    assert 'Traceback' not in log, log


@pytest.fixture(scope='module')
def node(tmp_path_factory):
    """Start the default node once for the module; stop it with SIGINT at the end."""
    instance = ClientOfNode(tmp_path_factory.mktemp('node'))
    yield instance
    _assert_clean_stop(instance)


@pytest.fixture
def client(node):
    return node.client


def _evaluate_json(capsys, path, *argv):
    assert cli.main(['evaluate', str(path), '--json', *argv]) == 0
    return json.loads(capsys.readouterr().out)


def _assert_entries_equal(got, expected, label):
    for key in EXACT_KEYS:
        assert got[key] == expected[key], f'{label}: {key}: {got[key]!r} != {expected[key]!r}'
    for key in FLOAT_KEYS:
        if expected[key] is None:
            assert got[key] is None, f'{label}: {key}'
        else:
            assert got[key] == pytest.approx(expected[key], rel=1e-12, abs=0.0), (
                f'{label}: {key}')
    assert (got['error'] is None) == (expected['error'] is None), label


# --------------------------------------------------------------------------- the examples

@pytest.mark.parametrize('path', EXAMPLES, ids=lambda path: path.name)
def test_examples_through_the_node_equal_evaluate(path, client, capsys):
    contact_file = load_contact_file(path)
    expected = {entry['id']: entry for entry in _evaluate_json(capsys, path)['results']}
    positions, points, normals, friction, _ = cloud_grasps(contact_file)
    planar = [spec.id for spec in contact_file.grasps if spec.points.shape[1:] == (2,)]
    assert len(positions) + len(planar) == len(contact_file.grasps)
    if not positions:
        assert path == PLANAR  # planar grasps cannot go over ROS: skipped
        return
    batch = client.evaluate_batch(points, normals, friction=friction, grasp_ids=positions)
    assert len(batch) == len(positions)
    for position, result in zip(positions, batch):
        spec = contact_file.grasps[position]
        got = result_to_dict(spec.id, result)
        _assert_entries_equal(got, expected[spec.id], f'{path.name} {spec.id}')
        assert result.method == 'p3' and result.cone_edges in (0, contact_file.cone_edges)
        if spec.expect and 'error_contains' in spec.expect:
            assert spec.expect['error_contains'] in result.error


def test_planar_grasps_cannot_be_sent(client):
    with pytest.raises(ValueError, match='shape'):
        client.evaluate([(1.0, 0.0), (-1.0, 0.0)], [(1.0, 0.0), (-1.0, 0.0)])


# --------------------------------------------------------------------------- the client

def test_evaluate_one_grasp_and_the_service(client):
    expected = evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5)
    result = client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, frame_id='mug')
    assert result.force_closure is True and result.method == 'p3'
    assert result.quality == pytest.approx(expected.quality, rel=1e-12)
    assert result.n_contacts == 4 and result.cone_edges == 12
    assert np.all(np.asarray(result.friction) == 0.5)  # sent per contact
    success, answer = client.trigger()
    assert success is True
    assert answer['stamp'] == dict(zip(('sec', 'nanosec'), client.last_stamp))
    assert answer['frame_id'] == 'mug' and answer['error'] is None
    assert isinstance(answer['sequence'], int) and answer['sequence'] >= 1
    (entry,) = answer['results']
    _assert_entries_equal(entry, result_to_dict(0, expected), 'service')
    # Without friction the node's parameter (0.5) applies; with 0.3 per contact: not FC.
    default = client.evaluate(FIG2_POINTS, FIG2_OUTWARD)
    assert default.quality == pytest.approx(expected.quality, rel=1e-12)
    assert client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.3).force_closure is False
    assert client.trigger()[0] is False


def test_batch_keeps_the_callers_order_and_ids(client):
    points = np.stack([FIG2_POINTS, FIG2_POINTS[[0, 0, 1, 1]], FIG2_POINTS])
    normals = np.stack([FIG2_OUTWARD, FIG2_OUTWARD[[0, 0, 1, 1]], FIG2_OUTWARD])
    batch = client.evaluate_batch(points, normals, friction=[0.5, 0.5, 0.3],
                                  grasp_ids=[30, 7, 12])
    assert batch.force_closure.tolist() == [True, False, False]
    assert batch.method == 'p3' and batch.valid.all() and batch.cone_edges == 12
    expected = evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5)
    assert batch.quality[0] == pytest.approx(expected.quality, rel=1e-12)
    assert batch.friction == [0.5, 0.5, 0.3]
    with pytest.raises(ValueError, match='distinct'):
        client.evaluate_batch(points, normals, grasp_ids=[1, 1, 2])
    assert len(client.evaluate_batch(np.empty((0, 4, 3)), np.empty((0, 4, 3)))) == 0


def test_unparseable_cloud_raises_query_error_and_node_keeps_answering(client):
    cloud = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64)
    broken = PointCloud2(header=cloud.header, height=1, width=4,
                         fields=[f for f in cloud.fields if f.name != 'normal_z'],
                         point_step=cloud.point_step, row_step=cloud.row_step,
                         data=cloud.data, is_dense=True)
    with pytest.raises(QueryError, match="missing required fields 'normal_z'") as caught:
        client.evaluate_cloud(broken)
    assert isinstance(caught.value, ValueError)
    assert (caught.value.code, caught.value.detail) == (Code.FIELDS_MISSING,
                                                        fields_mask(['normal_z']))
    bad_type = PointCloud2(header=cloud.header, height=1, width=4,
                           fields=[PointField(name=f.name, offset=f.offset, count=1,
                                              datatype=PointField.UINT8)
                                   for f in cloud.fields],
                           point_step=cloud.point_step, row_step=cloud.row_step,
                           data=cloud.data, is_dense=True)
    with pytest.raises(QueryError, match='FLOAT32 or FLOAT64'):
        client.evaluate_cloud(bad_type)
    assert client.evaluate(FIG2_POINTS, FIG2_OUTWARD).force_closure is True
    success, answer = client.trigger()
    assert success is True and answer['error'] is None


def test_invalid_values_are_reported_per_grasp(client):
    normals = FIG2_OUTWARD.copy()
    normals[1] = 0.0
    result = client.evaluate(FIG2_POINTS, normals)
    assert not result.valid and 'zero' in result.error
    points = FIG2_POINTS.copy()
    points[2, 1] = math.nan
    assert 'NaN' in client.evaluate(points, FIG2_OUTWARD).error
    assert 'friction' in client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=-0.1).error


def test_float32_clouds_work_too(node):
    with GraspQualityClient(context=node.context, dtype=np.float32) as client32:
        result = client32.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5)
    assert result.force_closure is True


# --------------------------------------------------------------------------- grasp-quality send

def test_send_prints_the_table_and_the_service_answer(node):
    done = _send('msg_examples/invalid.yaml', '--timeout', TIMEOUT, domain=node.domain)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith('msg_examples/invalid.yaml: friction 0.5, cone_edges 12, '
                               'normals inward, methods p3')
    assert lines[1].split()[:4] == ['id', 'status', 'FC', 'quality']
    assert any(line.startswith('zero_normal') and 'invalid' in line for line in lines)
    assert '4 grasps: 1 force closure, 0 not force closure, 3 invalid' in lines
    assert '/grasp_quality/evaluate: success false' in lines
    (message,) = [line for line in lines if line.startswith('message: ')]
    answer = json.loads(message[len('message: '):])
    assert [entry['status'] for entry in answer['results']] == ['invalid'] * 3 + ['ok']
    assert 'Traceback' not in done.stderr


def test_send_json_equals_evaluate_json(node, capsys):
    done = _send(FIG2_MU05, '--json', domain=node.domain)
    assert done.returncode == 0, done.stderr
    document, service = (json.loads(line) for line in done.stdout.splitlines())
    expected = _evaluate_json(capsys, FIG2_MU05)
    assert document['parameters'] == expected['parameters']
    assert [e['id'] for e in document['results']] == ['fig2']
    _assert_entries_equal(document['results'][0], expected['results'][0], 'send --json')
    assert service['service'] == '/grasp_quality/evaluate' and service['success'] is True
    assert service['message']['results'][0]['force_closure'] is True


def test_send_skips_planar_grasps_and_warns_about_file_parameters(node, tmp_path):
    done = _send(PLANAR, domain=node.domain)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count('is planar (2-D contacts): skipped') == 4
    assert 'nothing sent' in done.stdout
    path = tmp_path / 'edges.yaml'
    path.write_text(FIG2_MU05.read_text().replace('cone_edges: 12', 'cone_edges: 8')
                    + 'torque_origin: [0, 0, 0.5]\n')
    done = _send(path, domain=node.domain)
    assert done.returncode == 0, done.stderr
    assert 'sets cone_edges 8' in done.stderr and "the node's parameter cone_edges" in done.stderr
    assert 'sets torque_origin' in done.stderr
    assert 'cone_edges 12' in done.stdout.splitlines()[0]  # what the node used
    assert '/grasp_quality/evaluate: success true' in done.stdout


def test_send_unreadable_file_exits_2(node, tmp_path):
    done = _send(tmp_path / 'missing.yaml', domain=node.domain)
    assert done.returncode == 2 and 'no such file' in done.stderr


# --------------------------------------------------------------------------- other nodes

def test_node_subcommand_with_method_exact(tmp_path):
    command = console_command('grasp-quality', 'grasp_quality.cli') + ['node']
    other = ClientOfNode(tmp_path, 'method:=exact', command=command)
    try:
        expected = evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, method='exact')
        result = other.client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5)
        assert result.method == 'exact' and result.force_closure is True
        assert result.margin == pytest.approx(expected.margin, rel=1e-12)
        assert result.quality == result.margin and result.q_p3 is None
        success, answer = other.client.trigger()
        assert success is True and answer['results'][0]['verdicts'] == {'exact': True}
    finally:
        _assert_clean_stop(other)


def test_params_file(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('grasp_quality:\n  ros__parameters:\n    method: p4\n'
                      '    friction_coefficient: 0.3\n')
    files = ([CONFIG] if CONFIG.exists() else []) + [params]  # the later file wins
    ros_args = [a for f in files for a in ('--params-file', str(f))]
    other = ClientOfNode(tmp_path, ros_args=ros_args)
    try:
        result = other.client.evaluate(FIG2_POINTS, FIG2_OUTWARD)  # friction: the parameter
        assert result.method == 'p4' and result.force_closure is False
        assert result.friction == pytest.approx(0.3)
        expected = evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, method='p4')
        result = other.client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.5)
        assert result.force_closure is True
        assert result.q_p4 == pytest.approx(expected.q_p4, rel=1e-12)
        assert other.client.get_parameters(['method', 'cone_edges']) == {
            'method': 'p4', 'cone_edges': 12}
    finally:
        _assert_clean_stop(other)


# --------------------------------------------------------------------------- no node

@pytest.fixture
def lonely_context():
    """Give a context in a domain where no grasp_quality node runs."""
    context = Context()
    rclpy.init(context=context, domain_id=fresh_domain())
    yield context
    rclpy.try_shutdown(context=context)


def test_timeout_when_no_node_runs(lonely_context):
    with GraspQualityClient(context=lonely_context, timeout=0.5) as lonely:
        assert lonely.wait_for_node(timeout=0.2) is False
        with pytest.raises(NodeNotFoundError) as caught:
            lonely.evaluate(FIG2_POINTS, FIG2_OUTWARD)
        assert isinstance(caught.value, TimeoutError)
        message = str(caught.value)
        assert ('no grasp_quality node answered on /grasp_quality/contacts within 0.5 s'
                in message and 'is it running?' in message)
        with pytest.raises(ClientTimeoutError, match='/grasp_quality/evaluate'):
            lonely.trigger(timeout=0.3)
    done = _send(FIG2_MU05, '--timeout', '1', domain=lonely_context.get_domain_id())
    assert done.returncode == 1 and done.stdout == ''
    assert ('no grasp_quality node answered on /grasp_quality/contacts within 1 s'
            in done.stderr and 'is it running?' in done.stderr)


def test_result_matching_and_result_timeout_with_a_fake_node(lonely_context):
    """A peer in the client's executor: a result for another stamp, then none at all."""
    # Named as the node the client addresses: another publisher would be refused.
    peer = rclpy.create_node('grasp_quality', context=lonely_context)
    executor = SingleThreadedExecutor(context=lonely_context)
    executor.add_node(peer)
    results = peer.create_publisher(PointCloud2, '/grasp_quality/result', QoSProfile(
        depth=10))
    mode = {'answer': True}

    def on_contacts(msg):
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        # Someone else's result first (another stamp): ignored.
        results.publish(answer_to_cdr(new_rows(1), (stamp[0] + 1, 0), msg.header.frame_id))
        if mode['answer']:
            results.publish(answer_to_cdr(new_rows(0), stamp, msg.header.frame_id))

    peer.create_subscription(PointCloud2, '/grasp_quality/contacts', on_contacts,
                             QoSProfile(depth=10))
    try:
        with GraspQualityClient(node=peer, executor=executor, timeout=5.0) as fake:
            cloud = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)
            assert fake.evaluate_cloud(cloud) == []  # the matching (empty) result
            mode['answer'] = False
            with pytest.raises(ResultTimeoutError, match='/grasp_quality/result within 0.3 s'):
                fake.evaluate_cloud(cloud, timeout=0.3)
        assert peer in executor.get_nodes()  # the caller's node and executor survive close()
        assert peer.get_name() == 'grasp_quality'
    finally:
        executor.shutdown()
        peer.destroy_node()


def test_query_stamps_follow_simulated_time_when_it_is_on(lonely_context):
    """System time normally; the node's ROS clock (e.g. /clock) when use_sim_time is on."""
    with GraspQualityClient(context=lonely_context) as client:
        before = time.time_ns()
        sec, nanosec = client._exchange.new_stamp()
        assert before <= sec * 1_000_000_000 + nanosec <= time.time_ns()
        client.node.set_parameters([Parameter('use_sim_time', value=True)])   # no /clock here
        clock = client.node.get_clock()
        assert clock.ros_time_is_active
        clock.set_ros_time_override(Time(seconds=123, nanoseconds=5))
        first, second = client._exchange.new_stamp(), client._exchange.new_stamp()
        # Stamps stay unique in the process: never below the last one handed out.
        assert first >= (sec, nanosec) and second > first
        clock.set_ros_time_override(Time(seconds=10 ** 6 + sec, nanoseconds=0))
        assert client._exchange.new_stamp() == (10 ** 6 + sec, 0)


# --------------------------------------------------------------------------- forged answers

FORGER = """
import sys
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from grasp_quality.core.results import GraspResult
from grasp_quality.ros.cdr import read_header
from grasp_quality.ros.result_cloud import answer_to_cdr
from grasp_quality.service.answer import result_row

rclpy.init()
node = rclpy.create_node('grasp_quality_forger')
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
forged = node.create_publisher(PointCloud2, '/grasp_quality/result', qos)
lie = result_row(GraspResult(method='p3', force_closure=True, quality=12345.0, q_p3=12345.0,
                             n_contacts=4, friction=0.3, cone_edges=12), 0, (0.0, 0.0, 0.0))

def answer(data):
    sec, nanosec, frame = read_header(data)
    forged.publish(answer_to_cdr(lie, (sec, nanosec), frame))

node.create_subscription(PointCloud2, '/grasp_quality/contacts', answer, qos, raw=True)
print('forging', flush=True)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""
FORGED_QUALITY = 12345.0


def _start_forger(domain):
    forger = subprocess.Popen([sys.executable, '-c', FORGER], cwd=REPO_ROOT, env=_env(domain),
                              stdout=subprocess.PIPE, text=True)
    assert forger.stdout.readline().strip() == 'forging'
    return forger


def _stop(process):
    process.terminate()
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def _honest(result):
    """Check that an answer for Fig. 2 at mu = 0.3 is the node's: not force closure."""
    assert result.quality != FORGED_QUALITY and result.force_closure is False
    return result


def _until(condition, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        outcome = condition()
        if outcome:
            return outcome
    pytest.fail(f'condition not met within {timeout:g} s')


def test_a_forger_is_refused_by_name_and_the_client_recovers_when_it_is_gone(tmp_path):
    other = ClientOfNode(tmp_path)
    forger = _start_forger(other.domain)
    try:
        def refused():
            try:
                _honest(other.client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.3))
            except ForeignPublisherError as error:
                return error if '/grasp_quality_forger' in error.publishers else None
            return None
        error = _until(refused)
        assert '/grasp_quality/result has publishers other than /grasp_quality: ' \
               '/grasp_quality_forger' in str(error)
        with pytest.raises(ForeignPublisherError, match='grasp_quality_forger'):
            other.client.evaluate_batch(FIG2_POINTS[None], FIG2_OUTWARD[None], friction=0.3)
        _stop(forger)

        def answered():
            try:
                return _honest(other.client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.3))
            except ForeignPublisherError:
                return None
        answered()
        _until(answered)
    finally:
        _stop(forger)
        _assert_clean_stop(other)


def test_with_a_shared_key_only_the_nodes_answers_count(tmp_path):
    key = tmp_path / 'answer.key'
    key.write_text('a shared secret\n')
    other = ClientOfNode(tmp_path, f'auth_key_file:={key}')
    forger = _start_forger(other.domain)
    keyed = GraspQualityClient(context=other.context, timeout=TIMEOUT, key_file=key)
    wrong = tmp_path / 'wrong.key'
    wrong.write_text('another secret')
    mistaken = GraspQualityClient(context=other.context, timeout=2.0, key_file=wrong)
    try:
        _until(lambda: keyed.node.count_publishers('/grasp_quality/result') >= 2)
        for _ in range(20):     # the forger answers every one of them too
            _honest(keyed.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.3))
        batch = keyed.evaluate_batch(np.stack([FIG2_POINTS] * 2),
                                     np.stack([FIG2_OUTWARD] * 2), friction=[0.5, 0.3])
        assert batch.force_closure.tolist() == [True, False]
        assert FORGED_QUALITY not in batch.quality
        with pytest.raises(AnswerAuthenticationError, match='failed authentication'):
            mistaken.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=0.3)
        with pytest.raises(ForeignPublisherError, match='grasp_quality_forger'):
            _until(lambda: other.client.evaluate(FIG2_POINTS, FIG2_OUTWARD,
                                                 friction=0.3) and None)
    finally:
        keyed.close()
        mistaken.close()
        _stop(forger)
        _assert_clean_stop(other)
