"""
Live replay (``grasp-quality replay BAG --publish``): play the queries into a running node.

The recorded query bytes are published, at the recorded pace (contacts ``log_time``) or
``rate`` times faster (0: as fast as possible), on the recorded ``<ns>/contacts`` topics
into a running node; its results are collected on ``<ns>/result``, matched by stamp and
frame id, and compared with the first recorded result of each query as
:mod:`grasp_quality.replay.compare` says.  A query the node does not answer within
``timeout`` is a mismatch; so is an answer that cannot be read.  The node evaluates with
its own parameters: when its ``~/parameters`` differ from those recorded, the report says
so.  What the bag itself holds that cannot be compared is reported as offline
(:mod:`grasp_quality.replay.offline`).
"""

from collections import deque
import math
import time
from typing import Any, Deque, Dict, Optional, Sequence, Tuple
import uuid

from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String

from .compare import check_rtol, DEFAULT_RTOL, Mismatch, ReplayReport
from .offline import compare_answer, new_report, no_result
from .recorded import (Key, load_bag, parameters_to_settings, read_result, RecordedQuery,
                       ResultRead)
from ..ros.environment import configure_fastdds
from ..ros.interface import CONTACTS_TOPIC, interface_name, PARAMETERS_TOPIC, RESULT_TOPIC
from ..ros.spinning import spin_until
from ..service.settings import EvaluationSettings

__all__ = ['DEFAULT_TIMEOUT_S', 'NodeNotAnsweringError', 'replay_bag_publish']

#: Seconds :func:`replay_bag_publish` waits for the node, and for its last answer.
DEFAULT_TIMEOUT_S = 10.0

# Once the topics have matched, the nodes' side of each match completes within this, s.
_SETTLE_S = 0.2


class NodeNotAnsweringError(RuntimeError):
    """Raised by :func:`replay_bag_publish` when no node matches the recorded topics."""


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
        ``mode='publish'``; a query without an answer is a mismatch (field ``result``);
        ``compared_nothing`` (and nothing played) when the bag has no query.

    Raises
    ------
    UnreadableBagError
        Nothing of the bag can be read.
    NodeNotAnsweringError
        No node subscribes to a recorded contacts topic and publishes its results within
        ``timeout``.
    ValueError
        Bad ``rate``, ``timeout`` or ``rtol``.

    """
    rtol = check_rtol(rtol)
    if not rate >= 0 or math.isinf(rate):
        raise ValueError(f'rate must be a finite number >= 0, got {rate}')
    if not timeout > 0:
        raise ValueError(f'timeout must be > 0, got {timeout}')
    bag = load_bag(path)
    report = new_report(path, 'publish', rtol, bag)
    if not bag.queries:
        return report
    answers, live_settings = _play(bag.queries, rate, timeout, context)
    first_settings = {}
    for query in bag.queries:
        if query.answers and query.namespace not in first_settings:
            first_settings[query.namespace] = query.answers[0].settings
    for namespace, live in sorted(live_settings.items()):
        recorded = first_settings.get(namespace)
        if recorded is not None and live is not None and live != recorded:
            report.notes.append(f'the node on {namespace} evaluates with {live.to_record()}, '
                                f'the bag recorded {recorded.to_record()}')
    for query in bag.queries:
        if not query.answers:
            no_result(report, query)
            continue
        answer = answers.get(query.index)
        if answer is None:
            report.mismatches.append(Mismatch(query.index, None, 'result', 'recorded',
                                              f'no answer within {timeout:g} s',
                                              query.stamp))
            report.grasps += len(query.answers[0].result.rows)
            continue
        if answer.error is not None:
            report.mismatches.append(Mismatch(query.index, None, 'unreadable',
                                              stamp=query.stamp,
                                              problem=f'unreadable answer now ({answer.error})'))
            continue
        compare_answer(report, query, query.answers[0], lambda rows=answer.rows: rows)
    return report


def _play(queries: Sequence[RecordedQuery], rate: float, timeout: float, context: Any
          ) -> Tuple[Dict[int, ResultRead], Dict[str, Optional[EvaluationSettings]]]:
    """Publish the queries, collect the answers: query index -> result, live settings."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    owned = None
    if context is None:
        owned = context = Context()
        configure_fastdds()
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


def _play_on(node: Any, executor: Any, queries: Sequence[RecordedQuery], rate: float,
             timeout: float
             ) -> Tuple[Dict[int, ResultRead], Dict[str, Optional[EvaluationSettings]]]:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    namespaces = sorted({q.namespace for q in queries})
    pending: Dict[Key, Deque[int]] = {}
    headless: Dict[str, Deque[int]] = {ns: deque() for ns in namespaces}
    answers: Dict[int, ResultRead] = {}
    live: Dict[str, Optional[EvaluationSettings]] = {}
    publishers, subscriptions = {}, []

    def on_result(namespace: str, data: bytes) -> None:
        read = read_result(data)
        waiting = None
        if read.stamp is not None:
            waiting = pending.get((namespace, read.stamp[0], read.stamp[1],
                                   read.frame_id or ''))
        if not waiting and read.refused:
            waiting = headless[namespace]
        while waiting and waiting[0] in answers:  # a headless query answered by its stamp
            waiting.popleft()
        if waiting:
            answers[waiting.popleft()] = read

    def on_parameters(namespace: str, data: bytes) -> None:
        try:
            live[namespace] = parameters_to_settings(data)
        except Exception:  # noqa: B902 - only used for a note
            live[namespace] = None

    for namespace in namespaces:
        publishers[namespace] = node.create_publisher(
            PointCloud2, interface_name(namespace, CONTACTS_TOPIC), qos)
        subscriptions.append(node.create_subscription(
            PointCloud2, interface_name(namespace, RESULT_TOPIC),
            lambda data, ns=namespace: on_result(ns, data), qos, raw=True))
        subscriptions.append(node.create_subscription(
            String, interface_name(namespace, PARAMETERS_TOPIC),
            lambda data, ns=namespace: on_parameters(ns, data), latched, raw=True))

    if not spin_until(executor, time.monotonic() + timeout, lambda: all(
            publishers[ns].get_subscription_count() > 0
            and subscriptions[2 * i].get_publisher_count() > 0
            for i, ns in enumerate(namespaces))):
        raise NodeNotAnsweringError(
            f"no grasp_quality node answered on {', '.join(namespaces)} within "
            f'{timeout:g} s — is it running, with the same ROS_DOMAIN_ID and '
            'ROS_AUTOMATIC_DISCOVERY_RANGE?')
    spin_until(executor, time.monotonic() + _SETTLE_S)

    start = time.monotonic()
    first_ns = queries[0].log_time_ns
    for query in queries:
        if rate > 0:
            spin_until(executor, start + (query.log_time_ns - first_ns) / 1e9 / rate)
        if query.key is not None:
            pending.setdefault(query.key, deque()).append(query.index)
        if query.headless:
            headless[query.namespace].append(query.index)
        publishers[query.namespace].publish(query.data)
        executor.spin_once(timeout_sec=0)
    spin_until(executor, time.monotonic() + timeout, lambda: len(answers) >= len(queries))
    for subscription in subscriptions:
        node.destroy_subscription(subscription)
    for publisher in publishers.values():
        node.destroy_publisher(publisher)
    return answers, live
