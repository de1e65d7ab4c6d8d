"""
The grasp_quality ROS 2 node: contacts in, answers, statuses, markers and health out.

Interface: the names of :mod:`.interface`, what each carries in README's table (the answer's
rows are :mod:`.result_cloud`'s), and ``/diagnostics`` (health, once a second).

Every query gets exactly one answer within the limits of :mod:`grasp_quality.service.limits`,
in arrival order: a small one in the callback that received it (which then takes the messages
waiting behind it, for up to ``TAKE_AHEAD_S``), a large one as a job of the
:class:`~grasp_quality.service.query_queue.QueryQueue` worked through in steps of about a
quarter of a second from a guard condition, other callbacks running between steps (at most
``qos_depth`` jobs; one more is refused at once, NODE_BUSY).  Each answer is serialised once;
those bytes are published and recorded (docs/bag-format.md) by a
:class:`~grasp_quality.bag.BackgroundRecorder` off the executor thread: the bytes received
(the middleware's receive time, the sender's publish time), the bytes published, every
settings change and the service's events; times the node takes are system time, strictly
increasing.  On SIGINT or SIGTERM :func:`~.node_main.main` stops between two steps, refuses
what is not evaluated yet (INTERRUPTED) and closes the bag.
"""

import concurrent.futures
from concurrent.futures import ThreadPoolExecutor
import json
import os
import time
import traceback
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.service_introspection import ServiceIntrospectionState
from rclpy.task import Future
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from .answer_auth import read_key_file
from .health import health_status
from .interface import (CONTACTS_TOPIC, CONTACTS_TYPE, EVALUATE_EVENT_TYPE, EVALUATE_SERVICE,
                        MARKERS_TOPIC, NODE_NAME, PARAMETERS_TOPIC, PARAMETERS_TYPE,
                        RESULT_TOPIC, RESULT_TYPE, STATUSES_TOPIC)
from .markers import outcome_to_markers
from .parameters import (parameter_to_json, ParameterError, PARAMETERS,
                         settings_from_parameters, validate_parameter)
from .query_message import answer_header, read_query
from .result_cloud import outcome_to_cdr
from .statuses import outcome_to_statuses
from .warm_up import warm_up
from ..bag import BackgroundRecorder, BagError, BagWriter
from ..core.codes import Code
from ..files.report import to_json
from ..service.counters import Statistics
from ..service.evaluation import STEP_WORK
from ..service.outcome import QueryOutcome
from ..service.query_queue import Answered, QueryQueue

#: Seconds between two warnings about dropped bag messages.
DROP_WARNING_PERIOD_S = 5.0
#: Seconds a contacts callback goes on taking the messages waiting behind its query (each
#: once the one before is answered): other callbacks wait at most this beyond a query.
TAKE_AHEAD_S = 0.02
#: Seconds :meth:`GraspQualityNode.stop_recording` waits for the writer to drain and close.
RECORDER_CLOSE_TIMEOUT_S = 30.0
#: Estimated work (limits units) of the ``~/evaluate`` JSON of one grasp (25,000: 0.9 s).
JSON_WORK_PER_GRASP = 360.0
#: The output publishers take no QoS event handlers: rclpy checks a node's handlers on every
#: executor pass before its subscriptions (20-30 us of a one-grasp call); a subscriber that
#: does not fit is warned about by its own node, a client by the contacts subscription's.
QUIET = {'event_callbacks': PublisherEventCallbacks(use_default_callbacks=False)}


