"""
The one node test harness: the node in this process or in a subprocess, and a peer.

* :class:`Peer`: publishes queries, collects results (the result clouds' bytes, read into
  :class:`Answer` on demand), statuses, markers and /diagnostics, calls the service; in a
  private context of its own, or in a given one.
* :class:`Harness`: the node (with parameter overrides) and a peer in one private context
  and executor, for in-process tests.
* :class:`NodeProcess`: the node as a subprocess (``grasp_quality_node --ros-args -p ...``),
  for what only a process shows: signals, exit status, memory.

Every node gets a ROS domain of its own (:func:`fresh_domain`: ``ROS_DOMAIN_ID`` to
``ROS_DOMAIN_ID + 9``, in turn), and its peer joins that domain: two nodes alive at once (a
module's shared node and a test's own) never answer each other's peers, nor their parameter
requests.  Every wait is for a condition (an answer, a counter, a file), never a fixed sleep.
"""

import itertools
import json
import os
from pathlib import Path
import signal
import subprocess
import time
from typing import NamedTuple, Tuple
import uuid

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from grasp_quality.ros.cdr import read_header
from grasp_quality.ros.node import GraspQualityNode
from grasp_quality.ros.node_process import node_command
from grasp_quality.ros.result_cloud import cdr_to_answer
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

NAMESPACE = '/grasp_quality'
#: Domains used in turn, from ROS_DOMAIN_ID on (at most this many nodes are alive at once).
DOMAIN_SPAN = 10
_DOMAIN_OFFSETS = itertools.cycle(range(DOMAIN_SPAN))


class Answer(NamedTuple):
    """A result cloud as received: its bytes, header and rows."""

    data: bytes
    stamp: Tuple[int, int]
    frame_id: str
    rows: np.ndarray

    @classmethod
    def read(cls, data):
        stamp, frame_id, rows = cdr_to_answer(data)
        return cls(bytes(data), stamp, frame_id, rows)


def fresh_domain():
    """Return the next ROS domain id of this test process (``ROS_DOMAIN_ID`` + 0..9)."""
    return (int(os.environ.get('ROS_DOMAIN_ID', '0')) + next(_DOMAIN_OFFSETS)) % 102


