"""
Planner-side client of the grasp_quality node: publish a query, wait for its result.

:class:`GraspQualityClient` turns the node's topic interface into synchronous calls::

    with GraspQualityClient(timeout=2.0) as client:
        result = client.evaluate(points, normals)           # (n, 3) arrays -> GraspResult
        batch = client.evaluate_batch(points_b, normals_b)  # (B, n, 3) -> BatchResult
        success, answer = client.trigger()                  # the ~/evaluate service

A query is a ``sensor_msgs/PointCloud2`` on ``<namespace>/contacts`` with a stamp unique in
this process; its answer is the result cloud (:mod:`.result_cloud`) with that stamp and frame
id, read with numpy.  Waiting spins the client's executor, so the node and the client may
share one (as in the tests); do not call the client from its own executor's callbacks nor
from two threads at once.  FLOAT64 clouds by default: the node's results then equal
:func:`grasp_quality.evaluate` on the same arrays.  Errors are :class:`ClientTimeoutError`
(a ``TimeoutError``: no node, no answer in time) and :class:`QueryError` (a ``ValueError``:
the node refused the query as a whole, with its code, detail and text).  Answers are trusted
as :mod:`.answer_exchange` says: without a key only while the node alone publishes results,
with ``key_file`` only those whose HMAC-SHA256 verifies.
"""

import dataclasses
import itertools
import json
import time
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union
import uuid

import numpy as np
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from .answer_auth import AnswerAuthenticationError, read_key_file
from .answer_exchange import AnswerExchange
from .cdr import encode_fields, write_point_cloud2
from .client_errors import (ClientTimeoutError, ForeignPublisherError, NodeNotFoundError,
                            QueryError, ResponseError, ResultTimeoutError)
from .contact_cloud import cdr_to_contacts, contacts_to_cdr, grasps_to_cdr
from .environment import configure_fastdds
from .interface import DEFAULT_NAMESPACE, EVALUATE_SERVICE, interface_name
from .result_cloud import AnswerFormatError, cdr_to_answer
from .spinning import spin_until
from ..core.codes import describe
from ..core.results import BatchResult, GraspResult
from ..service.answer import is_refused_query, new_rows, row_result, rows_batch
from ..service.grouping import group_contacts

__all__ = ['GraspQualityClient', 'ClientTimeoutError', 'NodeNotFoundError',
           'ResultTimeoutError', 'QueryError', 'ResponseError', 'ForeignPublisherError',
           'AnswerAuthenticationError', 'DEFAULT_NAMESPACE', 'DEFAULT_TIMEOUT']

#: Seconds a call waits, unless the constructor or the call says otherwise.
DEFAULT_TIMEOUT = 5.0


