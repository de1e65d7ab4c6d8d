"""
Record rosbag2-compatible MCAP bags, recover them after a crash, read them back.

The storage layer of issue 4: no node code here.  A bag is a directory as ROS 2 Jazzy's
rosbag2 writes it (``../shared/ROSBAG2_MCAP.md``)::

    <dir>/metadata.yaml          version 9, written by close() or by recover()
    <dir>/<name>_0.mcap          name = basename of <dir>; _1, _2, ... when split

Inside each ``.mcap``: profile ``ros2``; one ``ros2msg`` schema per type (see
:func:`message_definition`); one ``cdr`` channel per topic with the channel metadata
``offered_qos_profiles`` (:func:`offered_qos_profiles`) and ``topic_type_hash``
(:func:`type_description_hash`); the messages (exact CDR bytes, ``log_time`` = receive time,
``publish_time`` = send time, in ns); and, written once when the file is closed, the
metadata record ``rosbag2`` whose ``serialized_metadata`` is the metadata.yaml document
without its top-level key.  A file that is never closed has no such record: rosbag2 refuses a
partial one.

Durability (what survives a SIGKILL)
------------------------------------
The ``mcap`` writer builds the open chunk in memory: a killed process loses it, and a chunk
is complete on disk only once the writer finalises it.  :class:`BagWriter` therefore
finalises the open chunk and flushes the file (``mcap.writer.Writer.flush``) at least every
``flush_interval_s`` (0.25 s by default): inline in :meth:`BagWriter.write` when the last
flush is older than that, and from a small background thread when no message arrives.
Chunks are also closed when they pass ``chunk_size`` (768 KiB, the rosbag2 default).  After
a SIGKILL, everything written more than ``flush_interval_s`` (plus the time of one flush,
milliseconds) before the kill is in complete chunks in the operating system's page cache,
hence on disk; a power cut needs ``fsync=True`` for the same promise.  :func:`recover` then
reads the complete chunks with ``mcap.reader.NonSeekingReader`` (chunk CRCs checked), stops
at the first truncated or corrupt record, and rewrites the file into a closed, indexed one.

Service events
--------------
rosidl has no ``.msg`` file for a service event type such as ``std_srvs/srv/Trigger_Event``:
it derives it from the ``.srv`` (``rosidl_parser.definition.Service``)::

    service_msgs/ServiceEventInfo info
    Trigger_Request[<=1] request
    Trigger_Response[<=1] response

:func:`message_definition` writes that text, then its dependencies by the same rules as
for any message, where ``<pkg>/<Srv>_Request`` and ``_Response`` are the two halves of the
``.srv`` file, verbatim.  The result describes exactly the type of the
``share/<pkg>/srv/<Srv>.json`` type description (same RIHS01 hash, checked by the tests)
and decodes with ROS 2 ``.msg`` parsers.  rosbag2 0.26 (Jazzy) instead stores
``SRV: <pkg>/srv/<Srv>`` followed by the raw ``.srv`` text, which ``.msg`` parsers such as
mcap-ros2-support, Foxglove or Lichtblick cannot read (ros2/rosbag2#2365); rosbag2 itself
never reads schema texts when it plays a bag back.

Reading
-------
:func:`read_bag` iterates the messages of all files in log-time order, :func:`bag_info`
summarises a bag (``grasp-quality bag info``), :func:`recover` closes a bag whose writer
was killed.  :class:`BackgroundRecorder` moves the writing off the caller's thread, behind a
bounded queue that drops (and counts) rather than blocks.
"""

from dataclasses import dataclass, field
import functools
import heapq
import importlib.util
import json
import logging
import os
import queue
import re
import sys
import threading
import time
from typing import (Any, Callable, Dict, Iterable, Iterator, List, NamedTuple, Optional,
                    Tuple)
import weakref

from mcap.reader import make_reader, NonSeekingReader
from mcap.records import Channel, Schema
from mcap.writer import CompressionType, Writer
import yaml

try:  # POSIX: lets recover() tell a killed writer from one that is still running
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = ['BackgroundRecorder', 'BagError', 'BagInUseError', 'BagInfo', 'BagMessage',
           'BagNotClosedError', 'BagWriter', 'FileInfo', 'FileRecovery', 'RecoveryReport',
           'TopicInfo', 'bag_info', 'message_definition', 'offered_qos_profiles', 'read_bag',
           'recover', 'type_description_hash', 'DEFAULT_CHUNK_SIZE',
           'DEFAULT_FLUSH_INTERVAL_S', 'DEFAULT_MAX_QUEUE', 'METADATA_FILE', 'ROS_DISTRO']

log = logging.getLogger(__name__)

#: Chunk size of the ``.mcap`` files (bytes): the rosbag2 / MCAP C++ default.
DEFAULT_CHUNK_SIZE = 768 * 1024
#: Longest time a written message stays in memory before its chunk is on disk (seconds).
DEFAULT_FLUSH_INTERVAL_S = 0.25
#: Messages :class:`BackgroundRecorder` holds before it starts dropping.
DEFAULT_MAX_QUEUE = 1000
#: Name of the bag's metadata file.
METADATA_FILE = 'metadata.yaml'
#: ``ros_distro`` written to metadata.yaml.
ROS_DISTRO = 'jazzy'
#: metadata.yaml format version (rosbag2 in Jazzy).
METADATA_VERSION = 9

_PROFILE = 'ros2'
_SCHEMA_ENCODING = 'ros2msg'
_MESSAGE_ENCODING = 'cdr'
_METADATA_RECORD = 'rosbag2'
_METADATA_KEY = 'serialized_metadata'
_TOP_KEY = 'rosbag2_bagfile_information'
_SEPARATOR = '=' * 80
_MAX_DEPTH = 50  # rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH
_MAGIC = b'\x89MCAP0\r\n'
_FOOTER_OPCODE = 0x02
_FOOTER_TAIL = 1 + 8 + 20 + len(_MAGIC)  # opcode, length, footer body, magic
_MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, two times
_COMPRESSION = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
                'lz4': CompressionType.LZ4}