class GraspQualityNode(Node):
    """
    Evaluate the grasps in each contacts message and publish the verdicts.

    Parameters
    ----------
    **kwargs
        For :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    """

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        # Values from the command line or a params file bypass the on-set callback.
        for name in PARAMETERS:
            reason = validate_parameter(self.get_parameter(name))
            if reason:
                raise ParameterError(reason)
        self._statistics = Statistics()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._apply_parameters()
        self._sequence = 0
        self._latest_query: Optional[bytes] = None
        self._latest: Optional[QueryOutcome] = None
        self._last_ns = 0
        self._recorder: Optional[BackgroundRecorder] = None
        self._recorder_error = ''
        self._locked = bool(self.get_parameter('lock_parameters').value)
        self._key = self._read_key()
        self._service_events = 0
        # Before the topics exist: nobody finds the node until it can answer at once.
        self._warm_up()

        depth = self.get_parameter('qos_depth').value
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._result_publisher = self.create_publisher(
            PointCloud2, '~/' + RESULT_TOPIC, qos, **QUIET)
        self._statuses_publisher = self.create_publisher(
            DiagnosticArray, '~/' + STATUSES_TOPIC, qos, **QUIET)
        self._max_status_grasps = int(self.get_parameter('max_status_grasps').value)
        # Queries wait here in arrival order and are worked through in steps, one step per
        # call of the guard's callback, other callbacks between them.
        self._queries = QueryQueue(depth)
        # A thread for a large query's ~/evaluate JSON; its jobs and the futures they complete.
        self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix='grasp_quality')
        self._writing: List[Tuple[concurrent.futures.Future, Future]] = []
        self._work_guard = self.create_guard_condition(self._work)
        self._marker_publisher = self.create_publisher(
            MarkerArray, '~/' + MARKERS_TOPIC, qos, **QUIET)
        self._parameters_publisher = self.create_publisher(
            String, '~/' + PARAMETERS_TOPIC, latched, **QUIET)
        self._health_publisher = self.create_publisher(
            DiagnosticArray, '/diagnostics', 10, **QUIET)
        # Raw bytes: the message is decoded here, so a malformed one is an answered query,
        # and the exact bytes received stay available for recording.
        self._contacts = self.create_subscription(PointCloud2, '~/' + CONTACTS_TOPIC,
                                                  self._on_contacts, qos, raw=True)
        # A call that waits for a re-evaluation holds its callback group until answered: a
        # group of its own keeps the node's other callbacks (the steps among them) running.
        self._service = self.create_service(Trigger, '~/' + EVALUATE_SERVICE, self._on_evaluate,
                                            callback_group=ReentrantCallbackGroup())
        # rcl publishes each call's REQUEST_RECEIVED and RESPONSE_SENT events, with the
        # client's GID, on <service>/_service_event.
        self._service.configure_introspection(self.get_clock(), self._service.qos_profile,
                                              ServiceIntrospectionState.CONTENTS)
        self._event_topic = self._service.service_name + '/_service_event'
        self._start_recording(qos, latched)
        self._publish_parameters()
        self._health_timer = self.create_timer(1.0, self._publish_health)
        self.get_logger().info(
            f'ready: {self._contacts.topic_name} -> {self._result_publisher.topic_name}, '
            f'service {self._service.service_name}, '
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
            for topic, type_name, profile in (
                    (self._contacts.topic_name, CONTACTS_TYPE, qos),
                    (self._result_publisher.topic_name, RESULT_TYPE, qos),
                    (self._parameters_publisher.topic_name, PARAMETERS_TYPE, latched),
                    (self._event_topic, EVALUATE_EVENT_TYPE, self._service.qos_profile)):
                recorder.add_topic(topic, type_name, profile)
        except (OSError, BagError, LookupError, ValueError) as error:
            recorder.close()
            self._recorder_error = f'cannot record into {writer.path}: {error}'
            self.get_logger().error(f'not recording: {self._recorder_error}')
            return
        self._recorder = recorder
        # As ros2 bag record does: the events' bytes, received like any other subscriber's.
        self._events = self.create_subscription(Trigger.Event, self._event_topic,
                                                self._on_service_event,
                                                self._service.qos_profile, raw=True)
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

    def _on_recorder_drop(self, topic: str, dropped: int) -> None:
        state = self._recorder.state if self._recorder is not None else 'starting'
        self.get_logger().warning(
            f'bag recorder cannot keep up ({state}): dropped a {topic} message, '
            f'{dropped} dropped so far', throttle_duration_sec=DROP_WARNING_PERIOD_S)

    def _record_sent(self, topic: str, data: bytes) -> None:
        if self._recorder is not None:
            now = self._now_ns()
            self._recorder.record(topic, data, now, now)

    def _record_received(self, topic: str, data: bytes, info: Mapping[str, Any]) -> None:
        """Record a message received: the middleware's receive time, the sender's time."""
        if self._recorder is not None:
            received = int(info.get('received_timestamp') or 0) if info else 0
            log_ns = received or self._now_ns()
            sent = int(info.get('source_timestamp') or 0) if info else 0
            self._recorder.record(topic, data, log_ns, sent or log_ns)

    def _on_service_event(self, data: bytes, info: Mapping[str, Any]) -> None:
        with self._statistics.callback():
            self._service_events += 1
            self._record_received(self._event_topic, data, info)

    @property
    def service_events(self) -> int:
        """Return how many ``~/evaluate`` events the recorder received (0 when not recording)."""
        return self._service_events

    def _read_key(self) -> Optional[bytes]:
        path = self.get_parameter('auth_key_file').value
        if not path:
            return None
        try:
            return read_key_file(os.path.expanduser(path))
        except (OSError, ValueError) as error:
            raise ParameterError(f'auth_key_file {path!r}: {error}') from None

    def stop_recording(self, timeout: float = RECORDER_CLOSE_TIMEOUT_S) -> bool:
        """Write what is queued and close the bag; whether it closed within ``timeout`` s."""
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
        self._writer.shutdown(wait=True)
        super().destroy_node()

    def _warm_up(self) -> None:
        """
        Evaluate a grasp alone and in a batch before the topics exist (:mod:`.warm_up`).

        numba compiles the kernels on their first call (15-20 s unless ``grasp-quality
        compile`` ran, 0.2 s from its cache): the first sender would otherwise time out.
        """
        start = time.monotonic()
        warm_up(self._settings)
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
        with self._statistics.callback():
            return self._check_parameters(parameters)

    def _check_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        if self._locked:
            names = ', '.join(p.name for p in parameters)
            return SetParametersResult(
                successful=False, reason=f'parameters are locked (lock_parameters was set at '
                f'start): {names} not changed')
        for parameter in parameters:
            reason = validate_parameter(parameter)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, parameters: List[Parameter]) -> None:
        with self._statistics.callback():
            self._apply_parameters()
            self._publish_parameters()

    def _publish_parameters(self) -> None:
        document = {'node': self.get_fully_qualified_name(),
                    'settings': self._settings.to_record(),
                    'parameters': {name: parameter_to_json(self.get_parameter(name).value)
                                   for name in PARAMETERS}}
        data = serialize_message(String(data=json.dumps(document)))
        self._parameters_publisher.publish(data)
        self._record_sent(self._parameters_publisher.topic_name, data)

    # Queries ----------------------------------------------------------------------------

    def _on_contacts(self, data: bytes, info: Mapping[str, Any]) -> None:
        with self._statistics.callback():
            started = time.perf_counter()
            while data is not None:
                self._record_received(self._contacts.topic_name, data, info)
                self._sequence += 1
                self._latest_query = data
                self._queue_query(data)
                if self._queries.pending or time.perf_counter() - started > TAKE_AHEAD_S:
                    break
                # Taken here, it skips the executor's pass: +16 % node_recording_grasps_per_s.
                contacts = self._contacts
                with contacts.handle:
                    data, info = (contacts.handle.take_message(contacts.msg_type, contacts.raw)
                                  or (None, None))

    def _queue_query(self, data: bytes, future: Optional[Future] = None) -> None:
        """Queue a query with the settings in force now, or refuse it when the queue is full."""
        settings = self._settings
        if not self._queries.add(read_query(data, settings, self._clock_ns), settings, future):
            stamp, frame_id = answer_header(data, self._clock_ns)
            self._publish(Answered(QueryOutcome.refused(
                stamp, frame_id, settings, Code.NODE_BUSY, self._queries.max_waiting),
                future, 0.0))
        elif len(self._queries) == 1:
            self._step()

    def _work(self) -> None:
        with self._statistics.callback():
            for job, future in [item for item in self._writing if item[0].done()]:
                self._writing.remove((job, future))
                future.set_result(job)
            self._step()

    def _step(self) -> None:
        """Take the next step of the first query, publish what is done; come back if more."""
        for answered in self._queries.work():
            self._publish(answered)
        if self._queries.pending:
            self._work_guard.trigger()

    def _publish(self, answered: Answered) -> None:
        started = time.perf_counter()
        outcome = answered.outcome
        data = outcome_to_cdr(outcome, self._key)
        self._result_publisher.publish(data)       # the answer first; bookkeeping after
        self._record_sent(self._result_publisher.topic_name, data)
        self._latest = outcome
        self._statistics.add(outcome)
        self._statistics.interrupted += answered.interrupted
        if self._publish_markers and self._marker_publisher.get_subscription_count() > 0:
            self._marker_publisher.publish(self._markers(outcome))
        if self._statuses_publisher.get_subscription_count() > 0:
            self._statuses_publisher.publish(
                outcome_to_statuses(outcome, self._max_status_grasps))
        self._statistics.busy(answered.busy_s + time.perf_counter() - started)
        if answered.tag is not None:
            answered.tag.set_result(outcome)

    def interrupt_queries(self) -> int:
        """Answer every query waiting now (INTERRUPTED where not evaluated); how many were."""
        answered = self._queries.interrupt()
        for job in answered:
            self._publish(job)
        return sum(job.interrupted for job in answered)

    def _markers(self, outcome: QueryOutcome) -> MarkerArray:
        return outcome_to_markers(outcome, int(self.get_parameter('max_marker_grasps').value))

    async def _on_evaluate(self, request: Trigger.Request,
                           response: Trigger.Response) -> Trigger.Response:
        with self._statistics.callback():
            outcome = self._latest
            if outcome is None:
                response.success = False
                response.message = to_json({
                    'stamp': None, 'frame_id': None, 'sequence': self._sequence, 'code': 0,
                    'detail': 0,
                    'error': f'no contacts query received yet on {self._contacts.topic_name}',
                    'parameters': self._settings.as_dict(), 'results': []})
                return response
            reevaluated = None
            if outcome.settings != self._settings and self._latest_query is not None:
                # Queued behind the queries already waiting; answered on ~/result too.
                reevaluated = self._future()
                self._queue_query(self._latest_query, reevaluated)
        if reevaluated is not None:
            outcome = await reevaluated
        sequence = self._sequence
        with self._statistics.callback():
            if JSON_WORK_PER_GRASP * len(outcome.rows) > STEP_WORK:
                # A large query's JSON takes seconds: written on a thread of its own.
                written = self._future()
                job = self._writer.submit(outcome.to_json, sequence)
                job.add_done_callback(lambda _: self._work_guard.trigger())
                self._writing.append((job, written))
            else:
                written = None
                message = outcome.to_json(sequence)
        if written is not None:
            job = await written
            try:
                message = job.result()
            except Exception:  # noqa: B902 - a bug, counted, and the call still answered
                self._statistics.internal_errors += 1
                self.get_logger().error('internal error writing an answer:\n'
                                        + traceback.format_exc())
                message = to_json({'error': 'internal error: the answer could not be written'})
        response.success = outcome.all_force_closure
        response.message = message
        return response

    def _future(self) -> Future:
        return Future(executor=self.executor)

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
        with self._statistics.callback():
            status = health_status(self.get_name(), self._statistics, self._recorder_values(),
                                   len(self._queries))
            self._health_publisher.publish(DiagnosticArray(
                header=Header(stamp=self.get_clock().now().to_msg()), status=[status]))
