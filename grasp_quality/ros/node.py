"""
The grasp_quality ROS 2 node: contacts in, verdicts, qualities and markers out.

Interface (names relative to the node, ``/grasp_quality/...`` by default):

* ``~/contacts`` (sensor_msgs/PointCloud2, subscribed): one query per message; fields
  ``x y z normal_x normal_y normal_z`` and optionally ``grasp_id`` and ``friction``.
* ``~/result`` (diagnostic_msgs/DiagnosticArray): one per query, one status per grasp.
* ``~/evaluate`` (std_srvs/Trigger): the verdict on the most recent query, as JSON.
* ``~/markers`` (visualization_msgs/MarkerArray): the latest query's contacts and cones.
* ``~/parameters`` (std_msgs/String, transient local): the evaluation settings as JSON,
  published at start-up and after every parameter change.
* ``/diagnostics``: the node's health, once a second (recorder state included).

Data flows one way: bytes -> PointCloud2 -> contacts (``ros_conversion``) -> the core ->
results -> messages.  Every query gets a result, whatever is wrong with it.  Each result is
serialised once (:func:`outcome_to_cdr`) and those bytes are published, and recorded.

Recording (issue 4; parameters ``record_bag``, ``record_split_bytes``,
``record_compression``, ``record_queue_size``): a rosbag2 bag (MCAP storage,
:mod:`grasp_quality.bag`) written off the executor thread by a
:class:`~grasp_quality.bag.BackgroundRecorder`.  Channels, with the QoS the node
actually uses as ``offered_qos_profiles``:

* ``<ns>/contacts``: the exact CDR bytes received; ``log_time`` = the middleware's receive
  time (``received_timestamp`` of the message info), ``publish_time`` = the sender's
  ``source_timestamp`` (both fall back to the node's clock reading when the middleware
  gives 0).
* ``<ns>/result``: the bytes published; log and publish time = the time of publishing.
* ``<ns>/parameters``: the bytes published on ``~/parameters`` (the full
  :class:`EvaluationSettings`, which :mod:`grasp_quality.replay.replay` re-evaluates with).
* ``<ns>/evaluate/_service_event`` (``std_srvs/srv/Trigger_Event``): for each call a
  REQUEST_RECEIVED and a RESPONSE_SENT event, built as rcl's service introspection builds
  them (``info.stamp`` = time of the event, ``info.sequence_number`` = the request's);
  ``info.client_gid`` is all zeros, because rclpy does not expose the requester's GUID.

Times the node takes itself are system time in ns, made strictly increasing, so the
order of results and parameter changes in the bag is the order they happened in.  The
recorder never blocks a callback: when its queue is full it drops the message, counts it
(``recorder_dropped`` in /diagnostics) and logs a throttled warning.  :func:`main` stops on
SIGINT or SIGTERM between two callbacks and closes the bag completely (summary, indexes,
metadata.yaml) before it exits.
"""

from dataclasses import dataclass
from functools import cached_property
import json
import math
import os
import signal
import sys
import threading
import time
import traceback
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import PointCloud2
from service_msgs.msg import ServiceEventInfo
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from .conversion import (CloudFormatError, contact_cloud_cdr, ContactCloud,
                         grasp_result_cdr, group_contacts, GroupedContacts,
                         make_batch_cloud, make_header, parse_contact_cdr,
                         parse_contact_cloud, peek_header, query_error_to_diagnostic_array,
                         results_to_diagnostic_array, results_to_marker_array,
                         stamped_results_cdr)
from ..bag import BackgroundRecorder, BagError, BagWriter, DEFAULT_MAX_QUEUE
from ..core import BatchEvaluator, BatchResult, GraspResult, METHODS
from ..core.contacts import NORMAL_DIRECTIONS
from ..core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from ..files.report import result_to_dict, to_json

NODE_NAME = 'grasp_quality'
#: Values of the ``record_compression`` parameter.
RECORD_COMPRESSIONS = ('none', 'zstd', 'lz4')