_FULL_TYPE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(msg|srv)/([A-Za-z][A-Za-z0-9_]*)$')
# rosbag2's MSG_FIELD_TYPE_REGEX: the first word of each line of a .msg text.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset(('bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                         'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_SRV_PARTS = ('_Request', '_Response')
_EVENT = '_Event'


class BagError(RuntimeError):
    """Raised for a bag that cannot be written, read or recovered as asked."""


class BagNotClosedError(BagError):
    """Raised when reading a bag whose ``.mcap`` file was never closed (see :func:`recover`)."""


class BagInUseError(BagError):
    """Raised by :func:`recover` for a file that a running process is still writing."""


# --------------------------------------------------------------------------------------------
# Schema texts, type hashes, QoS
# --------------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def _share_dir(package: str) -> str:
    """
    Find the ``share/<package>`` directory of an installed ROS package.

    ``ament_index_python`` first (it needs ``AMENT_PREFIX_PATH``), then the ament resource
    index of this interpreter's prefix (a virtual environment with ROS from PyPI), then the
    prefix of the package's Python module (``<prefix>/lib/pythonX.Y/site-packages``).
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory(package)
    except (ImportError, LookupError, OSError, ValueError):
        pass
    prefixes = [sys.prefix, sys.base_prefix]
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        prefixes.append(os.path.abspath(os.path.join(os.path.dirname(spec.origin),
                                                     *([os.pardir] * 4))))
    for prefix in prefixes:
        marker = os.path.join(prefix, 'share', 'ament_index', 'resource_index', 'packages',
                              package)
        if os.path.isfile(marker):
            return os.path.join(prefix, 'share', package)
    raise LookupError(f'ROS package {package!r} not found (AMENT_PREFIX_PATH, {sys.prefix})')


def _read_text(path: str) -> str:
    with open(path, 'r', encoding='utf-8', newline='') as stream:
        return stream.read()


def _split_srv(text: str) -> Tuple[str, str]:
    """Split a ``.srv`` text at its ``---`` line into the request and the response texts."""
    offset = 0
    for line in text.splitlines(keepends=True):
        if line.rstrip('\r\n') == '---':
            return text[:offset], text[offset + len(line):]
        offset += len(line)
    raise ValueError('a .srv file needs a --- line between request and response')


def _split_type(type_name: str) -> Tuple[str, Optional[str], str]:
    """Split ``pkg/Type`` or ``pkg/msg/Type`` into (package, namespace or None, name)."""
    parts = type_name.split('/')
    if len(parts) == 2 and all(parts):
        return parts[0], None, parts[1]
    if len(parts) == 3 and all(parts):
        return parts[0], parts[1], parts[2]
    raise ValueError(f'cannot understand the type name {type_name!r}')


@functools.lru_cache(maxsize=None)
def _definition_text(type_name: str) -> str:
    """
    Return the text of one type, without its dependencies.

    ``pkg/msg/Type`` and ``pkg/Type`` come from ``share/pkg/msg/Type.msg``;
    ``pkg/[srv/]Srv_Request`` and ``_Response`` are the halves of ``share/pkg/srv/Srv.srv``;
    ``pkg/[srv/]Srv_Event`` is the event message rosidl derives from that service.
    """
    package, namespace, name = _split_type(type_name)
    share = _share_dir(package)
    if namespace in (None, 'msg'):
        path = os.path.join(share, 'msg', name + '.msg')
        if os.path.isfile(path):
            return _read_text(path)
    if namespace in (None, 'srv'):
        if name.endswith(_EVENT):
            service = name[:-len(_EVENT)]
            if os.path.isfile(os.path.join(share, 'srv', service + '.srv')):
                return (f'service_msgs/ServiceEventInfo info\n'
                        f'{service}_Request[<=1] request\n'
                        f'{service}_Response[<=1] response\n')
        for index, suffix in enumerate(_SRV_PARTS):
            if name.endswith(suffix):
                path = os.path.join(share, 'srv', name[:-len(suffix)] + '.srv')
                if os.path.isfile(path):
                    return _split_srv(_read_text(path))[index]
    raise LookupError(f'no message definition for {type_name!r} in {share}')


def _dependencies(text: str, package: str) -> List[str]:
    """List the non-primitive field types of a ``.msg`` text, as written, sorted."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        found.add(name if '/' in name else package + '/' + name)
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """
    Build the ``ros2msg`` schema text of a message type, as rosbag2 stores it in MCAP.

    The type's own text comes first, verbatim; then each dependency not written yet, depth
    first and in alphabetical order at each level: a newline, a line of 80 ``=``, a line
    ``MSG: <dep>``, then the dependency's text, where ``<dep>`` is the type as the field
    writes it (``std_msgs/Header``; a bare name gets the package of the text it is in).
    The ``.msg`` files are found in the ``share/<pkg>/msg`` directories of the installed
    packages.  A service event type (``<pkg>/srv/<Srv>_Event``) gets the text rosidl derives
    from the ``.srv`` (module documentation).

    Parameters
    ----------
    type_name : str
        Full type name: ``'sensor_msgs/msg/PointCloud2'``, ``'std_srvs/srv/Trigger_Event'``
        (also ``..._Request`` and ``..._Response``).

    Returns
    -------
    str
        The complete message definition.

    Raises
    ------
    ValueError
        If ``type_name`` is not of the form ``pkg/msg/Type`` or ``pkg/srv/Type``.
    LookupError
        If the type or one of its dependencies has no definition installed.

    """
    match = _FULL_TYPE.match(type_name)
    if match is None:
        raise ValueError(f'type names look like pkg/msg/Type or pkg/srv/Type_Event, '
                         f'not {type_name!r}')
    seen = set()

    def append(text: str, package: str, depth: int) -> str:
        if depth > _MAX_DEPTH:
            raise ValueError(f'dependencies of {type_name!r} nest deeper than {_MAX_DEPTH}')
        out = [text]
        for dependency in _dependencies(text, package):
            if dependency in seen:
                continue
            seen.add(dependency)
            out.append('\n' + _SEPARATOR + '\nMSG: ' + dependency + '\n')
            out.append(append(_definition_text(dependency), dependency.split('/')[0],
                              depth + 1))
        return ''.join(out)

    return append(_definition_text(type_name), match.group(1), 1)


