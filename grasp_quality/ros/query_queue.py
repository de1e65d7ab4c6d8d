"""
The node's queries waiting and in progress, worked through in steps between other callbacks.

A query that arrives is a job at the end of a queue: queries are answered in the order they
arrived, a later one waiting behind the one in progress.  :meth:`QueryQueue.work`, which the
node runs from a guard condition, takes the next step of the first job (a
:class:`~grasp_quality.ros.query.QueryEvaluation` step of about
:data:`~grasp_quality.ros.query.STEP_WORK` estimated work) and triggers the guard again
while work remains; the executor runs every other ready callback (service calls,
/diagnostics, parameter requests, other subscriptions) before the next step.  A small query
(the usual planner's) is read, evaluated and answered in its first step, in the callback
that received it.

A large answer (more than :data:`~grasp_quality.ros.query.STEP_WORK` estimated work to
write: about 35,000 grasps) is written on a thread of its own (:meth:`QueryQueue.background`)
while the executor goes on; its job is published when that thread is done.  The same thread
runs other long writes the node gives it (the ``~/evaluate`` service's JSON of a large
query).
"""

from collections import deque
import threading
import time
import traceback
from typing import Any, Callable, Deque, List, Optional, Tuple

from .outcome import EvaluationSettings, QueryOutcome
from .query import QueryEvaluation, STEP_WORK

#: What :class:`QueryQueue` calls to publish a job's answer: (outcome, its bytes, the
#: executor time the job took in seconds, the job's ``on_answer`` or None).
Publish = Callable[[QueryOutcome, bytes, float, Optional[Callable[[QueryOutcome], None]]],
                   None]


class _Job:
    """One query: its evaluation, what its answer becomes, and the time it took so far."""

    __slots__ = ('evaluation', 'on_answer', 'busy_s', 'writing')

    def __init__(self, evaluation: QueryEvaluation,
                 on_answer: Optional[Callable[[QueryOutcome], None]]) -> None:
        self.evaluation = evaluation
        self.on_answer = on_answer
        self.busy_s = 0.0
        self.writing: Optional['_Background'] = None


class _Background:
    """A function run on a thread of its own; its result or error kept for the executor."""

    def __init__(self, function: Callable[[], Any], done: Callable[[], None]) -> None:
        self.result: Any = None
        self.error: Optional[str] = None

        def run() -> None:
            try:
                self.result = function()
            except Exception:  # noqa: B902 - reported on the executor thread
                self.error = traceback.format_exc()
            finally:
                done()

        self.thread = threading.Thread(target=run, name='grasp_quality answer', daemon=True)
        self.thread.start()

    @property
    def finished(self) -> bool:
        return not self.thread.is_alive()


class QueryQueue:
    """
    Queries in arrival order, evaluated step by step; answers published when complete.

    Parameters
    ----------
    max_waiting : int
        Jobs the queue holds at most (the one in progress included); :meth:`add` refuses
        more.
    to_bytes : callable(QueryOutcome) -> bytes
        Writes an answer (the node's ``~/result`` message, signed when keyed).
    publish : callable
        Publishes an answer (:data:`Publish`); called on the executor thread.
    trigger : callable
        Makes the executor call :meth:`work` again (a guard condition's ``trigger``); safe
        to call from any thread.
    clock_ns : callable
        Time (ns) for answers to queries whose header cannot be read.
    on_error : callable(str)
        Told the traceback of an answer that could not be written (a bug).

    """

    def __init__(self, max_waiting: int, to_bytes: Callable[[QueryOutcome], bytes],
                 publish: Publish, trigger: Callable[[], None],
                 clock_ns: Callable[[], int], on_error: Callable[[str], None]) -> None:
        self.max_waiting = max_waiting
        self._to_bytes = to_bytes
        self._publish = publish
        self._trigger = trigger
        self._clock_ns = clock_ns
        self._on_error = on_error
        self._jobs: Deque[_Job] = deque()
        self._background: List[Tuple[_Background, Callable[[_Background], None]]] = []

    def __len__(self) -> int:
        return len(self._jobs)

    def add(self, data: bytes, settings: EvaluationSettings,
            on_answer: Optional[Callable[[QueryOutcome], None]] = None) -> bool:
        """
        Queue a query, evaluated with ``settings`` to its end; work on it now if it is first.

        Returns
        -------
        bool
            False when :attr:`max_waiting` jobs are already queued (nothing was queued).

        """
        if len(self._jobs) >= self.max_waiting:
            return False
        self._jobs.append(_Job(QueryEvaluation(data, settings, self._clock_ns), on_answer))
        if len(self._jobs) == 1:
            self.work()
        return True

    def background(self, function: Callable[[], Any],
                   done: Callable[[Any, Optional[str]], None]) -> None:
        """
        Run ``function`` on a thread; then, on the executor thread, ``done(result, error)``.

        ``error`` is the traceback when ``function`` raised (``result`` None).
        """
        self._background.append((_Background(function, self._trigger),
                                 lambda task: done(task.result, task.error)))

    def work(self) -> None:
        """Take the next step of the first job, and finish what a thread has done."""
        finished = [item for item in self._background if item[0].finished]
        for item in finished:
            self._background.remove(item)
            item[1](item[0])
        if self._jobs:
            started = time.perf_counter()
            job = self._jobs[0]
            complete = self._step(job)
            job.busy_s += time.perf_counter() - started
            if complete:
                self._jobs.popleft()
                self._answer(job, job.writing.result if job.writing else None)
        if self._jobs and self._jobs[0].writing is None:
            self._trigger()

    def _step(self, job: _Job) -> bool:
        """Do a step of ``job``; return True when its answer can be published."""
        if job.writing is not None:
            return job.writing.finished
        evaluation = job.evaluation
        if not evaluation.step():
            return False
        if evaluation.answer_work <= STEP_WORK:
            return True
        outcome = evaluation.outcome
        job.writing = _Background(lambda: self._to_bytes(outcome), self._trigger)
        return False

    def _answer(self, job: _Job, data: Optional[bytes]) -> None:
        outcome = job.evaluation.outcome
        if job.writing is not None and job.writing.error is not None:
            self._on_error(job.writing.error)
            outcome = QueryOutcome(outcome.stamp, outcome.frame_id, outcome.settings, None,
                                   None, 'internal error: the answer could not be written')
            data = None
        if data is None:
            started = time.perf_counter()
            data = self._to_bytes(outcome)
            job.busy_s += time.perf_counter() - started
        self._publish(outcome, data, job.busy_s, job.on_answer)

    def interrupt(self) -> int:
        """
        Answer every queued job now: the complete ones whole, the others interrupted.

        An answer being written on its thread is waited for and published whole.

        Returns
        -------
        int
            How many jobs were answered as interrupted.

        """
        interrupted = 0
        while self._jobs:
            job = self._jobs.popleft()
            if job.writing is not None:
                job.writing.thread.join()
                self._answer(job, job.writing.result)
                continue
            if job.evaluation.outcome is None:
                interrupted += 1
                job.evaluation.outcome = job.evaluation.interrupted_outcome()
            self._answer(job, None)
        for task, _ in self._background:
            task.thread.join()
        self._background.clear()
        return interrupted