@dataclass(frozen=True)
class EvaluationSettings:
    """
    The parameters a query is evaluated with; equal settings give equal results.

    Attributes
    ----------
    friction : float
        Friction coefficient for contacts whose cloud carries none.
    cone_edges : int
        Edges of each linearised friction cone.
    methods : tuple of str
        Methods to run, primary first.
    normal_direction : str
        'outward' or 'inward'.
    torque_origin : tuple of 3 float
        Torque reference point in the object frame.
    object_radius : float
        Torque scale; 0 = automatic.
    max_points : int
        Largest cloud accepted.

    """

    friction: float
    cone_edges: int
    methods: Tuple[str, ...]
    normal_direction: str
    torque_origin: Tuple[float, float, float]
    object_radius: float
    max_points: int

    @cached_property
    def evaluator(self) -> BatchEvaluator:
        """Return the core evaluator of these settings (built once, then reused)."""
        return BatchEvaluator(cone_edges=self.cone_edges, method=self.methods,
                              normal_direction=self.normal_direction,
                              torque_origin=self.torque_origin,
                              object_radius=self.object_radius or None)

    def as_dict(self) -> dict:
        """Return the settings as the service answers them (``evaluate --json``'s names)."""
        record = self.to_record()
        return {'friction': record['friction'], 'cone_edges': record['cone_edges'],
                'methods': record['methods'], 'normals': record['normal_direction'],
                'torque_origin': record['torque_origin'],
                'object_radius': record['object_radius']}

    def to_record(self) -> Dict[str, Any]:
        """
        Return every field as JSON-ready data, as recorded on ``~/parameters``.

        Returns
        -------
        dict
            ``friction, cone_edges, methods, normal_direction, torque_origin,
            object_radius, max_points`` (the inverse of :meth:`from_record`).

        """
        return {'friction': self.friction, 'cone_edges': self.cone_edges,
                'methods': list(self.methods), 'normal_direction': self.normal_direction,
                'torque_origin': list(self.torque_origin),
                'object_radius': self.object_radius, 'max_points': self.max_points}

    @classmethod
    def from_record(cls, data: Mapping[str, Any]) -> 'EvaluationSettings':
        """
        Rebuild settings from :meth:`to_record` data (e.g. read back from a bag).

        Parameters
        ----------
        data : mapping
            The keys of :meth:`to_record`.

        Returns
        -------
        EvaluationSettings

        Raises
        ------
        KeyError, TypeError, ValueError
            A key is missing or a value has the wrong form.

        """
        origin = tuple(float(v) for v in data['torque_origin'])
        if len(origin) != 3:
            raise ValueError(f'torque_origin needs 3 numbers, got {len(origin)}')
        return cls(friction=float(data['friction']), cone_edges=int(data['cone_edges']),
                   methods=tuple(str(m) for m in data['methods']),
                   normal_direction=str(data['normal_direction']), torque_origin=origin,
                   object_radius=float(data['object_radius']),
                   max_points=int(data['max_points']))


class QueryOutcome:
    """
    The evaluation of one contacts message.

    Parameters
    ----------
    stamp : (int, int)
        The query's header stamp ``(sec, nanosec)``: it identifies the query.
    frame_id : str
        The query's header frame id, the object frame.
    settings : EvaluationSettings
        What it was evaluated with.
    grasps : GroupedContacts or None
        The contacts, grouped by grasp id; None when the message was unusable.
    results : BatchResult or None
        One result per grasp, in ``grasps.ids`` order.
    error : str or None
        Why the whole message was rejected, if it was.

    Attributes
    ----------
    stamp, frame_id, settings, error
        As given.
    result : GraspResult or None
        The result of a query of one grasp (a cloud without ``grasp_id``), made by
        :meth:`one_grasp`; None otherwise.

    Notes
    -----
    An outcome of :meth:`one_grasp` is answered from ``result`` alone; its ``grasps`` and
    ``results`` are built from the cloud and the result when first read, which for the
    node is after the answer is sent.

    """

    __slots__ = ('stamp', 'frame_id', 'settings', 'error', 'result', '_grasps', '_results',
                 '_cloud')

    def __init__(self, stamp: Tuple[int, int], frame_id: str, settings: EvaluationSettings,
                 grasps: Optional[GroupedContacts], results: Optional[BatchResult],
                 error: Optional[str]) -> None:
        self.stamp = stamp
        self.frame_id = frame_id
        self.settings = settings
        self.error = error
        self.result: Optional[GraspResult] = None
        self._grasps = grasps
        self._results = results
        self._cloud: Optional[ContactCloud] = None

    @classmethod
    def one_grasp(cls, cloud: ContactCloud, settings: EvaluationSettings,
                  result: GraspResult) -> 'QueryOutcome':
        """Build the outcome of a cloud without grasp ids (one grasp, id 0) from its result."""
        outcome = cls(cloud.stamp, cloud.frame_id, settings, None, None, None)
        outcome.result = result
        outcome._cloud = cloud
        return outcome

    @classmethod
    def rejected(cls, header: Header, settings: EvaluationSettings,
                 error: str) -> 'QueryOutcome':
        """Build the outcome of a query that could not be used at all."""
        return cls((int(header.stamp.sec), int(header.stamp.nanosec)), str(header.frame_id),
                   settings, None, None, error)

    @property
    def grasps(self) -> Optional[GroupedContacts]:
        """Return the contacts, grouped by grasp id (None when the query was rejected)."""
        if self._grasps is None and self._cloud is not None:
            self._grasps = group_contacts(self._cloud)
        return self._grasps

    @property
    def results(self) -> Optional[BatchResult]:
        """Return one result per grasp, in ``grasps.ids`` order (None when rejected)."""
        if self._results is None and self.result is not None:
            self._results = self.settings.evaluator.stack([self.result])
        return self._results

    @property
    def header(self) -> Header:
        """Return the query's header as a message, built on each call."""
        return make_header(self.frame_id, self.stamp)

    @property
    def all_force_closure(self) -> bool:
        """Tell whether the query was valid and every grasp in it is force closure."""
        if self.error is not None:
            return False
        if self.result is not None:
            return bool(self.result.force_closure)
        return (self.results is not None and len(self.results) > 0
                and bool(self.results.force_closure.all()))

    def __repr__(self) -> str:
        grasps = 1 if self.result is not None else (
            None if self._results is None else len(self._results))
        return (f'QueryOutcome(stamp={self.stamp}, frame_id={self.frame_id!r}, '
                f'grasps={grasps}, error={self.error!r})')