@functools.lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """
    Look up the RIHS01 type hash of a message type in its type description JSON file.

    Parameters
    ----------
    type_name : str
        Full type name, e.g. ``'sensor_msgs/msg/PointCloud2'`` (read from
        ``share/sensor_msgs/msg/PointCloud2.json``) or ``'std_srvs/srv/Trigger_Event'``
        (from ``share/std_srvs/srv/Trigger.json``).

    Returns
    -------
    str
        ``'RIHS01_<hex>'``, or ``''`` when no hash is installed for the type.

    """
    match = _FULL_TYPE.match(type_name)
    if match is None:
        return ''
    package, namespace, name = match.groups()
    if namespace == 'srv':
        for suffix in _SRV_PARTS + (_EVENT,):
            if name.endswith(suffix):
                name = name[:-len(suffix)]
                break
    try:
        path = os.path.join(_share_dir(package), namespace, name + '.json')
        with open(path, 'r', encoding='utf-8') as stream:
            document = json.load(stream)
    except (LookupError, OSError, ValueError):
        return ''
    for entry in document.get('type_hashes', ()):
        if entry.get('type_name') == type_name:
            return str(entry.get('hash_string', ''))
    return ''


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


def _default_qos() -> Any:
    from rclpy.qos import QoSProfile
    return QoSProfile(depth=10)


# --------------------------------------------------------------------------------------------
# metadata.yaml
# --------------------------------------------------------------------------------------------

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
class _TopicStats:
    name: str
    type_name: str
    serialization_format: str
    qos: str
    type_hash: str
    message_count: int = 0


@dataclass
class _FileStats:
    path: str  # relative to the bag directory
    message_count: int = 0
    start_ns: Optional[int] = None
    end_ns: Optional[int] = None
    counts: Dict[str, int] = field(default_factory=dict)  # topic -> messages

    def add(self, topic: str, log_time_ns: int) -> None:
        self.message_count += 1
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns


def _bag_metadata(files: List[_FileStats], topics: List[_TopicStats]) -> Dict[str, Any]:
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


def _serialized_metadata(metadata: Dict[str, Any]) -> str:
    return '\n'.join(_emit(metadata, 0))


def _metadata_yaml(metadata: Dict[str, Any]) -> str:
    return '\n'.join([_TOP_KEY + ':'] + _emit(metadata, 2)) + '\n'


def _fsync_dir(path: str) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory handles
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _write_metadata_yaml(directory: str, metadata: Dict[str, Any]) -> None:
    """Write metadata.yaml atomically (temporary file, fsync, rename)."""
    final = os.path.join(directory, METADATA_FILE)
    temporary = final + '.tmp'
    with open(temporary, 'w', encoding='utf-8') as stream:
        stream.write(_metadata_yaml(metadata))
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(temporary, final)
    _fsync_dir(directory)


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------

def _fresh_directory(directory: str) -> str:
    """Create and return ``directory``, or ``<directory>_1``, ``_2``, ... if it exists."""
    base = os.path.abspath(os.fspath(directory)).rstrip(os.sep) or os.sep
    parent = os.path.dirname(base)
    os.makedirs(parent, exist_ok=True)
    candidate, index = base, 0
    while True:
        try:
            os.mkdir(candidate)
            return candidate
        except FileExistsError:
            index += 1
            candidate = f'{base}_{index}'


def _flush_mcap(writer: Writer, stream: Any) -> None:
    """Finalise the open chunk and flush the stream (``Writer.flush`` where it exists)."""
    flush = getattr(writer, 'flush', None)
    if flush is not None:
        flush()
        return
    writer._Writer__finalize_chunk()  # mcap < 1.2 has no public flush()
    writer._Writer__flush()
    stream.flush()


def _lock_file(stream: Any) -> None:
    if fcntl is not None:
        try:
            fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # pragma: no cover - file systems without flock
            pass


def _flusher(writer_ref: 'weakref.ref[BagWriter]', stop: threading.Event,
             interval: float) -> None:
    """Flush a bag writer's open chunk periodically until ``stop`` is set or it is gone."""
    while not stop.wait(interval):
        writer = writer_ref()
        if writer is None:
            return
        try:
            writer._flush_if_dirty()
        except Exception as error:  # noqa: B902 - recorded, raised by the next write
            log.error('flushing bag %s failed: %s', writer.path, error)
        del writer


