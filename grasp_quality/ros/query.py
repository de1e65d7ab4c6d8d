"""
Query evaluation: the bytes of one contacts message in, its outcome out.

:func:`evaluate_query` is what the node does with each message it receives on ``~/contacts``
and what :mod:`grasp_quality.replay` does with each recorded one: read the cloud, group its
contacts into grasps, check the query against its limits, evaluate every admitted grasp
with the core, and say why anything was refused.  The outcome is then written as the
``~/result`` message (:func:`outcome_to_cdr`) and as the ``~/evaluate`` service's JSON
(:func:`outcome_to_json`).

Every query is checked against its limits (:mod:`grasp_quality.ros.limits`) before any
evaluation, and is evaluated in steps of bounded work (:class:`QueryEvaluation`), between
which the node answers its other callbacks.  The settings and the outcome types are
:mod:`grasp_quality.ros.outcome`'s.
"""

import time
from typing import Any, Callable, Dict, List, Optional, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from .batch_parts import concatenate_results, with_refused
from .cdr import read_header
from .contact_cloud import (cdr_to_contacts, cloud_to_contacts, CloudFormatError,
                            ContactCloud, contacts_to_cdr, grasps_to_cdr)
from .grouping import group_contacts, GroupedContacts
from .header import stamp_to_header
from .limits import grasp_refusal, grasp_work, query_refusal
from .outcome import EvaluationSettings, QueryOutcome
from .result_message import (query_error_to_cdr, query_error_to_diagnostic_array,
                             result_to_cdr, results_to_cdr, results_to_diagnostic_array)
from ..core import BatchResult, GraspResult
from ..core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from ..files.report import result_to_dict, to_json


#: Start of the ERROR text of a query whose evaluation a stop request interrupted.
INTERRUPTED_PREFIX = 'interrupted: the node is stopping'


#: Estimated work (:mod:`~grasp_quality.ros.limits` units, about 0.1 us each) one step of a
#: :class:`QueryEvaluation` does: the node answers other callbacks between steps.
STEP_WORK = 2_500_000
#: Estimated work of reading and grouping one contact of a cloud (1,000,000: 0.15 s).
READ_WORK_PER_POINT = 1.5
#: Estimated work of writing one grasp's status into the answer (250,000 grasps: 1.8 s).
ANSWER_WORK_PER_GRASP = 70.0