def evaluate_contacts(cloud: ContactCloud, settings: EvaluationSettings) -> QueryOutcome:
    """
    Evaluate every grasp of a parsed contacts cloud.

    Parameters
    ----------
    cloud : ContactCloud
        The query's contacts; a ``friction`` field overrides ``settings.friction`` contact
        by contact.
    settings : EvaluationSettings
        Parameters to evaluate with.

    Returns
    -------
    QueryOutcome
        Results; invalid grasps are marked in them.

    """
    if not cloud.has_grasp_ids:        # one grasp, a planner's single query
        result = settings.evaluator.evaluate_rows(cloud.rows, settings.friction)
        return QueryOutcome.one_grasp(cloud, settings, result)
    grasps = group_contacts(cloud)
    points, normals, friction = grasps.points, grasps.normals, grasps.friction
    stacked = grasps.stacked()
    if stacked is not None:            # (B, n, 3) arrays take the engine's fastest path
        points, normals, friction = stacked
    if friction is None:
        friction = settings.friction
    results = settings.evaluator(points, normals, friction)
    return QueryOutcome(cloud.stamp, cloud.frame_id, settings, grasps, results, None)


def evaluate_message(msg: PointCloud2, settings: EvaluationSettings) -> QueryOutcome:
    """
    Evaluate every grasp of a contacts message.

    Parameters
    ----------
    msg : sensor_msgs.msg.PointCloud2
        The query.
    settings : EvaluationSettings
        Parameters to evaluate with; a ``friction`` field in the cloud overrides
        ``settings.friction`` contact by contact.

    Returns
    -------
    QueryOutcome
        Results, or the reason the message could not be used.  Never raises for bad
        input: invalid grasps are marked in the results.

    """
    try:
        cloud = parse_contact_cloud(msg, max_points=settings.max_points)
    except CloudFormatError as error:
        return QueryOutcome.rejected(msg.header, settings, str(error))
    return evaluate_contacts(cloud, settings)


def evaluate_query(data: bytes, settings: EvaluationSettings,
                   clock_ns: Callable[[], int] = time.time_ns) -> QueryOutcome:
    """
    Evaluate a serialized contacts message, as the node does with what it receives.

    The bytes are read directly (:func:`~grasp_quality.ros.conversion.parse_contact_cdr`);
    the outcome equals :func:`evaluate_message` of the deserialized message.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/contacts``.
    settings : EvaluationSettings
        Parameters to evaluate with.
    clock_ns : callable
        The time (ns) to stamp the answer to a query whose header cannot be read.

    Returns
    -------
    QueryOutcome
        Results, or the reason the bytes could not be used.

    """
    try:
        cloud = parse_contact_cdr(data, max_points=settings.max_points)
    except CloudFormatError as error:
        return QueryOutcome.rejected(answer_header(data, clock_ns), settings, str(error))
    return evaluate_contacts(cloud, settings)


def _warm_up_queries() -> List[bytes]:
    """Return queries that reach every compiled kernel: one grasp, a batch, an invalid grasp."""
    invalid = FIG2_OUTWARD.copy()
    invalid[1] = 0.0
    batch = make_batch_cloud(np.stack([FIG2_POINTS] * 2), np.stack([FIG2_OUTWARD, invalid]),
                             friction=0.5)
    return [contact_cloud_cdr(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, dtype=np.float64),
            contact_cloud_cdr(FIG2_POINTS, invalid, dtype=np.float64),
            serialize_message(batch)]


def answer_header(data: bytes, clock_ns: Callable[[], int]) -> Header:
    """
    Return the header to answer serialized contacts with, even unusable ones.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/contacts``.
    clock_ns : callable
        The current time (ns), for bytes whose header cannot be read.

    Returns
    -------
    std_msgs.msg.Header
        The query's own header, which comes first in the bytes, so that the sender can
        match the answer; else the current time and no frame.

    """
    peeked = peek_header(data)
    if peeked is None:
        return Header(stamp=_to_time(clock_ns()))
    return make_header(peeked[2], peeked[:2])


def decode_contacts(data: bytes) -> Tuple[Optional[PointCloud2], Optional[str]]:
    """
    Deserialise a contacts message as the node does.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/contacts``.

    Returns
    -------
    msg : sensor_msgs.msg.PointCloud2 or None
        The message, or None when the bytes are not a PointCloud2.
    error : str or None
        Why decoding failed (the text of the node's ERROR result), else None.

    """
    try:
        return deserialize_message(data, PointCloud2), None
    except Exception as error:  # noqa: B902 - any decoding failure is a bad query
        return None, f'cannot decode PointCloud2: {error}'


