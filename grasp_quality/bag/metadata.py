"""
The bag's metadata document: metadata.yaml (version 9), its loader, ``offered_qos_profiles``.

rosbag2 writes the same document twice: as ``metadata.yaml`` beside the ``.mcap`` files
(under the top-level key ``rosbag2_bagfile_information``) and, without that key, in the
``rosbag2`` metadata record of each file (docs/bag-format.md, "metadata.yaml").  The
emitter writes yaml-cpp's block layout, so the files look like those rosbag2 writes.
"""

from dataclasses import dataclass, field
import json
import os
import re
from typing import Any, Dict, Iterable, List, Optional

from mcap.records import Channel, Schema
import yaml

from .errors import BagError
from ..files.atomic import fsync_directory

__all__ = ['FileStats', 'METADATA_FILE', 'METADATA_VERSION', 'ROS_DISTRO', 'TopicStats',
           'bag_metadata', 'default_qos', 'load_metadata_yaml', 'merge_topics',
           'offered_qos_profiles', 'serialized_metadata', 'stage_metadata_yaml',
           'topic_from_channel', 'write_metadata_yaml']

#: Name of the bag's metadata file.
METADATA_FILE = 'metadata.yaml'
#: ``ros_distro`` written to metadata.yaml.
ROS_DISTRO = 'jazzy'
#: metadata.yaml format version (rosbag2 in Jazzy).
METADATA_VERSION = 9

_TOP_KEY = 'rosbag2_bagfile_information'
_STAGED_SUFFIX = '.tmp'


def _policy_name(policy: Any) -> str:
    """Name a QoS policy the way rosbag2 writes it from metadata version 9 on."""
    name = getattr(policy, 'name', None)
    if name is None:  # a bare integer: rclpy's enums hold the rmw values
        raise TypeError(f'expected an rclpy QoS policy enum, got {policy!r}')
    return name.lower()


def _duration_yaml(duration: Any, indent: str) -> str:
    nanoseconds = int(getattr(duration, 'nanoseconds', duration))
    seconds, rest = divmod(nanoseconds, 1_000_000_000)
    return f'\n{indent}  sec: {seconds}\n{indent}  nsec: {rest}'


def offered_qos_profiles(*profiles: Any) -> str:
    """
    Serialise QoS profiles as rosbag2 writes ``offered_qos_profiles``.

    The text is the YAML list that rosbag2 (metadata version 9) puts in the channel
    metadata and, as a string, in metadata.yaml: keys ``history``, ``depth``,
    ``reliability``, ``durability``, ``deadline``, ``lifespan``, ``liveliness``,
    ``liveliness_lease_duration``, ``avoid_ros_namespace_conventions``; policies by name
    (``keep_last``, ``reliable``, ``volatile``, ``automatic``, ...), durations as
    ``{sec, nsec}``.

    Parameters
    ----------
    *profiles : rclpy.qos.QoSProfile
        The offered profiles (usually one).

    Returns
    -------
    str
        The YAML text, as yaml-cpp's ``YAML::Dump`` writes it (no trailing newline).

    """
    items = []
    for qos in profiles:
        items.append(
            f'- history: {_policy_name(qos.history)}\n'
            f'  depth: {int(qos.depth)}\n'
            f'  reliability: {_policy_name(qos.reliability)}\n'
            f'  durability: {_policy_name(qos.durability)}\n'
            f'  deadline:{_duration_yaml(qos.deadline, "  ")}\n'
            f'  lifespan:{_duration_yaml(qos.lifespan, "  ")}\n'
            f'  liveliness: {_policy_name(qos.liveliness)}\n'
            f'  liveliness_lease_duration:{_duration_yaml(qos.liveliness_lease_duration, "  ")}'
            f'\n  avoid_ros_namespace_conventions: '
            f'{"true" if qos.avoid_ros_namespace_conventions else "false"}')
    return '\n'.join(items)


def default_qos() -> Any:
    """Return the QoS a topic declared without one is recorded with: keep last 10."""
    from rclpy.qos import QoSProfile
    return QoSProfile(depth=10)


_PLAIN = re.compile(r'^[A-Za-z_/][A-Za-z0-9_/.\-]*$')
_YAML_WORDS = frozenset(('y', 'n', 'yes', 'no', 'on', 'off', 'true', 'false', 'null'))


def _scalar(value: Any) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    text = str(value)
    if _PLAIN.match(text) and text.lower() not in _YAML_WORDS:
        return text
    return json.dumps(text)  # a JSON string is a valid YAML double-quoted scalar


def _emit(node: Any, indent: int) -> List[str]:
    """Write YAML in yaml-cpp's block layout (what rosbag2's metadata.yaml looks like)."""
    pad = ' ' * indent
    lines = []
    if isinstance(node, dict):
        for key, value in node.items():
            if isinstance(value, (dict, list)) and value:
                lines.append(f'{pad}{key}:')
                lines.extend(_emit(value, indent + 2))
            else:
                empty = '{}' if isinstance(value, dict) else '[]'
                text = empty if isinstance(value, (dict, list)) else _scalar(value)
                lines.append(f'{pad}{key}: {text}')
    else:
        for item in node:
            if isinstance(item, (dict, list)) and item:
                inner = _emit(item, indent + 2)
                lines.append(f'{pad}- {inner[0][indent + 2:]}')
                lines.extend(inner[1:])
            else:
                lines.append(f'{pad}- {_scalar(item)}')
    return lines


