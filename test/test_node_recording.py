"""Test the node's bag recording: layout, decoding, service events, signals, SIGKILL, splits."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from cloud_helpers import contacts_to_cloud, grasps_to_cloud
from grasp_quality.bag import bag_info, message_definition, read_bag, type_description_hash
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.replay import replay_bag
from grasp_quality.ros.cdr import read_header
from grasp_quality.ros.parameters import PARAMETERS
from grasp_quality.ros.result_cloud import answer_fields
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from node_harness import Harness, NodeProcess
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
import yaml

pytestmark = pytest.mark.ros

REPO_ROOT = Path(__file__).resolve().parent.parent
CONTACTS, RESULT = '/grasp_quality/contacts', '/grasp_quality/result'
PARAMETERS_TOPIC = '/grasp_quality/parameters'
EVENTS = '/grasp_quality/evaluate/_service_event'
TYPES = {CONTACTS: 'sensor_msgs/msg/PointCloud2',
         RESULT: 'sensor_msgs/msg/PointCloud2',
         PARAMETERS_TOPIC: 'std_msgs/msg/String',
         EVENTS: 'std_srvs/srv/Trigger_Event'}
QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions']
FIG2_POINTS = np.array([(2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 2.0), (1.2, -2.0, 0.0)])
FIG2_OUTWARD = np.array([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0)])
REQUEST_SENT, REQUEST_RECEIVED, RESPONSE_SENT, RESPONSE_RECEIVED = 0, 1, 2, 3


def _batch(seed, count, friction=0.4):
    points, normals = spheroid_grasps(np.random.default_rng(seed), count)
    return grasps_to_cloud(points, normals, friction=friction, dtype=np.float64)


def _environment():
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Record a bag from an in-process node; return (path, what was sent, health seen)."""
    path = tmp_path_factory.mktemp('recorded') / 'session'
    harness = Harness(record_bag=str(path), qos_depth=20)
    sent = {'stamps': [], 'clouds': [], 'calls': 0, 'answers': 0}
    try:
        clouds = [contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, friction=np.full(4, 0.5),
                                    frame_id='mug', dtype=np.float64),
                  _batch(1, 40), _batch(2, 25, friction=None)]
        bad = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)
        bad.data = bytes(bad.data)[:-3]
        clouds.append(bad)
        for cloud in clouds:
            harness.query(cloud)
            sent['stamps'].append(harness.stamp_sec)
            sent['clouds'].append(cloud)
        assert harness.trigger()[0] is False        # about the bad cloud
        harness.query(clouds[1])                    # the 40 grasps again
        sent['stamps'].append(harness.stamp_sec)
        sent['clouds'].append(clouds[1])
        harness.grasp_node.set_parameters([Parameter('method', value='exact'),
                                           Parameter('compute_epsilon', value=True)])
        harness.trigger()                           # re-evaluates: exact + epsilon
        success, answer = harness.trigger()         # settings unchanged: no re-evaluation
        sent['calls'] = 3
        # The events reach the recorder through the middleware, as any subscriber's.
        harness.spin_until(lambda: harness.grasp_node.service_events == 2 * sent['calls'])
        sent['last_answer'] = answer
        sent['answers'] = len(harness.results)
        assert sent['answers'] == 6
        harness.spin_until(lambda: any(
            a.status and {kv.key: kv.value for kv in a.status[0].values}.get(
                'recorded_messages', '0') != '0' for a in harness.health), timeout=5.0)
        sent['health'] = list(harness.health)
        sent['bag'] = harness.grasp_node.bag_path
    finally:
        harness.close()
    return Path(sent['bag']), sent


def _decoded(path):
    """Decode every message of every file with mcap-ros2-support: (topic, log, pub, msg)."""
    factory = DecoderFactory()
    out = []
    for mcap_file in sorted(path.glob('*.mcap')):
        with open(mcap_file, 'rb') as stream:
            for schema, channel, message in make_reader(stream).iter_messages(
                    log_time_order=True):
                if schema.name.endswith('_Event'):
                    # mcap-ros2-support 0.6 rejects type names ending in _Event (its
                    # vendored rosidl name check): decode the unchanged text as another name.
                    schema = Schema(id=schema.id, name=schema.name.replace('_Event', 'Event'),
                                    encoding=schema.encoding, data=schema.data)
                decoder = factory.decoder_for(channel.message_encoding, schema)
                out.append((channel.topic, message.log_time, message.publish_time,
                            decoder(message.data)))
    return out


