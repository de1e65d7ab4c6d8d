"""Test the rosbag2 MCAP storage layer: schemas, metadata, splitting, SIGKILL recovery."""

import array
import errno
import hashlib
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_quality import recording
from grasp_quality.bag.recording import (BackgroundRecorder, bag_info, BagNotClosedError,
                                         BagWriter, message_definition, read_bag, recover,
                                         type_description_hash)
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from std_srvs.srv import Trigger
import yaml

REPO_ROOT = Path(__file__).resolve().parent.parent
SEPARATOR = '=' * 80
PC2 = 'sensor_msgs/msg/PointCloud2'
DIAG = 'diagnostic_msgs/msg/DiagnosticArray'
EVENT = 'std_srvs/srv/Trigger_Event'
QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions']
T0 = 1_700_000_000_000_000_000


def point_cloud(index, points=1000):
    msg = PointCloud2()
    msg.header.stamp = Time(sec=index, nanosec=7)
    msg.header.frame_id = f'object_{index}'
    msg.height, msg.width = 1, points
    msg.fields = [PointField(name=name, offset=4 * k, datatype=PointField.FLOAT32, count=1)
                  for k, name in enumerate(('x', 'y', 'z', 'intensity'))]
    msg.point_step, msg.row_step, msg.is_dense = 16, 16 * points, True
    msg.data = array.array('B', bytes((index + k) % 256 for k in range(16 * points)))
    return msg


def diagnostics(index, statuses=3):
    msg = DiagnosticArray()
    msg.header.stamp = Time(sec=index)
    msg.status = [DiagnosticStatus(level=bytes([k % 3]), name=f'grasp/{index}/{k}',
                                   message='force closure', hardware_id='hand',
                                   values=[KeyValue(key='quality', value=f'{index + k / 8}')])
                  for k in range(statuses)]
    return msg


def trigger_events():
    """Return a request and a response event, as service introspection publishes them."""
    request = Trigger.Event()
    request.info.event_type = request.info.REQUEST_RECEIVED
    request.info.stamp = Time(sec=12, nanosec=34)
    request.info.client_gid = list(range(1, 17))
    request.info.sequence_number = 5
    request.request = [Trigger.Request()]
    response = Trigger.Event()
    response.info.event_type = response.info.RESPONSE_SENT
    response.info.stamp = Time(sec=12, nanosec=99)
    response.info.client_gid = list(range(1, 17))
    response.info.sequence_number = 5
    response.response = [Trigger.Response(success=True, message='3 grasps, 2 force closure')]
    return [request, response]


def sections(text):
    """Split a ros2msg schema text into (header, body) pairs; the first header is ''."""
    parts = text.split('\n' + SEPARATOR + '\n')
    out = [('', parts[0])]
    for part in parts[1:]:
        header, _, body = part.partition('\n')
        out.append((header, body))
    return out


def has_no_footer_or_fails(path):
    """Tell whether a seeking reader refuses the file or the file has no footer."""
    with open(path, 'rb') as stream:
        stream.seek(-8, os.SEEK_END)
        if stream.read() != b'\x89MCAP0\r\n':
            return True
        stream.seek(0)
        try:
            return make_reader(stream).get_summary() is None
        except Exception:  # noqa: B902 - any refusal counts
            return True


def decoded_messages(path, topics=None):
    """Decode a file's messages with mcap-ros2-support: (topic, log time, message)."""
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(channel.topic, message.log_time, ros_msg) for _, channel, message, ros_msg
                in reader.iter_decoded_messages(topics=topics)]


def digest(directory):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(directory).iterdir())}


@pytest.fixture
def recorded(tmp_path):
    """Write a small bag: PointCloud2, DiagnosticArray and Trigger_Event messages."""
    clouds = [point_cloud(i) for i in range(5)]
    diags = [diagnostics(i) for i in range(7)]
    events = trigger_events()
    best_effort = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    with BagWriter(tmp_path / 'bag') as writer:
        writer.add_topic('/cloud', PC2, best_effort)
        writer.add_topic('/diagnostics', DIAG, QoSProfile(depth=10))
        writer.add_topic('/evaluate/_service_event', EVENT, QoSProfile(depth=10))
        written = []
        for i in range(7):
            if i < len(clouds):
                written.append(('/cloud', clouds[i], T0 + 100 * i, T0 + 100 * i - 5))
            written.append(('/diagnostics', diags[i], T0 + 100 * i + 50, T0 + 100 * i + 40))
        written += [('/evaluate/_service_event', e, T0 + 1000 + k, T0 + 990 + k)
                    for k, e in enumerate(events)]
        # serialize_message() leaves padding bytes undefined: keep the bytes written.
        written = [(topic, msg, serialize_message(msg), log_time, publish_time)
                   for topic, msg, log_time, publish_time in written]
        for topic, _, data, log_time, publish_time in written:
            writer.write(topic, data, log_time, publish_time)
    return writer.path, written