class BagWriter:
    """
    Write a rosbag2 bag directory (MCAP storage, metadata version 9).

    Parameters
    ----------
    directory : str or os.PathLike
        Bag directory to create.  An existing path is never overwritten: the writer creates
        ``<directory>_1`` (``_2``, ...) instead; :attr:`path` is the one chosen.  Files are
        ``<name>_0.mcap``, ``<name>_1.mcap``, ... with ``name`` its basename.
    split_bytes : int, optional
        Start the next file before a message is written when the current file has reached
        this size (bytes); 0 (default) never splits.
    chunk_size : int, optional
        Close a chunk when it holds this many bytes (default :data:`DEFAULT_CHUNK_SIZE`).
    flush_interval_s : float, optional
        Longest time (s) a written message stays in memory; see the module documentation.
        0 disables the periodic flush (chunks then reach disk only when full).
    compression : {'none', 'zstd', 'lz4'}, optional
        Chunk compression (default none, like rosbag2).
    fsync : bool, optional
        Also fsync at each periodic flush (survives power loss, costs disk latency).

    Notes
    -----
    Thread-safe: one lock guards the file.  Use as a context manager or call :meth:`close`,
    which writes the summary and indexes, the ``rosbag2`` metadata record and metadata.yaml.

    """

    def __init__(self, directory: Any, *, split_bytes: int = 0,
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
                 compression: str = 'none', fsync: bool = False) -> None:
        if int(split_bytes) < 0:
            raise ValueError(f'split_bytes must be >= 0, got {split_bytes}')
        if int(chunk_size) <= 0:
            raise ValueError(f'chunk_size must be > 0, got {chunk_size}')
        if not flush_interval_s >= 0:
            raise ValueError(f'flush_interval_s must be >= 0, got {flush_interval_s}')
        if compression not in _COMPRESSION:
            raise ValueError(f'compression must be one of {sorted(_COMPRESSION)}, '
                             f'got {compression!r}')
        self._split_bytes = int(split_bytes)
        self._chunk_size = int(chunk_size)
        self._interval = float(flush_interval_s)
        self._compression = _COMPRESSION[compression]
        self._fsync = bool(fsync)
        self._lock = threading.RLock()
        self._topics: Dict[str, _TopicStats] = {}
        self._files: List[_FileStats] = []
        self._schema_ids: Dict[str, int] = {}
        self._channel_ids: Dict[str, int] = {}
        self._writer: Optional[Writer] = None
        self._stream: Any = None
        self._pending = 0  # bytes added to the open chunk since the stream last grew
        self._stream_pos = 0
        self._dirty = False
        self._last_flush = time.monotonic()
        self._closed = False
        self._error: Optional[BaseException] = None
        self._path = _fresh_directory(directory)
        self._name = os.path.basename(self._path)
        self._open_file()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        if self._interval > 0:
            self._thread = threading.Thread(
                target=_flusher, args=(weakref.ref(self), self._stop, self._interval),
                name=f'bag-flush-{self._name}', daemon=True)
            self._thread.start()

    # -- properties ------------------------------------------------------------------------
    @property
    def path(self) -> str:
        """Absolute path of the bag directory actually created."""
        return self._path

    @property
    def files(self) -> List[str]:
        """Absolute paths of the ``.mcap`` files written so far."""
        return [os.path.join(self._path, f.path) for f in self._files]

    @property
    def message_count(self) -> int:
        """Messages written so far, all files together."""
        return sum(f.message_count for f in self._files)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    # -- files -------------------------------------------------------------------------------
    def _open_file(self) -> None:
        relative = f'{self._name}_{len(self._files)}.mcap'
        stream = open(os.path.join(self._path, relative), 'xb')
        _lock_file(stream)
        writer = Writer(stream, chunk_size=self._chunk_size, compression=self._compression)
        writer.start(profile=_PROFILE, library='grasp_quality.bag.recording')
        self._stream, self._writer = stream, writer
        self._files.append(_FileStats(relative))
        self._schema_ids.clear()
        self._channel_ids.clear()
        for topic in self._topics.values():
            self._register(topic)
        self._pending = 0
        self._stream_pos = stream.tell()

    def _register(self, topic: _TopicStats) -> None:
        schema_id = self._schema_ids.get(topic.type_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                topic.type_name, _SCHEMA_ENCODING,
                message_definition(topic.type_name).encode('utf-8'))
            self._schema_ids[topic.type_name] = schema_id
        self._channel_ids[topic.name] = self._writer.register_channel(
            topic.name, topic.serialization_format, schema_id,
            {'offered_qos_profiles': topic.qos, 'topic_type_hash': topic.type_hash})
        self._dirty = True

    def _close_file(self) -> None:
        """Write the metadata record, the summary and the footer; fsync; close the file."""
        writer, stream = self._writer, self._stream
        self._writer = self._stream = None
        try:
            metadata = _bag_metadata(self._files, list(self._topics.values()))
            writer.add_metadata(_METADATA_RECORD, {_METADATA_KEY: _serialized_metadata(metadata)})
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
        finally:
            stream.close()

    def _current_size(self) -> int:
        return self._stream_pos + self._pending

    # -- public API --------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, qos: Any = None, *,
                  serialization_format: str = _MESSAGE_ENCODING) -> None:
        """
        Declare a topic (an MCAP channel) before writing its messages.

        Parameters
        ----------
        name : str
            Topic name, e.g. ``'/grasp_quality/result'``.
        type_name : str
            Full type name, e.g. ``'sensor_msgs/msg/PointCloud2'`` or
            ``'std_srvs/srv/Trigger_Event'``; its schema text must be installed.
        qos : rclpy.qos.QoSProfile, optional
            The QoS the topic was offered with (default: keep last 10, reliable, volatile).
        serialization_format : str, optional
            Message encoding (default ``'cdr'``).

        Raises
        ------
        ValueError
            If the topic exists with another type, or the type name is malformed.
        LookupError
            If the type's definition is not installed.

        """
        with self._lock:
            self._check_open()
            known = self._topics.get(name)
            if known is not None:
                if known.type_name != type_name:
                    raise ValueError(f'topic {name!r} already has type {known.type_name!r}, '
                                     f'not {type_name!r}')
                return
            message_definition(type_name)  # fail here, not on the first message
            topic = _TopicStats(name, type_name, serialization_format,
                                offered_qos_profiles(qos if qos is not None else _default_qos()),
                                type_description_hash(type_name))
            self._topics[name] = topic
            self._register(topic)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        """
        Write one serialised message.

        Parameters
        ----------
        topic : str
            A topic declared with :meth:`add_topic`.
        data : bytes
            The CDR bytes, as received or published.
        log_time_ns : int
            Receive time (ns since the epoch); playback orders by it.
        publish_time_ns : int, optional
            Send time (ns); defaults to ``log_time_ns``.

        Raises
        ------
        KeyError
            If the topic was not declared.
        BagError
            If the writer is closed or an earlier write failed.
        OSError
            If the file system fails (disk full, ...); the writer is then unusable.

        """
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise TypeError(f'data must be bytes (serialized CDR), not {type(data).__name__}')
        log_time = int(log_time_ns)
        publish_time = log_time if publish_time_ns is None else int(publish_time_ns)
        with self._lock:
            self._check_open()
            if topic not in self._topics:
                raise KeyError(f'topic {topic!r} was not declared with add_topic()')
            try:
                current = self._files[-1]
                if (self._split_bytes and current.message_count
                        and self._current_size() >= self._split_bytes):
                    self._close_file()
                    self._open_file()
                    current = self._files[-1]
                self._writer.add_message(self._channel_ids[topic], log_time, data, publish_time)
                current.add(topic, log_time)
                self._topics[topic].message_count += 1
                self._dirty = True
                position = self._stream.tell()
                if position != self._stream_pos:  # the writer closed a chunk
                    self._stream_pos, self._pending = position, 0
                else:
                    self._pending += len(data) + _MESSAGE_OVERHEAD
                if self._interval and time.monotonic() - self._last_flush >= self._interval:
                    self._flush_locked()
            except Exception as error:
                self._error = error
                raise

    def flush(self) -> None:
        """Put everything written so far into complete chunks and hand them to the OS."""
        with self._lock:
            self._check_open()
            self._flush_locked()

    def _flush_locked(self) -> None:
        _flush_mcap(self._writer, self._stream)
        if self._fsync:
            os.fsync(self._stream.fileno())
        self._stream_pos, self._pending = self._stream.tell(), 0
        self._dirty = False
        self._last_flush = time.monotonic()

    def _flush_if_dirty(self) -> None:
        with self._lock:
            if self._closed or self._error is not None or not self._dirty:
                return
            try:
                self._flush_locked()
            except Exception as error:
                self._error = error
                raise

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'bag {self._path} is closed')
        if self._error is not None:
            raise BagError(f'bag {self._path} failed earlier: {self._error}') from self._error

    def close(self) -> None:
        """
        Close the bag: summary and indexes, ``rosbag2`` metadata record, metadata.yaml.

        Idempotent.  After a failed write (disk full, ...) the file is only released, not
        finished, and :class:`BagError` is raised: :func:`recover` then keeps its complete
        chunks and writes metadata.yaml.

        Raises
        ------
        BagError
            If an earlier write failed.
        OSError
            If finishing the file or writing metadata.yaml fails.

        """
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._error is not None:
                if self._stream is not None:
                    try:
                        self._stream.close()
                    except OSError:
                        pass
                self._writer = self._stream = None
                raise BagError(f'bag {self._path} was not closed after a failed write '
                               f'({self._error}); run recover() on it') from self._error
            self._close_file()
            _write_metadata_yaml(self._path, _bag_metadata(self._files,
                                                           list(self._topics.values())))

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        state = 'closed' if self._closed else 'open'
        return f'BagWriter({self._path!r}, {state}, {self.message_count} messages)'