class QueryEvaluation:
    """
    The evaluation of one query, done in steps of bounded work.

    Each :meth:`step` does about ``budget`` estimated work (:func:`~.limits.grasp_work`):
    the first reads and groups the cloud and checks the limits, every step evaluates the
    next grasps, at least one, while the step's budget lasts.  A query evaluated in steps
    has the outcome of the same query evaluated at once (:func:`evaluate_query` is its
    steps run to the end).

    Parameters
    ----------
    data : bytes or None
        The CDR bytes received on ``~/contacts``; None with ``cloud``.
    settings : EvaluationSettings
        What the query is evaluated with, to its end.
    clock_ns : callable
        The time (ns) to stamp the answer to a query whose header cannot be read.
    cloud : ContactCloud, optional
        The query already read (then ``data`` is None).

    Attributes
    ----------
    settings : EvaluationSettings
        As given.
    outcome : QueryOutcome or None
        Set by the step that completes the evaluation.

    """

    def __init__(self, data: Optional[bytes], settings: EvaluationSettings,
                 clock_ns: Callable[[], int] = time.time_ns,
                 cloud: Optional[ContactCloud] = None) -> None:
        self.settings = settings
        self.outcome: Optional[QueryOutcome] = None
        self._data = data
        self._clock_ns = clock_ns
        self._cloud = cloud
        self._grasps: Optional[GroupedContacts] = None
        self._admitted = np.zeros(0, dtype=np.int64)
        self._refused: Dict[int, str] = {}
        self._arrays: Tuple[Any, Any, Any] = ((), (), settings.friction)
        self._work = np.zeros(1)            # work before each admitted grasp, cumulative
        self._evaluated = 0
        self._parts: List[BatchResult] = []

    @property
    def done(self) -> bool:
        """Tell whether the outcome is complete."""
        return self.outcome is not None

    @property
    def answer_work(self) -> float:
        """Return the estimated work of writing the answer (:data:`ANSWER_WORK_PER_GRASP`)."""
        outcome = self.outcome
        if outcome is not None and (outcome.error is not None or outcome.result is not None):
            return ANSWER_WORK_PER_GRASP          # one status, whatever the cloud holds
        return ANSWER_WORK_PER_GRASP * (len(self._grasps) if self._grasps is not None else 1)

    def step(self, budget: float = STEP_WORK) -> bool:
        """
        Do about ``budget`` of the evaluation's remaining work (at least one grasp).

        Returns
        -------
        bool
            True when the evaluation is complete (:attr:`outcome` is set).

        """
        spent = 0.0
        if self._grasps is None and self.outcome is None:
            spent = self._read()
        total = len(self._admitted)
        while self.outcome is None and self._evaluated < total and spent < budget:
            start = self._evaluated
            stop = int(np.searchsorted(self._work, self._work[start] + budget - spent,
                                       side='right')) - 1
            stop = min(max(stop, start + 1), total)
            self._parts.append(self._evaluate(start, stop))
            spent += self._work[stop] - self._work[start]
            self._evaluated = stop
        if self.outcome is None and self._evaluated == total:
            self._finish()
        return self.done

    def interrupted_outcome(self) -> QueryOutcome:
        """
        Return the answer of this query when the node stops before it is complete.

        Returns
        -------
        QueryOutcome
            :attr:`outcome` if complete, else an ERROR starting :data:`INTERRUPTED_PREFIX`:
            ``interrupted: the node is stopping: interrupted after N of M grasps``.

        """
        if self.outcome is not None:
            return self.outcome
        header = (answer_header(self._data, self._clock_ns) if self._data is not None
                  else self._cloud_header())
        return QueryOutcome.rejected(
            header, self.settings, f'{INTERRUPTED_PREFIX}: interrupted after '
            f'{self._evaluated} of {len(self._admitted)} grasps')

    def _cloud_header(self) -> Header:
        return stamp_to_header(self._cloud.frame_id, self._cloud.stamp)

    def _read(self) -> float:
        """Read and group the cloud and check the limits; return the work it took."""
        settings = self.settings
        if self._cloud is None:
            try:
                self._cloud = cdr_to_contacts(self._data, max_points=settings.limits.max_points)
            except CloudFormatError as error:
                self.outcome = QueryOutcome.rejected(answer_header(self._data, self._clock_ns),
                                                     settings, str(error))
                return 0.0
        cloud = self._cloud
        work = READ_WORK_PER_POINT * len(cloud)
        checks = (settings.limits, settings.methods, settings.cone_edges,
                  settings.measure_work)
        if not cloud.has_grasp_ids:        # one grasp, a planner's single query
            n_contacts = len(cloud)
            why = (grasp_refusal(n_contacts, *checks)
                   or query_refusal(n_contacts, *checks))
            if why is None:
                friction = settings.friction if cloud.friction is None else cloud.friction
                result = settings.evaluator.evaluate_one(cloud.points, cloud.normals, friction)
            else:
                result = GraspResult.invalid(settings.methods[0], why, n_contacts, 3)
            self.outcome = QueryOutcome.one_grasp(cloud, settings, result)
            return work
        grasps = self._grasps = group_contacts(cloud)
        counts = grasps.counts
        # grasp_refusal grows with n: when the largest grasp is admitted, every grasp is.
        if counts.size and grasp_refusal(int(counts.max()), *checks) is not None:
            for n_contacts in np.unique(counts).tolist():
                why = grasp_refusal(n_contacts, *checks)
                if why is not None:
                    self._refused.update(dict.fromkeys(
                        np.flatnonzero(counts == n_contacts).tolist(), why))
        admitted = np.setdiff1d(np.arange(len(grasps)),
                                np.fromiter(self._refused, dtype=np.int64))
        why = query_refusal(counts[admitted], *checks)
        if why is not None:
            self.outcome = QueryOutcome(cloud.stamp, cloud.frame_id, settings, None, None, why)
            return work
        self._admitted = admitted
        self._work = np.concatenate([[0.0], np.cumsum(grasp_work(counts[admitted], *checks[1:]))])
        stacked = None if self._refused else grasps.stacked()
        if stacked is not None:            # (B, n, 3) arrays take the engine's fastest path
            points, normals, friction = stacked
        else:
            chosen = admitted.tolist()
            points = [grasps.points[i] for i in chosen]
            normals = [grasps.normals[i] for i in chosen]
            friction = (None if grasps.friction is None
                        else [grasps.friction[i] for i in chosen])
        self._arrays = (points, normals, settings.friction if friction is None else friction)
        return work

    def _evaluate(self, start: int, stop: int) -> BatchResult:
        points, normals, friction = self._arrays
        if not isinstance(friction, float):
            friction = friction[start:stop]
        return self.settings.evaluator(points[start:stop], normals[start:stop], friction)

    def _finish(self) -> None:
        settings, cloud, grasps = self.settings, self._cloud, self._grasps
        if self._refused and not self._parts:       # every grasp refused
            results = settings.evaluator.stack([
                GraspResult.invalid(settings.methods[0], self._refused[index], int(n), 3)
                for index, n in enumerate(grasps.counts.tolist())])
        else:
            if not self._parts:                     # an empty batch
                self._parts.append(self._evaluate(0, 0))
            results = concatenate_results(self._parts)
            if self._refused:
                results = with_refused(results, self._admitted, len(grasps), self._refused,
                                       grasps.counts)
        self._parts = []
        self.outcome = QueryOutcome(cloud.stamp, cloud.frame_id, settings, grasps, results, None)


