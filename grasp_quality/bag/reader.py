"""
Read a bag back: :func:`read_bag` (its messages) and :func:`bag_info` (its summary).

A bag's files are those its metadata.yaml lists, else the directory's ``*.mcap`` files in
natural order.  :func:`read_bag` reads only closed files (a seeking reader needs the summary
and indexes); :func:`bag_info` also scans a file that was never closed for its complete
messages, which is what ``recover`` would keep.
"""

from dataclasses import dataclass
import heapq
import os
import time
from typing import Any, Dict, Iterable, Iterator, List, NamedTuple, Optional, Tuple

from mcap.reader import make_reader, NonSeekingReader
import yaml

from .errors import BagNotClosedError
from .format import is_closed, MESSAGE_ENCODING, METADATA_KEY, METADATA_RECORD, natural_key
from .metadata import (FileStats, load_metadata_yaml, merge_topics, METADATA_FILE,
                       topic_from_channel, TopicStats)

__all__ = ['BagInfo', 'BagMessage', 'FileInfo', 'TopicInfo', 'bag_info', 'closed_file_stats',
           'describe_error', 'read_bag']


class BagMessage(NamedTuple):
    """One message read back from a bag."""

    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass
class TopicInfo:
    """A topic of a bag, with its message count."""

    name: str
    type_name: str
    message_count: int
    serialization_format: str = MESSAGE_ENCODING
    offered_qos_profiles: str = ''
    type_hash: str = ''


@dataclass
class FileInfo:
    """One ``.mcap`` file of a bag."""

    path: str
    size_bytes: int
    message_count: int
    start_ns: Optional[int]
    end_ns: Optional[int]
    closed: bool


@dataclass
class BagInfo:
    """What ``grasp-quality bag info`` shows about a bag."""

    path: str
    files: List[FileInfo]
    topics: List[TopicInfo]
    message_count: int
    start_ns: Optional[int]
    end_ns: Optional[int]
    size_bytes: int
    closed: bool
    has_metadata_yaml: bool
    ros_distro: str = ''

    @property
    def duration_ns(self) -> int:
        """Log time from the first to the last message (ns); 0 for an empty bag."""
        if self.start_ns is None or self.end_ns is None:
            return 0
        return self.end_ns - self.start_ns

    def to_dict(self) -> Dict[str, Any]:
        """Return the information as plain data (for ``--json``)."""
        return {
            'path': self.path, 'closed': self.closed, 'size_bytes': self.size_bytes,
            'message_count': self.message_count, 'start_ns': self.start_ns,
            'end_ns': self.end_ns, 'duration_ns': self.duration_ns,
            'has_metadata_yaml': self.has_metadata_yaml, 'ros_distro': self.ros_distro,
            'files': [vars(f).copy() for f in self.files],
            'topics': [vars(t).copy() for t in self.topics],
        }

    def to_text(self) -> str:
        """Render the information like ``ros2 bag info`` does."""
        def stamp(ns: Optional[int]) -> str:
            if ns is None:
                return '-'
            seconds, rest = divmod(ns, 1_000_000_000)
            return (time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(seconds))
                    + f'.{rest:09d} ({seconds}.{rest:09d})')

        lines = [
            f'Bag:              {self.path}',
            f'Files:            {", ".join(os.path.basename(f.path) for f in self.files)}',
            f'Bag size:         {self.size_bytes / 2**20:.3f} MiB ({self.size_bytes} bytes)',
            'Storage id:       mcap',
            f'ROS distro:       {self.ros_distro or "-"}',
            f'Duration:         {self.duration_ns // 1_000_000_000}.'
            f'{self.duration_ns % 1_000_000_000:09d} s',
            f'Start:            {stamp(self.start_ns)}',
            f'End:              {stamp(self.end_ns)}',
            f'Messages:         {self.message_count}',
        ]
        width = max((len(t.name) for t in self.topics), default=0)
        for index, topic in enumerate(self.topics):
            label = 'Topic information: ' if index == 0 else ' ' * 19
            lines.append(f'{label}Topic: {topic.name:<{width}} | Type: {topic.type_name} | '
                         f'Count: {topic.message_count} | '
                         f'Serialization Format: {topic.serialization_format}')
        if not self.closed:
            unclosed = [os.path.basename(f.path) for f in self.files if not f.closed]
            lines.append(f'NOT CLOSED:       {", ".join(unclosed) or METADATA_FILE} '
                         f'(run: grasp-quality bag recover {self.path})')
        return '\n'.join(lines)


def _bag_files(directory: str) -> List[str]:
    """List the bag's ``.mcap`` files: metadata.yaml's list, else the directory's, in order."""
    if not os.path.isdir(directory):
        raise FileNotFoundError(f'no bag directory {directory}')
    metadata = load_metadata_yaml(directory)
    if metadata is not None and metadata.get('relative_file_paths'):
        return [os.path.join(directory, p) for p in metadata['relative_file_paths']]
    names = [n for n in os.listdir(directory) if n.endswith('.mcap')]
    return [os.path.join(directory, n) for n in sorted(names, key=natural_key)]


def _require_closed(path: str) -> None:
    if not is_closed(path):
        raise BagNotClosedError(f'{path} was never closed (no footer or summary); '
                                f'run recover() (grasp-quality bag recover) first')


def _iter_file(path: str, topics: Optional[frozenset]) -> Iterator[BagMessage]:
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(
                topics=list(topics) if topics is not None else None, log_time_order=True):
            yield BagMessage(channel.topic, schema.name if schema is not None else '',
                             bytes(message.data), message.log_time, message.publish_time)


