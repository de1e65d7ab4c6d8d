"""
Close a bag whose writer was killed: :func:`recover`.

A file that was never closed keeps its complete chunks (docs/bag-format.md, "Durability
and recovery").  :func:`recover` copies them into a new, closed and indexed file beside the
original, and puts every new file and metadata.yaml in place only once all of them are
complete on disk.  Until then the bag is untouched, so a recovery that fails (disk full, a
file-size limit, an unreadable file) leaves the bag exactly as it was and says why.
"""

from dataclasses import dataclass
import logging
import os
from typing import Any, Callable, Dict, List, Optional, Tuple

from mcap.reader import NonSeekingReader
from mcap.records import Channel, Schema
from mcap.writer import CompressionType, Writer
import yaml

from .errors import BagError, BagInUseError
from .format import (DEFAULT_CHUNK_SIZE, is_closed, METADATA_KEY, METADATA_RECORD, natural_key,
                     PROFILE)
from .metadata import (bag_metadata, FileStats, load_metadata_yaml, merge_topics,
                       METADATA_FILE, serialized_metadata, stage_metadata_yaml,
                       topic_from_channel, TopicStats)
from .reader import closed_file_stats, describe_error
from ..files.atomic import fsync_directory

try:  # POSIX: tells a killed writer from one that is still running
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = ['FileRecovery', 'RecoveryReport', 'recover']

log = logging.getLogger(__name__)

_LIBRARY = 'grasp_quality.bag (recovered)'
# An unclosed file set aside as <file>.orig, with <file> incomplete beside it, is what an
# interrupted in-place rewrite leaves: the .orig holds the data and is read again.
_ORIGINAL_SUFFIX = '.orig'
# The new file while it is written; renamed over the original once complete.
_RECOVERING_SUFFIX = '.recovering'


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
                if metadata.name != METADATA_RECORD:
                    records.append((metadata.name, dict(metadata.metadata)))
    except Exception:  # noqa: B902 - stop at the damage, keep what was read
        pass
    return records


def _rewrite(source: str, target: str, stats: FileStats,
             bag_files: Callable[[], List[FileStats]],
             topics: Dict[str, TopicStats]) -> str:
    """
    Copy the complete records of an unclosed file into a new, closed and indexed file.

    ``stats`` receives the counts of the copied messages; ``bag_files()`` (the bag's files,
    in order, this one included) and ``topics`` feed the ``rosbag2`` metadata record of the
    new file.  Return why the copy stopped before the end of the source ('' if it did not).
    Only reading the source may end the copy early: a failure to write the target (disk
    full, ...) raises.
    """
    problem = ''
    extra_metadata = _copy_metadata_records(source)
    with open(source, 'rb') as original, open(target, 'wb') as out:
        writer = Writer(out, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.NONE)
        writer.start(profile=PROFILE, library=_LIBRARY)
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
            merge_topics(topics, [topic_from_channel(channel, schema)])
            return channel_ids[channel.id]

        messages = reader.iter_messages(log_time_order=False)
        while True:
            try:
                schema, channel, message = next(messages)
            except StopIteration:
                break
            except Exception as error:  # noqa: B902 - the end of the complete data
                problem = describe_error(error)
                break
            channel_id = channel_ids.get(channel.id)
            if channel_id is None:
                channel_id = register(schema, channel)
            writer.add_message(channel_id, message.log_time, message.data,
                               message.publish_time, message.sequence)
            stats.add(channel.topic, message.log_time)
        # Channels declared before the kill but without complete messages.
        known_schemas = getattr(reader, '_schemas', {})
        for channel in list(getattr(reader, '_channels', {}).values()):
            if channel.id not in channel_ids:
                register(known_schemas.get(channel.schema_id), channel)
        for name, data in extra_metadata:
            writer.add_metadata(name, data)
        metadata = bag_metadata(bag_files(), list(topics.values()))
        writer.add_metadata(METADATA_RECORD, {METADATA_KEY: serialized_metadata(metadata)})
        writer.finish()
        out.flush()
        os.fsync(out.fileno())
    return problem


def _remove(paths: List[str]) -> None:
    for path in paths:
        try:
            os.remove(path)
        except FileNotFoundError:
            pass
        except OSError as error:  # pragma: no cover - reported, the bag itself is intact
            log.error('could not remove the partial recovery output %s: %s', path, error)


def _source_of(path: str) -> str:
    """Return the file that holds ``path``'s data: a ``.orig`` left aside, else itself."""
    original = path + _ORIGINAL_SUFFIX
    return original if os.path.exists(original) else path


