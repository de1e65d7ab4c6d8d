"""
What one query may cost: the node's query limits, checked before any evaluation.

* ``max_points_per_message``: contacts in one message (the whole query is refused);
* ``max_contacts_per_grasp``: contacts n of one grasp;
* ``max_lp_columns``: n * cone_edges of one grasp, the columns of its linear programs;
* ``max_hull_points``: n * cone_edges of one grasp when epsilon is computed: the points of
  the 6-D convex hull qhull builds for a grasp the compiled search cannot certify (rare, and
  then up to 0.45 s a grasp at 128 points), which no estimate foresees;
* ``max_query_work``: the estimated work of the whole query (:func:`grasp_work` summed);
* ``max_reference_seconds``: what the reference LPs of the grasps the kernels leave
  undecided may take in one query (:class:`~grasp_quality.core.linprog.ReferenceBudget`):
  the one cost no estimate foresees; a grasp left when it is spent is answered as an LP
  that did not finish.

A grasp over a grasp limit is refused with a code naming the limit and its value as detail
(the other grasps are evaluated); a query over ``max_points_per_message`` or
``max_query_work`` is refused as a whole, with one answer row.
"""

from dataclasses import dataclass
import math
import numbers
from typing import Any, Mapping, Optional, Tuple, Union

import numpy as np

from ..core.codes import Code

#: A refusal: the code of the limit exceeded and its detail (the limit's value).
Refusal = Tuple[Code, int]

#: Work per primitive wrench (contact x cone edge) of each method, in units of about 0.1 us
#: of this machine (p3 on a batch of 4-contact grasps at 12 cone edges), measured on
#: batches of 4 to 64 contacts at 12 to 256 cone edges and rounded up to cover each case.
#: p4's linear program grows with the contacts: its weight is multiplied by n / 2.
WORK_PER_WRENCH = {'p3': 1.0, 'p4': 1.0, 'exact': 2.0, 'ray_shooting': 3.0}
#: p3 and p4 factor matrices of 6 x (n * cone_edges): per wrench their cost grows beyond
#: this many wrenches, as their number over it (16 contacts x 256 edges cost twice
#: 4 x 12 per wrench).
FACTORED_COLUMNS = 2048
#: Work of epsilon per grasp, the exact LP it decides with included: this times
#: n ** 1.2 * cone_edges ** 0.5 (the compiled search from an inner simplex, measured on
#: force-closure grasps, the costlier ones, at n = 3 to 64 and 4 to 256 cone edges: at most
#: 0.98 of it, 0.33 at least; 4 x 12 costs 2,900, 64 x 64 118,000).
EPSILON_WORK = 300.0


@dataclass(frozen=True)
class QueryLimits:
    """
    What one query may cost; a grasp or query beyond a limit is refused, not evaluated.

    Attributes
    ----------
    max_points : int
        Contacts in one message (``max_points_per_message``).
    max_contacts : int
        Contacts of one grasp (``max_contacts_per_grasp``).
    max_lp_columns : int
        ``n * cone_edges`` of one grasp (``max_lp_columns``).
    max_hull_points : int
        ``n * cone_edges`` of one grasp when epsilon is computed (``max_hull_points``).
    max_work : int
        Estimated work of one query (``max_query_work``, :func:`grasp_work` summed).
    max_reference_seconds : float
        The reference LPs' time in one query (``max_reference_seconds``).

    """

    max_points: int = 1_000_000
    max_contacts: int = 64
    max_lp_columns: int = 4096
    max_hull_points: int = 128
    max_work: int = 12_000_000
    max_reference_seconds: float = 2.0


#: Record keys of :class:`QueryLimits` (the node's parameter names).
LIMIT_NAMES = {'max_points': 'max_points_per_message', 'max_contacts': 'max_contacts_per_grasp',
               'max_lp_columns': 'max_lp_columns', 'max_hull_points': 'max_hull_points',
               'max_work': 'max_query_work', 'max_reference_seconds': 'max_reference_seconds'}


