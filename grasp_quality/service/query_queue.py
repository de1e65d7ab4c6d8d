"""
The queries waiting and in progress, worked through in steps between other callbacks.

A query that arrives is a job at the end of a :class:`QueryQueue`: queries are answered in
the order they arrived, a later one waiting behind the one in progress.  :meth:`QueryQueue.work`
takes the next step of the first job (a :class:`~.evaluation.QueryEvaluation` step of about
:data:`~.evaluation.STEP_WORK` estimated work) and returns the job if that completed it; the
caller (the node, from a guard condition it triggers again while :attr:`QueryQueue.pending`)
publishes the answer and runs its other callbacks before the next step.  A small query (the
usual planner's) is evaluated in its first step.
"""

from collections import deque
import time
from typing import Any, Deque, List, NamedTuple, Optional

from .evaluation import Query, QueryEvaluation
from .outcome import QueryOutcome
from .settings import EvaluationSettings

__all__ = ['Answered', 'QueryQueue']


class Answered(NamedTuple):
    """
    A job done: its outcome, its tag, what it cost, and whether it was cut short.

    ``tag`` is the caller's (:meth:`QueryQueue.add`), ``busy_s`` the seconds of the caller's
    thread its steps took; ``interrupted``: :meth:`QueryQueue.interrupt` answered it.
    """

    outcome: QueryOutcome
    tag: Any
    busy_s: float
    interrupted: bool = False


class _Job:
    """One query: its evaluation, the caller's tag, and the time it took so far."""

    __slots__ = ('evaluation', 'tag', 'busy_s')

    def __init__(self, evaluation: QueryEvaluation, tag: Any) -> None:
        self.evaluation = evaluation
        self.tag = tag
        self.busy_s = 0.0


class QueryQueue:
    """
    Queries in arrival order, evaluated step by step.

    Parameters
    ----------
    max_waiting : int
        Jobs the queue holds at most (the one in progress included); :meth:`add` refuses
        more.

    """

    def __init__(self, max_waiting: int) -> None:
        self.max_waiting = max_waiting
        self._jobs: Deque[_Job] = deque()

    def __len__(self) -> int:
        return len(self._jobs)

    @property
    def pending(self) -> bool:
        """Tell whether a job is waiting or in progress (:meth:`work` has work to do)."""
        return bool(self._jobs)

    def add(self, query: Query, settings: EvaluationSettings, tag: Any = None) -> bool:
        """Queue a query, evaluated with ``settings``; False when the queue is full."""
        if len(self._jobs) >= self.max_waiting:
            return False
        self._jobs.append(_Job(QueryEvaluation(query, settings), tag))
        return True

    def work(self) -> List[Answered]:
        """Take the next step of the first job; return the job if that completed it."""
        if not self._jobs:
            return []
        job = self._jobs[0]
        started = time.perf_counter()
        complete = job.evaluation.step()
        job.busy_s += time.perf_counter() - started
        if not complete:
            return []
        self._jobs.popleft()
        return [Answered(job.evaluation.outcome, job.tag, job.busy_s)]

    def interrupt(self) -> List[Answered]:
        """Answer every job now, in arrival order: the complete ones whole, others refused."""
        answered = []
        while self._jobs:
            job = self._jobs.popleft()
            evaluation = job.evaluation
            outcome: Optional[QueryOutcome] = evaluation.outcome
            answered.append(Answered(outcome or evaluation.interrupted_outcome(), job.tag,
                                     job.busy_s, outcome is None))
        return answered
