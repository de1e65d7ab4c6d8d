"""
Query evaluation: the bytes of one contacts message in, its outcome out.

:func:`evaluate_query` is what the node does with each message it receives on ``~/contacts``
and what :mod:`grasp_quality.replay` does with each recorded one: read the cloud, group its
contacts into grasps, check the query against its limits, evaluate every admitted grasp
with the core, and say why anything was refused.  The outcome is then written as the
``~/result`` message (:func:`outcome_to_cdr`) and as the ``~/evaluate`` service's JSON
(:func:`outcome_to_json`).

Every query is checked against its limits (:mod:`grasp_quality.ros.limits`) before any
evaluation.
"""

from dataclasses import dataclass, fields, replace
from functools import cached_property
import math
import time
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from .cdr import read_header
from .contact_cloud import (cdr_to_contacts, cloud_to_contacts, CloudFormatError,
                            ContactCloud, contacts_to_cdr, grasps_to_cdr)
from .grouping import group_contacts, GroupedContacts
from .header import stamp_to_header
from .limits import (grasp_refusal, LIMIT_NAMES, limits_from_record, query_refusal,
                     QueryLimits)
from .result_message import (query_error_to_cdr, query_error_to_diagnostic_array,
                             results_to_cdr, results_to_diagnostic_array)
from ..core import BatchEvaluator, BatchResult, GraspResult
from ..core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from ..files.report import result_to_dict, to_json


