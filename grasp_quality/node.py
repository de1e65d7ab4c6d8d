"""
The grasp_quality ROS 2 node: contacts in, verdicts, qualities and markers out.

Interface (names relative to the node, ``/grasp_quality/...`` by default):

* ``~/contacts`` (sensor_msgs/PointCloud2, subscribed): one query per message; fields
  ``x y z normal_x normal_y normal_z`` and optionally ``grasp_id`` and ``friction``.
* ``~/result`` (diagnostic_msgs/DiagnosticArray): one per query, one status per grasp.
* ``~/evaluate`` (std_srvs/Trigger): the verdict on the most recent query, as JSON.
* ``~/markers`` (visualization_msgs/MarkerArray): the latest query's contacts and cones.
* ``/diagnostics``: the node's health, once a second.

Data flows one way: bytes -> PointCloud2 -> contacts (``ros_conversion``) -> the core ->
results -> messages.  Every query gets a result, whatever is wrong with it.
"""

from dataclasses import dataclass
import math
import sys
import traceback
from typing import List, Optional, Sequence, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from .core import BatchResult, evaluate_batch, METHODS
from .core.contacts import NORMAL_DIRECTIONS
from .report import result_to_dict, to_json
from .ros_conversion import (CloudFormatError, group_contacts, GroupedContacts,
                             parse_contact_cloud, query_error_to_diagnostic_array,
                             results_to_diagnostic_array, results_to_marker_array)

NODE_NAME = 'grasp_quality'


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

    def as_dict(self) -> dict:
        """Return the settings as plain JSON-ready data."""
        return {'friction': self.friction, 'cone_edges': self.cone_edges,
                'methods': list(self.methods), 'normals': self.normal_direction,
                'torque_origin': list(self.torque_origin),
                'object_radius': self.object_radius}


