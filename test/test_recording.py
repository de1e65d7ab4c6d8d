"""Test the bag writer and reader: MCAP layout, schemas and type hashes, metadata, splits."""

import os
from pathlib import Path
import re

from bag_samples import (decoded_messages, DIAG, diagnostics, EVENT, PC2, point_cloud,
                         QOS_KEYS, sections, T0, write_sample_bag)
from grasp_quality.bag import (bag_info, BagWriter, message_definition, read_bag,
                               type_description_hash)
from grasp_quality.bag.schemas import share_dir
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import serialize_message
import yaml


@pytest.fixture
def recorded(tmp_path):
    """Write a small bag: PointCloud2, DiagnosticArray and Trigger_Event messages."""
    return write_sample_bag(tmp_path / 'bag')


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
    share = Path(share_dir('sensor_msgs'))  # ament index, else sys.prefix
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
