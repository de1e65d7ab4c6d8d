"""Read a bag this package wrote with rosbags, the pure-Python bag library: every topic."""

from pathlib import Path

from bag_samples import DIAG, diagnostics, EVENT, PC2, point_cloud, T0, trigger_events
from grasp_quality.bag import bag_info, BagWriter, type_description_hash
from grasp_quality.service.answer import ANSWER_FIELDS
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype
from rosbags.rosbag2 import Reader
from rosbags.serde import SerdeError
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

STRING = 'std_msgs/msg/String'
SERVICE_EVENTS = '/grasp_quality/evaluate/_service_event'
_SRV_PARTS = ('_Request', '_Response', '_Event')


def _srv_name(name):
    package, *_, base = name.split('/')
    return f'{package}/srv/{base}' if base.endswith(_SRV_PARTS) else name


def _srv_names(node):
    """Rename the nested type names of a rosbags field description (see service_types)."""
    if isinstance(node, tuple) and len(node) == 2 and node[0] == Nodetype.NAME:
        return (Nodetype.NAME, _srv_name(node[1]))
    if isinstance(node, tuple):
        return tuple(_srv_names(item) for item in node)
    return node


def service_types(typestore, connection):
    """
    Register the types of a service event topic in a rosbags type store.

    The Jazzy type store has no service types, and rosbags' ``.msg`` parser files the
    types of a service event schema under ``<pkg>/srv/msg/<Srv>_Event`` and
    ``<pkg>/msg/<Srv>_Request``: parse the bag's own schema text and file its types under
    ``<pkg>/srv/`` again.  Types the store already has are kept.
    """
    parsed = get_types_from_msg(connection.msgdef.data, connection.msgtype)
    types = {_srv_name(name): (constants, [(field, _srv_names(description))
                                           for field, description in fields])
             for name, (constants, fields) in parsed.items()}
    typestore.register({name: definition for name, definition in types.items()
                        if name not in typestore.fielddefs})


def _write(directory, with_events=True):
    statuses = [String(data=f'status {k}: ok') for k in range(3)]
    written = {'/cloud': [point_cloud(k, points=50) for k in range(4)],
               '/diagnostics': [diagnostics(k) for k in range(5)],
               '/grasp_quality/status': statuses}
    if with_events:
        written[SERVICE_EVENTS] = trigger_events()
    types = {'/cloud': PC2, '/diagnostics': DIAG, '/grasp_quality/status': STRING,
             SERVICE_EVENTS: EVENT}
    with BagWriter(directory) as writer:
        stamp = T0
        for topic, messages in written.items():
            writer.add_topic(topic, types[topic])
            for msg in messages:
                stamp += 10
                writer.write(topic, serialize_message(msg), stamp, stamp - 3)
    return Path(writer.path), written, types


def _check(topic, got, sent):
    """Compare a message rosbags decoded with the rclpy message that was written."""
    if topic == '/cloud':
        assert (got.header.stamp.sec, got.header.stamp.nanosec, got.header.frame_id) == (
            sent.header.stamp.sec, 7, sent.header.frame_id)
        assert (got.height, got.width, got.point_step, got.row_step, got.is_dense) == (
            1, 50, 16, 800, True)
        assert [(f.name, f.offset, f.datatype, f.count) for f in got.fields] == [
            (f.name, f.offset, f.datatype, f.count) for f in sent.fields]
        assert bytes(got.data) == bytes(sent.data)
    elif topic == '/diagnostics':
        assert got.header.stamp.sec == sent.header.stamp.sec
        assert [(s.level, s.name, s.message, s.hardware_id,
                 [(v.key, v.value) for v in s.values]) for s in got.status] == [
            (ord(s.level), s.name, s.message, s.hardware_id,
             [(v.key, v.value) for v in s.values]) for s in sent.status]
    elif topic == '/grasp_quality/status':
        assert got.data == sent.data
    else:
        assert (got.info.event_type, got.info.sequence_number) == (
            sent.info.event_type, sent.info.sequence_number)
        assert (got.info.stamp.sec, got.info.stamp.nanosec) == (
            sent.info.stamp.sec, sent.info.stamp.nanosec)
        assert list(got.info.client_gid) == list(sent.info.client_gid) == list(range(1, 17))
        assert len(got.request) == len(sent.request)
        assert [(r.success, r.message) for r in got.response] == [
            (r.success, r.message) for r in sent.response]


