"""
Replay a recorded bag: re-evaluate every query and compare with the recorded results.

A bag recorded by the node (parameter ``record_bag``, see :mod:`grasp_quality.ros.node`) holds,
per node namespace ``<ns>`` (``/grasp_quality`` by default):

* ``<ns>/contacts``: each query, the exact bytes received;
* ``<ns>/result``: each result published, in publishing order;
* ``<ns>/parameters``: the node's full evaluation settings (JSON, ``"settings"`` key: see
  :meth:`grasp_quality.ros.query.EvaluationSettings.to_record`), at start-up and after every
  parameter change.

Offline replay (:func:`replay_bag`, ``grasp-quality replay BAG``)
----------------------------------------------------------------------
Every recorded result is paired with the most recent query received before it that has
the same namespace, header stamp and frame id (a service call that re-evaluates the latest
query after a parameter change publishes a second result for it: each is checked with its
own settings).  A result for bytes that were not a PointCloud2 at all carries the node's
clock instead of a query stamp; it is paired with the oldest such query not yet answered.

The query is evaluated again, in this process and without ROS communication, by the
node's own functions (:func:`grasp_quality.ros.query.decode_contacts`,
:func:`~grasp_quality.ros.query.evaluate_message`,
:func:`~grasp_quality.ros.query.outcome_to_diagnostic_array`) with the settings recorded for
that result: ``method`` (and whether epsilon was computed), ``cone_edges`` and
``friction`` are read from the result's own statuses, as far as they tell;
``normal_direction``, ``torque_origin``, ``object_radius`` and ``max_points`` from the
latest ``<ns>/parameters`` message logged before the result (the node's defaults, with a
note in the report, when the bag has none).

Comparison
----------
Both results are read back with :func:`grasp_quality.ros.conversion.diagnostic_array_to_statuses`
and compared status by status (matched by name, i.e. grasp id):

* exactly: the level, ``force_closure``, ``marginal``, ``method``, ``error``,
  ``n_contacts``, ``cone_edges`` and the object frame (``hardware_id``);
* with relative tolerance ``rtol`` (default ``1e-9``): ``quality``, ``q_p3``, ``q_p4``,
  ``epsilon``, ``margin`` and ``friction``, i.e. ``|a - b| <= rtol * max(|a|, |b|)``, no
  absolute tolerance; ``inf`` equals only ``inf`` of the same sign, ``nan`` equals ``nan``,
  and an empty value (not computed) equals only an empty value.

Timing (``eval_time_us``) and the human message are not compared.  A grasp present on one
side only is a mismatch too.  The report counts queries, results, grasps (statuses
compared), matches (statuses equal in every field) and lists each mismatch: query index
(0-based, among the bag's queries in log order), grasp id, field, recorded value and the
value now.  Queries without a recorded result (the last ones of a bag recovered after a
crash) and results without a query are reported, not counted as mismatches.

Live replay (:func:`replay_bag_publish`, ``grasp-quality replay BAG --publish``)
-----------------------------------------------------------------------------------
The recorded query bytes are published, at the recorded pace (contacts ``log_time``) or
``rate`` times faster (0: as fast as possible), on the recorded ``<ns>/contacts`` topics
into a running node; its results are collected on ``<ns>/result``, matched by stamp and
frame id, and compared with the first recorded result of each query as above.  A query
the node does not answer within ``timeout`` is a mismatch.  The node evaluates with its
own parameters: when its ``~/parameters`` differ from those recorded, the report says so.
"""

from collections import deque
from dataclasses import dataclass, field
import json
import math
import time
from typing import Any, Deque, Dict, List, Optional, Sequence, Tuple
import uuid

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from ..bag import BagError, BagMessage, read_bag
from ..ros.conversion import diagnostic_array_to_statuses, GraspStatus
from ..ros.parameters import default_settings
from ..ros.query import (decode_contacts, evaluate_message, EvaluationSettings,
                         outcome_to_diagnostic_array, QueryOutcome)

__all__ = ['Mismatch', 'ReplayReport', 'UnreadableBagError', 'NodeNotAnsweringError',
           'replay_bag', 'replay_bag_publish', 'compare_statuses', 'settings_for_result',
           'DEFAULT_RTOL', 'DEFAULT_TIMEOUT_S']

#: Relative tolerance of the quality comparison.
DEFAULT_RTOL = 1e-9
#: Seconds :func:`replay_bag_publish` waits for the node, and for its last answer.
DEFAULT_TIMEOUT_S = 10.0

