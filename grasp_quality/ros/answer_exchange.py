"""
One query out, its answer back: the topic exchange under ``GraspQualityClient``.

:class:`AnswerExchange` publishes a query on ``<namespace>/contacts`` and spins the executor
until the result cloud with its stamp and frame id arrives on ``<namespace>/result``; the
subscription takes raw bytes and reads only their header, so other clients' answers cost
nothing.  Trust: without a key, an answer counts only while the result topic has no
publisher but the node addressed (else :class:`~.client_errors.ForeignPublisherError`,
naming them); with a key, only answers whose HMAC-SHA256 verifies count, and a call that got
only forged ones raises :class:`~.answer_auth.AnswerAuthenticationError`.
"""

import threading
import time
from typing import Dict, Optional, Tuple, Union

from rclpy.clock_type import ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future
from sensor_msgs.msg import PointCloud2

from .answer_auth import AnswerAuthenticationError, verify_answer
from .cdr import read_header
from .client_errors import ForeignPublisherError, NodeNotFoundError, ResultTimeoutError
from .interface import CONTACTS_TOPIC, interface_name, RESULT_TOPIC
from .spinning import POLL_S, spin_until

__all__ = ['AnswerExchange']

# Longest wait for the graph to name a result writer DDS has matched, seconds (the node's
# name reaches the graph a little after its endpoints).
GRAPH_NAME_S = 1.0
# The node name the graph shows for an endpoint whose node it does not know yet.
_UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
# Once the topics have matched, give the node's side of the match this long to complete
# before the first query goes out (DDS matches each direction separately, and the node's
# result writer drops a volatile sample for a reader it has not matched yet).
_SETTLE_S = 0.1

# Stamps are unique within the process, over every client.
_stamp_lock = threading.Lock()
_last_stamp_ns = 0


def _unique_stamp(now_ns: int) -> Tuple[int, int]:
    global _last_stamp_ns
    with _stamp_lock:
        ns = max(int(now_ns), _last_stamp_ns + 1)
        _last_stamp_ns = ns
    return divmod(ns, 1_000_000_000)


def _qualified(namespace: str, name: str) -> str:
    return namespace.rstrip('/') + '/' + name