def test_rosbags_reader_decodes_every_topic(tmp_path):
    path, written, types = _write(tmp_path / 'bag')
    typestore = get_typestore(Stores.ROS2_JAZZY)
    decoded = {topic: [] for topic in written}
    with Reader(path) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in connections.items()} == types
        assert reader.message_count == sum(len(m) for m in written.values())
        events = connections[SERVICE_EVENTS]
        assert events.msgtype not in typestore.fielddefs  # why the recipe registers it
        service_types(typestore, events)
        for connection in connections.values():
            assert connection.ext.serialization_format == 'cdr'
            assert connection.ext.offered_qos_profiles[0].depth == 10
            assert connection.digest == type_description_hash(connection.msgtype)
            if connection is not events:
                # The hash rosbags computes from its own definitions is the one recorded.
                assert typestore.hash_rihs01(connection.msgtype) == connection.digest
        # rosbags hashes a char field as IDL char (type id 13), rosidl as uint8 (3): its
        # hash of ServiceEventInfo, hence of every service event, is not ROS 2's.  The
        # request and response types parsed from the bag's schema text hash right.
        for part in ('std_srvs/srv/Trigger_Request', 'std_srvs/srv/Trigger_Response'):
            assert typestore.hash_rihs01(part) == type_description_hash(part)
        previous = 0
        for connection, log_time, raw in reader.messages():
            assert log_time > previous
            previous = log_time
            decoded[connection.topic].append(typestore.deserialize_cdr(raw, connection.msgtype))
    for topic, messages in written.items():
        assert len(decoded[topic]) == len(messages)
        for got, sent in zip(decoded[topic], messages):
            _check(topic, got, sent)
    request, response = decoded[SERVICE_EVENTS]
    assert request.info.event_type == 1 and request.response == []
    assert response.info.event_type == 2 and response.response[0].success is True


def test_rosbags_anyreader_reads_a_bag_without_service_events(tmp_path):
    path, written, _ = _write(tmp_path / 'bag', with_events=False)
    decoded = {topic: [] for topic in written}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection, _, raw in reader.messages():
            decoded[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    for topic, messages in written.items():
        assert len(decoded[topic]) == len(messages)
        for got, sent in zip(decoded[topic], messages):
            _check(topic, got, sent)


def test_rosbags_reads_every_topic_of_a_bag_a_live_node_recorded():
    """The regression bag, recorded by a node with rcl's own service events, read whole."""
    bag = Path(__file__).parent / 'data' / 'regression_bag'
    typestore = get_typestore(Stores.ROS2_JAZZY)
    counts = {}
    gids = set()
    undecodable = 0
    with Reader(bag) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in connections.items()} == {
            '/grasp_quality/contacts': PC2, '/grasp_quality/result': PC2,
            '/grasp_quality/parameters': STRING, SERVICE_EVENTS: EVENT}
        service_types(typestore, connections[SERVICE_EVENTS])
        for connection, _, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            try:
                msg = typestore.deserialize_cdr(raw, connection.msgtype)
            except SerdeError:
                # The bag holds an undecodable query on purpose: rclpy must refuse it too.
                assert connection.topic == '/grasp_quality/contacts'
                with pytest.raises(Exception):
                    deserialize_message(bytes(raw), PointCloud2)
                undecodable += 1
                continue
            if connection.topic == SERVICE_EVENTS:
                assert msg.info.event_type in (0, 1, 2, 3)
                gids.add(bytes(msg.info.client_gid))
            elif connection.topic == '/grasp_quality/result':
                # What a reader with another decoder sees: every answer field, one row a grasp.
                assert [f.name for f in msg.fields] == [name for name, _, _ in ANSWER_FIELDS]
                assert len(msg.data) == msg.height * msg.row_step
                assert msg.row_step == msg.width * msg.point_step
            elif connection.topic == '/grasp_quality/contacts':
                assert msg.fields is not None
    info = bag_info(bag)
    assert counts == {t.name: t.message_count for t in info.topics}
    assert counts[SERVICE_EVENTS] > 0 and bytes(16) not in gids   # the real requesters' GIDs
    assert undecodable <= 1
