"""
Spin an executor until a future is done or a condition holds, without rclpy's leaking helper.

rclpy 7.1 (Jazzy, also the version on PyPI) adds a new done callback to the future on every
pass of ``Executor.spin_until_future_complete``; when the future completes, each callback
becomes a task that wakes the executor, and the executor walks its whole task list on every
later pass (ros2/rclpy#1374), so the cost of a call grows with the number of calls before
it (tens of milliseconds after a thousand empty Trigger calls).  :func:`spin_until` spins the
executor one callback at a time until ``future.done()`` (or any condition: a match, a count)
holds, and registers nothing.
"""

import time
from typing import Callable, Optional

from rclpy.executors import Executor

__all__ = ['POLL_S', 'spin_until']

#: Longest single executor wait of :func:`spin_until` before it looks again, seconds.
POLL_S = 0.01


def spin_until(executor: Executor, deadline: float,
               condition: Optional[Callable[[], bool]] = None) -> bool:
    """
    Run the executor's callbacks until ``condition()`` holds or the monotonic ``deadline``.

    Returns whether it holds.  Without a condition, spin until the deadline (True).
    """
    while condition is None or not condition():
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return condition is None
        executor.spin_once(timeout_sec=min(POLL_S, remaining))
    return True