def test_mcap_layout(recorded):
    path, written = recorded
    assert os.path.basename(path) == 'bag'
    assert sorted(os.listdir(path)) == ['bag_0.mcap', 'metadata.yaml']
    with open(os.path.join(path, 'bag_0.mcap'), 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {PC2, DIAG, EVENT}
        for name, schema in schemas.items():
            assert schema.encoding == 'ros2msg'
            assert schema.data.decode() == message_definition(name)
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == {'/cloud', '/diagnostics', '/evaluate/_service_event'}
        for channel in channels.values():
            assert channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert re.fullmatch(r'RIHS01_[0-9a-f]{64}', channel.metadata['topic_type_hash'])
        assert channels['/cloud'].metadata['topic_type_hash'] == type_description_hash(PC2)
        qos = yaml.safe_load(channels['/cloud'].metadata['offered_qos_profiles'])
        assert isinstance(qos, list) and len(qos) == 1 and list(qos[0]) == QOS_KEYS
        assert qos[0]['history'] == 'keep_last' and qos[0]['depth'] == 5
        assert qos[0]['reliability'] == 'best_effort' and qos[0]['durability'] == 'volatile'
        assert qos[0]['deadline'] == {'sec': 0, 'nsec': 0}
        counts = {summary.channels[i].topic: n
                  for i, n in summary.statistics.channel_message_counts.items()}
        assert counts == {'/cloud': 5, '/diagnostics': 7, '/evaluate/_service_event': 2}
        records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
        assert len(records) == 1 and list(records[0].metadata) == ['serialized_metadata']
        serialized = yaml.safe_load(records[0].metadata['serialized_metadata'])
        messages = [(c.topic, m.log_time, m.publish_time, m.data)
                    for _, c, m in reader.iter_messages(log_time_order=True)]
    expected = sorted((t, lt, pt, data) for t, _, data, lt, pt in written)
    assert sorted(messages) == expected
    with open(os.path.join(path, 'metadata.yaml')) as stream:
        assert serialized == yaml.safe_load(stream)['rosbag2_bagfile_information']


def test_schema_texts():
    cloud = sections(message_definition(PC2))
    share = Path(recording._share_dir('sensor_msgs'))  # ament index, else sys.prefix
    assert cloud[0][1] == (share / 'msg' / 'PointCloud2.msg').read_text()
    assert [h for h, _ in cloud[1:]] == ['MSG: sensor_msgs/PointField', 'MSG: std_msgs/Header',
                                         'MSG: builtin_interfaces/Time']
    event = sections(message_definition(EVENT))
    assert event[0][1] == ('service_msgs/ServiceEventInfo info\n'
                           'Trigger_Request[<=1] request\n'
                           'Trigger_Response[<=1] response\n')
    assert [h for h, _ in event[1:]] == [
        'MSG: service_msgs/ServiceEventInfo', 'MSG: builtin_interfaces/Time',
        'MSG: std_srvs/Trigger_Request', 'MSG: std_srvs/Trigger_Response']
    assert event[3][1] == '' and event[4][1].startswith('bool success')
    with pytest.raises(ValueError):
        message_definition('sensor_msgs/PointCloud2')
    assert type_description_hash('no_such_pkg/msg/Nothing') == ''


_TYPE_IDS = {'int8': 2, 'uint8': 3, 'char': 3, 'int16': 4, 'uint16': 5, 'int32': 6,
             'uint32': 7, 'int64': 8, 'uint64': 9, 'float32': 10, 'float64': 11, 'bool': 15,
             'byte': 16, 'string': 17, 'wstring': 18}


def _full_name(package, name):
    namespace = 'srv' if re.search(r'_(Request|Response|Event)$', name) else 'msg'
    return f'{package}/{namespace}/{name}'


def _type_description(type_name, body, parse_message_string):
    """Describe one schema section the way rosidl_generator_type_description does."""
    package, _, name = type_name.split('/')
    fields = []
    for item in parse_message_string(package, name.replace('_', ''), body).fields:
        kind = item.type
        if kind.is_primitive_type():
            type_id, nested = _TYPE_IDS[kind.type], ''
            string_capacity = kind.string_upper_bound or 0
            if string_capacity:
                type_id = 21 if kind.type == 'string' else 22
        else:
            type_id, nested, string_capacity = 1, _full_name(kind.pkg_name, kind.type), 0
        capacity = 0
        if kind.is_array:
            if kind.is_upper_bound:
                type_id, capacity = type_id + 96, kind.array_size
            elif kind.array_size:
                type_id, capacity = type_id + 48, kind.array_size
            else:
                type_id += 144
        fields.append({'name': item.name,
                       'type': {'type_id': type_id, 'capacity': capacity,
                                'string_capacity': string_capacity, 'nested_type_name': nested},
                       'default_value': ''})
    if not fields:  # rosidl gives an empty structure one uint8 member
        fields.append({'name': 'structure_needs_at_least_one_member',
                       'type': {'type_id': 3, 'capacity': 0, 'string_capacity': 0,
                                'nested_type_name': ''}, 'default_value': ''})
    return {'type_name': type_name, 'fields': fields}


@pytest.mark.parametrize('type_name', [PC2, DIAG, EVENT])
def test_schema_text_has_the_installed_type_hash(type_name):
    # Parse every section of the schema text with rosidl's own .msg parser, describe it as
    # rosidl does, and hash: the RIHS01 hash must be the one of share/<pkg>/*/<Type>.json.
    parser = pytest.importorskip('rosidl_adapter.parser')
    hashing = pytest.importorskip('rosidl_generator_type_description')
    parts = sections(message_definition(type_name))
    described = [_type_description(type_name, parts[0][1], parser.parse_message_string)]
    for header, body in parts[1:]:
        package, *_, name = header[len('MSG: '):].split('/')
        described.append(_type_description(_full_name(package, name), body,
                                           parser.parse_message_string))
    document = {'type_description': described[0],
                'referenced_type_descriptions': sorted(described[1:],
                                                       key=lambda d: d['type_name'])}
    assert hashing.calculate_type_hash(document) == type_description_hash(type_name)


def test_independent_decoder(recorded):
    path, written = recorded
    mcap_file = os.path.join(path, 'bag_0.mcap')
    decoded = {(topic, log_time): msg for topic, log_time, msg in decoded_messages(
        mcap_file, topics=['/cloud', '/diagnostics'])}
    events = []
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream)
        factory = DecoderFactory()
        for schema, channel, message in reader.iter_messages(topics=['/evaluate/_service_event']):
            # mcap-ros2-support 0.6 rejects message names ending in _Event (its vendored
            # rosidl_adapter name check): decode the unchanged text under another name.
            alias = Schema(id=schema.id, name='std_srvs/srv/TriggerEvent',
                           encoding=schema.encoding, data=schema.data)
            events.append(factory.decoder_for(channel.message_encoding, alias)(message.data))
    assert len(decoded) == 12 and len(events) == 2
    for topic, msg, _, log_time, _ in written:
        if topic == '/cloud':
            got = decoded[(topic, log_time)]
            assert (got.header.stamp.sec, got.header.frame_id) == (msg.header.stamp.sec,
                                                                   msg.header.frame_id)
            assert (got.width, got.point_step, got.is_dense) == (msg.width, 16, True)
            assert [f.name for f in got.fields] == ['x', 'y', 'z', 'intensity']
            assert bytes(got.data) == bytes(msg.data)
        elif topic == '/diagnostics':
            got = decoded[(topic, log_time)]
            assert [(s.level, s.name, s.message, s.hardware_id, s.values[0].value)
                    for s in got.status] == [
                (ord(s.level), s.name, s.message, s.hardware_id, s.values[0].value)
                for s in msg.status]
    request, response = events
    assert request.info.event_type == 1 and request.info.sequence_number == 5
    assert list(request.info.client_gid) == list(range(1, 17))
    assert len(request.request) == 1 and request.response == []
    assert response.info.stamp.nanosec == 99 and response.request == []
    assert response.response[0].success is True
    assert response.response[0].message == '3 grasps, 2 force closure'