CONTACTS_TYPE = 'sensor_msgs/msg/PointCloud2'
RESULT_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
PARAMETERS_TYPE = 'std_msgs/msg/String'
_SUFFIXES = {CONTACTS_TYPE: '/contacts', RESULT_TYPE: '/result',
             PARAMETERS_TYPE: '/parameters'}
_EXACT_FIELDS = ('force_closure', 'marginal', 'method', 'error', 'n_contacts', 'cone_edges')
_CLOSE_FIELDS = ('quality', 'q_p3', 'q_p4', 'epsilon', 'margin', 'friction')
_UNDECODABLE_PREFIX = 'cannot decode PointCloud2'
_POLL_S = 0.01
_SETTLE_S = 0.2

Key = Tuple[str, int, int, str]  # namespace, sec, nanosec, frame_id


class UnreadableBagError(BagError):
    """Raised when a bag cannot be read (missing, not closed, corrupt)."""


class NodeNotAnsweringError(RuntimeError):
    """Raised by :func:`replay_bag_publish` when no node matches the recorded topics."""


@dataclass
class Mismatch:
    """
    One difference between a recorded result and the result now.

    Attributes
    ----------
    query_index : int or None
        Index of the query among the bag's queries (log order); None for a result without
        a query.
    grasp_id : int or None
        The grasp; None for a query-level status or a whole missing result.
    field : str
        The value that differs (``'status'``: a grasp on one side only; ``'result'``: no
        result at all).
    recorded, now : object
        The two values (None: empty).

    """

    query_index: Optional[int]
    grasp_id: Optional[int]
    field: str  # noqa: A003 - the natural name, as in the report
    recorded: Any
    now: Any

    def to_dict(self) -> Dict[str, Any]:
        """Return the mismatch as JSON-ready data (floats that are not finite as text)."""
        return {'query_index': self.query_index, 'grasp_id': self.grasp_id,
                'field': self.field, 'recorded': _jsonable(self.recorded),
                'now': _jsonable(self.now)}

    def __str__(self) -> str:
        grasp = 'query' if self.grasp_id is None else f'grasp {self.grasp_id}'
        query = '-' if self.query_index is None else str(self.query_index)
        return (f'query {query}, {grasp}: {self.field} recorded {_text(self.recorded)}, '
                f'now {_text(self.now)}')