def recover(directory: Any) -> RecoveryReport:
    """
    Close a bag whose writer was killed: rewrite unfinished files, write metadata.yaml.

    A file is unfinished when it lacks the footer and a readable summary.  The complete
    chunks of each unfinished ``<file>`` are read with ``mcap.reader.NonSeekingReader``
    (CRCs checked; reading stops at the first truncated or corrupt record) and written, with
    their schemas, channels (and channel metadata) and metadata records, into a closed,
    indexed ``<file>.recovering``; metadata.yaml, computed from the messages of all files, is
    written beside it.  Only when every new file is complete on disk are they renamed over
    the originals and metadata.yaml put in place.  A ``<file>.orig`` left by an interrupted
    recovery is the original of ``<file>`` and is read again (then removed).  A bag that was
    closed properly is not touched.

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
    BagError
        If writing the recovered bag fails (disk full, ...).  The bag is then exactly as it
        was before the call: no file renamed, metadata.yaml unchanged, partial outputs
        removed; the message names the file and the cause.

    """
    directory = os.path.abspath(os.fspath(directory))
    if not os.path.isdir(directory):
        raise FileNotFoundError(f'no bag directory {directory}')
    try:
        metadata = load_metadata_yaml(directory)
    except (BagError, yaml.YAMLError):
        metadata = None
    entries = os.listdir(directory)
    names = {n for n in entries if n.endswith('.mcap')}
    names |= {n[:-len(_ORIGINAL_SUFFIX)] for n in entries
              if n.endswith('.mcap' + _ORIGINAL_SUFFIX)}
    if not names:
        raise FileNotFoundError(f'{directory} holds no .mcap file')
    paths = [os.path.join(directory, n) for n in sorted(names, key=natural_key)]
    closed = {p: (not os.path.exists(p + _ORIGINAL_SUFFIX)) and is_closed(p) for p in paths}
    listed = metadata is not None and [os.path.basename(p) for p in paths] == list(
        metadata.get('relative_file_paths') or ())
    if all(closed.values()) and listed:
        counts = [closed_file_stats(p)[0].message_count for p in paths]
        return RecoveryReport(directory, True,
                              [FileRecovery(p, True, n) for p, n in zip(paths, counts)],
                              False, sum(counts))
    for path in paths:
        if not closed[path]:
            _check_not_in_use(path)
            _check_not_in_use(path + _ORIGINAL_SUFFIX)

    file_stats: Dict[str, FileStats] = {}
    topics: Dict[str, TopicStats] = {}
    for path in paths:
        if closed[path]:
            stats, file_topics, _ = closed_file_stats(path)
            file_stats[path] = stats
            merge_topics(topics, file_topics)
    results: List[FileRecovery] = []
    staged: List[Tuple[str, str]] = []  # (new file, the path it replaces)
    step = ''
    try:
        for path in paths:
            if closed[path]:
                results.append(FileRecovery(path, True, file_stats[path].message_count))
                continue
            temporary = path + _RECOVERING_SUFFIX
            step = (f'rewriting {os.path.basename(_source_of(path))} into '
                    f'{os.path.basename(temporary)}')
            staged.append((temporary, path))
            stats = file_stats[path] = FileStats(os.path.basename(path))
            problem = _rewrite(_source_of(path), temporary, stats,
                               lambda: [file_stats[p] for p in paths if p in file_stats],
                               topics)
            results.append(FileRecovery(path, False, stats.message_count, True, problem))
        step = f'writing {METADATA_FILE}'
        ordered = [file_stats[p] for p in paths]
        staged.append((stage_metadata_yaml(directory, bag_metadata(ordered,
                                                                   list(topics.values()))),
                       os.path.join(directory, METADATA_FILE)))
    except BaseException as error:  # any failure, an interrupt too: undo, then say why
        _remove([temporary for temporary, _ in staged])
        fsync_directory(directory)
        if not isinstance(error, Exception):
            raise
        raise BagError(f'could not recover {directory}: {step} failed '
                       f'({type(error).__name__}: {error}); the bag is unchanged and the '
                       f'partial output removed') from error
    for temporary, final in staged:
        os.replace(temporary, final)
    fsync_directory(directory)
    _remove([path + _ORIGINAL_SUFFIX for path in paths])
    fsync_directory(directory)
    for item in results:
        if item.rewritten:
            log.info('recovered %s: %d messages kept%s', item.path, item.messages_kept,
                     f' (stopped at {item.note})' if item.note else '')
    return RecoveryReport(directory, False, results, True,
                          sum(s.message_count for s in ordered))