def outcome_to_diagnostic_array(outcome: QueryOutcome) -> DiagnosticArray:
    """
    Build the ``~/result`` message of a query outcome.

    Parameters
    ----------
    outcome : QueryOutcome
        The evaluation (or the reason it failed).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
        One status per grasp, or one ``grasp_quality/query`` ERROR status.

    """
    if outcome.error is not None:
        return query_error_to_diagnostic_array(outcome.error, outcome.header,
                                               outcome.settings.methods[0])
    return results_to_diagnostic_array(outcome.results, outcome.grasps.ids, outcome.header)


def outcome_to_cdr(outcome: QueryOutcome) -> bytes:
    """
    Serialise the ``~/result`` message of a query outcome, as the node publishes it.

    Results go through :func:`grasp_quality.ros.conversion.stamped_results_cdr`
    (column-wise, no message objects); a rejected query's one status through
    :func:`rclpy.serialization.serialize_message`.  Either decodes to
    :func:`outcome_to_diagnostic_array`.

    Parameters
    ----------
    outcome : QueryOutcome
        The evaluation (or the reason it failed).

    Returns
    -------
    bytes
        The CDR bytes of the ``diagnostic_msgs/msg/DiagnosticArray``.

    """
    if outcome.error is not None:
        return serialize_message(outcome_to_diagnostic_array(outcome))
    if outcome.result is not None:
        return grasp_result_cdr(outcome.result, 0, outcome.stamp, outcome.frame_id)
    return stamped_results_cdr(outcome.results, outcome.grasps.ids, outcome.stamp,
                               outcome.frame_id)


def outcome_to_json(outcome: QueryOutcome, sequence: int) -> str:
    """
    Build the ``~/evaluate`` service's JSON answer for a query.

    Returns
    -------
    str
        ``{"stamp": {"sec", "nanosec"}, "frame_id", "sequence", "error", "parameters",
        "results": [...]}`` with results as ``grasp-quality evaluate --json`` writes them.

    """
    results = []
    if outcome.error is None:
        results = [result_to_dict(int(grasp_id), result)
                   for grasp_id, result in zip(outcome.grasps.ids, outcome.results)]
    sec, nanosec = outcome.stamp
    return to_json({
        'stamp': {'sec': int(sec), 'nanosec': int(nanosec)},
        'frame_id': outcome.frame_id, 'sequence': sequence,
        'error': outcome.error, 'parameters': outcome.settings.as_dict(),
        'results': results})


class _Statistics:
    """Counters behind the node's /diagnostics status."""

    def __init__(self) -> None:
        self.queries = 0
        self.grasps = 0
        self.invalid_inputs = 0
        self.internal_errors = 0
        self.eval_time_total_us = 0.0
        self.eval_time_max_us = 0.0

    def add(self, outcome: QueryOutcome) -> None:
        if outcome.error is not None:
            self.invalid_inputs += 1
            return
        single = outcome.result
        if single is not None:      # no batch columns for one grasp
            self.grasps += 1
            self.invalid_inputs += single.error is not None
            self.eval_time_total_us += single.eval_time_us
            self.eval_time_max_us = max(self.eval_time_max_us, single.eval_time_us)
            return
        results = outcome.results
        self.grasps += len(results)
        self.invalid_inputs += len(results) - int(np.count_nonzero(results.valid))
        times = results.eval_time_us.tolist()  # Python sums: cheaper than numpy for one
        if times:
            self.eval_time_total_us += sum(times)
            self.eval_time_max_us = max(self.eval_time_max_us, max(times))


def _descriptor(description: str, read_only: bool = False,
                floating: Optional[Tuple[float, float]] = None,
                integer: Optional[Tuple[int, int]] = None) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if floating is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=floating[0], to_value=floating[1], step=0.0)]
    if integer is not None:
        descriptor.integer_range = [
            IntegerRange(from_value=integer[0], to_value=integer[1], step=0)]
    return descriptor