@dataclass
class ReplayReport:
    """
    The outcome of a replay.

    Attributes
    ----------
    bag : str
        The bag directory.
    mode : str
        ``'offline'`` (:func:`replay_bag`) or ``'publish'`` (:func:`replay_bag_publish`).
    rtol : float
        Relative tolerance of the quality comparison.
    queries : int
        Queries in the bag.
    results : int
        Result messages compared.
    grasps : int
        Statuses compared (one per grasp, or one for a rejected query).
    matches : int
        Statuses equal in every compared field.
    mismatches : list of Mismatch
        Every difference found.
    unanswered : list of int
        Indices of queries without a recorded result (not compared).
    orphan_results : int
        Recorded results without a recorded query (not compared).
    notes : list of str
        Remarks (missing parameters, settings of the live node, ...).

    """

    bag: str
    mode: str
    rtol: float
    queries: int = 0
    results: int = 0
    grasps: int = 0
    matches: int = 0
    mismatches: List[Mismatch] = field(default_factory=list)
    unanswered: List[int] = field(default_factory=list)
    orphan_results: int = 0
    notes: List[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Tell whether every compared result matched."""
        return not self.mismatches

    def to_dict(self) -> Dict[str, Any]:
        """Return the report as JSON-ready data (``--json``)."""
        return {'bag': self.bag, 'mode': self.mode, 'rtol': self.rtol, 'ok': self.ok,
                'queries': self.queries, 'results': self.results, 'grasps': self.grasps,
                'matches': self.matches, 'mismatch_count': len(self.mismatches),
                'mismatches': [m.to_dict() for m in self.mismatches],
                'unanswered': list(self.unanswered), 'orphan_results': self.orphan_results,
                'notes': list(self.notes)}

    def to_text(self, limit: int = 50) -> str:
        """
        Render the summary for the command line.

        Parameters
        ----------
        limit : int
            Mismatches listed at most (the count is always complete).

        Returns
        -------
        str
            A few lines, without a trailing newline.

        """
        lines = [f'replay ({self.mode}) of {self.bag}',
                 f'  queries {self.queries}, results compared {self.results}, '
                 f'grasps {self.grasps}, matches {self.matches}, '
                 f'mismatches {len(self.mismatches)} (rtol {self.rtol:g})']
        if self.unanswered:
            shown = ', '.join(str(i) for i in self.unanswered[:10])
            more = ', ...' if len(self.unanswered) > 10 else ''
            lines.append(f'  {len(self.unanswered)} queries without a recorded result '
                         f'(not compared): {shown}{more}')
        if self.orphan_results:
            lines.append(f'  {self.orphan_results} recorded results without their query '
                         '(not compared)')
        lines.extend(f'  note: {note}' for note in self.notes)
        for mismatch in self.mismatches[:limit]:
            lines.append(f'  MISMATCH {mismatch}')
        if len(self.mismatches) > limit:
            lines.append(f'  ... and {len(self.mismatches) - limit} more mismatches')
        lines.append('  OK: every result matches' if self.ok else
                     f'  FAILED: {len(self.mismatches)} mismatches')
        return '\n'.join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value


def _text(value: Any) -> str:
    if value is None:
        return "''"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, tuple):
        return '[' + ', '.join(_text(v) for v in value) + ']'
    return repr(value) if isinstance(value, str) else str(value)


# --------------------------------------------------------------------------- comparison

def _close(recorded: Any, now: Any, rtol: float) -> bool:
    if recorded is None or now is None:
        return recorded is None and now is None
    if isinstance(recorded, tuple) or isinstance(now, tuple):
        if not (isinstance(recorded, tuple) and isinstance(now, tuple)):
            return False
        return len(recorded) == len(now) and all(
            _close(a, b, rtol) for a, b in zip(recorded, now))
    a, b = float(recorded), float(now)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if a == b:
        return True
    if math.isinf(a) or math.isinf(b):
        return False
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def compare_statuses(recorded: Sequence[GraspStatus], now: Sequence[GraspStatus],
                     query_index: Optional[int], rtol: float = DEFAULT_RTOL
                     ) -> Tuple[int, int, List[Mismatch]]:
    """
    Compare two results of one query, status by status (module documentation).

    Parameters
    ----------
    recorded, now : sequence of GraspStatus
        The statuses of the recorded result and of the result now.
    query_index : int or None
        Put into each :class:`Mismatch`.
    rtol : float
        Relative tolerance of the qualities.

    Returns
    -------
    compared : int
        Statuses compared (those of the recorded result, plus extra ones now).
    matches : int
        Statuses equal in every field.
    mismatches : list of Mismatch

    """
    now_by_name = {s.name: s for s in now}
    recorded_names = {s.name for s in recorded}
    mismatches: List[Mismatch] = []
    matches = 0
    for old in recorded:
        new = now_by_name.get(old.name)
        if new is None:
            mismatches.append(Mismatch(query_index, old.grasp_id, 'status', 'present',
                                       'missing'))
            continue
        found = []
        if old.level != new.level:
            found.append(Mismatch(query_index, old.grasp_id, 'level', old.level, new.level))
        if old.hardware_id != new.hardware_id:
            found.append(Mismatch(query_index, old.grasp_id, 'frame_id', old.hardware_id,
                                  new.hardware_id))
        for key in _EXACT_FIELDS:
            if old.values.get(key) != new.values.get(key):
                found.append(Mismatch(query_index, old.grasp_id, key, old.values.get(key),
                                      new.values.get(key)))
        for key in _CLOSE_FIELDS:
            if not _close(old.values.get(key), new.values.get(key), rtol):
                found.append(Mismatch(query_index, old.grasp_id, key, old.values.get(key),
                                      new.values.get(key)))
        mismatches.extend(found)
        matches += not found
    extra = [s for s in now if s.name not in recorded_names]
    for status in extra:
        mismatches.append(Mismatch(query_index, status.grasp_id, 'status', 'missing',
                                   'present'))
    return len(recorded) + len(extra), matches, mismatches


def settings_for_result(statuses: Sequence[GraspStatus],
                        recorded: Optional[EvaluationSettings]) -> EvaluationSettings:
    """
    Work out the settings a recorded result was computed with.

    Parameters
    ----------
    statuses : sequence of GraspStatus
        The recorded result.
    recorded : EvaluationSettings or None
        The latest settings recorded on ``<ns>/parameters`` before the result (None: the
        node's defaults are assumed).

    Returns
    -------
    EvaluationSettings
        ``recorded``, with ``methods``, ``cone_edges`` and ``friction`` taken from the
        statuses where they tell (module documentation).

    """
    base = recorded if recorded is not None else default_settings()
    method = next((str(s.values['method']) for s in statuses if s.values.get('method')),
                  base.methods[0])
    valid = [s for s in statuses if s.grasp_id is not None and s.values.get('error') is None]
    if valid:
        with_epsilon = any(s.values.get('epsilon') is not None for s in valid)
    else:
        with_epsilon = 'epsilon' in base.methods
    methods = (method,) + (('epsilon',) if with_epsilon and method != 'epsilon' else ())
    edges = next((int(s.values['cone_edges']) for s in valid
                  if s.values.get('cone_edges')), base.cone_edges)
    friction = next((float(s.values['friction']) for s in valid
                     if isinstance(s.values.get('friction'), float)
                     and math.isfinite(s.values['friction'])), base.friction)
    return EvaluationSettings(friction=friction, cone_edges=edges, methods=methods,
                              normal_direction=base.normal_direction,
                              torque_origin=base.torque_origin,
                              object_radius=base.object_radius, limits=base.limits)


# --------------------------------------------------------------------------- reading

@dataclass
class _Query:
    index: int
    namespace: str
    data: bytes
    log_ns: int
    msg: Optional[PointCloud2]
    decode_error: Optional[str]
    key: Optional[Key]
    answers: List[Tuple[DiagnosticArray, Optional[EvaluationSettings]]] = field(
        default_factory=list)


def _namespace(message: BagMessage) -> Optional[str]:
    suffix = _SUFFIXES.get(message.type_name)
    if suffix is None or not message.topic.endswith(suffix):
        return None
    return message.topic[:-len(suffix)]


def _key(namespace: str, header: Any) -> Key:
    return (namespace, int(header.stamp.sec), int(header.stamp.nanosec),
            str(header.frame_id))


def _is_undecodable_answer(statuses: Sequence[GraspStatus]) -> bool:
    return (len(statuses) == 1 and statuses[0].is_query_error
            and str(statuses[0].values.get('error') or '').startswith(_UNDECODABLE_PREFIX))


def _parameters(data: bytes) -> EvaluationSettings:
    document = json.loads(deserialize_message(data, String).data)
    return EvaluationSettings.from_record(document['settings'])


@dataclass
class _Bag:
    queries: List[_Query]
    orphans: int
    notes: List[str]
    results: int


def _load(path: Any) -> _Bag:
    """Read a bag, pair each result with its query (module documentation)."""
    try:
        messages = list(read_bag(path))
    except Exception as error:  # noqa: B902 - whatever the reason, the bag is unreadable
        raise UnreadableBagError(f'cannot read the bag {path}: {error}') from error
    queries: List[_Query] = []
    latest: Dict[Key, _Query] = {}
    undecodable: Dict[str, Deque[_Query]] = {}
    settings: Dict[str, Optional[EvaluationSettings]] = {}
    notes: List[str] = []
    orphans = results = 0
    for message in messages:
        namespace = _namespace(message)
        if namespace is None:
            continue
        if message.type_name == CONTACTS_TYPE:
            msg, error = decode_contacts(message.data)
            key = _key(namespace, msg.header) if msg is not None else None
            query = _Query(len(queries), namespace, message.data, message.log_time_ns, msg,
                           error, key)
            queries.append(query)
            if key is not None:
                latest[key] = query
            else:
                undecodable.setdefault(namespace, deque()).append(query)
        elif message.type_name == PARAMETERS_TYPE:
            try:
                settings[namespace] = _parameters(message.data)
            except Exception as error:  # noqa: B902 - reported, the defaults apply
                notes.append(f'unreadable {message.topic} message at log time '
                             f'{message.log_time_ns}: {error}')
        else:
            results += 1
            try:
                answer = deserialize_message(message.data, DiagnosticArray)
                query = latest.get(_key(namespace, answer.header))
                if query is None and _is_undecodable_answer(
                        diagnostic_array_to_statuses(answer)):
                    pending = undecodable.get(namespace)
                    query = pending.popleft() if pending else None
            except Exception as error:  # noqa: B902 - a corrupt result cannot be paired
                notes.append(f'unreadable {message.topic} message at log time '
                             f'{message.log_time_ns}: {error}')
                orphans += 1
                continue
            if query is None:
                orphans += 1
                continue
            query.answers.append((answer, settings.get(namespace)))
    if queries and not settings:
        notes.append('the bag has no parameters topic: normal_direction, torque_origin, '
                     "object_radius and max_points are assumed at the node's defaults")
    return _Bag(queries, orphans, notes, results)


def _evaluate(query: _Query, settings: EvaluationSettings, header: Any) -> DiagnosticArray:
    """Answer a query again, as the node does (``header`` for an undecodable one)."""
    if query.msg is None:
        outcome = QueryOutcome.rejected(header, settings, query.decode_error)
    else:
        try:
            outcome = evaluate_message(query.msg, settings)
        except Exception as error:  # noqa: B902 - as the node: an answer, whatever happens
            outcome = QueryOutcome.rejected(query.msg.header, settings,
                                            f'internal error: {error!r}')
    return outcome_to_diagnostic_array(outcome)


def _check_rtol(rtol: float) -> float:
    rtol = float(rtol)
    if not rtol >= 0 or math.isinf(rtol):
        raise ValueError(f'rtol must be a finite number >= 0, got {rtol}')
    return rtol


def replay_bag(path: Any, rtol: float = DEFAULT_RTOL) -> ReplayReport:
    """
    Re-evaluate every recorded query and compare with its recorded result(s).

    Parameters
    ----------
    path : str or os.PathLike
        The bag directory (closed; run ``grasp-quality bag recover`` on a crashed one).
    rtol : float
        Relative tolerance of the qualities (module documentation).

    Returns
    -------
    ReplayReport
        ``mode='offline'``; ``report.ok`` when nothing differs.

    Raises
    ------
    UnreadableBagError
        The bag is missing, was never closed, or cannot be read.
    ValueError
        ``rtol`` is negative or not finite.

    """
    rtol = _check_rtol(rtol)
    bag = _load(path)
    report = ReplayReport(bag=str(path), mode='offline', rtol=rtol, queries=len(bag.queries),
                          orphan_results=bag.orphans, notes=list(bag.notes))
    for query in bag.queries:
        if not query.answers:
            report.unanswered.append(query.index)
        for answer, recorded in query.answers:
            statuses = diagnostic_array_to_statuses(answer)
            settings = settings_for_result(statuses, recorded)
            now = diagnostic_array_to_statuses(_evaluate(query, settings, answer.header))
            compared, matches, mismatches = compare_statuses(statuses, now, query.index, rtol)
            report.results += 1
            report.grasps += compared
            report.matches += matches
            report.mismatches.extend(mismatches)
    return report


# --------------------------------------------------------------------------- live replay

def replay_bag_publish(path: Any, rate: float = 1.0, timeout: float = DEFAULT_TIMEOUT_S,
                       rtol: float = DEFAULT_RTOL, context: Any = None) -> ReplayReport:
    """
    Play the recorded queries into a running node and compare its answers.

    Parameters
    ----------
    path : str or os.PathLike
        The bag directory.
    rate : float
        Speed-up of the recorded pace (1 = as recorded, 10 = ten times faster); 0 sends
        the queries back to back.
    timeout : float
        Seconds to wait for the node to match the topics, and for the answers after the
        last query was sent.
    rtol : float
        Relative tolerance of the qualities.
    context : rclpy.context.Context, optional
        An initialised context to use (e.g. a test's); by default a private one is
        initialised, without signal handlers, and shut down at the end.

    Returns
    -------
    ReplayReport
        ``mode='publish'``; a query without an answer is a mismatch (field ``result``).

    Raises
    ------
    UnreadableBagError
        The bag cannot be read.
    NodeNotAnsweringError
        No node subscribes to a recorded contacts topic and publishes its results within
        ``timeout``.
    ValueError
        Bad ``rate``, ``timeout`` or ``rtol``.

    """
    rtol = _check_rtol(rtol)
    if not rate >= 0 or math.isinf(rate):
        raise ValueError(f'rate must be a finite number >= 0, got {rate}')
    if not timeout > 0:
        raise ValueError(f'timeout must be > 0, got {timeout}')
    bag = _load(path)
    report = ReplayReport(bag=str(path), mode='publish', rtol=rtol, queries=len(bag.queries),
                          orphan_results=bag.orphans, notes=list(bag.notes))
    if not bag.queries:
        return report
    answers, live_settings = _play(bag.queries, rate, timeout, context)
    first_settings = {}
    for query in bag.queries:
        if query.answers and query.namespace not in first_settings:
            first_settings[query.namespace] = query.answers[0][1]
    for namespace, live in sorted(live_settings.items()):
        recorded = first_settings.get(namespace)
        if recorded is not None and live is not None and live != recorded:
            report.notes.append(f'the node on {namespace} evaluates with {live.to_record()}, '
                                f'the bag recorded {recorded.to_record()}')
    for query in bag.queries:
        if not query.answers:
            report.unanswered.append(query.index)
            continue
        recorded = diagnostic_array_to_statuses(query.answers[0][0])
        answer = answers.get(query.index)
        if answer is None:
            report.mismatches.append(Mismatch(query.index, None, 'result', 'recorded',
                                              f'no answer within {timeout:g} s'))
            report.grasps += len(recorded)
            continue
        compared, matches, mismatches = compare_statuses(
            recorded, diagnostic_array_to_statuses(answer), query.index, rtol)
        report.results += 1
        report.grasps += compared
        report.matches += matches
        report.mismatches.extend(mismatches)
    return report


def _play(queries: Sequence[_Query], rate: float, timeout: float, context: Any
          ) -> Tuple[Dict[int, DiagnosticArray], Dict[str, Optional[EvaluationSettings]]]:
    """Publish the queries, collect the answers: query index -> result, live settings."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    owned = None
    if context is None:
        owned = context = Context()
        rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f'grasp_quality_replay_{uuid.uuid4().hex[:12]}',
                             context=context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        return _play_on(node, executor, queries, rate, timeout)
    finally:
        executor.shutdown()
        node.destroy_node()
        if owned is not None:
            rclpy.try_shutdown(context=owned)


def _play_on(node: Any, executor: Any, queries: Sequence[_Query], rate: float,
             timeout: float
             ) -> Tuple[Dict[int, DiagnosticArray], Dict[str, Optional[EvaluationSettings]]]:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    namespaces = sorted({q.namespace for q in queries})
    pending: Dict[Key, Deque[int]] = {}
    undecodable: Dict[str, Deque[int]] = {ns: deque() for ns in namespaces}
    answers: Dict[int, DiagnosticArray] = {}
    live: Dict[str, Optional[EvaluationSettings]] = {}
    publishers, subscriptions = {}, []

    def on_result(namespace: str, data: bytes) -> None:
        answer = deserialize_message(data, DiagnosticArray)
        waiting = pending.get(_key(namespace, answer.header))
        if not waiting and _is_undecodable_answer(diagnostic_array_to_statuses(answer)):
            waiting = undecodable[namespace]
        if waiting:
            answers[waiting.popleft()] = answer

    def on_parameters(namespace: str, data: bytes) -> None:
        try:
            live[namespace] = _parameters(data)
        except Exception:  # noqa: B902 - only used for a note
            live[namespace] = None

    for namespace in namespaces:
        publishers[namespace] = node.create_publisher(PointCloud2, namespace + '/contacts', qos)
        subscriptions.append(node.create_subscription(
            DiagnosticArray, namespace + '/result',
            lambda data, ns=namespace: on_result(ns, data), qos, raw=True))
        subscriptions.append(node.create_subscription(
            String, namespace + '/parameters',
            lambda data, ns=namespace: on_parameters(ns, data), latched, raw=True))

    deadline = time.monotonic() + timeout
    while not all(publishers[ns].get_subscription_count() > 0
                  and subscriptions[2 * i].get_publisher_count() > 0
                  for i, ns in enumerate(namespaces)):
        if time.monotonic() > deadline:
            raise NodeNotAnsweringError(
                f"no grasp_quality node answered on {', '.join(namespaces)} within "
                f'{timeout:g} s — is it running, with the same ROS_DOMAIN_ID and '
                'ROS_AUTOMATIC_DISCOVERY_RANGE?')
        executor.spin_once(timeout_sec=_POLL_S)
    _spin_until(executor, time.monotonic() + _SETTLE_S)

    start = time.monotonic()
    first_ns = queries[0].log_ns
    for query in queries:
        if rate > 0:
            _spin_until(executor, start + (query.log_ns - first_ns) / 1e9 / rate)
        if query.key is not None:
            pending.setdefault(query.key, deque()).append(query.index)
        else:
            undecodable[query.namespace].append(query.index)
        publishers[query.namespace].publish(query.data)
        executor.spin_once(timeout_sec=0)
    deadline = time.monotonic() + timeout
    while len(answers) < len(queries) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=_POLL_S)
    for subscription in subscriptions:
        node.destroy_subscription(subscription)
    for publisher in publishers.values():
        node.destroy_publisher(publisher)
    return answers, live


def _spin_until(executor: Any, until: float) -> None:
    while True:
        remaining = until - time.monotonic()
        if remaining <= 0:
            return
        executor.spin_once(timeout_sec=min(_POLL_S, remaining))