def limits_from_record(data: Mapping[str, Any]) -> QueryLimits:
    """
    Read the limits of a :meth:`.settings.EvaluationSettings.to_record` document, by name.

    Missing ones take their default; ``max_points``, the name older bags use, stands for
    ``max_points_per_message``.
    """
    defaults = QueryLimits()
    values = {}
    for name, parameter in LIMIT_NAMES.items():
        value = data.get(parameter, data.get(name, getattr(defaults, name)))
        values[name] = type(getattr(defaults, name))(value)
    return QueryLimits(**values)


#: Work of a grasp the compiled engine leaves to the reference functions as a whole (its
#: contacts mix frictionless and frictional cones), per method: this times
#: max(1, n * cone_edges / 48) ** 2 (p4 also times max(n / 2, 1); epsilon's qhull as
#: :data:`REFERENCE_HULL_WORK` says).  scipy's set-up dominates small grasps and HiGHS's
#: dense inequality rows large ones: measured at n = 4 to 64 and 12 to 64 cone edges, at
#: most 0.82 of it (p3 4 x 12: 41,000; exact 64 x 64: 85,000,000, 0.29 of it).
REFERENCE_WORK = 50_000.0
#: qhull's work on a grasp's 6-D hull: this times (n * cone_edges) ** 2 times
#: max(1, cone_edges / 12) ** 1.5 (close cone edges give the hull more facets).
REFERENCE_HULL_WORK = 120.0


#: Linear programs of the planner measures per grasp, in exact-test LPs: a robustness
#: sample is one LP of the primary method and about this many exact LPs (the margin of the
#: samples in force closure) ...
SAMPLE_EXACT_LPS = 0.3
#: ... min_friction about this many (7 exact LPs of its search, and its 6 x 6 Newton solves) ...
MIN_FRICTION_LPS = 8.0
#: ... and task_force one.
TASK_FORCE_LPS = 1.0


@dataclass(frozen=True)
class MeasureWork:
    """
    The planner measures a query computes, as the work estimate counts them.

    Attributes
    ----------
    samples : int
        Perturbed samples per grasp (``uncertainty_samples``; 0: no robustness).
    min_friction : bool
        Whether ``min_friction`` is computed (``compute_min_friction``).
    task_force : bool
        Whether ``task_force`` is computed (``task_wrench`` set).

    """

    samples: int = 0
    min_friction: bool = False
    task_force: bool = False

    def work(self, counts: np.ndarray, methods: Tuple[str, ...],
             cone_edges: int) -> np.ndarray:
        """
        Estimate the work of the measures for each grasp (added by :func:`grasp_work`).

        Returns
        -------
        (G,) ndarray of float
            ``samples`` x (the primary method's work + :data:`SAMPLE_EXACT_LPS` exact
            LPs), plus :data:`MIN_FRICTION_LPS` and :data:`TASK_FORCE_LPS` exact LPs when
            those are computed; an exact LP is the exact method's :func:`grasp_work`.

        """
        exact = grasp_work(counts, ('exact',), cone_edges)
        work = (MIN_FRICTION_LPS * self.min_friction
                + TASK_FORCE_LPS * self.task_force) * exact
        if self.samples:
            primary = grasp_work(counts, methods[:1], cone_edges)
            work = work + self.samples * (primary + SAMPLE_EXACT_LPS * exact)
        return work


#: No planner measure.
NO_MEASURES = MeasureWork()