#: name -> (default, descriptor).  The type of each parameter is that of its default.
PARAMETERS = {
    'friction_coefficient': (0.5, _descriptor(
        'Coulomb friction coefficient of contacts whose cloud has no friction field',
        floating=(0.0, 10.0))),
    'cone_edges': (12, _descriptor('Edges of each linearised friction cone',
                                   integer=(3, 256))),
    'method': ('p3', _descriptor(f"Primary method: {' | '.join(METHODS)}")),
    'compute_epsilon': (False, _descriptor(
        'Also compute Ferrari-Canny epsilon (costly: a 6-D convex hull per grasp)')),
    'normal_direction': ('outward', _descriptor(
        'Whether the cloud normals point out of the object (default) or into it')),
    'torque_origin': ([0.0, 0.0, 0.0], _descriptor(
        'Torque reference point [x, y, z] in the object frame (the centre of mass)')),
    'object_radius': (0.0, _descriptor(
        'Torque scale r in metres; 0 = largest contact distance from the torque origin',
        floating=(0.0, 1.0e6))),
    'max_points_per_message': (1_000_000, _descriptor(
        'Largest contacts cloud accepted; larger ones get an ERROR result',
        integer=(1, 100_000_000))),
    'qos_depth': (10, _descriptor('Keep-last depth of every topic (reliable, volatile)',
                                  read_only=True, integer=(1, 10_000))),
    'publish_markers': (True, _descriptor('Publish ~/markers for RViz or Foxglove')),
    'max_marker_grasps': (50, _descriptor('Largest number of grasps drawn on ~/markers',
                                          integer=(0, 10_000))),
    'record_bag': ('', _descriptor(
        'Bag directory to record queries, results, service calls and parameters into '
        '(rosbag2, MCAP); empty = off.  An existing path is kept: <path>_1, _2, ... is used',
        read_only=True)),
    'record_split_bytes': (0, _descriptor(
        'Start the next .mcap file of the bag when the current one reaches this size '
        '(bytes); 0 = never', read_only=True, integer=(0, 2 ** 62))),
    'record_compression': ('none', _descriptor(
        'Chunk compression of the bag: none, zstd or lz4 (rosbag2 reads all three)',
        read_only=True)),
    'record_queue_size': (DEFAULT_MAX_QUEUE, _descriptor(
        'Messages waiting for the bag writer at most; more are dropped and counted',
        read_only=True, integer=(1, 1_000_000))),
}


def settings_from_parameters(values: Mapping[str, Any]) -> EvaluationSettings:
    """
    Compute the evaluation settings from parameter values.

    Parameters
    ----------
    values : mapping of str to object
        Parameter name -> value; names missing get their :data:`PARAMETERS` default.

    Returns
    -------
    EvaluationSettings
        ``methods`` is ``(method,)``, plus ``'epsilon'`` when ``compute_epsilon`` is set.

    """
    def value(name: str) -> Any:
        return values[name] if name in values else PARAMETERS[name][0]

    method = value('method')
    methods = (method,)
    if value('compute_epsilon') and method != 'epsilon':
        methods += ('epsilon',)
    return EvaluationSettings(
        friction=float(value('friction_coefficient')),
        cone_edges=int(value('cone_edges')), methods=methods,
        normal_direction=value('normal_direction'),
        torque_origin=tuple(float(v) for v in value('torque_origin')),
        object_radius=float(value('object_radius')),
        max_points=int(value('max_points_per_message')))


def default_settings() -> EvaluationSettings:
    """Return the settings of a node started with every parameter at its default."""
    return settings_from_parameters({})


def validate_parameter(parameter: Parameter) -> str:
    """
    Check a parameter value beyond what its descriptor's range enforces.

    Returns
    -------
    str
        Why the value is refused, or '' when it is acceptable.

    """
    value = parameter.value
    if parameter.name == 'method' and value not in METHODS:
        return f"method must be one of {', '.join(METHODS)}, got {value!r}"
    if parameter.name == 'normal_direction' and value not in NORMAL_DIRECTIONS:
        return f"normal_direction must be 'outward' or 'inward', got {value!r}"
    if parameter.name == 'record_compression' and value not in RECORD_COMPRESSIONS:
        return (f"record_compression must be one of {', '.join(RECORD_COMPRESSIONS)}, "
                f'got {value!r}')
    if parameter.name == 'torque_origin':
        if len(value) != 3 or not all(math.isfinite(v) for v in value):
            return f'torque_origin must be 3 finite numbers, got {list(value)!r}'
    return ''


#: Seconds between two warnings about dropped bag messages.
DROP_WARNING_PERIOD_S = 5.0
#: Seconds :meth:`GraspQualityNode.stop_recording` waits for the writer to drain and close.
RECORDER_CLOSE_TIMEOUT_S = 30.0
#: Longest wait (s) of :func:`main`'s executor: how soon a signal is acted upon.
SPIN_PERIOD_S = 0.1

_NO_CLIENT_GID = [0] * 16


def _to_time(nanoseconds: int) -> Time:
    seconds, rest = divmod(int(nanoseconds), 1_000_000_000)
    return Time(sec=seconds, nanosec=rest)