@dataclass(frozen=True)
class QueryOutcome:
    """
    The evaluation of one contacts message.

    Attributes
    ----------
    header : std_msgs.msg.Header
        The query's header (stamp identifies it, frame_id is the object frame).
    settings : EvaluationSettings
        What it was evaluated with.
    grasps : GroupedContacts or None
        The contacts, grouped by grasp id; None when the message was unusable.
    results : BatchResult or None
        One result per grasp, in ``grasps.ids`` order.
    error : str or None
        Why the whole message was rejected, if it was.

    """

    header: Header
    settings: EvaluationSettings
    grasps: Optional[GroupedContacts]
    results: Optional[BatchResult]
    error: Optional[str]

    @property
    def all_force_closure(self) -> bool:
        """Tell whether the query was valid and every grasp in it is force closure."""
        return (self.error is None and self.results is not None and len(self.results) > 0
                and bool(self.results.force_closure.all()))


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
        return QueryOutcome(msg.header, settings, None, None, str(error))
    grasps = group_contacts(cloud)
    friction = grasps.friction if grasps.friction is not None else settings.friction
    results = evaluate_batch(grasps.points, grasps.normals, friction=friction,
                             cone_edges=settings.cone_edges, method=settings.methods,
                             normal_direction=settings.normal_direction,
                             torque_origin=settings.torque_origin,
                             object_radius=settings.object_radius or None)
    return QueryOutcome(msg.header, settings, grasps, results, None)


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
    if outcome.results is not None:
        results = [result_to_dict(int(grasp_id), result)
                   for grasp_id, result in zip(outcome.grasps.ids, outcome.results)]
    stamp = outcome.header.stamp
    return to_json({
        'stamp': {'sec': int(stamp.sec), 'nanosec': int(stamp.nanosec)},
        'frame_id': outcome.header.frame_id, 'sequence': sequence,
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
        if outcome.results is None:
            self.invalid_inputs += 1
            return
        times = outcome.results.eval_time_us
        self.grasps += len(outcome.results)
        self.invalid_inputs += int((~outcome.results.valid).sum())
        if times.size:
            self.eval_time_total_us += float(times.sum())
            self.eval_time_max_us = max(self.eval_time_max_us, float(times.max()))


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
}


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
    if parameter.name == 'torque_origin':
        if len(value) != 3 or not all(math.isfinite(v) for v in value):
            return f'torque_origin must be 3 finite numbers, got {list(value)!r}'
    return ''


class GraspQualityNode(Node):
    """Evaluate the grasps in each contacts message and publish the verdicts."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._settings = self._read_settings()
        self._statistics = _Statistics()
        self._sequence = 0
        self._latest_message: Optional[PointCloud2] = None
        self._latest: Optional[QueryOutcome] = None

        depth = self.get_parameter('qos_depth').value
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self._result_publisher = self.create_publisher(DiagnosticArray, '~/result', qos)
        self._marker_publisher = self.create_publisher(MarkerArray, '~/markers', qos)
        self._health_publisher = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # Raw bytes: the message is decoded here, so a malformed one is an answered query,
        # and the exact bytes received stay available for recording.
        self._contacts = self.create_subscription(PointCloud2, '~/contacts',
                                                  self._on_contacts, qos, raw=True)
        self._service = self.create_service(Trigger, '~/evaluate', self._on_evaluate)
        self._health_timer = self.create_timer(1.0, self._publish_health)
        self.get_logger().info(
            f'ready: {self._contacts.topic_name} -> {self._result_publisher.topic_name}, '
            f"service {self.resolve_service_name('~/evaluate')}, "
            f'method {self._settings.methods[0]}')

    # Parameters -------------------------------------------------------------------------

    def _read_settings(self) -> EvaluationSettings:
        value = self.get_parameter
        method = value('method').value
        methods = (method,)
        if value('compute_epsilon').value and method != 'epsilon':
            methods += ('epsilon',)
        return EvaluationSettings(
            friction=float(value('friction_coefficient').value),
            cone_edges=int(value('cone_edges').value), methods=methods,
            normal_direction=value('normal_direction').value,
            torque_origin=tuple(float(v) for v in value('torque_origin').value),
            object_radius=float(value('object_radius').value),
            max_points=int(value('max_points_per_message').value))

    def _on_set_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            reason = validate_parameter(parameter)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, parameters: List[Parameter]) -> None:
        self._settings = self._read_settings()

    # Queries ----------------------------------------------------------------------------

    def _on_contacts(self, data: bytes) -> None:
        self._sequence += 1
        try:
            msg = deserialize_message(data, PointCloud2)
        except Exception as error:  # noqa: B902 - any decoding failure is a bad query
            self._answer_undecodable(f'cannot decode PointCloud2: {error}')
            return
        self._latest_message = msg
        self._evaluate_and_publish(msg)

    def _answer_undecodable(self, reason: str) -> None:
        header = Header(stamp=self.get_clock().now().to_msg())
        outcome = QueryOutcome(header, self._settings, None, None, reason)
        self._latest_message = None
        self._latest = outcome
        self._publish(outcome)

    def _evaluate_and_publish(self, msg: PointCloud2) -> QueryOutcome:
        try:
            outcome = evaluate_message(msg, self._settings)
        except Exception as error:  # noqa: B902 - the node must answer whatever happens
            self._statistics.internal_errors += 1
            self.get_logger().error(f'internal error evaluating a query:\n'
                                    f'{traceback.format_exc()}')
            outcome = QueryOutcome(msg.header, self._settings, None, None,
                                   f'internal error: {error!r}')
        self._latest = outcome
        self._publish(outcome)
        return outcome

    def _publish(self, outcome: QueryOutcome) -> None:
        self._statistics.queries += 1
        self._statistics.add(outcome)
        if outcome.results is None:
            result = query_error_to_diagnostic_array(outcome.error, outcome.header,
                                                     outcome.settings.methods[0])
        else:
            result = results_to_diagnostic_array(outcome.results, outcome.grasps.ids,
                                                 outcome.header)
        self._result_publisher.publish(result)
        if self.get_parameter('publish_markers').value:
            self._marker_publisher.publish(self._markers(outcome))

    def _markers(self, outcome: QueryOutcome) -> MarkerArray:
        if outcome.results is None:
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
        if self._latest is None:
            response.success = False
            response.message = to_json({'error': 'no contacts query received yet on '
                                        f'{self._contacts.topic_name}', 'results': []})
            return response
        outcome = self._latest
        if outcome.settings != self._settings and self._latest_message is not None:
            outcome = self._evaluate_and_publish(self._latest_message)
        response.success = outcome.all_force_closure
        response.message = outcome_to_json(outcome, self._sequence)
        return response

    # Health -----------------------------------------------------------------------------

    def _publish_health(self) -> None:
        statistics = self._statistics
        mean = (statistics.eval_time_total_us / statistics.grasps
                if statistics.grasps else 0.0)
        values = {
            'queries': statistics.queries, 'grasps': statistics.grasps,
            'invalid_inputs': statistics.invalid_inputs,
            'internal_errors': statistics.internal_errors,
            'mean_eval_time_us': mean, 'max_eval_time_us': statistics.eval_time_max_us,
            'recorder': 'off',
        }
        level = DiagnosticStatus.OK if not statistics.internal_errors else DiagnosticStatus.WARN
        status = DiagnosticStatus(
            level=level, name=f'{self.get_name()}: node', hardware_id='',
            message=f'{statistics.queries} queries, {statistics.grasps} grasps',
            values=[KeyValue(key=k, value=repr(v) if isinstance(v, float) else str(v))
                    for k, v in values.items()])
        self._health_publisher.publish(DiagnosticArray(
            header=Header(stamp=self.get_clock().now().to_msg()), status=[status]))


def main(args: Optional[Sequence[str]] = None) -> int:
    """
    Run the node until SIGINT or SIGTERM.

    Parameters
    ----------
    args : sequence of str, optional
        Command line, program name first (``sys.argv`` by default); ``--ros-args`` and
        what follows it (``-p name:=value``, ``--params-file FILE``) are ROS's.

    Returns
    -------
    int
        0 on a clean shutdown.

    """
    rclpy.init(args=list(args) if args is not None else sys.argv)
    node = None
    try:
        node = GraspQualityNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
