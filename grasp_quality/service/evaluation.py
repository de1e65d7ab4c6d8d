"""
Query evaluation: a query's contacts in, its outcome out, in steps of bounded work.

:class:`QueryEvaluation` is what the node does with each query it receives on ``~/contacts``
and what :mod:`grasp_quality.replay` does with each recorded one: group the contacts into
grasps, check the query against its limits (:mod:`.limits`), evaluate every admitted grasp
with the core, and write the answer's rows (:mod:`.answer`) as it goes.  A query is given as
its :class:`~.contact_cloud.ContactCloud`, or as the outcome already decided for it (a cloud
that could not be read is refused before any evaluation); reading message bytes is the ROS
layer's.
"""

from typing import Any, Optional, Tuple, Union

import numpy as np

from .answer import fill_refused, fill_results, new_rows
from .contact_cloud import ContactCloud
from .grouping import group_contacts, GroupedContacts
from .limits import grasp_refusal, grasp_work, query_refusal
from .outcome import QueryOutcome
from .settings import EvaluationSettings
from ..core.codes import Code
from ..core.linprog import ReferenceBudget
from ..core.results import GraspResult

__all__ = ['Query', 'QueryEvaluation', 'evaluate_query', 'STEP_WORK', 'READ_WORK_PER_POINT']

#: A query: its contacts, or the outcome decided for it before any evaluation.
Query = Union[ContactCloud, QueryOutcome]

#: Estimated work (:mod:`.limits` units, about 0.1 us each) one step of a
#: :class:`QueryEvaluation` does: the node answers other callbacks between steps.
STEP_WORK = 2_500_000
#: Estimated work of grouping one contact of a cloud (1,000,000: 0.15 s).
READ_WORK_PER_POINT = 1.5


