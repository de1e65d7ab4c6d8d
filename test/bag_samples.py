"""Sample messages and bags for the bag storage tests, and the checks they share."""

import array
import hashlib
import os
from pathlib import Path

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_quality.bag import BagWriter
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from std_srvs.srv import Trigger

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


def write_sample_bag(directory, extra_topics=()):
    """
    Write a small bag: PointCloud2, DiagnosticArray and Trigger_Event messages.

    ``extra_topics`` adds ``(topic, type_name, messages)`` after those.  Return the bag's
    path and the written ``(topic, message, data, log_time, publish_time)`` tuples.
    """
    clouds = [point_cloud(i) for i in range(5)]
    diags = [diagnostics(i) for i in range(7)]
    events = trigger_events()
    best_effort = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    with BagWriter(directory) as writer:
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
        for topic, type_name, messages in extra_topics:
            writer.add_topic(topic, type_name)
            written += [(topic, m, T0 + 2000 + k, T0 + 1990 + k) for k, m in enumerate(messages)]
        # serialize_message() leaves padding bytes undefined: keep the bytes written.
        written = [(topic, msg, serialize_message(msg), log_time, publish_time)
                   for topic, msg, log_time, publish_time in written]
        for topic, _, data, log_time, publish_time in written:
            writer.write(topic, data, log_time, publish_time)
    return writer.path, written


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
    """Map each file name of a directory to the SHA-256 of its content."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(directory).iterdir()) if p.is_file()}


def unclose(bag, keep=0.8):
    """
    Make a closed bag look like one whose writer was killed.

    metadata.yaml goes, and each ``.mcap`` file loses its end (summary, footer and the
    ``rosbag2`` record) and keeps the fraction ``keep`` of its bytes.
    """
    os.remove(os.path.join(bag, 'metadata.yaml'))
    for path in sorted(Path(bag).glob('*.mcap')):
        data = path.read_bytes()
        path.write_bytes(data[:int(len(data) * keep)])