def test_mcap_layout_schemas_and_channels(recorded):
    path, sent = recorded
    assert path.name == 'session' and sorted(p.name for p in path.iterdir()) == [
        'metadata.yaml', 'session_0.mcap']
    with open(path / 'session_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.id: s for s in summary.schemas.values()}
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(TYPES)
        for topic, channel in channels.items():
            schema = schemas[channel.schema_id]
            assert schema.name == TYPES[topic] and schema.encoding == 'ros2msg'
            assert schema.data.decode() == message_definition(TYPES[topic])
            assert channel.message_encoding == 'cdr'
            assert channel.metadata['topic_type_hash'] == type_description_hash(TYPES[topic])
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
            (qos,) = yaml.safe_load(channel.metadata['offered_qos_profiles'])
            assert list(qos) == QOS_KEYS
            assert qos['reliability'] == 'reliable' and qos['history'] == 'keep_last'
            expected = {CONTACTS: (20, 'volatile'), RESULT: (20, 'volatile'),
                        PARAMETERS_TOPIC: (1, 'transient_local'), EVENTS: (10, 'volatile')}
            assert (qos['depth'], qos['durability']) == expected[topic]
        counts = {channels_topic: summary.statistics.channel_message_counts[c.id]
                  for channels_topic, c in channels.items()}
        assert counts[CONTACTS] == len(sent['stamps']) == 5
        assert counts[RESULT] == sent['answers']
        assert counts[EVENTS] == 2 * sent['calls']
        metadata = list(reader.iter_metadata())
        assert [m.name for m in metadata] == ['rosbag2']
        document = yaml.safe_load((path / 'metadata.yaml').read_text())
        assert yaml.safe_load(metadata[0].metadata['serialized_metadata']) == document[
            'rosbag2_bagfile_information']


def test_every_message_decodes_with_mcap_ros2(recorded):
    path, sent = recorded
    messages = _decoded(path)
    by_topic = {}
    for topic, log_time, publish_time, msg in messages:
        by_topic.setdefault(topic, []).append((log_time, publish_time, msg))
    contacts = by_topic[CONTACTS]
    assert [m.header.stamp.sec for _, _, m in contacts] == sent['stamps']
    for (log_time, publish_time, got), cloud in zip(contacts, sent['clouds']):
        assert (got.header.frame_id, got.width, got.point_step) == (
            cloud.header.frame_id, cloud.width, cloud.point_step)
        assert [f.name for f in got.fields] == [f.name for f in cloud.fields]
        assert bytes(got.data) == bytes(cloud.data)
        assert publish_time <= log_time < publish_time + 5_000_000_000   # sender's time
    results = by_topic[RESULT]
    assert len(results) == sent['answers']
    names = [name for name, _, _, _ in answer_fields()]
    assert all([f.name for f in r.fields] == names for _, _, r in results)
    first = results[0][2]
    assert first.header.frame_id == 'mug' and first.width == 1
    offsets = {f.name: f.offset for f in first.fields}
    assert bytes(first.data)[offsets['status']] == 0                   # force closure
    assert sorted(r.width for _, _, r in results) == [1, 1, 25, 40, 40, 40]
    assert bytes(results[-1][2].data)[offsets['method']] == 2         # exact
    for _, _, msg in by_topic[PARAMETERS_TOPIC]:
        assert set(json.loads(msg.data)) == {'node', 'settings', 'parameters'}


def test_service_events_are_recorded_as_rosbag2_would(recorded):
    path, sent = recorded
    events = [(log, pub, msg) for topic, log, pub, msg in _decoded(path) if topic == EVENTS]
    assert [m.info.event_type for _, _, m in events] == [REQUEST_RECEIVED, RESPONSE_SENT] * 3
    sequences = [m.info.sequence_number for _, _, m in events]
    assert sequences[0::2] == sequences[1::2] and sequences[0::2] == sorted(set(sequences))
    for log_time, publish_time, msg in events:
        # rcl stamps the event when it publishes it; the bag logs it when received.
        assert msg.info.stamp.sec * 10**9 + msg.info.stamp.nanosec <= log_time
        assert len(msg.info.client_gid) == 16 and any(msg.info.client_gid)
    gids = {tuple(int(v) for v in m.info.client_gid) for _, _, m in events}
    assert len(gids) == 1                   # one client made every call
    for _, _, request in events[0::2]:
        assert len(request.request) == 1 and request.response == []
    for _, _, response in events[1::2]:
        assert response.request == [] and len(response.response) == 1
    last = events[-1][2].response[0]
    assert last.success is False and json.loads(last.message) == sent['last_answer']


def test_recorded_client_gid_is_the_clients(tmp_path):
    from rclpy.qos import qos_profile_services_default
    from rclpy.service_introspection import ServiceIntrospectionState
    from std_srvs.srv import Trigger
    harness = Harness(record_bag=str(tmp_path / 'gid'))
    try:
        client = harness.node.create_client(Trigger, '/grasp_quality/evaluate')
        # The client publishes its own events (REQUEST_SENT, RESPONSE_RECEIVED) with its GID.
        client.configure_introspection(harness.node.get_clock(), qos_profile_services_default,
                                       ServiceIntrospectionState.CONTENTS)
        harness.trigger(client=client)
        harness.spin_until(lambda: harness.grasp_node.service_events == 4)
    finally:
        harness.close()
    events = [deserialize_message(m.data, Trigger.Event)
              for m in read_bag(tmp_path / 'gid', topics=[EVENTS])]
    kinds = sorted(e.info.event_type for e in events)
    assert kinds == [REQUEST_SENT, REQUEST_RECEIVED, RESPONSE_SENT, RESPONSE_RECEIVED]
    assert len({e.info.sequence_number for e in events}) == 1
    server = {bytes(e.info.client_gid) for e in events
              if e.info.event_type in (REQUEST_RECEIVED, RESPONSE_SENT)}
    client = {bytes(e.info.client_gid) for e in events
              if e.info.event_type in (REQUEST_SENT, RESPONSE_RECEIVED)}
    assert len(server) == 1 and len(client) == 1 and any(next(iter(server)))
    # The server's events name the requesting client's endpoint: the client's participant
    # (GUID prefix, the first 12 bytes), one of its entities.
    assert next(iter(server))[:12] == next(iter(client))[:12]


def test_metadata_yaml_is_complete(recorded):
    path, sent = recorded
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy' and info['relative_file_paths'] == ['session_0.mcap']
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {n: t['topic_metadata']['type'] for n, t in topics.items()} == TYPES
    assert topics[CONTACTS]['message_count'] == 5
    assert topics[EVENTS]['message_count'] == 6
    assert info['message_count'] == sum(t['message_count'] for t in topics.values())
    for topic in topics.values():
        metadata = topic['topic_metadata']
        assert metadata['serialization_format'] == 'cdr'
        assert metadata['type_description_hash'] == type_description_hash(metadata['type'])
        assert isinstance(metadata['offered_qos_profiles'], str)
    assert info['files'][0]['message_count'] == info['message_count']


def test_parameters_are_recorded_when_they_change(recorded):
    path, _ = recorded
    documents = [json.loads(deserialize_message(m.data, String).data)
                 for m in read_bag(path, topics=[PARAMETERS_TOPIC])]
    assert documents[0]['settings']['methods'] == ['p3']
    assert documents[-1]['settings']['methods'] == ['exact', 'epsilon']
    assert documents[0]['settings']['normal_direction'] == 'outward'
    assert set(documents[0]['parameters']) == set(PARAMETERS)
    assert documents[0]['parameters']['record_bag'].endswith('session')


def test_fresh_bag_replays(recorded):
    path, sent = recorded
    report = replay_bag(path)
    assert report.ok, report.to_text()
    assert report.queries == 5 and report.results == sent['answers']
    assert report.grasps == report.matches == 1 + 40 + 25 + 1 + 40 + 40
    assert not report.unanswered and not report.orphan_results


def test_diagnostics_report_the_recorder(recorded):
    path, sent = recorded
    values = {kv.key: kv.value for kv in sent['health'][-1].status[0].values}
    assert values['recorder'] == 'recording' and values['bag'] == str(path)
    assert int(values['recorded_messages']) > 0 and values['recorder_dropped'] == '0'


def test_recording_is_off_by_default():
    harness = Harness()
    try:
        harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD))
        harness.spin_until(lambda: harness.health, timeout=3.0)
        values = {kv.key: kv.value for kv in harness.health[-1].status[0].values}
        assert values['recorder'] == 'off' and values['recorded_messages'] == '0'
        assert harness.grasp_node.recorder is None
    finally:
        harness.close()