class AnswerExchange:
    """
    The contacts publisher and result subscription of a client, and the wait in between.

    Parameters
    ----------
    node : rclpy.node.Node
        Where the publisher and the subscription are created.
    executor : rclpy.executors.Executor
        Spun while waiting; it holds ``node``.
    namespace : str
        ``/<name>`` of the node addressed: ``<namespace>/contacts`` and ``/result``.
    qos : rclpy.qos.QoSProfile
        Of both endpoints.
    key : bytes, optional
        The shared answer key; None to accept answers while no one else publishes.

    """

    def __init__(self, node: Node, executor: Executor, namespace: str, qos: QoSProfile,
                 key: Optional[bytes]) -> None:
        self.node = node
        self.executor = executor
        self.namespace = namespace
        self.contacts_topic = interface_name(namespace, CONTACTS_TOPIC)
        self.result_topic = interface_name(namespace, RESULT_TOPIC)
        self._key = key
        self._pending: Dict[Tuple[int, int, str], Future] = {}
        self._lock = threading.Lock()
        self._settled = False
        self._rejected_error: Optional[AnswerAuthenticationError] = None
        # Result writers matched or unmatched so far and the writers matched now, each as
        # it was when the graph last showed the node alone: the publisher check runs again
        # only after either changed.
        self._matches = 0
        self._checked: Tuple[int, int] = (-1, -1)
        self.publisher = node.create_publisher(PointCloud2, self.contacts_topic, qos)
        self.subscription = node.create_subscription(
            PointCloud2, self.result_topic, self._on_result, qos, raw=True,
            event_callbacks=SubscriptionEventCallbacks(matched=self._on_matched))

    def cancel(self) -> None:
        """Cancel every query still waiting (the client is closing)."""
        with self._lock:
            for future in self._pending.values():
                future.cancel()
            self._pending.clear()

    @property
    def connected(self) -> bool:
        """Tell whether a node subscribes to the contacts and publishes the results."""
        return (self.publisher.get_subscription_count() > 0
                and self.subscription.get_publisher_count() > 0)

    def wait_connected(self, deadline: float) -> bool:
        """Spin until :attr:`connected` or the monotonic ``deadline``; whether connected."""
        if self.connected:
            return True
        self._settled = False
        return spin_until(self.executor, deadline, lambda: self.connected)

    def settle(self, deadline: float) -> None:
        """Once after each new match, let the node's side of it complete."""
        if not self._settled:
            spin_until(self.executor, min(time.monotonic() + _SETTLE_S, deadline))
            self._settled = True

    def not_found(self, timeout: float) -> NodeNotFoundError:
        """Return the error saying which of the two topics no node matched."""
        missing = []
        if self.publisher.get_subscription_count() == 0:
            missing.append(f'nothing subscribes to {self.contacts_topic}')
        if self.subscription.get_publisher_count() == 0:
            missing.append(f'nothing publishes {self.result_topic}')
        return NodeNotFoundError(
            f'no grasp_quality node answered on {self.contacts_topic} within {timeout:g} s '
            f"— is it running? ({' and '.join(missing)}; the node and this client need the "
            'same ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE)', self.contacts_topic,
            timeout)

    def new_stamp(self) -> Tuple[int, int]:
        """Return ``(sec, nanosec)`` of the node's clock, unique within this process."""
        clock = self.node.get_clock()
        # The node's ROS clock is the system clock unless simulated time is on; reading
        # the system clock directly skips building rclpy Time objects on every query.
        if clock.clock_type == ClockType.ROS_TIME and not clock.ros_time_is_active:
            return _unique_stamp(time.time_ns())
        now = clock.now().nanoseconds
        if now <= 0:  # simulated time before the first /clock message
            now = time.time_ns()
        return _unique_stamp(now)

    def _on_result(self, data: bytes) -> None:
        key = read_header(data)
        if key is None:  # no header to match: no query's answer
            return
        with self._lock:
            future = self._pending.get(key)
        if future is None or future.done():
            return
        if self._key is not None:
            try:
                verify_answer(data, self._key)
            except AnswerAuthenticationError as error:
                self._rejected_error = error     # dropped: the node's answer may follow
                return
        with self._lock:
            self._pending.pop(key, None)
        future.set_result(data)

    def _on_matched(self, info: object) -> None:
        self._matches += 1

    def _check_publishers(self, deadline: float) -> None:
        """
        Raise ForeignPublisherError while another node publishes results (no key).

        The graph (about 80 us of a one-grasp round trip) is read again only when the
        matched writers changed since it last showed the node alone: their count, or the
        matched events seen (which also catch a writer that replaced another).  A matched
        writer the graph does not name yet is waited for (up to :data:`GRAPH_NAME_S` and
        ``deadline``) and is someone else's if it stays unnamed.
        """
        if self._key is not None:
            return
        state = (self._matches, self.subscription.get_publisher_count())
        if state == self._checked:
            return
        patience = min(deadline, time.monotonic() + GRAPH_NAME_S)
        while True:
            infos = self.node.get_publishers_info_by_topic(self.result_topic)
            named = [_qualified(info.node_namespace, info.node_name) for info in infos
                     if info.node_name != _UNKNOWN_NODE_NAME]
            others = sorted({name for name in named if name != self.namespace})
            unnamed = self.subscription.get_publisher_count() - len(named)
            if others or unnamed <= 0 or time.monotonic() >= patience:
                break
            self.executor.spin_once(timeout_sec=POLL_S)
        if others or unnamed > 0:
            listed = ', '.join(others + ['an endpoint not in the graph yet'] * (unnamed > 0))
            raise ForeignPublisherError(
                f'{self.result_topic} has publishers other than {self.namespace}: {listed}; '
                "their answers cannot be told from the node's, so none is accepted until "
                "they are gone (or use key_file with the node's auth_key_file)", others)
        self._checked = (self._matches, self.subscription.get_publisher_count())

    def exchange(self, query: Union[PointCloud2, bytes], stamp: Tuple[int, int],
                 frame_id: str, timeout: float) -> bytes:
        """
        Publish a query (message or CDR bytes) and return its answer's bytes.

        ``stamp`` and ``frame_id`` are the query's header (the stamp unique among the queries
        waiting); ``timeout`` covers discovery and answer.  Raises NodeNotFoundError,
        ResultTimeoutError, AnswerAuthenticationError or ForeignPublisherError.
        """
        deadline = time.monotonic() + timeout
        if not self.wait_connected(deadline):
            raise self.not_found(timeout)
        self.settle(deadline)
        key = stamp + (frame_id,)
        future = Future()
        with self._lock:
            if key in self._pending:
                raise ValueError(f'a query with stamp {stamp} and frame '
                                 f'{frame_id!r} is already waiting')
            self._pending[key] = future
        self._rejected_error = None
        try:
            self.publisher.publish(query)
            spin_until(self.executor, deadline, future.done)
        finally:
            with self._lock:
                self._pending.pop(key, None)
        if not future.done() or future.cancelled():
            if self._rejected_error is not None:
                raise AnswerAuthenticationError(
                    f'only answers that failed authentication came on {self.result_topic} '
                    f'within {timeout:g} s (query stamp {stamp[0]}.{stamp[1]:09d}): '
                    f'{self._rejected_error}')
            raise ResultTimeoutError(
                f'no grasp_quality node answered on {self.result_topic} within {timeout:g} s '
                f'(query stamp {stamp[0]}.{stamp[1]:09d} sent on {self.contacts_topic}) — '
                'is it running, and not overloaded?', self.result_topic, timeout)
        # Checked once the answer is in: a writer that sent it is matched, so it shows.
        self._check_publishers(deadline)
        return future.result()