class QueryEvaluation:
    """
    The evaluation of one query, done in steps of bounded work.

    Each :meth:`step` does about ``budget`` estimated work (:func:`~.limits.grasp_work`):
    the first groups the contacts and checks the limits, every step evaluates the next
    grasps, at least one, while the step's budget lasts, and writes their rows.  A query
    evaluated in steps has the outcome of the same query evaluated at once
    (:func:`evaluate_query` is its steps run to the end).

    Parameters
    ----------
    query : ContactCloud or QueryOutcome
        The query's contacts, or its outcome (then the evaluation is complete at once).
    settings : EvaluationSettings
        What the query is evaluated with, to its end.

    Attributes
    ----------
    settings : EvaluationSettings
        As given.
    outcome : QueryOutcome or None
        Set by the step that completes the evaluation.

    """

    def __init__(self, query: Query, settings: EvaluationSettings) -> None:
        self.settings = settings
        self.outcome: Optional[QueryOutcome] = query if isinstance(query, QueryOutcome) else None
        self._cloud = query if isinstance(query, ContactCloud) else None
        self._grasps: Optional[GroupedContacts] = None
        self._rows: Optional[np.ndarray] = None
        self._admitted = np.zeros(0, dtype=np.int64)
        self._arrays: Tuple[Any, Any, Any] = ((), (), settings.friction)
        self._budget = ReferenceBudget(settings.limits.max_reference_seconds)
        self._work = np.zeros(1)            # work before each admitted grasp, cumulative
        self._evaluated = 0

    @property
    def done(self) -> bool:
        """Tell whether the outcome is complete."""
        return self.outcome is not None

    def step(self, budget: float = STEP_WORK) -> bool:
        """
        Do about ``budget`` of the evaluation's remaining work (at least one grasp).

        Returns
        -------
        bool
            True when the evaluation is complete (:attr:`outcome` is set).

        """
        spent = 0.0
        if self._rows is None and self.outcome is None:
            spent = self._plan()
        total = len(self._admitted)
        while self.outcome is None and self._evaluated < total and spent < budget:
            start = self._evaluated
            stop = int(np.searchsorted(self._work, self._work[start] + budget - spent,
                                       side='right')) - 1
            stop = min(max(stop, start + 1), total)
            self._evaluate(start, stop)
            spent += self._work[stop] - self._work[start]
            self._evaluated = stop
        if self.outcome is None and self._evaluated == total:
            cloud = self._cloud
            self.outcome = QueryOutcome(cloud.stamp, cloud.frame_id, self.settings, self._rows,
                                        self._grasps)
        return self.done

    def interrupted_outcome(self) -> QueryOutcome:
        """
        Return the answer of this query when the node stops before it is complete.

        Returns
        -------
        QueryOutcome
            :attr:`outcome` if complete, else refused with code INTERRUPTED (its detail: how
            many grasps were evaluated).

        """
        if self.outcome is not None:
            return self.outcome
        cloud = self._cloud
        return QueryOutcome.refused(cloud.stamp, cloud.frame_id, self.settings,
                                    Code.INTERRUPTED, self._evaluated, cloud.signed_ids)

    def _plan(self) -> float:
        """Group the contacts, check the limits, write the rows' ids; return the work."""
        settings, cloud = self.settings, self._cloud
        work = READ_WORK_PER_POINT * len(cloud)
        checks = (settings.limits, settings.methods, settings.cone_edges,
                  settings.measure_work)
        if not cloud.has_grasp_ids:        # one grasp, a planner's single query
            self.outcome = QueryOutcome.one_grasp(cloud, settings, self._one_grasp(checks))
            return work
        grasps = self._grasps = group_contacts(cloud)
        counts = grasps.counts
        refused = {}
        # grasp_refusal grows with n: when the largest grasp is admitted, every grasp is.
        if counts.size and grasp_refusal(int(counts.max()), *checks) is not None:
            for n_contacts in np.unique(counts).tolist():
                why = grasp_refusal(n_contacts, *checks)
                if why is not None:
                    refused[n_contacts] = why
        admitted = np.flatnonzero(~np.isin(counts, list(refused)))
        mixed = grasps.mixed_friction[admitted]
        work_per_grasp = grasp_work(counts[admitted], *checks[1:], mixed)
        why = query_refusal(float(work_per_grasp.sum()), settings.limits)
        if why is not None:
            self.outcome = QueryOutcome.refused(cloud.stamp, cloud.frame_id, settings, *why,
                                                signed_ids=cloud.signed_ids)
            return work
        rows = self._rows = new_rows(len(grasps), cloud.signed_ids)
        rows['grasp_id'] = grasps.ids
        for axis, name in enumerate('xyz'):
            rows[name] = grasps.centroids[:, axis]
        for n_contacts, (code, detail) in refused.items():
            fill_refused(rows, counts == n_contacts, code, detail, n_contacts,
                         settings.methods[0], settings.cone_edges)
        self._admitted = admitted
        self._work = np.concatenate([[0.0], np.cumsum(work_per_grasp)])
        stacked = None if refused else grasps.stacked()
        if stacked is not None:            # (B, n, 3) arrays take the engine's fastest path
            points, normals, friction = stacked
        else:
            chosen = admitted.tolist()
            points = [grasps.points[i] for i in chosen]
            normals = [grasps.normals[i] for i in chosen]
            friction = (None if grasps.friction is None
                        else [grasps.friction[i] for i in chosen])
        self._arrays = (points, normals, settings.friction if friction is None else friction)
        return work

    def _one_grasp(self, checks: tuple) -> GraspResult:
        settings, cloud = self.settings, self._cloud
        n_contacts = len(cloud)
        frictionless = 0 if cloud.friction is None else int((cloud.friction == 0.0).sum())
        mixed = 0 < frictionless < n_contacts
        why = grasp_refusal(n_contacts, *checks) or query_refusal(
            float(grasp_work(n_contacts, *checks[1:], mixed)), settings.limits)
        if why is not None:
            return GraspResult.invalid(settings.methods[0], *why, n_contacts, 3,
                                       settings.cone_edges)
        friction = settings.friction if cloud.friction is None else cloud.friction
        with self._budget.applied():
            return settings.evaluator.evaluate_one(cloud.points, cloud.normals, friction)

    def _evaluate(self, start: int, stop: int) -> None:
        points, normals, friction = self._arrays
        if not isinstance(friction, float):
            friction = friction[start:stop]
        with self._budget.applied():
            results = self.settings.evaluator(points[start:stop], normals[start:stop], friction)
        fill_results(self._rows, self._admitted[start:stop], results)


def evaluate_query(query: Query, settings: EvaluationSettings) -> QueryOutcome:
    """
    Evaluate a query at once: the node's :class:`QueryEvaluation` steps, run to the end.

    Parameters
    ----------
    query : ContactCloud or QueryOutcome
        The query's contacts, or the outcome already decided for it.
    settings : EvaluationSettings
        Parameters to evaluate with, limits included.

    Returns
    -------
    QueryOutcome

    """
    evaluation = QueryEvaluation(query, settings)
    while not evaluation.step():
        pass
    return evaluation.outcome