def _plain(value: Any) -> Any:
    """Turn a parameter value into JSON-ready data (arrays become lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return [_plain(v) for v in value]


class ParameterError(ValueError):
    """A start-up parameter value the node cannot run with."""


class GraspQualityNode(Node):
    """Evaluate the grasps in each contacts message and publish the verdicts."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        # Values from the command line or a params file bypass the on-set callback.
        for name in PARAMETERS:
            reason = validate_parameter(self.get_parameter(name))
            if reason:
                raise ParameterError(reason)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._apply_parameters()
        self._statistics = _Statistics()
        self._sequence = 0
        self._latest_query: Optional[bytes] = None
        self._latest: Optional[QueryOutcome] = None
        self._last_ns = 0
        self._recorder: Optional[BackgroundRecorder] = None
        self._recorder_error = ''
        self._request_ns = 0
        self._request: Optional[Trigger.Request] = None
        # Before the topics exist: nobody finds the node until it can answer at once.
        self._warm_up()

        depth = self.get_parameter('qos_depth').value
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._result_publisher = self.create_publisher(DiagnosticArray, '~/result', qos)
        self._marker_publisher = self.create_publisher(MarkerArray, '~/markers', qos)
        self._parameters_publisher = self.create_publisher(String, '~/parameters', latched)
        self._health_publisher = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # Raw bytes: the message is decoded here, so a malformed one is an answered query,
        # and the exact bytes received stay available for recording.
        self._contacts = self.create_subscription(PointCloud2, '~/contacts',
                                                  self._on_contacts, qos, raw=True)
        self._service = self.create_service(Trigger, '~/evaluate', self._on_evaluate)
        self._event_topic = self._service.service_name + '/_service_event'
        self._start_recording(qos, latched)
        self._publish_parameters()
        self._health_timer = self.create_timer(1.0, self._publish_health)
        self.get_logger().info(
            f'ready: {self._contacts.topic_name} -> {self._result_publisher.topic_name}, '
            f"service {self.resolve_service_name('~/evaluate')}, "
            f'method {self._settings.methods[0]}')

    # Recording --------------------------------------------------------------------------

    @property
    def recorder(self) -> Optional[BackgroundRecorder]:
        """Return the bag recorder, or None when ``record_bag`` is empty (or failed)."""
        return self._recorder

    @property
    def bag_path(self) -> str:
        """Return the directory being recorded into ('' when not recording)."""
        return self._recorder.writer.path if self._recorder is not None else ''

    def _start_recording(self, qos: QoSProfile, latched: QoSProfile) -> None:
        path = self.get_parameter('record_bag').value
        if not path:
            return
        try:
            writer = BagWriter(os.path.expanduser(path),
                               split_bytes=self.get_parameter('record_split_bytes').value,
                               compression=self.get_parameter('record_compression').value)
        except (OSError, BagError, ValueError) as error:
            self._recorder_error = f'cannot create the bag {path!r}: {error}'
            self.get_logger().error(f'not recording: {self._recorder_error}')
            return
        recorder = BackgroundRecorder(writer, self.get_parameter('record_queue_size').value,
                                      on_drop=self._on_recorder_drop)
        try:
            recorder.add_topic(self._contacts.topic_name, 'sensor_msgs/msg/PointCloud2', qos)
            recorder.add_topic(self._result_publisher.topic_name,
                               'diagnostic_msgs/msg/DiagnosticArray', qos)
            recorder.add_topic(self._parameters_publisher.topic_name, 'std_msgs/msg/String',
                               latched)
            recorder.add_topic(self._event_topic, 'std_srvs/srv/Trigger_Event',
                               self._service.qos_profile)
        except (OSError, BagError, LookupError, ValueError) as error:
            recorder.close()
            self._recorder_error = f'cannot record into {writer.path}: {error}'
            self.get_logger().error(f'not recording: {self._recorder_error}')
            return
        self._recorder = recorder
        # The executor calls send_response(response, header) after _on_evaluate: the
        # request header (sequence number, times) is only available there.
        self._send_response = self._service.send_response
        self._service.send_response = self._send_response_and_record
        path_note = '' if writer.path == os.path.abspath(os.path.expanduser(path)) else (
            f' ({path} exists: a fresh directory was chosen)')
        self.get_logger().info(f'recording to {writer.path}{path_note}')

    def _clock_ns(self) -> int:
        """Return the node's ROS time (ns): simulated time when use_sim_time is set."""
        return self.get_clock().now().nanoseconds

    def _now_ns(self) -> int:
        """Return system time (ns), strictly increasing over the node's calls."""
        self._last_ns = max(time.time_ns(), self._last_ns + 1)
        return self._last_ns

    def _record(self, topic: str, data: bytes, log_ns: int,
                publish_ns: Optional[int] = None) -> None:
        if self._recorder is not None:
            self._recorder.record(topic, data, log_ns, publish_ns)

    def _on_recorder_drop(self, topic: str, dropped: int) -> None:
        state = self._recorder.state if self._recorder is not None else 'starting'
        self.get_logger().warning(
            f'bag recorder cannot keep up ({state}): dropped a {topic} message, '
            f'{dropped} dropped so far', throttle_duration_sec=DROP_WARNING_PERIOD_S)

    def _send_response_and_record(self, response: Trigger.Response, header: Any) -> None:
        request_id = getattr(header, 'request_id', header)
        sequence = int(getattr(request_id, 'sequence_number', 0))
        request_ns = self._request_ns or self._now_ns()
        source_ns = int(getattr(header, 'source_timestamp', 0) or 0) or request_ns
        event = Trigger.Event()
        event.info = ServiceEventInfo(event_type=ServiceEventInfo.REQUEST_RECEIVED,
                                      stamp=_to_time(request_ns), client_gid=_NO_CLIENT_GID,
                                      sequence_number=sequence)
        event.request = [self._request if self._request is not None else Trigger.Request()]
        self._record(self._event_topic, serialize_message(event), request_ns, source_ns)
        self._send_response(response, header)
        sent_ns = self._now_ns()
        event = Trigger.Event()
        event.info = ServiceEventInfo(event_type=ServiceEventInfo.RESPONSE_SENT,
                                      stamp=_to_time(sent_ns), client_gid=_NO_CLIENT_GID,
                                      sequence_number=sequence)
        event.response = [response]
        self._record(self._event_topic, serialize_message(event), sent_ns)
        self._request_ns, self._request = 0, None

    def stop_recording(self, timeout: float = RECORDER_CLOSE_TIMEOUT_S) -> bool:
        """
        Write what is queued and close the bag (summary, indexes, metadata.yaml).

        Idempotent; :meth:`destroy_node` calls it.

        Parameters
        ----------
        timeout : float
            Longest wait (s) for the queue to drain and the file to close.

        Returns
        -------
        bool
            True if the bag closed cleanly or nothing was being recorded.

        """
        recorder = self._recorder
        if recorder is None or recorder.state == 'closed':
            return True
        closed = recorder.close(timeout=timeout)
        message = (f'bag {recorder.writer.path}: {recorder.written} messages written, '
                   f'{recorder.dropped} dropped, {recorder.state}')
        if closed:
            self.get_logger().info(f'closed {message}')
        else:
            self.get_logger().error(f'could not close {message}')
        return closed

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        self.stop_recording()
        super().destroy_node()

    def _warm_up(self) -> None:
        """
        Evaluate a grasp alone and in a batch before the first query arrives.

        numba compiles the kernels on their first call, or loads them from its cache: about
        15-20 s on the first start after installing, 0.2 s after that.  Doing it before the
        node's topics exist keeps that time out of the first query, whose sender would
        otherwise find the node and time out waiting.
        """
        start = time.monotonic()
        # Through the query path itself, so that every kernel meets the arrays queries give.
        for query in _warm_up_queries():
            evaluate_query(query, self._settings)
        elapsed = time.monotonic() - start
        if elapsed > 1.0:
            self.get_logger().info(f'compiled the evaluation kernels in {elapsed:.1f} s '
                                   '(numba caches them: later starts take a fraction of this)')

    # Parameters -------------------------------------------------------------------------

    def _apply_parameters(self) -> None:
        """Read the parameters the query path uses into attributes (it runs per query)."""
        self._settings = settings_from_parameters(
            {name: self.get_parameter(name).value for name in PARAMETERS})
        self._publish_markers = bool(self.get_parameter('publish_markers').value)

    def _on_set_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            reason = validate_parameter(parameter)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, parameters: List[Parameter]) -> None:
        self._apply_parameters()
        self._publish_parameters()

    def _publish_parameters(self) -> None:
        document = {'node': self.get_fully_qualified_name(),
                    'settings': self._settings.to_record(),
                    'parameters': {name: _plain(self.get_parameter(name).value)
                                   for name in PARAMETERS}}
        data = serialize_message(String(data=json.dumps(document)))
        self._parameters_publisher.publish(data)
        now = self._now_ns()
        self._record(self._parameters_publisher.topic_name, data, now, now)

    # Queries ----------------------------------------------------------------------------

    def _on_contacts(self, data: bytes, info: Mapping[str, Any]) -> None:
        if self._recorder is not None:
            received = int(info.get('received_timestamp') or 0) if info else 0
            log_ns = received or self._now_ns()
            sent = int(info.get('source_timestamp') or 0) if info else 0
            self._recorder.record(self._contacts.topic_name, data, log_ns, sent or log_ns)
        self._sequence += 1
        self._latest_query = data
        self._evaluate_and_publish(data)

    def _evaluate_and_publish(self, data: bytes) -> QueryOutcome:
        try:
            outcome = evaluate_query(data, self._settings, self._clock_ns)
        except Exception as error:  # noqa: B902 - the node must answer whatever happens
            self._statistics.internal_errors += 1
            self.get_logger().error(f'internal error evaluating a query:\n'
                                    f'{traceback.format_exc()}')
            outcome = QueryOutcome.rejected(answer_header(data, self._clock_ns),
                                            self._settings, f'internal error: {error!r}')
        self._latest = outcome
        self._publish(outcome)
        return outcome

    def _publish(self, outcome: QueryOutcome) -> None:
        data = outcome_to_cdr(outcome)
        self._result_publisher.publish(data)       # the answer first; bookkeeping after
        if self._recorder is not None:
            now = self._now_ns()
            self._recorder.record(self._result_publisher.topic_name, data, now, now)
        self._statistics.queries += 1
        self._statistics.add(outcome)
        if self._publish_markers and self._marker_publisher.get_subscription_count() > 0:
            self._marker_publisher.publish(self._markers(outcome))

    def _markers(self, outcome: QueryOutcome) -> MarkerArray:
        if outcome.error is not None:
            return MarkerArray(markers=[Marker(header=outcome.header,
                                               action=Marker.DELETEALL)])
        settings = outcome.settings
        return results_to_marker_array(
            outcome.grasps, outcome.results, outcome.header,
            max_grasps=self.get_parameter('max_marker_grasps').value,
            normal_direction=settings.normal_direction, friction=settings.friction,
            cone_edges=settings.cone_edges)

    def _on_evaluate(self, request: Trigger.Request,
                     response: Trigger.Response) -> Trigger.Response:
        self._request_ns, self._request = self._now_ns(), request
        if self._latest is None:
            response.success = False
            response.message = to_json({
                'stamp': None, 'frame_id': None, 'sequence': self._sequence,
                'error': f'no contacts query received yet on {self._contacts.topic_name}',
                'parameters': self._settings.as_dict(), 'results': []})
            return response
        outcome = self._latest
        if outcome.settings != self._settings and self._latest_query is not None:
            outcome = self._evaluate_and_publish(self._latest_query)
        response.success = outcome.all_force_closure
        response.message = outcome_to_json(outcome, self._sequence)
        return response

    # Health -----------------------------------------------------------------------------

    def _recorder_values(self) -> Dict[str, Union[str, int]]:
        recorder = self._recorder
        if recorder is None:
            state = f'error: {self._recorder_error}' if self._recorder_error else 'off'
            return {'recorder': state, 'bag': '', 'recorded_messages': 0,
                    'recorder_dropped': 0}
        return {'recorder': recorder.state, 'bag': recorder.writer.path,
                'recorded_messages': recorder.written, 'recorder_dropped': recorder.dropped}

    def _publish_health(self) -> None:
        statistics = self._statistics
        mean = (statistics.eval_time_total_us / statistics.grasps
                if statistics.grasps else 0.0)
        recording = self._recorder_values()
        values = {
            'queries': statistics.queries, 'grasps': statistics.grasps,
            'invalid_inputs': statistics.invalid_inputs,
            'internal_errors': statistics.internal_errors,
            'mean_eval_time_us': mean, 'max_eval_time_us': statistics.eval_time_max_us,
            **recording,
        }
        message = f'{statistics.queries} queries, {statistics.grasps} grasps'
        level = DiagnosticStatus.OK
        if statistics.internal_errors or recording['recorder_dropped']:
            level = DiagnosticStatus.WARN
        if str(recording['recorder']).startswith('error'):
            level = DiagnosticStatus.ERROR
            message += f"; recorder {recording['recorder']}"
        elif recording['recorder_dropped']:
            message += f"; recorder dropped {recording['recorder_dropped']} messages"
        status = DiagnosticStatus(
            level=level, name=f'{self.get_name()}: node', hardware_id='',
            message=message,
            values=[KeyValue(key=k, value=repr(v) if isinstance(v, float) else str(v))
                    for k, v in values.items()])
        self._health_publisher.publish(DiagnosticArray(
            header=Header(stamp=self.get_clock().now().to_msg()), status=[status]))