def test_metadata_yaml(recorded):
    path, written = recorded
    with open(os.path.join(path, 'metadata.yaml')) as stream:
        document = yaml.safe_load(stream)
    assert list(document) == ['rosbag2_bagfile_information']
    info = document['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy' and info['custom_data'] is None
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    times = [log_time for _, _, _, log_time, _ in written]
    assert info['starting_time'] == {'nanoseconds_since_epoch': min(times)}
    assert info['duration'] == {'nanoseconds': max(times) - min(times)}
    assert info['message_count'] == len(written) == 14
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in topics.items()} == {
        '/cloud': 5, '/diagnostics': 7, '/evaluate/_service_event': 2}
    event = topics['/evaluate/_service_event']['topic_metadata']
    assert event['type'] == EVENT and event['serialization_format'] == 'cdr'
    assert event['type_description_hash'] == type_description_hash(EVENT)
    assert isinstance(event['offered_qos_profiles'], str)  # rosbag2 stores the YAML as text
    assert list(yaml.safe_load(event['offered_qos_profiles'])[0]) == QOS_KEYS
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['files'] == [{'path': 'bag_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': min(times)},
                              'duration': {'nanoseconds': max(times) - min(times)},
                              'message_count': 14}]
    summary = bag_info(path)
    assert summary.closed and summary.message_count == 14
    assert summary.duration_ns == max(times) - min(times)
    assert {t.name: (t.type_name, t.message_count) for t in summary.topics} == {
        '/cloud': (PC2, 5), '/diagnostics': (DIAG, 7), '/evaluate/_service_event': (EVENT, 2)}
    assert summary.size_bytes == os.path.getsize(os.path.join(path, 'bag_0.mcap'))
    assert 'Trigger_Event' in summary.to_text() and summary.to_dict()['message_count'] == 14


