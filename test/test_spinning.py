"""spin_until: waits like spin_until_future_complete, without its task leak."""

import time

from grasp_quality.ros.spinning import spin_until
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.task import Future
from std_srvs.srv import Trigger

pytestmark = pytest.mark.ros


@pytest.fixture
def service_pair():
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('spinning_test', context=context)
    node.create_service(Trigger, '/spinning_test/trigger',
                        lambda request, response: Trigger.Response(success=True))
    client = node.create_client(Trigger, '/spinning_test/trigger')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield executor, client
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_many_calls_leave_no_tasks_behind(service_pair):
    executor, client = service_pair
    assert spin_until(executor, time.monotonic() + 10.0, _ready(executor, client).done)
    for _ in range(200):
        future = client.call_async(Trigger.Request())
        assert spin_until(executor, time.monotonic() + 10.0, future.done)
        assert future.result().success
    # Executor._tasks is private, but it is where rclpy 7.1's spin_until_future_complete
    # leaves one task per spin (ros2/rclpy#1374); the service client's own clean-up task
    # of the last call may still be queued.
    assert len(executor._tasks) <= 2


def test_times_out_and_returns_false(service_pair):
    executor, _ = service_pair
    future = Future()
    assert not spin_until(executor, time.monotonic() + 0.05, future.done)
    assert not spin_until(executor, time.monotonic() + 0.0, future.done)
    future.set_result(1)
    assert spin_until(executor, time.monotonic() + 0.0, future.done)


def test_waits_for_a_condition_or_the_deadline(service_pair):
    executor, client = service_pair
    assert spin_until(executor, time.monotonic() + 10.0, client.service_is_ready)
    start = time.monotonic()
    assert spin_until(executor, start + 0.05)              # no condition: to the deadline
    assert time.monotonic() - start >= 0.05
    assert not spin_until(executor, time.monotonic() + 0.02, lambda: False)


def _ready(executor, client) -> Future:
    """Return a future completed once the service is available."""
    future = Future()
    for _ in range(200):
        if client.service_is_ready():
            future.set_result(True)
            break
        executor.spin_once(timeout_sec=0.05)
    return future
