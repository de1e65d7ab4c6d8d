"""
What a bag recorded: the node's queries, each with its results and the settings of each.

A bag recorded by the node (parameter ``record_bag``, see :mod:`grasp_quality.ros.node`)
holds, per node namespace ``<ns>`` (``/grasp_quality`` by default):

* ``<ns>/contacts``: each query, the exact bytes received;
* ``<ns>/result``: each result published, in publishing order;
* ``<ns>/parameters``: the node's full evaluation settings (JSON, ``"settings"`` key: see
  :meth:`grasp_quality.service.settings.EvaluationSettings.to_record`), at start-up and after every
  parameter change.

A namespace is the node's when the bag has a ``<ns>/contacts`` topic of type PointCloud2,
and ``/grasp_quality`` always is.  Every recorded result is paired with the most recent
query received before it that has the same namespace, header stamp and frame id (a
service call that re-evaluates the latest query after a parameter change publishes a
second result for it: each is checked with its own settings).  A result for bytes whose
header could not be read carries the node's clock instead of a query stamp; it is paired
with the oldest such query not yet answered.  Each result is read with the latest
``<ns>/parameters`` message logged before it.  A settings record without a limit (a bag
recorded before the node had that limit) is read with that limit lifted: the node that
recorded it had none.

Whatever cannot be read becomes a :class:`~grasp_quality.replay.compare.Mismatch`, never an
exception: a result that is not a result cloud (a PointCloud2 with the answer's fields), a
``<ns>/parameters`` message that is not the node's JSON, a foreign type on one of the
node's topics, a result without a query.  A bag whose results are the
``diagnostic_msgs/msg/DiagnosticArray`` answers of the node's earlier versions predates the
result cloud: it cannot be replayed (:class:`PredatesResultCloudError`).  A bag with a file
that was never closed (no footer) is read from a recovered copy
(:func:`grasp_quality.bag.recover` on a copy in a temporary directory; the bag itself is not
touched), and the messages lost are reported.
"""

from collections import deque
from dataclasses import dataclass, field
import json
import os
import shutil
import tempfile
from typing import Any, Deque, Dict, List, Optional, Tuple

import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from .compare import Mismatch
from ..bag import BagError, BagMessage, BagNotClosedError, read_bag, recover
from ..core.codes import Code
from ..ros.cdr import read_header
from ..ros.interface import (CONTACTS_TOPIC, CONTACTS_TYPE, DEFAULT_NAMESPACE, PARAMETERS_TOPIC,
                             PARAMETERS_TYPE, RESULT_TOPIC, RESULT_TYPE)
from ..ros.result_cloud import cdr_to_answer
from ..service.answer import is_refused_query
from ..service.limits import LIMIT_NAMES
from ..service.settings import EvaluationSettings

__all__ = ['PredatesResultCloudError', 'RecordedAnswer', 'RecordedBag', 'RecordedQuery',
           'ResultRead', 'UnreadableBagError', 'is_interrupted', 'load_bag',
           'parameters_to_settings', 'read_result']

#: The type of the results of the node's versions before the result cloud.
OLD_RESULT_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
# The suffixes of the node's recorded topics after its namespace, and their types.
_CONTACTS, _RESULT, _PARAMETERS = (
    '/' + name for name in (CONTACTS_TOPIC, RESULT_TOPIC, PARAMETERS_TOPIC))
_TYPES = {_CONTACTS: CONTACTS_TYPE, _RESULT: RESULT_TYPE, _PARAMETERS: PARAMETERS_TYPE}
# A limit the recording node did not have: as large as a limit can be.
_NO_LIMIT = 2 ** 32 - 1

Key = Tuple[str, int, int, str]  # namespace, sec, nanosec, frame_id


class UnreadableBagError(BagError):
    """Raised when nothing of a bag can be read (missing, not a bag, no complete message)."""


class PredatesResultCloudError(UnreadableBagError):
    """Raised for a bag whose results are the DiagnosticArray answers of earlier versions."""