def read_bag(directory: Any, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
    """
    Iterate the messages of a bag in log-time order, across all its files.

    Parameters
    ----------
    directory : str or os.PathLike
        The bag directory.  Its files are those of metadata.yaml, or else the directory's
        ``*.mcap`` files in natural order.
    topics : iterable of str, optional
        Only these topics (default: all).

    Yields
    ------
    BagMessage
        ``(topic, type_name, data, log_time_ns, publish_time_ns)``.

    Raises
    ------
    BagNotClosedError
        If a file was never closed (run :func:`.recovery.recover` first).
    FileNotFoundError
        If the directory does not exist.

    """
    directory = os.fspath(directory)
    paths = _bag_files(directory)
    for path in paths:
        _require_closed(path)
    wanted = frozenset(topics) if topics is not None else None
    yield from heapq.merge(*(_iter_file(p, wanted) for p in paths),
                           key=lambda m: m.log_time_ns)


def closed_file_stats(path: str) -> Tuple[FileStats, List[TopicStats], Dict[str, str]]:
    """Read per-topic counts and times of a closed file from its summary."""
    stats = FileStats(os.path.basename(path))
    topics: List[TopicStats] = []
    record: Dict[str, str] = {}
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        statistics = summary.statistics if summary is not None else None
        for channel_id, channel in sorted(summary.channels.items() if summary else ()):
            schema = summary.schemas.get(channel.schema_id)
            topics.append(topic_from_channel(channel, schema))
            count = statistics.channel_message_counts.get(channel_id, 0) if statistics else 0
            stats.counts[channel.topic] = stats.counts.get(channel.topic, 0) + count
        if statistics is not None and statistics.message_count:
            stats.message_count = statistics.message_count
            stats.start_ns = statistics.message_start_time
            stats.end_ns = statistics.message_end_time
        elif statistics is None:  # no statistics record: count the messages
            stats.counts.clear()
            seen = {t.name for t in topics}
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.topic not in seen:
                    seen.add(channel.topic)
                    topics.append(topic_from_channel(channel, schema))
                stats.add(channel.topic, message.log_time)
        for metadata in reader.iter_metadata():
            if metadata.name == METADATA_RECORD:
                record = dict(metadata.metadata)
    return stats, topics, record


def _scan_file_stats(path: str) -> Tuple[FileStats, List[TopicStats], str]:
    """Count the complete messages of an unclosed file (non-seeking scan, stops at damage)."""
    stats = FileStats(os.path.basename(path))
    topics: Dict[int, TopicStats] = {}
    problem = ''
    try:
        with open(path, 'rb') as stream:
            reader = NonSeekingReader(stream, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.id not in topics:
                    topics[channel.id] = topic_from_channel(channel, schema)
                stats.add(channel.topic, message.log_time)
    except Exception as error:  # noqa: B902 - truncation shows up as several exception types
        problem = describe_error(error)
    return stats, list(topics.values()), problem


def describe_error(error: BaseException) -> str:
    """Name an exception that ended a scan (an empty EndOfFile means a truncated record)."""
    text = str(error)
    if not text and type(error).__name__ == 'EndOfFile':
        text = 'truncated record at the end of the file'
    return f'{type(error).__name__}: {text}' if text else type(error).__name__


def bag_info(directory: Any) -> BagInfo:
    """
    Summarise a bag: files, topics, types, message counts, time span, size.

    Closed files are described from their MCAP summaries; a file that was never closed is
    scanned for its complete messages and reported ``closed=False`` (what
    :func:`.recovery.recover` would keep).

    Parameters
    ----------
    directory : str or os.PathLike
        The bag directory.

    Returns
    -------
    BagInfo
        The summary; ``closed`` is False if a file or metadata.yaml needs
        :func:`.recovery.recover`.

    """
    directory = os.path.abspath(os.fspath(directory))
    paths = _bag_files(directory)
    metadata = load_metadata_yaml(directory)
    files: List[FileInfo] = []
    topics: Dict[str, TopicStats] = {}
    counts: Dict[str, int] = {}
    ros_distro = str(metadata.get('ros_distro', '')) if metadata else ''
    for path in paths:
        closed = os.path.isfile(path) and is_closed(path)
        if closed:
            stats, file_topics, record = closed_file_stats(path)
            if not ros_distro and record.get(METADATA_KEY):
                try:
                    ros_distro = str(yaml.safe_load(record[METADATA_KEY]).get('ros_distro', ''))
                except (yaml.YAMLError, AttributeError):
                    pass
        elif os.path.isfile(path):
            stats, file_topics, _ = _scan_file_stats(path)
        else:
            stats, file_topics = FileStats(os.path.basename(path)), []
        merge_topics(topics, file_topics)
        for topic, count in stats.counts.items():
            counts[topic] = counts.get(topic, 0) + count
        size = os.path.getsize(path) if os.path.isfile(path) else 0
        files.append(FileInfo(path, size, stats.message_count, stats.start_ns, stats.end_ns,
                              closed))
    starts = [f.start_ns for f in files if f.start_ns is not None]
    ends = [f.end_ns for f in files if f.end_ns is not None]
    return BagInfo(
        path=directory, files=files,
        topics=[TopicInfo(t.name, t.type_name, counts.get(t.name, 0), t.serialization_format,
                          t.qos, t.type_hash) for t in topics.values()],
        message_count=sum(f.message_count for f in files),
        start_ns=min(starts) if starts else None, end_ns=max(ends) if ends else None,
        size_bytes=sum(f.size_bytes for f in files),
        closed=metadata is not None and all(f.closed for f in files),
        has_metadata_yaml=metadata is not None, ros_distro=ros_distro)