def test_fresh_name_is_chosen(tmp_path):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run' / 'keep.txt').write_text('mine')
    paths = []
    for _ in range(2):
        with BagWriter(tmp_path / 'run', flush_interval_s=0) as writer:
            writer.add_topic('/diagnostics', DIAG)
            writer.write('/diagnostics', serialize_message(diagnostics(0)), T0)
        paths.append(writer.path)
    assert paths == [str(tmp_path / 'run_1'), str(tmp_path / 'run_2')]
    assert os.listdir(tmp_path / 'run') == ['keep.txt']
    assert sorted(os.listdir(paths[0])) == ['metadata.yaml', 'run_1_0.mcap']


def test_split_bag_reads_back_whole_and_in_order(tmp_path):
    clouds = [serialize_message(point_cloud(i)) for i in range(30)]
    with BagWriter(tmp_path / 'split', split_bytes=100_000, chunk_size=40_000) as writer:
        writer.add_topic('/cloud', PC2)
        writer.add_topic('/diagnostics', DIAG)
        for i, data in enumerate(clouds):
            writer.write('/cloud', data, T0 + 10 * i, T0 + 10 * i - 1)
            writer.write('/diagnostics', serialize_message(diagnostics(i)), T0 + 10 * i + 5)
    names = sorted(os.listdir(writer.path))
    mcaps = [f'split_{k}.mcap' for k in range(len(names) - 1)]
    assert len(mcaps) >= 4 and names == sorted(mcaps + ['metadata.yaml'])
    with open(os.path.join(writer.path, 'metadata.yaml')) as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert info['relative_file_paths'] == mcaps
    assert [f['path'] for f in info['files']] == mcaps
    assert sum(f['message_count'] for f in info['files']) == info['message_count'] == 60
    for item in info['files']:
        with open(os.path.join(writer.path, item['path']), 'rb') as stream:
            reader = make_reader(stream)
            assert reader.get_summary().statistics.message_count == item['message_count']
            assert len({s.name for s in reader.get_summary().schemas.values()}) == 2
            assert any(m.name == 'rosbag2' for m in reader.iter_metadata())
        assert os.path.getsize(os.path.join(writer.path, item['path'])) < 100_000 + 2 * 40_000
    messages = list(read_bag(writer.path))
    assert [m.log_time_ns for m in messages] == sorted(m.log_time_ns for m in messages)
    assert [m.data for m in messages if m.topic == '/cloud'] == clouds
    assert len(messages) == 60 and messages[0].publish_time_ns == T0 - 1
    only = [m.topic for m in read_bag(writer.path, topics=['/diagnostics'])]
    assert only == ['/diagnostics'] * 30
    assert bag_info(writer.path).message_count == 60