@dataclass
class ResultRead:
    """
    A result message read back as far as it can be.

    Attributes
    ----------
    stamp : (int, int) or None
        Its header stamp; None when not even the header can be read.
    frame_id : str or None
        Its header frame id.
    rows : ndarray of :func:`~grasp_quality.service.answer.answer_dtype`
        Its answer (no rows when it cannot be read).
    error : str or None
        Why the message could not be read (then ``rows`` is empty).

    """

    stamp: Optional[Tuple[int, int]]
    frame_id: Optional[str]
    rows: np.ndarray
    error: Optional[str] = None

    @property
    def refused(self) -> bool:
        """Tell whether the answer refuses its query as a whole (one row, no contacts)."""
        return self.error is None and is_refused_query(self.rows)


def _why(error: BaseException) -> str:
    return f'{type(error).__name__}: {error}'


def read_result(data: bytes) -> ResultRead:
    """
    Read a serialized result; never raise (what cannot be read is said in the return value).

    Parameters
    ----------
    data : bytes
        The CDR bytes of a ``<ns>/result`` message.

    Returns
    -------
    ResultRead
        The rows of :func:`grasp_quality.ros.result_cloud.cdr_to_answer`, or why it refuses
        the message (with the header, when that can be read).

    """
    try:
        stamp, frame_id, rows = cdr_to_answer(data)
        return ResultRead(tuple(stamp), frame_id, rows)
    except Exception as error:  # noqa: B902 - any failure is reported, never raised
        peeked = read_header(data)
        return ResultRead(peeked[:2] if peeked else None, peeked[2] if peeked else None,
                          np.zeros(0), error=_why(error))


def is_interrupted(read: ResultRead) -> bool:
    """Tell whether a result is the node's refusal INTERRUPTED (it was stopping)."""
    return read.refused and int(read.rows['code'][0]) == Code.INTERRUPTED


@dataclass
class RecordedAnswer:
    """One recorded result of a query, with the settings recorded before it."""

    result: ResultRead
    settings: Optional[EvaluationSettings]
    log_time_ns: int


@dataclass
class RecordedQuery:
    """
    One recorded query.

    Attributes
    ----------
    index : int
        Among the bag's queries, in log order.
    namespace : str
        The node's namespace.
    data : bytes
        The bytes received.
    log_time_ns : int
        When the node received it.
    key : (str, int, int, str) or None
        Namespace, stamp and frame id, when its header can be read (the node answers
        with that header, whatever follows it in the bytes); None when the node answered
        with its clock (:attr:`headless`).
    answers : list of RecordedAnswer
        Its recorded results, in log order.

    """

    index: int
    namespace: str
    data: bytes
    log_time_ns: int
    key: Optional[Key]
    answers: List[RecordedAnswer] = field(default_factory=list)

    @property
    def stamp(self) -> Optional[Tuple[int, int]]:
        """Return the query's header stamp, when it can be read."""
        return None if self.key is None else (self.key[1], self.key[2])

    @property
    def headless(self) -> bool:
        """Tell whether the query's header cannot be read (then its answer has none)."""
        return self.key is None


@dataclass
class RecordedBag:
    """A bag's queries, paired with their results, and what could not be read."""

    queries: List[RecordedQuery]
    results: int
    orphans: int
    mismatches: List[Mismatch]
    notes: List[str]
    topics: List[Tuple[str, str]]


def parameters_to_settings(data: bytes) -> EvaluationSettings:
    """Read a ``<ns>/parameters`` message; a limit it lacks is lifted (module docstring)."""
    record = dict(json.loads(deserialize_message(data, String).data)['settings'])
    for name, parameter in LIMIT_NAMES.items():
        if parameter not in record and name not in record:
            record[parameter] = _NO_LIMIT
    return EvaluationSettings.from_record(record)