# --------------------------------------------------------------------------------------------
# Writing off the caller's thread
# --------------------------------------------------------------------------------------------

_STOP = object()


class BackgroundRecorder:
    """
    Write messages to a :class:`BagWriter` on a thread of its own, behind a bounded queue.

    Parameters
    ----------
    writer : BagWriter
        The writer (anything with ``write(topic, data, log_time_ns, publish_time_ns)`` and
        ``close()``); the recorder owns it and closes it in :meth:`close`.
    max_queue : int, optional
        Messages waiting at most (default :data:`DEFAULT_MAX_QUEUE`).
    on_drop : callable, optional
        Called as ``on_drop(topic, dropped_total)`` for each dropped message, on the thread
        that dropped it; exceptions it raises are logged and ignored.

    Notes
    -----
    :meth:`record` never waits: when the queue is full, or after the writer failed (disk
    full, ...), it drops the message, counts it in :attr:`dropped` and calls ``on_drop``.
    :attr:`state` is ``'recording'``, ``'closed'`` or ``'error: <reason>'``.

    """

    def __init__(self, writer: Any, max_queue: int = DEFAULT_MAX_QUEUE,
                 on_drop: Optional[Callable[[str, int], Any]] = None) -> None:
        if int(max_queue) <= 0:
            raise ValueError(f'max_queue must be > 0, got {max_queue}')
        self._writer = writer
        self._queue: 'queue.Queue[Any]' = queue.Queue(int(max_queue))
        self._on_drop = on_drop
        self._drop_lock = threading.Lock()
        self._dropped = 0
        self._written = 0
        self._error: Optional[str] = None
        self._closing = False
        self._closed = False
        name = os.path.basename(str(getattr(writer, 'path', 'bag')))
        self._thread = threading.Thread(target=self._run, name=f'bag-writer-{name}',
                                        daemon=True)
        self._thread.start()

    @property
    def writer(self) -> Any:
        """Return the writer that messages go to."""
        return self._writer

    @property
    def dropped(self) -> int:
        """Messages dropped so far (queue full, writer failed, or recorder closed)."""
        return self._dropped

    @property
    def written(self) -> int:
        """Messages the writer has accepted so far."""
        return self._written

    @property
    def pending(self) -> int:
        """Messages waiting in the queue (approximate)."""
        return self._queue.qsize()

    @property
    def state(self) -> str:
        """Report ``'recording'``, ``'closed'`` or ``'error: <reason>'`` (diagnostics)."""
        if self._error is not None:
            return 'error: ' + self._error
        return 'closed' if self._closed else 'recording'

    def add_topic(self, name: str, type_name: str, qos: Any = None) -> None:
        """Declare a topic on the writer (synchronously, before recording its messages)."""
        self._writer.add_topic(name, type_name, qos)

    def record(self, topic: str, data: bytes, log_time_ns: int,
               publish_time_ns: Optional[int] = None) -> bool:
        """
        Queue one message for writing; never blocks.

        Parameters
        ----------
        topic : str
            A topic declared on the writer.
        data : bytes
            The CDR bytes.
        log_time_ns : int
            Receive time (ns).
        publish_time_ns : int, optional
            Send time (ns); defaults to ``log_time_ns``.

        Returns
        -------
        bool
            True if queued, False if dropped.

        """
        if self._error is None and not self._closing:
            try:
                self._queue.put_nowait((topic, data, log_time_ns, publish_time_ns))
                return True
            except queue.Full:
                pass
        self._drop(topic)
        return False

    def _drop(self, topic: str) -> None:
        with self._drop_lock:
            self._dropped += 1
            total = self._dropped
        if self._on_drop is not None:
            try:
                self._on_drop(topic, total)
            except Exception:  # noqa: B902 - a callback must not break recording
                log.exception('on_drop callback failed')

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                break
            if self._error is not None:
                self._drop(item[0])
                continue
            try:
                self._writer.write(*item)
                self._written += 1
            except Exception as error:  # noqa: B902 - reported through state and drops
                self._error = f'{type(error).__name__}: {error}'
                log.error('recording failed, dropping further messages: %s', self._error)
                self._drop(item[0])
        try:
            self._writer.close()
        except Exception as error:  # noqa: B902 - reported through state
            self._error = self._error or f'{type(error).__name__}: {error}'
            log.error('closing the bag failed: %s', error)
        self._closed = True

    def close(self, timeout: Optional[float] = 10.0) -> bool:
        """
        Write what is queued, then close the writer and stop the thread.

        Parameters
        ----------
        timeout : float, optional
            Longest wait (s) for the queue to drain and the writer to close; None waits as
            long as it takes.

        Returns
        -------
        bool
            True if the queue drained and the writer closed without error.  False after an
            error (see :attr:`state`) or if the time ran out; in that case the writer thread
            goes on and closes the writer when it has written the rest.

        """
        if not self._closing:
            self._closing = True  # from now on record() drops
            try:
                self._queue.put(_STOP, timeout=timeout)
            except queue.Full:
                log.warning('bag writer did not drain within %s s (%d pending)', timeout,
                            self.pending)
                return False
        self._thread.join(timeout)
        if self._thread.is_alive():
            log.warning('bag writer did not finish within %s s (%d pending)', timeout,
                        self.pending)
            return False
        return self._error is None

    def __enter__(self) -> 'BackgroundRecorder':
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------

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
    serialization_format: str = _MESSAGE_ENCODING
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