@dataclass
class TopicStats:
    """A topic of a bag as its metadata describes it, with the messages counted so far."""

    name: str
    type_name: str
    serialization_format: str
    qos: str
    type_hash: str
    message_count: int = 0


@dataclass
class FileStats:
    """One ``.mcap`` file of a bag as its metadata describes it."""

    path: str  # relative to the bag directory
    message_count: int = 0
    start_ns: Optional[int] = None
    end_ns: Optional[int] = None
    counts: Dict[str, int] = field(default_factory=dict)  # topic -> messages

    def add(self, topic: str, log_time_ns: int) -> None:
        """Count one message of ``topic`` logged at ``log_time_ns``."""
        self.message_count += 1
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns


def topic_from_channel(channel: Channel, schema: Optional[Schema]) -> TopicStats:
    """Describe the topic of an MCAP channel (no messages counted)."""
    return TopicStats(channel.topic, schema.name if schema is not None else '',
                      channel.message_encoding,
                      channel.metadata.get('offered_qos_profiles', ''),
                      channel.metadata.get('topic_type_hash', ''))


def merge_topics(into: Dict[str, TopicStats], topics: Iterable[TopicStats]) -> None:
    """Add the topics not yet in ``into`` (by name), with their counts at zero."""
    for topic in topics:
        if topic.name not in into:
            into[topic.name] = TopicStats(topic.name, topic.type_name,
                                          topic.serialization_format, topic.qos,
                                          topic.type_hash)


def bag_metadata(files: List[FileStats], topics: List[TopicStats]) -> Dict[str, Any]:
    """Build the rosbag2 ``BagMetadata`` document (version 9) of a bag."""
    starts = [f.start_ns for f in files if f.start_ns is not None]
    ends = [f.end_ns for f in files if f.end_ns is not None]
    start = min(starts) if starts else 0
    totals: Dict[str, int] = {}
    for stats in files:
        for topic, count in stats.counts.items():
            totals[topic] = totals.get(topic, 0) + count
    return {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': (max(ends) - start) if ends else 0},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.message_count for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type_name,
                                'serialization_format': t.serialization_format,
                                'offered_qos_profiles': t.qos,
                                'type_description_hash': t.type_hash},
             'message_count': totals.get(t.name, 0)} for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.path for f in files],
        'files': [
            {'path': f.path,
             'starting_time': {'nanoseconds_since_epoch': f.start_ns or 0},
             'duration': {'nanoseconds': ((f.end_ns - f.start_ns)
                                          if f.start_ns is not None else 0)},
             'message_count': f.message_count} for f in files],
        'custom_data': None,
        'ros_distro': ROS_DISTRO,
    }


def serialized_metadata(metadata: Dict[str, Any]) -> str:
    """Render the document as the ``rosbag2`` record's ``serialized_metadata`` (no top key)."""
    return '\n'.join(_emit(metadata, 0))


def _metadata_yaml(metadata: Dict[str, Any]) -> str:
    return '\n'.join([_TOP_KEY + ':'] + _emit(metadata, 2)) + '\n'


def stage_metadata_yaml(directory: str, metadata: Dict[str, Any]) -> str:
    """
    Write metadata.yaml's content to a temporary file beside it, fsynced; return its path.

    ``os.replace(staged, <directory>/metadata.yaml)`` then puts it in place atomically, so
    a reader sees the old document or the new one, never a partial one.  A failed write
    removes the temporary file before it raises.
    """
    staged = os.path.join(directory, METADATA_FILE + _STAGED_SUFFIX)
    try:
        with open(staged, 'w', encoding='utf-8') as stream:
            stream.write(_metadata_yaml(metadata))
            stream.flush()
            os.fsync(stream.fileno())
    except BaseException:
        _remove_quietly(staged)
        raise
    return staged


def _remove_quietly(path: str) -> None:
    try:
        os.remove(path)
    except OSError:
        pass


def write_metadata_yaml(directory: str, metadata: Dict[str, Any]) -> None:
    """Write metadata.yaml atomically (temporary file, fsync, rename)."""
    os.replace(stage_metadata_yaml(directory, metadata),
               os.path.join(directory, METADATA_FILE))
    fsync_directory(directory)


def load_metadata_yaml(directory: str) -> Optional[Dict[str, Any]]:
    """
    Load a bag's metadata.yaml document (below its top-level key).

    Returns
    -------
    dict or None
        The document, or None when the bag has no metadata.yaml.

    Raises
    ------
    BagError
        If the file has no ``rosbag2_bagfile_information`` mapping.
    yaml.YAMLError
        If the file is not YAML.

    """
    path = os.path.join(directory, METADATA_FILE)
    if not os.path.isfile(path):
        return None
    with open(path, 'r', encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    if not isinstance(document, dict) or not isinstance(document.get(_TOP_KEY), dict):
        raise BagError(f'{path} has no {_TOP_KEY} mapping')
    return document[_TOP_KEY]
