"""
What one query may cost: the node's query limits, checked before any evaluation.

* ``max_points_per_message``: contacts in one message (the whole query is refused);
* ``max_contacts_per_grasp``: contacts n of one grasp;
* ``max_lp_columns``: n * cone_edges of one grasp, the columns of its linear programs;
* ``max_hull_points``: n * cone_edges of one grasp when epsilon is computed, the points of
  its 6-D convex hull;
* ``max_query_work``: the estimated work of the whole query (:func:`query_work`).

A grasp over a grasp limit gets an ERROR status naming the limit and its value (the other
grasps are evaluated); a query over ``max_points_per_message`` or ``max_query_work`` gets
one ERROR status for the whole query.
"""

from dataclasses import dataclass
from typing import Any, Mapping, Optional, Tuple

import numpy as np


#: Work per primitive wrench (contact x cone edge) of each method, in units of about 0.1 us
#: of this machine (p3 on a batch of 4-contact grasps); measured on batches of 4-contact
#: grasps at 256 cone edges and on single grasps of up to 1,000 contacts, rounded up.  p4's
#: linear program grows with the contacts: its weight is multiplied by n / 2.
WORK_PER_WRENCH = {'p3': 1.0, 'p4': 1.0, 'exact': 14.0, 'ray_shooting': 10.0}
#: Work of epsilon per grasp: this times (n * cone_edges) ** 2 (qhull in 6-D).
EPSILON_WORK = 100.0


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
        Estimated work of one query (``max_query_work``, :func:`query_work`).

    """

    max_points: int = 1_000_000
    max_contacts: int = 64
    max_lp_columns: int = 4096
    max_hull_points: int = 128
    max_work: int = 12_000_000


#: Record keys of :class:`QueryLimits` (the node's parameter names).
LIMIT_NAMES = {'max_points': 'max_points_per_message', 'max_contacts': 'max_contacts_per_grasp',
               'max_lp_columns': 'max_lp_columns', 'max_hull_points': 'max_hull_points',
               'max_work': 'max_query_work'}


def limits_from_record(data: Mapping[str, Any]) -> QueryLimits:
    """
    Read the limits of a :meth:`EvaluationSettings.to_record` document.

    Parameters
    ----------
    data : mapping
        Limits by parameter name; missing ones take their default (``max_points``, the
        name older bags use, stands for ``max_points_per_message``).

    Returns
    -------
    QueryLimits

    """
    defaults = QueryLimits()
    values = {}
    for name, parameter in LIMIT_NAMES.items():
        value = data.get(parameter, data.get(name, getattr(defaults, name)))
        values[name] = int(value)
    return QueryLimits(**values)


def query_work(counts: np.ndarray, methods: Tuple[str, ...], cone_edges: int) -> float:
    """
    Estimate the work of evaluating grasps of the given sizes (compared with ``max_work``).

    Parameters
    ----------
    counts : (G,) ndarray of int
        Contacts of each grasp to evaluate.
    methods : tuple of str
        The methods computed.
    cone_edges : int
        Edges of each friction cone.

    Returns
    -------
    float
        Sum over grasps and methods of :data:`WORK_PER_WRENCH` times n * cone_edges (for
        p4 also times n / 2, at least 1), plus :data:`EPSILON_WORK` * (n * cone_edges) ** 2
        per grasp when epsilon is computed; about 0.1 us each on this machine.

    """
    wrenches = counts.astype(np.float64) * cone_edges
    total = 0.0
    for method in methods:
        if method == 'epsilon':
            total += EPSILON_WORK * float(np.dot(wrenches, wrenches))
        elif method == 'p4':
            total += float(np.dot(wrenches, np.maximum(counts / 2.0, 1.0)))
        else:
            total += WORK_PER_WRENCH[method] * float(wrenches.sum())
    return total


def grasp_refusal(n_contacts: int, limits: QueryLimits, methods: Tuple[str, ...],
                  cone_edges: int) -> Optional[str]:
    """
    Tell why a grasp of ``n_contacts`` contacts is over a grasp limit, if it is.

    Returns
    -------
    str or None
        The ERROR text, naming the limit and its value (e.g. ``grasp has 65 contacts, more
        than max_contacts_per_grasp = 64``); None when the grasp is admitted.

    """
    edges = cone_edges
    if n_contacts > limits.max_contacts:
        return (f'grasp has {n_contacts} contacts, more than max_contacts_per_grasp = '
                f'{limits.max_contacts}')
    columns = n_contacts * edges
    if columns > limits.max_lp_columns:
        return (f'grasp has {n_contacts} contacts x {edges} cone edges = {columns} '
                f'wrenches, more than max_lp_columns = {limits.max_lp_columns}')
    if 'epsilon' in methods and columns > limits.max_hull_points:
        return (f'epsilon: {n_contacts} contacts x {edges} cone edges = {columns} hull '
                f'points, more than max_hull_points = {limits.max_hull_points}')
    return None


def query_refusal(counts: np.ndarray, limits: QueryLimits, methods: Tuple[str, ...],
                  cone_edges: int) -> Optional[str]:
    """
    Tell why grasps of the given sizes are, together, over ``max_query_work``, if they are.

    Returns
    -------
    str or None
        The ERROR text of the whole query, naming the limit and its value; None when
        admitted.

    """
    work = query_work(counts, methods, cone_edges)
    if work > limits.max_work:
        return (f'query too costly: estimated work {work:.4g} ({len(counts)} grasps, '
                f"{int(counts.sum())} contacts, {'+'.join(methods)}, {cone_edges} cone "
                f'edges) is more than max_query_work = {limits.max_work}')
    return None
