"""A test peer of the grasp_quality node: publishes queries, collects results and health."""

import json
import os
import subprocess
import sys
import time
import uuid

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from grasp_quality.ros.node import GraspQualityNode
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

NAMESPACE = '/grasp_quality'


class Peer:
    """Publisher of contacts, subscriber of results and /diagnostics, service client."""

    def __init__(self, context=None, executor=None):
        self.owned = context is None
        if context is None:
            context = Context()
            rclpy.init(context=context, args=[],
                       signal_handler_options=SignalHandlerOptions.NO)
        self.context = context
        self.node = rclpy.create_node(f'test_peer_{uuid.uuid4().hex[:8]}', context=context,
                                      start_parameter_services=False)
        self.executor = executor or SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        qos = QoSProfile(depth=100)
        self.results, self.health = [], []
        self.node.create_subscription(DiagnosticArray, NAMESPACE + '/result',
                                      self.results.append, qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.health.append, qos)
        self.publisher = self.node.create_publisher(PointCloud2, NAMESPACE + '/contacts', qos)
        self.trigger_client = self.node.create_client(Trigger, NAMESPACE + '/evaluate')
        self.stamp_sec = 100

    def spin_until(self, condition, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError('condition not met in time')
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def wait_connected(self, timeout=20.0):
        self.spin_until(lambda: self.publisher.get_subscription_count() > 0
                        and self.node.count_publishers(NAMESPACE + '/result') > 0, timeout)
        self.spin_for(0.2)

    def send(self, cloud):
        """Publish a cloud with a fresh stamp (sec) and return that stamp."""
        self.stamp_sec += 1
        cloud.header.stamp = Time(sec=self.stamp_sec, nanosec=0)
        self.publisher.publish(cloud)
        return self.stamp_sec

    def answer(self, stamp_sec, timeout=10.0):
        self.spin_until(lambda: any(r.header.stamp.sec == stamp_sec for r in self.results),
                        timeout)
        return next(r for r in self.results if r.header.stamp.sec == stamp_sec)

    def query(self, cloud, timeout=10.0):
        return self.answer(self.send(cloud), timeout)

    def trigger(self, timeout=10.0):
        self.spin_until(self.trigger_client.service_is_ready, timeout)
        future = self.trigger_client.call_async(Trigger.Request())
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

    def __init__(self, **parameters):
        context = Context()
        rclpy.init(context=context, args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.grasp_node = GraspQualityNode(
            context=context,
            parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(self.grasp_node)
        super().__init__(context=context, executor=executor)
        self.owned = True
        self.wait_connected()

    def close(self):
        self.executor.remove_node(self.grasp_node)
        self.grasp_node.destroy_node()
        super().close()


def start_node(*parameters, env=None):
    """Start the node in a subprocess: ``name:=value`` parameters; return the Popen."""
    command = [sys.executable, '-m', 'grasp_quality.ros.node', '--ros-args']
    for parameter in parameters:
        command += ['-p', parameter]
    return subprocess.Popen(command, env=dict(env or os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