def _read_closed(path: str) -> Tuple[List[BagMessage], List[Mismatch]]:
    """Read a closed bag; damage part-way is reported after what was read before it."""
    messages: List[BagMessage] = []
    try:
        for message in read_bag(path):
            messages.append(message)
    except BagNotClosedError:
        raise
    except Exception as error:  # noqa: B902 - whatever the damage, keep what was read
        if not messages:
            raise UnreadableBagError(f'cannot read the bag {path}: {error}') from error
        return messages, [Mismatch(None, None, 'bag', problem=(
            f'bag {path}: reading stopped after {len(messages)} messages '
            f'({_why(error)}); the rest was not compared'))]
    return messages, []


def _read_recovered(path: str) -> Tuple[List[BagMessage], List[Mismatch]]:
    """Read a bag with an unclosed file from a recovered copy; report what is lost."""
    with tempfile.TemporaryDirectory(prefix='grasp_quality_replay_') as scratch:
        copy = os.path.join(scratch, os.path.basename(os.path.normpath(path)) or 'bag')
        try:
            shutil.copytree(path, copy)
            report = recover(copy)
            messages, problems = _read_closed(copy)
        except UnreadableBagError:
            raise
        except Exception as error:  # noqa: B902 - the copy could not be recovered
            raise UnreadableBagError(
                f'cannot read the bag {path}: it was never closed and a recovered copy '
                f'could not be made ({error}); run grasp-quality bag recover {path}'
            ) from error
    if not messages:
        raise UnreadableBagError(f'cannot read the bag {path}: it was never closed and holds '
                                 'no complete message (grasp-quality bag recover keeps none)')
    for item in report.files:
        if item.rewritten:
            stopped = f', stopped at: {item.note}' if item.note else ''
            problems.append(Mismatch(None, None, 'bag', problem=(
                f'bag {path}: {os.path.basename(item.path)} was never closed (no footer); '
                f'read its {item.messages_kept} complete messages{stopped}; anything after '
                f'them is lost (run grasp-quality bag recover {path} to close the bag)')))
    return messages, problems


def _read_messages(path: Any) -> Tuple[List[BagMessage], List[Mismatch]]:
    path = os.fspath(path)
    try:
        return _read_closed(path)
    except BagNotClosedError:
        return _read_recovered(path)
    except UnreadableBagError:
        raise
    except Exception as error:  # noqa: B902 - whatever the reason, the bag is unreadable
        raise UnreadableBagError(f'cannot read the bag {path}: {error}') from error


def _query_key(namespace: str, data: bytes) -> Optional[Key]:
    peeked = read_header(data)  # the node answers any bytes with their own header, if any
    return None if peeked is None else (namespace, peeked[0], peeked[1], peeked[2])


def _namespaces(messages: List[BagMessage]) -> Dict[str, str]:
    """Map each of the node's topics in the bag to its namespace (module docstring)."""
    spaces = {DEFAULT_NAMESPACE}
    spaces.update(m.topic[:-len(_CONTACTS)] for m in messages
                  if m.type_name == CONTACTS_TYPE and m.topic.endswith(_CONTACTS))
    return {space + suffix: space for space in spaces for suffix in _TYPES}