def test_existing_directory_is_kept_and_a_fresh_name_used(tmp_path):
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'bag' / 'keep.txt').write_text('mine')
    harness = Harness(record_bag=str(tmp_path / 'bag'))
    try:
        assert harness.grasp_node.bag_path == str(tmp_path / 'bag_1')
        harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD))
    finally:
        harness.close()
    assert os.listdir(tmp_path / 'bag') == ['keep.txt']
    assert bag_info(tmp_path / 'bag_1').closed


def test_unusable_bag_path_is_reported_and_queries_still_answered(tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('not a directory')
    harness = Harness(record_bag=str(blocker / 'bag'))
    try:
        rows = harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)).rows
        assert rows['status'].tolist() == [0]
        harness.spin_until(lambda: harness.health, timeout=3.0)
        status = harness.health[-1].status[0]
        values = {kv.key: kv.value for kv in status.values}
        assert values['recorder'].startswith('error: cannot create the bag')
        assert status.level == status.ERROR
    finally:
        harness.close()


def test_queue_overflow_is_counted_and_every_query_answered(tmp_path):
    harness = Harness(record_bag=str(tmp_path / 'slow'), record_queue_size=2, qos_depth=50)
    writer = harness.grasp_node.recorder.writer
    write = writer.write

    def slow_write(*args, **kwargs):
        time.sleep(0.05)
        write(*args, **kwargs)

    writer.write = slow_write
    try:
        stamps = [harness.send(_batch(k, 5)) for k in range(12)]
        for stamp in stamps:
            harness.answer(stamp)                     # every query is answered
        harness.spin_until(lambda: any(
            int({kv.key: kv.value for kv in a.status[0].values}['recorder_dropped']) > 0
            for a in harness.health), timeout=5.0)
        status = harness.health[-1].status[0]
        assert status.level == status.WARN and 'dropped' in status.message
        dropped = harness.grasp_node.recorder.dropped
        assert dropped > 0
    finally:
        harness.close()
    info = bag_info(tmp_path / 'slow')
    assert info.closed
    assert info.message_count + dropped == 1 + 2 * len(stamps)   # parameters + 12 x 2
    report = replay_bag(tmp_path / 'slow')
    # A dropped query leaves its result unpaired, a dropped result its query: each is
    # reported, and every result that was paired matches.
    unpaired = len(report.unanswered) + report.orphan_results
    assert 0 < unpaired <= dropped, report.to_text()
    assert sorted(m.field for m in report.mismatches) == sorted(
        ['result'] * len(report.unanswered) + ['query'] * report.orphan_results)
    assert report.results > 0 and report.matches == report.grasps, report.to_text()


