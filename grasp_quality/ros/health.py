"""The node's health: counters of what it answered, and the /diagnostics status built from them."""

import time
from typing import Any, Mapping, Union

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
import numpy as np

from .outcome import QueryOutcome


class Statistics:
    """Counters behind the node's /diagnostics status."""

    def __init__(self) -> None:
        self.queries = 0
        self.grasps = 0
        self.invalid_inputs = 0
        self.internal_errors = 0
        self.interrupted = 0
        self.eval_time_total_us = 0.0
        self.eval_time_max_us = 0.0
        self.busy_last_s = 0.0
        self.busy_max_s = 0.0
        self.callback_max_s = 0.0

    def busy(self, seconds: float) -> None:
        """Count how long one query kept the executor, all its steps together."""
        self.busy_last_s = seconds
        self.busy_max_s = max(self.busy_max_s, seconds)

    def callback(self) -> '_CallbackTiming':
        """Time one of the node's executor callbacks (``max_callback_s``): ``with`` it."""
        return _CallbackTiming(self)

    def add(self, outcome: QueryOutcome) -> None:
        """Count one answered query."""
        if outcome.error is not None:
            self.invalid_inputs += 1
            return
        single = outcome.result
        if single is not None:      # no batch columns for one grasp
            self.grasps += 1
            self.invalid_inputs += single.error is not None
            self.eval_time_total_us += single.eval_time_us
            self.eval_time_max_us = max(self.eval_time_max_us, single.eval_time_us)
            return
        results = outcome.results
        self.grasps += len(results)
        self.invalid_inputs += len(results) - int(np.count_nonzero(results.valid))
        times = results.eval_time_us.tolist()  # Python sums: cheaper than numpy for one
        if times:
            self.eval_time_total_us += sum(times)
            self.eval_time_max_us = max(self.eval_time_max_us, max(times))


class _CallbackTiming:
    """The time of one callback, into :attr:`Statistics.callback_max_s` when it ends."""

    __slots__ = ('_statistics', '_started')

    def __init__(self, statistics: Statistics) -> None:
        self._statistics = statistics

    def __enter__(self) -> None:
        self._started = time.perf_counter()

    def __exit__(self, *exc_info: Any) -> None:
        statistics = self._statistics
        statistics.callback_max_s = max(statistics.callback_max_s,
                                        time.perf_counter() - self._started)


def health_status(name: str, statistics: Statistics, recording: Mapping[str, Union[str, int]],
                  queued: int = 0) -> DiagnosticStatus:
    """
    Build the node's /diagnostics status.

    Parameters
    ----------
    name : str
        The node's name (the status is ``<name>: node``).
    statistics : Statistics
        What the node answered so far.
    recording : mapping
        ``recorder`` (state, ``error: ...`` when it failed), ``bag``, ``recorded_messages``,
        ``recorder_dropped``.
    queued : int
        Queries waiting or in progress (``queued_queries``).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticStatus
        OK; WARN after an internal error or a dropped bag message; ERROR when the
        recorder failed.

    """
    mean = (statistics.eval_time_total_us / statistics.grasps if statistics.grasps else 0.0)
    values = {
        'queries': statistics.queries, 'grasps': statistics.grasps,
        'invalid_inputs': statistics.invalid_inputs,
        'internal_errors': statistics.internal_errors,
        'interrupted_queries': statistics.interrupted,
        'mean_eval_time_us': mean, 'max_eval_time_us': statistics.eval_time_max_us,
        'last_query_busy_s': statistics.busy_last_s, 'max_query_busy_s': statistics.busy_max_s,
        'max_callback_s': statistics.callback_max_s, 'queued_queries': queued,
        **recording,
    }
    message = f'{statistics.queries} queries, {statistics.grasps} grasps'
    level = DiagnosticStatus.OK
    if statistics.internal_errors or recording['recorder_dropped']:
        level = DiagnosticStatus.WARN
    if str(recording['recorder']).startswith('error'):
        level = DiagnosticStatus.ERROR
        message += f"; recorder {recording['recorder']}"
    elif recording['recorder_dropped']:
        message += f"; recorder dropped {recording['recorder_dropped']} messages"
    return DiagnosticStatus(
        level=level, name=f'{name}: node', hardware_id='', message=message,
        values=[KeyValue(key=k, value=repr(v) if isinstance(v, float) else str(v))
                for k, v in values.items()])