class _Pairing:
    """Pair each result with its query as the bag is read (module docstring)."""

    def __init__(self) -> None:
        self.queries: List[RecordedQuery] = []
        self.latest: Dict[Key, RecordedQuery] = {}
        self.headless: Dict[str, Deque[RecordedQuery]] = {}
        self.settings: Dict[str, Optional[EvaluationSettings]] = {}
        self.mismatches: List[Mismatch] = []
        self.results = self.orphans = 0

    def query(self, namespace: str, message: BagMessage) -> None:
        key = _query_key(namespace, message.data)
        query = RecordedQuery(len(self.queries), namespace, message.data,
                              message.log_time_ns, key)
        self.queries.append(query)
        if key is not None:
            self.latest[key] = query
        else:
            self.headless.setdefault(namespace, deque()).append(query)

    def parameters(self, namespace: str, message: BagMessage) -> None:
        try:
            self.settings[namespace] = parameters_to_settings(message.data)
        except Exception as error:  # noqa: B902 - reported; the previous settings stay
            self.mismatches.append(Mismatch(None, None, 'parameters', problem=(
                f'{message.topic} message logged at {message.log_time_ns} ns is unreadable '
                f'({_why(error)}); the results after it are compared with the settings '
                'before it')))

    def result(self, namespace: str, message: BagMessage) -> None:
        self.results += 1
        read = read_result(message.data)
        query = None
        if read.stamp is not None:
            query = self.latest.get((namespace, read.stamp[0], read.stamp[1],
                                     read.frame_id or ''))
        if query is None and read.refused:
            pending = self.headless.get(namespace)
            while pending and pending[0].answers:
                pending.popleft()
            query = pending.popleft() if pending else None
        if query is not None:
            query.answers.append(RecordedAnswer(read, self.settings.get(namespace),
                                                message.log_time_ns))
            return
        self.orphans += 1
        if read.stamp is None:
            self.mismatches.append(Mismatch(None, None, 'unreadable', problem=(
                f'{message.topic} message logged at {message.log_time_ns} ns: unreadable '
                f'result ({read.error}); its query is unknown')))
        elif read.error is not None:
            self.mismatches.append(Mismatch(None, None, 'unreadable', stamp=read.stamp,
                                            problem=f'unreadable result ({read.error}) and '
                                            'no recorded query with its stamp'))
        else:
            self.mismatches.append(Mismatch(None, None, 'query', stamp=read.stamp, problem=(
                f'recorded result ({len(read.rows)} grasps, frame {read.frame_id!r}) without '
                'its query')))


def load_bag(path: Any) -> RecordedBag:
    """
    Read a bag; pair each result with its query (module documentation).

    Parameters
    ----------
    path : str or os.PathLike
        The bag directory.

    Returns
    -------
    RecordedBag
        Queries with their answers; ``mismatches`` holds what could not be read or paired.

    Raises
    ------
    UnreadableBagError
        Nothing of the bag can be read (:class:`PredatesResultCloudError`: its results are
        an earlier version's DiagnosticArray answers).

    """
    messages, problems = _read_messages(path)
    ours = _namespaces(messages)
    pairing = _Pairing()
    pairing.mismatches.extend(problems)
    topics: Dict[str, str] = {}
    foreign: Dict[str, int] = {}
    for message in messages:
        topics.setdefault(message.topic, message.type_name)
        namespace = ours.get(message.topic)
        if namespace is None:
            continue
        if message.type_name == OLD_RESULT_TYPE and message.topic == namespace + _RESULT:
            raise PredatesResultCloudError(
                f'the bag {path} predates the result cloud: its {message.topic} answers are '
                f'{OLD_RESULT_TYPE} messages of an earlier version of the node, which this '
                'version does not read; record it again, or replay it with the version '
                'that recorded it')
        suffix = message.topic[len(namespace):]
        if message.type_name != _TYPES[suffix]:
            foreign[message.topic] = foreign.get(message.topic, 0) + 1
        elif suffix == _CONTACTS:
            pairing.query(namespace, message)
        elif suffix == _PARAMETERS:
            pairing.parameters(namespace, message)
        else:
            pairing.result(namespace, message)
    for topic, count in foreign.items():
        namespace = ours[topic]
        pairing.mismatches.append(Mismatch(None, None, 'topic', problem=(
            f'topic {topic}: type {topics[topic]}, expected '
            f'{_TYPES[topic[len(namespace):]]}; its {count} messages were not read')))
    notes = []
    if pairing.queries and not pairing.settings:
        notes.append('the bag has no parameters topic: normal_direction, torque_origin, '
                     "object_radius and the limits are assumed at the node's defaults")
    return RecordedBag(pairing.queries, pairing.results, pairing.orphans, pairing.mismatches,
                       notes, list(topics.items()))