def test_split_bag_replays_whole(tmp_path):
    harness = Harness(record_bag=str(tmp_path / 'split'), record_split_bytes=30_000)
    try:
        for seed in range(8):
            harness.query(_batch(seed, 30))
    finally:
        harness.close()
    info = bag_info(tmp_path / 'split')
    names = [os.path.basename(f.path) for f in info.files]
    assert len(names) >= 3 and names == [f'split_{k}.mcap' for k in range(len(names))]
    metadata = yaml.safe_load((tmp_path / 'split' / 'metadata.yaml').read_text())
    assert metadata['rosbag2_bagfile_information']['relative_file_paths'] == names
    report = replay_bag(tmp_path / 'split')
    assert report.ok and report.queries == 8 and report.grasps == report.matches == 240


def _stream(peer, node, queries, grasps=20):
    """Send ``queries`` queries, each once the previous one was answered: [(stamp, time)]."""
    sent = []
    for seed in range(1, queries + 1):
        started = time.monotonic()
        peer.query(_batch(seed, grasps))
        sent.append((peer.stamp_sec, started))
        assert node.process.poll() is None
    return sent


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_closes_the_bag_completely(tmp_path, signum):
    bag = tmp_path / 'signalled'
    node = NodeProcess(f'record_bag:={bag}', env=_environment(), log_dir=tmp_path)
    peer = node.peer()
    try:
        peer.wait_connected(timeout=90.0)
        sent = _stream(peer, node, 20)
        for _ in range(20):            # a stream still arriving when the signal comes
            peer.send(_batch(7, 20))
        status, stderr = node.stop(signum)
    finally:
        node.close()
        peer.close()
    assert status == 0, stderr
    assert 'Traceback' not in stderr and 'closed bag' in stderr
    info = bag_info(bag)
    assert info.closed and info.has_metadata_yaml      # no recovery needed
    report = replay_bag(bag)
    assert report.ok, report.to_text()
    assert report.queries >= len(sent) and not report.unanswered