CHILD = textwrap.dedent("""\
    import os, sys, time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.serialization import serialize_message
    from grasp_quality.bag.recording import BagWriter
    writer = BagWriter(sys.argv[1])
    writer.add_topic('/stream', 'diagnostic_msgs/msg/DiagnosticArray')
    side = os.open(sys.argv[2], os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    os.write(side, ('path ' + writer.path + '\\n').encode())
    index = 0
    while True:
        msg = DiagnosticArray()
        msg.header.stamp.sec = index
        msg.status = [DiagnosticStatus(name='s%d' % k, message='x' * 40) for k in range(4)]
        now = time.time_ns()
        writer.write('/stream', serialize_message(msg), now, now)
        os.write(side, ('%d %d\\n' % (index, time.time_ns())).encode())  # after write()
        index += 1
        time.sleep(0.002)
    """)


def test_sigkill_durability_and_recovery(tmp_path):
    script, side = tmp_path / 'child.py', tmp_path / 'side.txt'
    script.write_text(CHILD)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO_ROOT)] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    child = subprocess.Popen([sys.executable, str(script), str(tmp_path / 'live'), str(side)],
                             env=env)
    try:
        deadline = time.monotonic() + 30
        while not side.exists() or side.read_text().count('\n') < 20:
            assert child.poll() is None, 'the writer process died'
            assert time.monotonic() < deadline, 'the writer process did not start'
            time.sleep(0.01)
        time.sleep(2.0)
        killed_at = time.time_ns()
        child.send_signal(signal.SIGKILL)
    finally:
        child.kill()
        child.wait()
    lines = side.read_text().split('\n')
    path = lines[0].split(' ', 1)[1]
    written = dict(tuple(map(int, line.split())) for line in lines[1:-1])  # complete lines
    mcap_file = os.path.join(path, 'live_0.mcap')
    assert has_no_footer_or_fails(mcap_file)
    assert not os.path.exists(os.path.join(path, 'metadata.yaml'))
    with pytest.raises(BagNotClosedError):
        next(read_bag(path))
    info = bag_info(path)
    assert not info.closed and not info.files[0].closed and info.message_count > 0

    report = recover(path)
    assert not report.already_closed and report.metadata_written
    assert report.files[0].rewritten and not report.files[0].was_closed
    kept = report.files[0].messages_kept
    assert sorted(os.listdir(path)) == ['live_0.mcap', 'metadata.yaml']  # .orig removed

    with open(mcap_file, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.message_count == kept
    indices = [msg.header.stamp.sec for _, _, msg in decoded_messages(mcap_file)]
    assert indices == list(range(kept))  # a prefix of the stream, nothing out of order
    must_survive = [i for i, at in written.items() if at < killed_at - 1_000_000_000]
    assert must_survive and max(must_survive) < kept
    lost = [at for i, at in written.items() if i >= kept]
    window_s = (killed_at - min(lost)) / 1e9 if lost else 0.0
    print(f'SIGKILL: {len(written)} written, {kept} recovered, {len(lost)} lost, '
          f'oldest lost message written {window_s:.3f} s before the kill')
    with open(os.path.join(path, 'metadata.yaml')) as stream:
        metadata = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert metadata['message_count'] == kept and metadata['files'][0]['message_count'] == kept
    assert [m.topic for m in read_bag(path)] == ['/stream'] * kept

    before = digest(path)
    again = recover(path)
    assert again.already_closed and again.message_count == kept
    assert digest(path) == before


def test_recover_leaves_a_closed_bag_alone(recorded):
    path, _ = recorded
    before = digest(path)
    mtimes = {p: os.stat(os.path.join(path, p)).st_mtime_ns for p in os.listdir(path)}
    report = recover(path)
    assert report.already_closed and not report.metadata_written
    assert report.message_count == 14 and 'nothing changed' in report.to_text()
    assert digest(path) == before
    assert {p: os.stat(os.path.join(path, p)).st_mtime_ns for p in os.listdir(path)} == mtimes


def test_recover_truncated_file_and_interrupted_recovery(tmp_path):
    with BagWriter(tmp_path / 'cut', chunk_size=20_000) as writer:
        writer.add_topic('/cloud', PC2)
        writer.add_topic('/idle', DIAG)  # declared, never written: kept by recover()
        for i in range(30):
            writer.write('/cloud', serialize_message(point_cloud(i)), T0 + i)
    path, mcap_file = writer.path, writer.files[0]
    os.remove(os.path.join(path, 'metadata.yaml'))
    data = Path(mcap_file).read_bytes()
    # An interrupted earlier recovery: the original set aside, a partial new file.
    Path(mcap_file + '.orig').write_bytes(data[:len(data) // 2 + 100])
    Path(mcap_file).write_bytes(b'garbage')
    report = recover(path)
    kept = report.files[0].messages_kept
    assert report.files[0].rewritten and 0 < kept < 30 and 'truncated' in report.files[0].note
    assert sorted(os.listdir(path)) == ['cut_0.mcap', 'metadata.yaml']
    messages = list(read_bag(path))
    assert [m.log_time_ns for m in messages] == [T0 + i for i in range(kept)]
    info = bag_info(path)
    assert info.closed and info.message_count == kept
    assert {t.name: t.message_count for t in info.topics} == {'/cloud': kept, '/idle': 0}


class _SlowWriter:
    """Accept messages slowly, as a stalled disk would."""

    path = 'slow'

    def __init__(self, delay_s=0.02, fail=None):
        self.delay_s, self.fail = delay_s, fail
        self.messages, self.closed = [], False

    def write(self, topic, data, log_time_ns, publish_time_ns):
        time.sleep(self.delay_s)
        if self.fail is not None:
            raise self.fail
        self.messages.append((topic, data, log_time_ns, publish_time_ns))

    def close(self):
        self.closed = True


def test_background_recorder_drops_and_counts_on_overflow():
    stub, drops = _SlowWriter(), []
    recorder = BackgroundRecorder(stub, max_queue=4, on_drop=lambda t, n: drops.append((t, n)))
    durations, accepted = [], []
    for i in range(60):
        start = time.perf_counter()
        if recorder.record('/result', b'%d' % i, i):
            accepted.append(i)
        durations.append(time.perf_counter() - start)
    # Waiting for the writer would take >= 50 x 20 ms; dropping takes microseconds.
    assert sum(durations) < 0.25
    assert recorder.dropped == 60 - len(accepted) == len(drops) and len(accepted) <= 10
    assert drops == [('/result', n) for n in range(1, recorder.dropped + 1)]
    assert recorder.state == 'recording'
    assert recorder.close(timeout=5)
    assert stub.closed and [m[2] for m in stub.messages] == accepted
    assert recorder.state == 'closed' and recorder.written == len(accepted)
    assert not recorder.record('/result', b'late', 99) and recorder.dropped == len(drops)


def test_background_recorder_survives_a_write_error():
    stub = _SlowWriter(delay_s=0, fail=OSError(errno.ENOSPC, 'No space left on device'))
    drops = []
    recorder = BackgroundRecorder(stub, max_queue=100, on_drop=lambda t, n: drops.append(n))
    assert recorder.record('/result', b'x', 1)
    deadline = time.monotonic() + 5
    while not recorder.state.startswith('error') and time.monotonic() < deadline:
        time.sleep(0.001)
    assert recorder.state.startswith('error: OSError') and 'No space left' in recorder.state
    for i in range(10):
        assert recorder.record('/result', b'x', i) is False  # no exception, counted
    assert recorder.dropped == 11 == len(drops)
    assert recorder.close(timeout=5) is False and stub.closed
    assert recorder.state.startswith('error: ')


def test_background_recorder_with_bag_writer(tmp_path):
    writer = BagWriter(tmp_path / 'bg')
    recorder = BackgroundRecorder(writer, max_queue=10_000)
    recorder.add_topic('/diagnostics', DIAG)
    payloads = [serialize_message(diagnostics(i)) for i in range(200)]
    threads = [threading.Thread(target=lambda k=k: [
        recorder.record('/diagnostics', payloads[i], T0 + i, T0 + i - 1)
        for i in range(k, 200, 4)]) for k in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert recorder.close(timeout=10) and recorder.state == 'closed'
    assert recorder.dropped == 0 and recorder.written == 200 and writer.closed
    messages = list(read_bag(writer.path))
    assert [m.data for m in messages] == payloads
    assert [m.publish_time_ns for m in messages] == [T0 + i - 1 for i in range(200)]
