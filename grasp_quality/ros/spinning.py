"""
Wait for an rclpy future by spinning an executor, without rclpy's leaking helper.

rclpy 7.1 (Jazzy, also the version on PyPI) adds a new done callback to the future on every
pass of ``Executor.spin_until_future_complete``; when the future completes, each callback
becomes a task that wakes the executor, and the executor walks its whole task list on every
later pass (ros2/rclpy#1374).  The cost of a call therefore grows with the number of calls
before it: 300 back-to-back empty Trigger calls left about 900 tasks behind, and the median
call went from 0.4 ms to 86 ms within 1,200 calls.  :func:`spin_until_done` spins the
executor one callback at a time until the future is done, and registers nothing.
"""

import time

from rclpy.executors import Executor
from rclpy.task import Future

__all__ = ['spin_until_done']


def spin_until_done(executor: Executor, future: Future, timeout_sec: float) -> bool:
    """
    Run the executor's callbacks until ``future`` is done or ``timeout_sec`` has passed.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Spun from this thread; it must hold the entity whose callback completes the future.
    future : rclpy.task.Future
        Completed by one of the executor's callbacks (a subscription, a service client).
    timeout_sec : float
        Seconds at most; 0 or less only checks the future.

    Returns
    -------
    bool
        Whether the future is done.

    """
    deadline = time.monotonic() + timeout_sec
    while not future.done():
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        executor.spin_once(timeout_sec=remaining)
    return True