class GraspQualityClient:
    """
    Send contact queries to a grasp_quality node and wait for the results.

    Parameters
    ----------
    node : rclpy.node.Node, optional
        Where the client's endpoints live; by default a node ``grasp_quality_client_<hex>``
        of its own (initialising ``context`` without signal handlers if needed, and
        shutting it down in :meth:`close`).
    executor : rclpy.executors.Executor, optional
        Spun while waiting (pass the one spinning the grasp_quality node to run both in
        one thread); by default ``node``'s executor, else a private one.
    namespace : str
        The node's fully qualified name: ``<namespace>/contacts``, ``/result``, ``/evaluate``.
    timeout : float
        Default seconds each call may take, discovery included.
    context : rclpy.context.Context, optional
        Context of the client's own node; the default context when omitted.
    dtype : numpy dtype
        Float type of the clouds sent: ``np.float64`` (exact) or ``np.float32``.
    qos_depth : int
        Keep-last depth of both endpoints (reliable, volatile, as the node).
    key_file : str or pathlib.Path, optional
        The node's ``auth_key_file``: only answers with its HMAC-SHA256 are accepted, and
        other publishers on the result topic are tolerated (:class:`ForeignPublisherError`
        without it).

    Attributes
    ----------
    node : rclpy.node.Node
        The node the client's endpoints live on.
    last_stamp : tuple of int or None
        ``(sec, nanosec)`` of the most recent query sent.

    """

    def __init__(self, node: Optional[Node] = None, executor: Optional[Executor] = None,
                 namespace: str = DEFAULT_NAMESPACE, timeout: float = DEFAULT_TIMEOUT,
                 context: Optional[Context] = None, dtype: Any = np.float64,
                 qos_depth: int = 10, key_file: Any = None) -> None:
        self.timeout = float(timeout)
        key = None if key_file is None else read_key_file(key_file)
        self.dtype = np.dtype(dtype)
        self.namespace = '/' + namespace.strip('/')
        self.evaluate_service = interface_name(self.namespace, EVALUATE_SERVICE)
        self.last_stamp: Optional[Tuple[int, int]] = None
        self._owned_context: Optional[Context] = None
        self._owns_node = node is None
        if executor is None and node is not None:
            executor = node.executor
        self._owns_executor = executor is None
        self._added_to_executor = False
        self._closed = False
        self._exchange: Optional[AnswerExchange] = None
        self._parameter_client = None

        if node is None:
            if context is None:
                context = rclpy.get_default_context()
            if not context.ok():
                configure_fastdds()
                rclpy.init(args=[], context=context,
                           signal_handler_options=SignalHandlerOptions.NO)
                self._owned_context = context
            node = Node(f'grasp_quality_client_{uuid.uuid4().hex[:12]}', context=context,
                        start_parameter_services=False)
        self.node = node
        try:
            if executor is None:
                executor = SingleThreadedExecutor(context=node.context)
            self._executor = executor
            if node not in executor.get_nodes():
                executor.add_node(node)
                self._added_to_executor = True
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(qos_depth),
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
            self._exchange = AnswerExchange(node, executor, self.namespace, qos, key)
            self._trigger = node.create_client(Trigger, self.evaluate_service)
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> 'GraspQualityClient':
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()

    def close(self) -> None:
        """Destroy what the client created (node, executor, context init); idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._exchange is not None:
            self._exchange.cancel()
        node = getattr(self, 'node', None)
        executor = getattr(self, '_executor', None)
        if node is not None:
            if self._added_to_executor and executor is not None:
                executor.remove_node(node)
            if self._owns_node:
                node.destroy_node()
            else:
                exchange = self._exchange
                for handle, destroy in (
                        (exchange and exchange.publisher, node.destroy_publisher),
                        (exchange and exchange.subscription, node.destroy_subscription),
                        (getattr(self, '_trigger', None), node.destroy_client),
                        (self._parameter_client, node.destroy_client)):
                    if handle is not None:
                        destroy(handle)
        if self._owns_executor and executor is not None:
            executor.shutdown()
        if self._owned_context is not None:
            rclpy.try_shutdown(context=self._owned_context)

    def _timeout(self, timeout: Optional[float]) -> float:
        return self.timeout if timeout is None else float(timeout)

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError('the GraspQualityClient is closed')

    @property
    def connected(self) -> bool:
        """Tell whether a node subscribes to the contacts and publishes the results."""
        return self._exchange.connected

    def wait_for_node(self, timeout: Optional[float] = None) -> bool:
        """Wait up to ``timeout`` s (the default when None) until :attr:`connected`."""
        self._check_open()
        deadline = time.monotonic() + self._timeout(timeout)
        if not self._exchange.wait_connected(deadline):
            return False
        self._exchange.settle(deadline)
        return True

    def _answer(self, query: Union[PointCloud2, bytes], stamp: Tuple[int, int],
                frame_id: str, timeout: Optional[float]) -> bytes:
        """Publish a query (a message or its CDR bytes) and return its answer's bytes."""
        self._check_open()
        self.last_stamp = stamp
        return self._exchange.exchange(query, stamp, frame_id, self._timeout(timeout))

    def send_cloud(self, msg: PointCloud2, timeout: Optional[float] = None,
                   restamp: bool = True, raw: bool = False) -> Union[PointCloud2, bytes]:
        """
        Publish a contacts cloud and return the node's result cloud, unread.

        Parameters
        ----------
        msg : sensor_msgs.msg.PointCloud2
            The query; not modified.
        timeout : float, optional
            Seconds for discovery and answer together; the client's default when omitted.
        restamp : bool
            Send with a new stamp unique in this process; with False the caller must make
            the cloud's own stamp unique.
        raw : bool
            Return the result's CDR bytes instead of the message.

        Returns
        -------
        sensor_msgs.msg.PointCloud2 or bytes
            The result cloud whose header stamp and frame id are the query's.

        Raises
        ------
        NodeNotFoundError, ResultTimeoutError
            No node matched the topics in time (nothing sent), or no answer came in time.

        """
        stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
        query: Union[PointCloud2, bytes] = msg
        if restamp:
            stamp = self._exchange.new_stamp()
            query = write_point_cloud2(
                stamp, str(msg.header.frame_id), int(msg.height), int(msg.width),
                encode_fields([(f.name, int(f.offset), int(f.datatype), int(f.count))
                               for f in msg.fields]),
                bool(msg.is_bigendian), int(msg.point_step), int(msg.row_step),
                bytes(msg.data), bool(msg.is_dense))
        data = self._answer(query, stamp, str(msg.header.frame_id), timeout)
        return data if raw else deserialize_message(data, PointCloud2)

    @staticmethod
    def _rows(data: bytes) -> np.ndarray:
        """Read an answer's rows; a refused query raises QueryError."""
        try:
            stamp, _, rows = cdr_to_answer(data)
        except AnswerFormatError as error:
            raise ResponseError(f'the node sent a result that cannot be read: {error}') \
                from None
        if is_refused_query(rows):
            code, detail = int(rows['code'][0]), int(rows['detail'][0])
            raise QueryError(describe(code, detail), code, detail, stamp)
        return rows

    def evaluate_cloud(self, msg: PointCloud2, timeout: Optional[float] = None,
                       restamp: bool = True) -> List[Tuple[int, GraspResult]]:
        """
        Evaluate a prebuilt contacts cloud (any layout the node accepts; not modified).

        Returns ``(grasp_id, result)`` per grasp, in increasing id order, with what the answer
        carries (:func:`~grasp_quality.service.answer.row_result`); raises QueryError when
        the node refused the query as a whole, ClientTimeoutError as :meth:`send_cloud`.
        """
        rows = self._rows(self.send_cloud(msg, timeout=timeout, restamp=restamp, raw=True))
        return [(int(row['grasp_id']), row_result(row)) for row in rows]

    def evaluate(self, points: Any, normals: Any, friction: Any = None, grasp_ids: Any = None,
                 frame_id: str = 'object', timeout: Optional[float] = None) -> GraspResult:
        """
        Evaluate one grasp.

        Parameters
        ----------
        points, normals : (n, 3) array_like
            Contact points in ``frame_id``, and normals in the node's ``normal_direction``.
        friction : float or (n,) array_like, optional
            Sent per contact; the node's ``friction_coefficient`` when omitted.
        grasp_ids : int or (n,) array_like of int, optional
            The grasp's id (one for every contact); none when omitted (the node says 0).
        frame_id : str
            The object frame.
        timeout : float, optional
            Seconds; the client's default when omitted.

        Returns
        -------
        GraspResult
            As :meth:`evaluate_cloud`'s, per-contact friction as sent; invalid input gives a
            result with ``error`` set.

        Raises
        ------
        ValueError
            Bad shapes, or ``grasp_ids`` naming more than one grasp.
        QueryError, ClientTimeoutError
            As :meth:`evaluate_cloud`.

        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f'points must have shape (n, 3), not {pts.shape} '
                             '(contacts over ROS are spatial; use evaluate_batch for many '
                             'grasps)')
        ids = None
        if grasp_ids is not None:
            ids = np.broadcast_to(np.asarray(grasp_ids), (pts.shape[0],))
            if ids.size and np.unique(ids).size > 1:
                raise ValueError('grasp_ids name more than one grasp; use evaluate_batch')
        stamp = self._exchange.new_stamp()
        query = contacts_to_cdr(pts, normals, grasp_ids=ids, friction=friction,
                                frame_id=frame_id, stamp=stamp, dtype=self.dtype)
        rows = self._rows(self._answer(query, stamp, str(frame_id), timeout))
        if len(rows) != 1:
            raise ResponseError(f'the node answered a query of one grasp with {len(rows)} '
                                'grasps')
        result = row_result(rows)
        if result.valid and result.friction != result.friction:   # contacts differ
            result = _with_friction(result, friction)
        return result

    def evaluate_batch(self, points: Any, normals: Any, friction: Any = None,
                       grasp_ids: Any = None, frame_id: str = 'object',
                       timeout: Optional[float] = None) -> BatchResult:
        """
        Evaluate many grasps with one message.

        Parameters
        ----------
        points, normals : (B, n, 3) array_like or list of (n_b, 3) array_like
            Each grasp's contacts (at least one), as for :meth:`evaluate`.
        friction : float, (B,), (B, n) array_like or list of (n_b,) array_like, optional
            Per query, grasp or contact, sent per contact; the node's when omitted.
        grasp_ids : (B,) array_like of int, optional
            Distinct 32-bit ids; ``0 .. B-1`` when omitted.
        frame_id, timeout
            As for :meth:`evaluate`.

        Returns
        -------
        BatchResult
            In the order given, read column-wise from the answer's rows
            (:func:`~grasp_quality.service.answer.rows_batch`; per-contact friction as
            sent); empty for B = 0 (nothing is sent).

        Raises
        ------
        ValueError
            Bad shapes, repeated ids or a grasp without contacts.
        ResponseError
            The answer lacks a grasp or has one that was not sent.
        QueryError, ClientTimeoutError
            As :meth:`evaluate_cloud`.

        """
        if isinstance(points, np.ndarray) or not isinstance(points, (list, tuple)):
            points = np.asarray(points, dtype=np.float64)
            count = points.shape[0] if points.ndim == 3 else -1
            sizes = [points.shape[1]] * count if count > 0 else []
        else:
            count = len(points)
            sizes = [np.shape(p)[0] if np.ndim(p) == 2 else -1 for p in points]
        if count == 0:
            return rows_batch(new_rows(0))
        if 0 in sizes:
            raise ValueError(f'grasp {sizes.index(0)} has no contacts (a PointCloud2 cannot '
                             'carry an empty grasp)')
        if grasp_ids is None:
            ids = np.arange(count, dtype=np.int64)
        else:
            ids = np.asarray(grasp_ids).reshape(-1).astype(np.int64)
            distinct, counts = np.unique(ids, return_counts=True)
            if distinct.size != ids.size:
                raise ValueError('grasp_ids must be distinct; repeated: '
                                 f'{distinct[counts > 1][:5].tolist()}')
        stamp = self._exchange.new_stamp()
        query = grasps_to_cdr(points, normals, friction=friction, grasp_ids=ids,
                              frame_id=frame_id, stamp=stamp, dtype=self.dtype)
        rows = self._rows(self._answer(query, stamp, str(frame_id), timeout))
        answered = rows['grasp_id'].astype(np.int64)
        order = np.argsort(ids, kind='stable')
        if answered.size != ids.size or not np.array_equal(answered, ids[order]):
            missing = np.setdiff1d(ids, answered)[:5].tolist()
            extra = np.setdiff1d(answered, ids)[:5].tolist()
            raise ResponseError(f'the answer does not hold the grasps sent: missing '
                                f'{missing}, not sent {extra} ({answered.size} grasps '
                                f'answered, {ids.size} sent)')
        positions = np.empty(ids.size, dtype=np.int64)
        positions[order] = np.arange(ids.size)
        batch = rows_batch(np.take(rows, positions))      # rows[...] copies field by field
        differ = np.flatnonzero(batch.valid & np.isnan(rows['friction'][positions]))
        if differ.size:                   # contacts of different friction: as sent
            grouped = group_contacts(cdr_to_contacts(query, max_points=None))
            for index in differ.tolist():
                batch.friction[index] = tuple(grouped.friction[positions[index]].tolist())
        return batch

    def _call(self, client: Any, request: Any, timeout: float, what: str) -> Any:
        deadline = time.monotonic() + timeout
        if not spin_until(self._executor, deadline, client.service_is_ready):
            raise NodeNotFoundError(
                f'no grasp_quality node answered on {what} within {timeout:g} s '
                '(service not available) — is it running?', what, timeout)
        future = client.call_async(request)
        if not spin_until(self._executor, deadline, future.done):
            client.remove_pending_request(future)
            raise ResultTimeoutError(
                f'no grasp_quality node answered on {what} within {timeout:g} s '
                '(request sent, no response) — is it running, and not overloaded?',
                what, timeout)
        return future.result()

    def trigger(self, timeout: Optional[float] = None) -> Tuple[bool, Dict[str, Any]]:
        """
        Call the node's ``~/evaluate`` service (std_srvs/Trigger): ``(success, answer)``.

        ``success``: the node's latest query was valid and all its grasps force closure;
        ``answer``: its JSON message (``stamp``, ``frame_id``, ``sequence``, ``code``,
        ``detail``, ``error``, ``results`` as ``grasp-quality evaluate --json``), or
        ``{'message': text}`` for one that is not a JSON object.  Raises ClientTimeoutError
        when the service is not available, or does not answer, within ``timeout`` s (the
        client's default when None).
        """
        self._check_open()
        timeout = self._timeout(timeout)
        response = self._call(self._trigger, Trigger.Request(), timeout,
                              self.evaluate_service)
        try:
            answer = json.loads(response.message)
        except ValueError:
            answer = None
        if not isinstance(answer, dict):
            answer = {'message': response.message}
        return bool(response.success), answer

    def get_parameters(self, names: Sequence[str],
                       timeout: Optional[float] = None) -> Mapping[str, Any]:
        """
        Read the node's parameters ``names``: Python values, None for one it does not have.

        Raises ClientTimeoutError when its ``get_parameters`` service does not answer in
        ``timeout`` s (the client's default when None).
        """
        self._check_open()
        if self._parameter_client is None:
            self._parameter_client = self.node.create_client(
                GetParameters, f'{self.namespace}/get_parameters')
        request = GetParameters.Request(names=list(names))
        response = self._call(self._parameter_client, request, self._timeout(timeout),
                              f'{self.namespace}/get_parameters')
        values = [parameter_value_to_python(v) for v in response.values]
        return dict(itertools.zip_longest(names, values[:len(names)]))


def _with_friction(result: GraspResult, friction: Any) -> GraspResult:
    """Return the result with the per-contact friction sent (the answer's is NaN)."""
    values = np.broadcast_to(np.asarray(friction, dtype=np.float64), (result.n_contacts,))
    return dataclasses.replace(result, friction=tuple(values.tolist()))