def evaluate_contacts(cloud: ContactCloud, settings: EvaluationSettings) -> QueryOutcome:
    """
    Evaluate every grasp of a parsed contacts cloud, within the settings' limits.

    Parameters
    ----------
    cloud : ContactCloud
        The query's contacts; a ``friction`` field overrides ``settings.friction`` contact
        by contact.
    settings : EvaluationSettings
        Parameters to evaluate with, limits included.

    Returns
    -------
    QueryOutcome
        Results; invalid grasps, and grasps over a grasp limit, are marked in them; a query
        over ``max_query_work`` is rejected as a whole.

    """
    evaluation = QueryEvaluation(None, settings, cloud=cloud)
    while not evaluation.step():
        pass
    return evaluation.outcome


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
                   clock_ns: Callable[[], int] = time.time_ns) -> QueryOutcome:
    """
    Evaluate a serialized contacts message, as the node does with what it receives.

    The bytes are read directly (:func:`~grasp_quality.ros.contact_cloud.cdr_to_contacts`);
    the outcome equals :func:`evaluate_message` of the deserialized message, and that of
    the node, which takes the same :class:`QueryEvaluation` steps with other callbacks
    between them.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/contacts``.
    settings : EvaluationSettings
        Parameters to evaluate with, limits included.
    clock_ns : callable
        The time (ns) to stamp the answer to a query whose header cannot be read.

    Returns
    -------
    QueryOutcome
        Results, or the reason the bytes could not be used.

    """
    evaluation = QueryEvaluation(data, settings, clock_ns)
    while not evaluation.step():
        pass
    return evaluation.outcome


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
    (column-wise, no message objects), the one result of a query of one grasp through
    :func:`~grasp_quality.ros.result_message.result_to_cdr`; a rejected query's one status through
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
        return result_to_cdr(outcome.result, 0, outcome.stamp, outcome.frame_id)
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
