"""The node's counters of what it answered, behind its /diagnostics status."""

import time
from typing import Any

import numpy as np

from .outcome import QueryOutcome

__all__ = ['Statistics']


class Statistics:
    """
    Counters of the queries a node answered, and of how long its callbacks took.

    Attributes
    ----------
    queries, grasps, invalid_inputs, internal_errors, interrupted : int
        Queries answered, grasps in them, invalid or refused grasps and refused queries,
        bugs, and queries answered as interrupted.
    eval_time_total_us, eval_time_max_us : float
        Sum and largest of the grasps' evaluation times.
    busy_last_s, busy_max_s : float
        Executor time of the last query and the largest of one query, all its steps.
    callback_max_s : float
        The longest of the node's callbacks.

    """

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
        self.queries += 1
        rows = outcome.rows
        if outcome.refusal is not None:
            self.invalid_inputs += 1
            return
        self.grasps += len(rows)
        self.invalid_inputs += outcome.invalid_count
        if len(rows) == 1:              # the one-grasp query: Python floats, no reductions
            time_us = float(rows['eval_time_us'][0])
            self.eval_time_total_us += time_us
            self.eval_time_max_us = max(self.eval_time_max_us, time_us)
        elif len(rows):
            times = rows['eval_time_us']
            self.eval_time_total_us += float(np.sum(times, dtype=np.float64))
            self.eval_time_max_us = max(self.eval_time_max_us, float(times.max()))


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
