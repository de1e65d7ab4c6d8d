"""
Write a rosbag2 bag directory in MCAP storage: :class:`BagWriter`.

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
hence on disk; a power cut needs ``fsync=True`` for the same promise.  ``recover`` then
closes such a file (docs/bag-format.md, "Durability and recovery").
"""

import logging
import os
import threading
import time
from typing import Any, Dict, List, Optional
import weakref

from mcap.writer import CompressionType, Writer

from .errors import BagError
from .format import (DEFAULT_CHUNK_SIZE, MESSAGE_ENCODING, METADATA_KEY, METADATA_RECORD,
                     PROFILE, SCHEMA_ENCODING)
from .metadata import (bag_metadata, default_qos, FileStats, offered_qos_profiles,
                       serialized_metadata, TopicStats, write_metadata_yaml)
from .schemas import message_definition, type_description_hash

try:  # POSIX: lets recover() tell a killed writer from one that is still running
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = ['BagWriter', 'DEFAULT_FLUSH_INTERVAL_S']

log = logging.getLogger(__name__)

#: Longest time a written message stays in memory before its chunk is on disk (seconds).
DEFAULT_FLUSH_INTERVAL_S = 0.25

_MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, two times
_COMPRESSION = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
                'lz4': CompressionType.LZ4}
_LIBRARY = 'grasp_quality.bag'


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
    """Finalise the open chunk (``Writer.flush``) and flush the stream to the file."""
    writer.flush()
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
        self._topics: Dict[str, TopicStats] = {}
        self._files: List[FileStats] = []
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
        writer.start(profile=PROFILE, library=_LIBRARY)
        self._stream, self._writer = stream, writer
        self._files.append(FileStats(relative))
        self._schema_ids.clear()
        self._channel_ids.clear()
        for topic in self._topics.values():
            self._register(topic)
        self._pending = 0
        self._stream_pos = stream.tell()

    def _register(self, topic: TopicStats) -> None:
        schema_id = self._schema_ids.get(topic.type_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                topic.type_name, SCHEMA_ENCODING,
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
            metadata = bag_metadata(self._files, list(self._topics.values()))
            writer.add_metadata(METADATA_RECORD, {METADATA_KEY: serialized_metadata(metadata)})
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
        finally:
            stream.close()

    def _current_size(self) -> int:
        return self._stream_pos + self._pending

    # -- public API --------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, qos: Any = None, *,
                  serialization_format: str = MESSAGE_ENCODING) -> None:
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
            topic = TopicStats(name, type_name, serialization_format,
                               offered_qos_profiles(qos if qos is not None else default_qos()),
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
        finished, and :class:`BagError` is raised: :func:`.recovery.recover` then keeps its
        complete chunks and writes metadata.yaml.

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
            write_metadata_yaml(self._path, bag_metadata(self._files,
                                                         list(self._topics.values())))

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        state = 'closed' if self._closed else 'open'
        return f'BagWriter({self._path!r}, {state}, {self.message_count} messages)'