class Peer:
    """
    Publisher of contacts, subscriber of results, statuses and /diagnostics, service client.

    The results are kept as the bytes received (:attr:`results`); :meth:`answer` reads one.
    """

    def __init__(self, context=None, executor=None, domain_id=None):
        self.owned = context is None
        if context is None:
            context = Context()
            rclpy.init(context=context, args=[], domain_id=domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
        self.context = context
        self.node = rclpy.create_node(f'test_peer_{uuid.uuid4().hex[:8]}', context=context,
                                      start_parameter_services=False)
        self.executor = executor or SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        qos = QoSProfile(depth=100)
        self.results, self.health, self.markers, self.statuses = [], [], [], []
        self.result_subscription = self.node.create_subscription(
            PointCloud2, NAMESPACE + '/result', self.results.append, qos, raw=True)
        self.node.create_subscription(DiagnosticArray, NAMESPACE + '/statuses',
                                      self.statuses.append, qos)
        self.node.create_subscription(MarkerArray, NAMESPACE + '/markers',
                                      self.markers.append, qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.health.append, qos)
        self.publisher = self.node.create_publisher(PointCloud2, NAMESPACE + '/contacts', qos)
        self.trigger_client = self.node.create_client(Trigger, NAMESPACE + '/evaluate')
        self.stamp_sec = 100
        # A peer of its own talks to a node in another participant (see query).
        self.first_query = context is None

    def spin_until(self, condition, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError('condition not met in time')
            self.executor.spin_once(timeout_sec=0.02)

    def wait_connected(self, timeout=20.0):
        self.spin_until(lambda: self.publisher.get_subscription_count() > 0
                        and self.node.count_publishers(NAMESPACE + '/result') > 0, timeout)
        # Matched both ways: this peer's result subscription sees the node's publisher too.
        self.spin_until(lambda: self.result_subscription.get_publisher_count() > 0, timeout)

    def send(self, cloud):
        """Publish a cloud with a fresh stamp (sec) and return that stamp."""
        self.stamp_sec += 1
        cloud.header.stamp = Time(sec=self.stamp_sec, nanosec=0)
        self.publisher.publish(cloud)
        return self.stamp_sec

    def answered(self, stamp_sec, timeout):
        """Tell whether the result of the query of this stamp (sec) came within ``timeout``."""
        try:
            self.spin_until(lambda: any(read_header(r)[0] == stamp_sec for r in self.results),
                            timeout)
        except TimeoutError:
            return False
        return True

    def answer(self, stamp_sec, timeout=10.0):
        """Wait for the result of the query of this stamp (sec); return it read."""
        self.spin_until(lambda: any(read_header(r)[0] == stamp_sec for r in self.results),
                        timeout)
        return Answer.read(next(r for r in self.results if read_header(r)[0] == stamp_sec))

    def latest(self):
        """Return the latest result, read."""
        return Answer.read(self.results[-1])

    def health_values(self):
        """Return the values of the latest /diagnostics status of the node (or {})."""
        for array in reversed(self.health):
            for status in array.status:
                if status.name == 'grasp_quality: node':
                    return {kv.key: kv.value for kv in status.values}
        return {}

    def query(self, cloud, timeout=10.0):
        """
        Send a cloud and return its answer, read.

        DDS matches each direction on its own: a node in another participant may match this
        peer's result reader only after its first answer went out, which volatile delivery
        then drops.  So a peer's first query is sent again, as a new one, until an answer
        comes (the node answered and recorded the lost ones).
        """
        stamp = self.send(cloud)
        started = time.monotonic()
        while self.first_query and not self.answered(stamp, timeout=2.0):
            assert time.monotonic() - started < 60.0, 'no first answer in 60 s'
            stamp = self.send(cloud)
        self.first_query = False
        return self.answer(stamp, timeout)

    def trigger(self, timeout=10.0, client=None):
        client = client or self.trigger_client
        self.spin_until(client.service_is_ready, timeout)
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, timeout)
        response = future.result()
        return response.success, json.loads(response.message)

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        if self.owned:
            self.executor.shutdown()
            rclpy.try_shutdown(context=self.context)


class Harness(Peer):
    """The node (with parameter overrides) and a peer in one private context and executor."""

    def __init__(self, parameters=(), **named):
        parameters = list(parameters) + [Parameter(k, value=v) for k, v in named.items()]
        context = Context()
        self.domain_id = fresh_domain()
        rclpy.init(context=context, args=[], domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.grasp_node = GraspQualityNode(
            context=context,
            parameter_overrides=parameters)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(self.grasp_node)
        super().__init__(context=context, executor=executor)
        self.owned = True
        self.wait_connected()

    def close(self):
        self.executor.remove_node(self.grasp_node)
        self.grasp_node.destroy_node()
        super().close()


class NodeProcess:
    """
    The node in a subprocess: ``grasp_quality_node --ros-args -p name:=value ...``.

    Parameters
    ----------
    *parameters : str
        ``name:=value`` settings.
    env : mapping, optional
        The environment (this process's by default; discovery stays on localhost and
        ``ROS_DOMAIN_ID`` is :attr:`domain_id`).
    log_dir : path, optional
        Where stderr goes (a file, read by :meth:`log`); ``/tmp`` otherwise.
    command : sequence of str, optional
        What starts the node (e.g. ``grasp-quality node``); ``grasp_quality_node`` otherwise.
    ros_args : sequence of str
        More ROS arguments after ``--ros-args`` (e.g. ``--params-file FILE``).

    Attributes
    ----------
    domain_id : int
        The node's ROS domain (:func:`fresh_domain`); :meth:`peer` joins it.

    """

    def __init__(self, *parameters, env=None, log_dir=None, command=None, ros_args=()):
        command = list(command) if command else node_command()
        command += ['--ros-args', *ros_args]
        for parameter in parameters:
            command += ['-p', parameter]
        environment = dict(env or os.environ)
        environment['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.domain_id = fresh_domain()
        environment['ROS_DOMAIN_ID'] = str(self.domain_id)
        root = str(Path(__file__).resolve().parent.parent)
        environment['PYTHONPATH'] = os.pathsep.join(
            filter(None, [root, environment.get('PYTHONPATH')]))
        self.stderr_path = Path(log_dir or '/tmp') / f'node-{uuid.uuid4().hex[:8]}.err'
        self._stderr = open(self.stderr_path, 'w+')
        self.process = subprocess.Popen(command, env=environment, stdout=subprocess.DEVNULL,
                                        stderr=self._stderr, text=True)

    def peer(self, **options):
        """Return a new :class:`Peer` in this node's domain (options as for :class:`Peer`)."""
        return Peer(domain_id=self.domain_id, **options)

    @property
    def pid(self):
        return self.process.pid

    def log(self):
        """Return what the node wrote on stderr so far."""
        self._stderr.flush()
        return self.stderr_path.read_text()

    def peak_rss_kib(self):
        """Return the process's peak resident memory (VmHWM of /proc/PID/status), in KiB."""
        for line in Path(f'/proc/{self.pid}/status').read_text().splitlines():
            if line.startswith('VmHWM:'):
                return int(line.split()[1])
        raise RuntimeError('no VmHWM in /proc status')

    def send_signal(self, signum):
        self.process.send_signal(signum)

    def wait(self, timeout=30.0):
        """Wait for the process to exit; return (exit status, stderr)."""
        status = self.process.wait(timeout=timeout)
        return status, self.log()

    def stop(self, signum=signal.SIGINT, timeout=30.0):
        """Stop the node with a signal; return (exit status, stderr)."""
        if self.process.poll() is None:
            self.send_signal(signum)
        return self.wait(timeout)

    def close(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self._stderr.close()
