"""
The node's process: :func:`main` runs a :class:`~.node.GraspQualityNode` until SIGINT or SIGTERM.

``grasp-quality node`` and ``grasp_quality_node`` (``ros2 run grasp_quality ...``) run it.
"""

import signal
import sys
import threading
from typing import Any, Dict, Optional, Sequence

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from .environment import configure_fastdds
from .interface import NODE_NAME
from .node import GraspQualityNode
from .parameters import ParameterError
from ..files.kernel_cache import drop_stale_caches

__all__ = ['main', 'SPIN_PERIOD_S', 'DRAIN_SPINS']

#: Longest wait (s) of :func:`main`'s executor: how soon a signal is acted upon when idle.
SPIN_PERIOD_S = 0.1
#: Spins after a stop signal that take what is already on its way (events of the last call).
DRAIN_SPINS = 5


class _StopRequest:
    """
    SIGINT / SIGTERM handler that asks :func:`main`'s loop to stop.

    The loop stops after the callback running (a step of a query at most); a second SIGINT
    before that raises KeyboardInterrupt; once the node is closing, signals are ignored.
    """

    def __init__(self) -> None:
        self.signal: Optional[int] = None
        self.closing = False
        self._previous: Dict[int, Any] = {}

    def __call__(self, signum: int, frame: Any) -> None:
        if self.closing:
            return
        if self.signal is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signal = signum

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # signals can only be handled on the main thread
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous[signum] = signal.signal(signum, self)

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()


def main(args: Optional[Sequence[str]] = None) -> int:
    """
    Run the node until SIGINT or SIGTERM.

    rclpy's own signal handlers are not installed: they shut the context down at once,
    possibly in the middle of a callback.  Instead SIGINT and SIGTERM set a flag that the
    spin loop checks between callbacks (at least every :data:`SPIN_PERIOD_S`), so a query
    being evaluated stops between two steps; the queries not yet evaluated are answered
    with code INTERRUPTED (:meth:`GraspQualityNode.interrupt_queries`); then the node is
    destroyed, which closes the bag (summary, indexes, metadata.yaml), and the process exits
    with status 0.  A second SIGINT interrupts a callback that is still running; signals that
    arrive while the bag is being closed are ignored.  Stale kernel caches go first.

    Parameters
    ----------
    args : sequence of str, optional
        Command line, program name first (``sys.argv`` by default); ``--ros-args`` and
        what follows it (``-p name:=value``, ``--params-file FILE``) are ROS's.

    Returns
    -------
    int
        0 on a clean shutdown, 1 if the bag could not be closed cleanly, 2 if a start-up
        parameter was refused.

    """
    stop = _StopRequest()
    stop.install()
    node = None
    status = 0
    try:
        configure_fastdds()
        drop_stale_caches()
        rclpy.init(args=list(args) if args is not None else sys.argv,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = GraspQualityNode()
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        try:
            while stop.signal is None and node.context.ok():
                executor.spin_once(timeout_sec=SPIN_PERIOD_S)
            if stop.signal is not None:
                node.interrupt_queries()
            # Service events of the last calls may still be on their way to the recorder.
            for _ in range(DRAIN_SPINS):
                if node.context.ok():
                    executor.spin_once(timeout_sec=SPIN_PERIOD_S / DRAIN_SPINS)
        finally:
            executor.shutdown(timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, InvalidParameterValueException) as error:
        print(f'{NODE_NAME}: refusing to start: {error}', file=sys.stderr)
        status = 2
    finally:
        stop.closing = True
        if node is not None:
            if not node.stop_recording():
                status = 1
            node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    return status


if __name__ == '__main__':
    sys.exit(main())