def _natural_key(name: str) -> Tuple[Any, ...]:
    return tuple(int(part) if part.isdigit() else part for part in re.split(r'(\d+)', name))


def _load_metadata_yaml(directory: str) -> Optional[Dict[str, Any]]:
    path = os.path.join(directory, METADATA_FILE)
    if not os.path.isfile(path):
        return None
    with open(path, 'r', encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    if not isinstance(document, dict) or not isinstance(document.get(_TOP_KEY), dict):
        raise BagError(f'{path} has no {_TOP_KEY} mapping')
    return document[_TOP_KEY]


def _bag_files(directory: str) -> List[str]:
    """List the bag's ``.mcap`` files: metadata.yaml's list, else the directory's, in order."""
    if not os.path.isdir(directory):
        raise FileNotFoundError(f'no bag directory {directory}')
    metadata = _load_metadata_yaml(directory)
    if metadata is not None and metadata.get('relative_file_paths'):
        return [os.path.join(directory, p) for p in metadata['relative_file_paths']]
    names = [n for n in os.listdir(directory) if n.endswith('.mcap')]
    return [os.path.join(directory, n) for n in sorted(names, key=_natural_key)]


def _has_footer(path: str) -> bool:
    """Tell whether an ``.mcap`` file ends with a footer record and the magic."""
    try:
        with open(path, 'rb') as stream:
            stream.seek(0, os.SEEK_END)
            if stream.tell() < len(_MAGIC) + _FOOTER_TAIL:
                return False
            stream.seek(-_FOOTER_TAIL, os.SEEK_END)
            tail = stream.read(_FOOTER_TAIL)
    except OSError:
        return False
    return (tail[-len(_MAGIC):] == _MAGIC and tail[0] == _FOOTER_OPCODE
            and int.from_bytes(tail[1:9], 'little') == 20)


def _is_closed(path: str) -> bool:
    """Tell whether a file was closed properly: footer, magic, summary section readable."""
    if not _has_footer(path):
        return False
    try:
        with open(path, 'rb') as stream:
            make_reader(stream).get_summary()
    except Exception:  # noqa: B902 - any failure to read the summary means "not closed"
        return False
    return True


def _require_closed(path: str) -> None:
    if not _is_closed(path):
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
        If a file was never closed (run :func:`recover` first).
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


def _closed_file_stats(path: str) -> Tuple[_FileStats, List[_TopicStats], Dict[str, str]]:
    """Read per-topic counts and times of a closed file from its summary."""
    stats = _FileStats(os.path.basename(path))
    topics: List[_TopicStats] = []
    record: Dict[str, str] = {}
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        statistics = summary.statistics if summary is not None else None
        for channel_id, channel in sorted(summary.channels.items() if summary else ()):
            schema = summary.schemas.get(channel.schema_id)
            topics.append(_topic_from_channel(channel, schema))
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
                    topics.append(_topic_from_channel(channel, schema))
                stats.add(channel.topic, message.log_time)
        for metadata in reader.iter_metadata():
            if metadata.name == _METADATA_RECORD:
                record = dict(metadata.metadata)
    return stats, topics, record


def _topic_from_channel(channel: Channel, schema: Optional[Schema]) -> _TopicStats:
    return _TopicStats(channel.topic, schema.name if schema is not None else '',
                       channel.message_encoding,
                       channel.metadata.get('offered_qos_profiles', ''),
                       channel.metadata.get('topic_type_hash', ''))


def _scan_file_stats(path: str) -> Tuple[_FileStats, List[_TopicStats], str]:
    """Count the complete messages of an unclosed file (non-seeking scan, stops at damage)."""
    stats = _FileStats(os.path.basename(path))
    topics: Dict[int, _TopicStats] = {}
    problem = ''
    try:
        with open(path, 'rb') as stream:
            reader = NonSeekingReader(stream, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.id not in topics:
                    topics[channel.id] = _topic_from_channel(channel, schema)
                stats.add(channel.topic, message.log_time)
    except Exception as error:  # noqa: B902 - truncation shows up as several exception types
        problem = _describe(error)
    return stats, list(topics.values()), problem


def _describe(error: BaseException) -> str:
    """Name an exception that ended a scan (an empty EndOfFile means a truncated record)."""
    text = str(error)
    if not text and type(error).__name__ == 'EndOfFile':
        text = 'truncated record at the end of the file'
    return f'{type(error).__name__}: {text}' if text else type(error).__name__


def _merge_topics(into: Dict[str, _TopicStats], topics: Iterable[_TopicStats]) -> None:
    for topic in topics:
        if topic.name not in into:
            into[topic.name] = _TopicStats(topic.name, topic.type_name,
                                           topic.serialization_format, topic.qos,
                                           topic.type_hash)


def bag_info(directory: Any) -> BagInfo:
    """
    Summarise a bag: files, topics, types, message counts, time span, size.

    Closed files are described from their MCAP summaries; a file that was never closed is
    scanned for its complete messages and reported ``closed=False`` (what :func:`recover`
    would keep).

    Parameters
    ----------
    directory : str or os.PathLike
        The bag directory.

    Returns
    -------
    BagInfo
        The summary; ``closed`` is False if a file or metadata.yaml needs :func:`recover`.

    """
    directory = os.path.abspath(os.fspath(directory))
    paths = _bag_files(directory)
    metadata = _load_metadata_yaml(directory)
    files: List[FileInfo] = []
    topics: Dict[str, _TopicStats] = {}
    counts: Dict[str, int] = {}
    ros_distro = str(metadata.get('ros_distro', '')) if metadata else ''
    for path in paths:
        closed = os.path.isfile(path) and _is_closed(path)
        if closed:
            stats, file_topics, record = _closed_file_stats(path)
            if not ros_distro and record.get(_METADATA_KEY):
                try:
                    ros_distro = str(yaml.safe_load(record[_METADATA_KEY]).get('ros_distro', ''))
                except (yaml.YAMLError, AttributeError):
                    pass
        elif os.path.isfile(path):
            stats, file_topics, _ = _scan_file_stats(path)
        else:
            stats, file_topics = _FileStats(os.path.basename(path)), []
        _merge_topics(topics, file_topics)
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


# --------------------------------------------------------------------------------------------
# Recovery
# --------------------------------------------------------------------------------------------

@dataclass
class FileRecovery:
    """What :func:`recover` did with one ``.mcap`` file."""

    path: str
    was_closed: bool
    messages_kept: int
    rewritten: bool = False
    note: str = ''


@dataclass
class RecoveryReport:
    """The outcome of :func:`recover`."""

    directory: str
    already_closed: bool
    files: List[FileRecovery]
    metadata_written: bool
    message_count: int

    def to_text(self) -> str:
        """Render the report for the command line."""
        if self.already_closed:
            return (f'{self.directory}: the bag was closed properly; nothing changed '
                    f'({self.message_count} messages).')
        lines = [f'{self.directory}: recovered.']
        for item in self.files:
            name = os.path.basename(item.path)
            if item.rewritten:
                extra = f' (stopped at: {item.note})' if item.note else ''
                lines.append(f'  {name}: not closed; rewritten, kept {item.messages_kept} '
                             f'messages{extra}')
            else:
                lines.append(f'  {name}: closed; kept as is ({item.messages_kept} messages)')
        if self.metadata_written:
            lines.append(f'  {METADATA_FILE}: written ({self.message_count} messages in all)')
        return '\n'.join(lines)


def _check_not_in_use(path: str) -> None:
    if fcntl is None or not os.path.isfile(path):
        return
    with open(path, 'rb') as stream:
        try:
            fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BagInUseError(f'{path} is being written by a running process') from None
        except OSError:  # pragma: no cover - file systems without flock
            return
        fcntl.flock(stream.fileno(), fcntl.LOCK_UN)


def _copy_metadata_records(source: str) -> List[Tuple[str, Dict[str, str]]]:
    """Read the complete metadata records of a damaged file (except the ``rosbag2`` one)."""
    records = []
    try:
        with open(source, 'rb') as stream:
            for metadata in NonSeekingReader(stream, validate_crcs=True).iter_metadata():
                if metadata.name != _METADATA_RECORD:
                    records.append((metadata.name, dict(metadata.metadata)))
    except Exception:  # noqa: B902 - stop at the damage, keep what was read
        pass
    return records


def _rewrite(source: str, target: str, stats: _FileStats,
             bag_files: Callable[[], List[_FileStats]],
             topics: Dict[str, _TopicStats]) -> str:
    """
    Copy the complete records of an unclosed file into a new, closed and indexed file.

    ``stats`` receives the counts of the copied messages; ``bag_files()`` (the bag's files,
    in order, this one included) and ``topics`` feed the ``rosbag2`` metadata record of the
    new file.  Return why the copy stopped before the end of the source ('' if it did not).
    """
    problem = ''
    extra_metadata = _copy_metadata_records(source)
    with open(source, 'rb') as original, open(target, 'wb') as out:
        writer = Writer(out, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.NONE)
        writer.start(profile=_PROFILE, library='grasp_quality.bag.recording (recovered)')
        schema_ids: Dict[int, int] = {}
        channel_ids: Dict[int, int] = {}
        reader = NonSeekingReader(original, validate_crcs=True)

        def register(schema: Optional[Schema], channel: Channel) -> int:
            new_schema = 0
            if schema is not None:
                if schema.id not in schema_ids:
                    schema_ids[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                                   schema.data)
                new_schema = schema_ids[schema.id]
            channel_ids[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding, new_schema, dict(channel.metadata))
            _merge_topics(topics, [_topic_from_channel(channel, schema)])
            return channel_ids[channel.id]

        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                channel_id = channel_ids.get(channel.id)
                if channel_id is None:
                    channel_id = register(schema, channel)
                writer.add_message(channel_id, message.log_time, message.data,
                                   message.publish_time, message.sequence)
                stats.add(channel.topic, message.log_time)
        except Exception as error:  # noqa: B902 - the end of the complete data
            problem = _describe(error)
        # Channels declared before the kill but without complete messages.
        known_schemas = getattr(reader, '_schemas', {})
        for channel in list(getattr(reader, '_channels', {}).values()):
            if channel.id not in channel_ids:
                register(known_schemas.get(channel.schema_id), channel)
        for name, data in extra_metadata:
            writer.add_metadata(name, data)
        metadata = _bag_metadata(bag_files(), list(topics.values()))
        writer.add_metadata(_METADATA_RECORD, {_METADATA_KEY: _serialized_metadata(metadata)})
        writer.finish()
        out.flush()
        os.fsync(out.fileno())
    return problem


def recover(directory: Any) -> RecoveryReport:
    """
    Close a bag whose writer was killed: rewrite unfinished files, write metadata.yaml.

    A file is unfinished when it lacks the footer and a readable summary.  Each unfinished
    ``<file>`` is renamed ``<file>.orig``; its complete chunks are read with
    ``mcap.reader.NonSeekingReader`` (CRCs checked; reading stops at the first truncated or
    corrupt record) and written, with their schemas, channels (and channel metadata) and
    metadata records, into a closed, indexed file at the original path; ``<file>.orig`` is
    removed once the new file is on disk.  A ``<file>.orig`` left by an interrupted
    recovery is used again.  metadata.yaml is then computed from the messages of all files.
    A bag that was closed properly is not touched.

    Parameters
    ----------
    directory : str or os.PathLike
        The bag directory.

    Returns
    -------
    RecoveryReport
        Per file: closed or not, messages kept; ``already_closed`` if nothing changed.

    Raises
    ------
    FileNotFoundError
        If the directory does not exist or holds no ``.mcap`` file.
    BagInUseError
        If a running process still writes one of the files.

    """
    directory = os.path.abspath(os.fspath(directory))
    if not os.path.isdir(directory):
        raise FileNotFoundError(f'no bag directory {directory}')
    try:
        metadata = _load_metadata_yaml(directory)
    except (BagError, yaml.YAMLError):
        metadata = None
    entries = os.listdir(directory)
    names = {n for n in entries if n.endswith('.mcap')}
    names |= {n[:-len('.orig')] for n in entries if n.endswith('.mcap.orig')}
    if not names:
        raise FileNotFoundError(f'{directory} holds no .mcap file')
    paths = [os.path.join(directory, n) for n in sorted(names, key=_natural_key)]
    closed = {p: (not os.path.exists(p + '.orig')) and _is_closed(p) for p in paths}
    listed = metadata is not None and [os.path.basename(p) for p in paths] == list(
        metadata.get('relative_file_paths') or ())
    if all(closed.values()) and listed:
        counts = [_closed_file_stats(p)[0].message_count for p in paths]
        return RecoveryReport(directory, True,
                              [FileRecovery(p, True, n) for p, n in zip(paths, counts)],
                              False, sum(counts))
    for path in paths:
        if not closed[path]:
            _check_not_in_use(path)

    file_stats: Dict[str, _FileStats] = {}
    topics: Dict[str, _TopicStats] = {}
    for path in paths:
        if closed[path]:
            stats, file_topics, _ = _closed_file_stats(path)
            file_stats[path] = stats
            _merge_topics(topics, file_topics)
    results: List[FileRecovery] = []
    for path in paths:
        if closed[path]:
            results.append(FileRecovery(path, True, file_stats[path].message_count))
            continue
        original = path + '.orig'
        if not os.path.exists(original):
            os.replace(path, original)
            _fsync_dir(directory)
        temporary = path + '.recovering'
        stats = file_stats[path] = _FileStats(os.path.basename(path))
        problem = _rewrite(original, temporary, stats,
                           lambda: [file_stats[p] for p in paths if p in file_stats], topics)
        os.replace(temporary, path)
        _fsync_dir(directory)
        os.remove(original)
        _fsync_dir(directory)
        results.append(FileRecovery(path, False, stats.message_count, True, problem))
        log.info('recovered %s: %d messages kept%s', path, stats.message_count,
                 f' (stopped at {problem})' if problem else '')
    ordered = [file_stats[p] for p in paths]
    _write_metadata_yaml(directory, _bag_metadata(ordered, list(topics.values())))
    return RecoveryReport(directory, False, results, True,
                          sum(s.message_count for s in ordered))