class _StopRequest:
    """
    SIGINT / SIGTERM handler that asks :func:`main`'s loop to stop between callbacks.

    A second SIGINT before the loop stopped (a callback that takes long) raises
    KeyboardInterrupt there, as Python's default handler would; once the node is closing
    (the bag being finished), further signals are ignored.
    """

    def __init__(self) -> None:
        self.signal: Optional[int] = None
        self.closing = False
        self._previous: Dict[int, Any] = {}

    def __call__(self, signum: int, frame: Any) -> None:
        if self.closing:
            return
        if self.signal is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signal = signum

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # signals can only be handled on the main thread
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous[signum] = signal.signal(signum, self)

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()


def main(args: Optional[Sequence[str]] = None) -> int:
    """
    Run the node until SIGINT or SIGTERM.

    rclpy's own signal handlers are not installed: they shut the context down at once,
    possibly in the middle of a callback.  Instead SIGINT and SIGTERM set a flag that the
    spin loop checks between callbacks (at least every :data:`SPIN_PERIOD_S`); then the
    node is destroyed, which closes the bag (summary, indexes, metadata.yaml), and the
    process exits with status 0.  A second SIGINT interrupts a callback that is still
    running; signals that arrive while the bag is being closed are ignored.

    Parameters
    ----------
    args : sequence of str, optional
        Command line, program name first (``sys.argv`` by default); ``--ros-args`` and
        what follows it (``-p name:=value``, ``--params-file FILE``) are ROS's.

    Returns
    -------
    int
        0 on a clean shutdown, 1 if the bag could not be closed cleanly, 2 if a start-up
        parameter was refused.

    """
    stop = _StopRequest()
    stop.install()
    node = None
    status = 0
    try:
        rclpy.init(args=list(args) if args is not None else sys.argv,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = GraspQualityNode()
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        try:
            while stop.signal is None and node.context.ok():
                executor.spin_once(timeout_sec=SPIN_PERIOD_S)
        finally:
            executor.shutdown(timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, InvalidParameterValueException) as error:
        print(f'{NODE_NAME}: refusing to start: {error}', file=sys.stderr)
        status = 2
    finally:
        stop.closing = True
        if node is not None:
            if not node.stop_recording():
                status = 1
            node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    return status


if __name__ == '__main__':
    sys.exit(main())