def test_sigkill_mid_stream_then_recover_keeps_everything_older_than_one_second(tmp_path):
    bag = tmp_path / 'killed'
    node = NodeProcess(f'record_bag:={bag}', env=_environment(), log_dir=tmp_path)
    peer = node.peer()
    try:
        peer.wait_connected(timeout=90.0)
        sent = _stream(peer, node, 40)
        # Killed once the bag file holds data (its first chunks written), not after a delay.
        mcap_file = bag / 'killed_0.mcap'
        peer.spin_until(lambda: mcap_file.exists() and mcap_file.stat().st_size > 4096,
                        timeout=30.0)
        killed_at = time.monotonic()
        node.process.kill()
        node.process.wait(timeout=10)
    finally:
        node.close()
        peer.close()
    assert not bag_info(bag).closed
    done = subprocess.run([sys.executable, '-m', 'grasp_quality.cli', 'bag', 'recover',
                           str(bag)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert 'recovered' in done.stdout and 'kept' in done.stdout
    info = bag_info(bag)
    assert info.closed
    kept = {deserialize_message(m.data, PointCloud2).header.stamp.sec
            for m in read_bag(bag, topics=[CONTACTS])}
    old = [stamp for stamp, at in sent if at < killed_at - 1.0]
    assert old and set(old) <= kept
    answered = {read_header(m.data)[0] for m in read_bag(bag, topics=[RESULT])}
    assert set(old) <= answered
    report = replay_bag(bag)
    # The kill may land between the newest query's record and its result's: that result,
    # and nothing else, may be missing; every recorded result matches.
    assert report.queries == len(kept) and report.unanswered in ([], [report.queries - 1])
    assert [m.query_index for m in report.mismatches] == report.unanswered, report.to_text()
    assert report.results == report.queries - len(report.unanswered)
    assert report.matches == report.grasps > 0
    print(f'SIGKILL: {len(sent)} queries sent, {len(kept)} kept '
          f'({len(sent) - len(kept)} lost, all sent in the last '
          f'{killed_at - min((at for s, at in sent if s not in kept), default=killed_at):.2f}'
          ' s before the kill)')


def test_offered_qos_follows_the_qos_depth_parameter(tmp_path):
    harness = Harness(record_bag=str(tmp_path / 'qos'), qos_depth=3)
    try:
        harness.query(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD))
    finally:
        harness.close()
    topics = {t.name: t for t in bag_info(tmp_path / 'qos').topics}
    (qos,) = yaml.safe_load(topics[RESULT].offered_qos_profiles)
    assert qos['depth'] == 3