class QueryInterrupted(Exception):
    """Raised inside :func:`evaluate_query` when its ``interrupted`` callback says stop."""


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
    limits : QueryLimits
        What one query may cost.

    """

    friction: float
    cone_edges: int
    methods: Tuple[str, ...]
    normal_direction: str
    torque_origin: Tuple[float, float, float]
    object_radius: float
    limits: QueryLimits = QueryLimits()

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
            object_radius`` and the limits by parameter name (``max_points_per_message``,
            ...), the inverse of :meth:`from_record`.

        """
        return {'friction': self.friction, 'cone_edges': self.cone_edges,
                'methods': list(self.methods), 'normal_direction': self.normal_direction,
                'torque_origin': list(self.torque_origin),
                'object_radius': self.object_radius,
                **{LIMIT_NAMES[f.name]: getattr(self.limits, f.name)
                   for f in fields(QueryLimits)}}

    @classmethod
    def from_record(cls, data: Mapping[str, Any]) -> 'EvaluationSettings':
        """
        Rebuild settings from :meth:`to_record` data (e.g. read back from a bag).

        Parameters
        ----------
        data : mapping
            The keys of :meth:`to_record`; a limit that is missing (a bag recorded before
            it existed) takes its default, and ``max_points`` is read as
            ``max_points_per_message``.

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
                   object_radius=float(data['object_radius']), limits=limits_from_record(data))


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
        return stamp_to_header(self.frame_id, self.stamp)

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


def _with_refused(results: Optional[BatchResult], admitted: np.ndarray, count: int,
                  refused: Dict[int, str], counts: np.ndarray) -> BatchResult:
    """Spread the results of the admitted grasps over ``count``; the rest are invalid."""
    def spread(values: Any, fill: Any) -> Any:
        if isinstance(values, np.ndarray):
            out = np.full(count, fill, dtype=values.dtype)
            out[admitted] = values
            return out
        out_list = [fill] * count
        for index, value in zip(admitted.tolist(), values):
            out_list[index] = value
        return out_list

    fills = {'errors': None, 'friction': math.nan, 'eval_time_us': 0.0}
    changes = {}
    for item in fields(BatchResult):
        value = getattr(results, item.name)
        if isinstance(value, dict):
            changes[item.name] = {key: spread(column, '' if isinstance(column, list) else 0)
                                  for key, column in value.items()}
        elif isinstance(value, (np.ndarray, list)):
            fill = fills.get(item.name, 0)
            if item.name not in fills and isinstance(value, np.ndarray) and (
                    value.dtype.kind == 'f'):
                fill = math.nan
            changes[item.name] = spread(value, fill)
    merged = replace(results, **changes)
    for index, error in refused.items():
        merged.errors[index] = error
        merged.n_contacts[index] = counts[index]
        merged.dimension[index] = 3
    return merged


def evaluate_contacts(cloud: ContactCloud, settings: EvaluationSettings,
                      interrupted: Optional[Callable[[], bool]] = None) -> QueryOutcome:
    """
    Evaluate every grasp of a parsed contacts cloud, within the settings' limits.

    Parameters
    ----------
    cloud : ContactCloud
        The query's contacts; a ``friction`` field overrides ``settings.friction`` contact
        by contact.
    settings : EvaluationSettings
        Parameters to evaluate with, limits included.
    interrupted : callable, optional
        Asked between slices of the evaluation (every few thousand grasps); when it
        returns True, :class:`QueryInterrupted` is raised.

    Returns
    -------
    QueryOutcome
        Results; invalid grasps, and grasps over a grasp limit, are marked in them; a query
        over ``max_query_work`` is rejected as a whole.

    Raises
    ------
    QueryInterrupted
        ``interrupted`` returned True.

    """
    checks = (settings.limits, settings.methods, settings.cone_edges)
    if not cloud.has_grasp_ids:        # one grasp, a planner's single query
        n_contacts = len(cloud)
        counts = np.array([n_contacts])
        why = (grasp_refusal(n_contacts, *checks)
               or query_refusal(counts, *checks))
        if why is None:
            friction = settings.friction if cloud.friction is None else cloud.friction
            result = settings.evaluator.evaluate_one(cloud.points, cloud.normals, friction)
        else:
            result = GraspResult.invalid(settings.methods[0], why, n_contacts, 3)
        return QueryOutcome.one_grasp(cloud, settings, result)
    grasps = group_contacts(cloud)
    counts = grasps.counts
    refused: Dict[int, str] = {}
    # grasp_refusal grows with n: when the largest grasp is admitted, every grasp is.
    if counts.size and grasp_refusal(int(counts.max()), *checks) is not None:
        for n_contacts in np.unique(counts).tolist():
            why = grasp_refusal(n_contacts, *checks)
            if why is not None:
                refused.update(dict.fromkeys(np.flatnonzero(counts == n_contacts).tolist(),
                                             why))
    admitted = np.setdiff1d(np.arange(len(grasps)), np.fromiter(refused, dtype=np.int64))
    why = query_refusal(counts[admitted], *checks)
    if why is not None:
        return QueryOutcome(cloud.stamp, cloud.frame_id, settings, None, None, why)

    def progress(done: int, total: int) -> None:
        if interrupted is not None and interrupted():
            raise QueryInterrupted(f'interrupted after {done} of {total} grasps')

    if refused:
        if not admitted.size:
            results = settings.evaluator.stack([
                GraspResult.invalid(settings.methods[0], refused[index], int(n), 3)
                for index, n in enumerate(counts.tolist())])
            return QueryOutcome(cloud.stamp, cloud.frame_id, settings, grasps, results, None)
        chosen = admitted.tolist()
        friction = (settings.friction if grasps.friction is None
                    else [grasps.friction[i] for i in chosen])
        results = settings.evaluator([grasps.points[i] for i in chosen],
                                     [grasps.normals[i] for i in chosen], friction,
                                     progress=progress)
        results = _with_refused(results, admitted, len(grasps), refused, grasps.counts)
        return QueryOutcome(cloud.stamp, cloud.frame_id, settings, grasps, results, None)
    points, normals, friction = grasps.points, grasps.normals, grasps.friction
    stacked = grasps.stacked()
    if stacked is not None:            # (B, n, 3) arrays take the engine's fastest path
        points, normals, friction = stacked
    if friction is None:
        friction = settings.friction
    results = settings.evaluator(points, normals, friction, progress=progress)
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
        cloud = cloud_to_contacts(msg, max_points=settings.limits.max_points)
    except CloudFormatError as error:
        return QueryOutcome.rejected(msg.header, settings, str(error))
    return evaluate_contacts(cloud, settings)


def evaluate_query(data: bytes, settings: EvaluationSettings,
                   clock_ns: Callable[[], int] = time.time_ns,
                   interrupted: Optional[Callable[[], bool]] = None) -> QueryOutcome:
    """
    Evaluate a serialized contacts message, as the node does with what it receives.

    The bytes are read directly (:func:`~grasp_quality.ros.contact_cloud.cdr_to_contacts`);
    the outcome equals :func:`evaluate_message` of the deserialized message.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/contacts``.
    settings : EvaluationSettings
        Parameters to evaluate with, limits included.
    clock_ns : callable
        The time (ns) to stamp the answer to a query whose header cannot be read.
    interrupted : callable, optional
        As for :func:`evaluate_contacts`.

    Returns
    -------
    QueryOutcome
        Results, or the reason the bytes could not be used.

    Raises
    ------
    QueryInterrupted
        ``interrupted`` returned True.

    """
    try:
        cloud = cdr_to_contacts(data, max_points=settings.limits.max_points)
    except CloudFormatError as error:
        return QueryOutcome.rejected(answer_header(data, clock_ns), settings, str(error))
    return evaluate_contacts(cloud, settings, interrupted)


def _to_time(nanoseconds: int) -> Time:
    seconds, rest = divmod(int(nanoseconds), 1_000_000_000)
    return Time(sec=seconds, nanosec=rest)


def warm_up_queries() -> List[bytes]:
    """Return queries that reach every compiled kernel: one grasp, a batch, an invalid grasp."""
    invalid = FIG2_OUTWARD.copy()
    invalid[1] = 0.0
    batch = grasps_to_cdr(np.stack([FIG2_POINTS] * 2), np.stack([FIG2_OUTWARD, invalid]),
                          friction=0.5)
    return [contacts_to_cdr(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, dtype=np.float64),
            contacts_to_cdr(FIG2_POINTS, invalid, dtype=np.float64),
            batch]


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
    peeked = read_header(data)
    if peeked is None:
        return Header(stamp=_to_time(clock_ns()))
    return stamp_to_header(peeked[2], peeked[:2])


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

    Results go through :func:`grasp_quality.ros.result_message.results_to_cdr`
    (column-wise, no message objects); a rejected query's one status through
    :func:`grasp_quality.ros.result_message.query_error_to_cdr`.  Either decodes to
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
        return query_error_to_cdr(outcome.error, outcome.stamp, outcome.frame_id,
                                  outcome.settings.methods[0])
    if outcome.result is not None:
        return results_to_cdr([outcome.result], [0], outcome.stamp, outcome.frame_id)
    return results_to_cdr(outcome.results, outcome.grasps.ids, outcome.stamp,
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