def grasp_work(counts: Union[int, np.ndarray], methods: Tuple[str, ...], cone_edges: int,
               measures: MeasureWork = NO_MEASURES,
               reference: Any = False) -> Union[float, np.ndarray]:
    """
    Estimate the work of evaluating each grasp of the given sizes.

    Parameters
    ----------
    counts : int or (G,) ndarray of int
        Contacts of each grasp (an int: one grasp, and a number back).
    methods : tuple of str
        The methods computed.
    cone_edges : int
        Edges of each friction cone.
    measures : MeasureWork
        The planner measures computed (:meth:`MeasureWork.work` is added).
    reference : bool or (G,) ndarray of bool
        Grasps the reference functions evaluate whole (:func:`reference_work` instead).

    Returns
    -------
    float or (G,) ndarray of float
        For each grasp, the sum over the methods of :data:`WORK_PER_WRENCH` times
        n * cone_edges (p3 and p4 also times max(1, n * cone_edges / :data:`FACTORED_COLUMNS`),
        p4 also times max(n / 2, 1)), plus :data:`EPSILON_WORK` * n ** 1.2 *
        cone_edges ** 0.5 when epsilon is computed; about 0.1 us each on this machine.

    """
    # Operators and np.maximum only, so that one grasp is numpy scalars, not arrays (a
    # one-grasp query checks its work on every call).
    if not isinstance(counts, numbers.Integral):
        counts = np.asarray(counts, dtype=np.float64)
    wrenches = counts * cone_edges
    work = 0.0 * wrenches
    for method in methods:
        if method == 'epsilon':
            work = work + EPSILON_WORK * counts ** 1.2 * math.sqrt(cone_edges)
            continue
        cost = WORK_PER_WRENCH[method] * wrenches
        if method in ('p3', 'p4'):
            cost = cost * np.maximum(wrenches / FACTORED_COLUMNS, 1.0)
        if method == 'p4':
            cost = cost * np.maximum(counts / 2.0, 1.0)
        work = work + cost
    if measures.samples or measures.min_friction or measures.task_force:
        work = work + measures.work(counts, methods, cone_edges)
    # count_nonzero, not np.any: np.any of a one-grasp query's bool costs 6-8 us, more than
    # the rest of the estimate (count_nonzero about 1 us, of an array too).
    if np.count_nonzero(reference):
        work = np.where(reference, reference_work(counts, methods, cone_edges), work)
    return work if isinstance(work, np.ndarray) else float(work)


def reference_work(counts: Union[int, np.ndarray], methods: Tuple[str, ...],
                   cone_edges: int) -> Union[float, np.ndarray]:
    """Estimate the work of grasps the reference functions evaluate (:data:`REFERENCE_WORK`)."""
    wrenches = counts * cone_edges
    work = 0.0 * wrenches
    for method in methods:
        if method == 'epsilon':
            work = work + (REFERENCE_HULL_WORK * max(1.0, cone_edges / 12.0) ** 1.5
                           * wrenches * wrenches)
            continue
        cost = REFERENCE_WORK * np.maximum(wrenches / 48.0, 1.0) ** 2
        if method == 'p4':
            cost = cost * np.maximum(counts / 2.0, 1.0)
        work = work + cost
    return work


def grasp_refusal(n_contacts: int, limits: QueryLimits, methods: Tuple[str, ...],
                  cone_edges: int, measures: MeasureWork = NO_MEASURES) -> Optional[Refusal]:
    """
    Tell why a grasp of ``n_contacts`` contacts is over a grasp limit: its code and value.

    None when the grasp is admitted.  ``measures`` is accepted as :func:`grasp_work` takes
    it; no grasp limit depends on it (the measures solve LPs of the same size).
    """
    if n_contacts > limits.max_contacts:
        return Code.TOO_MANY_CONTACTS, limits.max_contacts
    columns = n_contacts * cone_edges
    if columns > limits.max_lp_columns:
        return Code.TOO_MANY_LP_COLUMNS, limits.max_lp_columns
    if 'epsilon' in methods and columns > limits.max_hull_points:
        return Code.TOO_MANY_HULL_POINTS, limits.max_hull_points
    return None


def query_refusal(work: float, limits: QueryLimits) -> Optional[Refusal]:
    """
    Tell why grasps of ``work`` in all (:func:`grasp_work` summed) are over ``max_work``.

    Returns the refusal's code and value, or None when the grasps are admitted.
    """
    if work > limits.max_work:
        return Code.QUERY_TOO_COSTLY, limits.max_work
    return None
