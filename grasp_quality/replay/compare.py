"""
Compare a recorded result with a fresh one; the report of a replay.

Both results are answer rows (:mod:`grasp_quality.service.answer`, read from the result
cloud) and are compared row by row, matched by ``grasp_id``:

* exactly: the verdicts and codes, ``status``, ``marginal``, ``method``, ``code``,
  ``detail``, ``n_contacts``, ``cone_edges``, and the planner measures
  ``p_force_closure``, ``p_force_closure_low`` and ``p_force_closure_high`` (a count of
  samples and its Wilson interval: the same seed gives the same numbers); NaN equals NaN;
* with relative tolerance ``rtol`` (default ``1e-9``): ``quality``, ``q_p3``, ``q_p4``,
  ``epsilon``, ``margin``, ``friction``, the planner measures ``expected_margin``,
  ``min_friction`` and ``task_force``, and the centroid ``x y z``, i.e.
  ``|a - b| <= rtol * max(|a|, |b|)``, no absolute tolerance; ``inf`` equals only ``inf``
  of the same sign, and NaN (not computed) equals only NaN.

The answer's frame (its header) is compared too; timing (``eval_time_us``) is not.  A grasp
present on one side only is a mismatch too.

A :class:`Mismatch` is either two values that differ (``recorded`` and ``now``) or a
``problem``: something replay could not compare (an unreadable message, a value it does
not expect, a query without a result, ...).  Either names the query (index and stamp) and
the grasp where they are known.
"""

from dataclasses import dataclass, field
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..files.report import json_number

__all__ = ['DEFAULT_RTOL', 'Mismatch', 'ReplayReport', 'check_rtol', 'compare_answers',
           'stamp_text', 'values_close', 'EXACT_FIELDS', 'CLOSE_FIELDS']

#: Relative tolerance of the quality comparison.
DEFAULT_RTOL = 1e-9

EXACT_FIELDS = ('status', 'marginal', 'method', 'code', 'detail', 'n_contacts', 'cone_edges',
                'p_force_closure', 'p_force_closure_low', 'p_force_closure_high')
CLOSE_FIELDS = ('quality', 'q_p3', 'q_p4', 'epsilon', 'margin', 'friction',
                'expected_margin', 'min_friction', 'task_force', 'x', 'y', 'z')

Stamp = Tuple[int, int]


def stamp_text(stamp: Optional[Stamp]) -> str:
    """Write a header stamp ``(sec, nanosec)`` as ``sec.nanosec`` (``unknown`` for None)."""
    if stamp is None:
        return 'unknown'
    return f'{stamp[0]}.{stamp[1]:09d}'


@dataclass
class Mismatch:
    """
    One difference between a recorded result and the result now, or one problem.

    Attributes
    ----------
    query_index : int or None
        Index of the query among the bag's queries (log order); None when no query is
        known (a result without a query, a topic, the bag).
    grasp_id : int or None
        The grasp; None for a refused query or the whole result.
    field : str
        The value that differs (``'grasp'``: a grasp on one side only), or what kind of
        problem this is: ``'result'`` (no result), ``'query'`` (no query), ``'unreadable'``,
        ``'value'`` (a value replay does not expect), ``'topic'`` (a foreign type on a
        node's topic), ``'parameters'``, ``'bag'`` (a truncated bag).
    recorded, now : object
        The two values (None: empty).
    stamp : (int, int) or None
        The query's header stamp, when known.
    problem : str
        What was wrong, when this is not two values that differ.

    """

    query_index: Optional[int]
    grasp_id: Optional[int]
    field: str  # noqa: A003 - the natural name, as in the report
    recorded: Any = None
    now: Any = None
    stamp: Optional[Stamp] = None
    problem: str = ''

    def to_dict(self) -> Dict[str, Any]:
        """Return the mismatch as strict-JSON data (non-finite numbers null; ``line`` exact)."""
        return {'query_index': self.query_index, 'grasp_id': self.grasp_id,
                'field': self.field, 'recorded': _jsonable(self.recorded),
                'now': _jsonable(self.now),
                'stamp': list(self.stamp) if self.stamp is not None else None,
                'problem': self.problem, 'line': str(self)}

    def __str__(self) -> str:
        if self.query_index is not None or self.stamp is not None:
            query = '-' if self.query_index is None else str(self.query_index)
            where = f'query {query} (stamp {stamp_text(self.stamp)}), '
        elif self.problem:
            return self.problem
        else:
            where = 'query -, '
        if self.grasp_id is not None:
            where += f'grasp {self.grasp_id}'
        else:
            where += 'every grasp' if self.problem else 'query'
        if self.problem:
            return f'{where}: {self.problem}'
        return (f'{where}: {self.field} recorded {_text(self.recorded)}, '
                f'now {_text(self.now)}')


@dataclass
class ReplayReport:
    """
    The outcome of a replay.

    Attributes
    ----------
    bag : str
        The bag directory.
    mode : str
        ``'offline'`` or ``'publish'``.
    rtol : float
        Relative tolerance of the quality comparison.
    queries : int
        Queries in the bag (messages on a ``<ns>/contacts`` topic of type PointCloud2).
    results : int
        Result messages compared.
    grasps : int
        Rows compared (one per grasp, or one for a refused query).
    matches : int
        Rows equal in every compared field.
    mismatches : list of Mismatch
        Every difference and every problem found.
    unanswered : list of int
        Indices of queries without a recorded result (each is also a mismatch).
    orphan_results : int
        Recorded results without a recorded query (each is also a mismatch).
    interrupted : list of int
        Indices of queries the node refused with code INTERRUPTED (it was stopping): not
        compared, and not a mismatch.
    topics : list of (str, str)
        Every topic of the bag and its type, in the order first seen.
    notes : list of str
        Remarks (missing parameters, settings of the live node, ...).

    """

    bag: str
    mode: str
    rtol: float
    queries: int = 0
    results: int = 0
    grasps: int = 0
    matches: int = 0
    mismatches: List[Mismatch] = field(default_factory=list)
    unanswered: List[int] = field(default_factory=list)
    orphan_results: int = 0
    interrupted: List[int] = field(default_factory=list)
    topics: List[Tuple[str, str]] = field(default_factory=list)
    notes: List[str] = field(default_factory=list)

    @property
    def compared_nothing(self) -> bool:
        """Tell whether the bag held no grasp_quality query to compare."""
        return self.queries == 0

    @property
    def ok(self) -> bool:
        """Tell whether the bag held queries and every compared result matched."""
        return not self.mismatches and not self.compared_nothing

    def add(self, compared: Tuple[int, int, List[Mismatch]]) -> None:
        """Count one compared result: :func:`compare_answers`' return value."""
        grasps, matches, mismatches = compared
        self.results += 1
        self.grasps += grasps
        self.matches += matches
        self.mismatches.extend(mismatches)

    def to_dict(self) -> Dict[str, Any]:
        """Return the report as strict-JSON data (``--json``)."""
        return {'bag': self.bag, 'mode': self.mode, 'rtol': self.rtol, 'ok': self.ok,
                'compared_nothing': self.compared_nothing,
                'queries': self.queries, 'results': self.results, 'grasps': self.grasps,
                'matches': self.matches, 'mismatch_count': len(self.mismatches),
                'mismatches': [m.to_dict() for m in self.mismatches],
                'unanswered': list(self.unanswered), 'orphan_results': self.orphan_results,
                'interrupted': list(self.interrupted),
                'topics': [{'name': name, 'type_name': type_name}
                           for name, type_name in self.topics],
                'notes': list(self.notes)}

    def to_text(self, limit: int = 50) -> str:
        """
        Render the summary for the command line.

        Parameters
        ----------
        limit : int
            Mismatches listed at most (the count is always complete).

        Returns
        -------
        str
            A few lines, without a trailing newline.

        """
        lines = [f'replay ({self.mode}) of {self.bag}',
                 f'  queries {self.queries}, results compared {self.results}, '
                 f'grasps {self.grasps}, matches {self.matches}, '
                 f'mismatches {len(self.mismatches)} (rtol {self.rtol:g})']
        if self.interrupted:
            lines.append(f'  {len(self.interrupted)} queries not compared (interrupted: the '
                         f'node was stopping): {_indices(self.interrupted)}')
        if self.unanswered:
            lines.append(f'  {len(self.unanswered)} queries without a recorded result: '
                         f'{_indices(self.unanswered)}')
        if self.orphan_results:
            lines.append(f'  {self.orphan_results} recorded results without their query')
        lines.extend(f'  note: {note}' for note in self.notes)
        for mismatch in self.mismatches[:limit]:
            lines.append(f'  MISMATCH {mismatch}')
        if len(self.mismatches) > limit:
            lines.append(f'  ... and {len(self.mismatches) - limit} more mismatches')
        if self.compared_nothing:
            found = ', '.join(f'{name} ({type_name})' for name, type_name in self.topics)
            lines.append('  NO QUERIES: the bag holds no grasp_quality query '
                         '(sensor_msgs/msg/PointCloud2 on a <namespace>/contacts topic) to '
                         f"compare; topics found: {found or 'none'}")
        elif self.ok:
            lines.append('  OK: every result matches')
        else:
            lines.append(f'  FAILED: {len(self.mismatches)} mismatches')
        return '\n'.join(lines)


def _indices(indices: Sequence[int]) -> str:
    more = ', ...' if len(indices) > 10 else ''
    return ', '.join(str(i) for i in indices[:10]) + more


def _jsonable(value: Any) -> Any:
    return json_number(value) if isinstance(value, float) else value


def _text(value: Any) -> str:
    return repr(value) if isinstance(value, (float, str)) else str(value)


def check_rtol(rtol: float) -> float:
    """Return ``rtol`` as a float; raise ValueError unless it is finite and >= 0."""
    rtol = float(rtol)
    if not rtol >= 0 or math.isinf(rtol):
        raise ValueError(f'rtol must be a finite number >= 0, got {rtol}')
    return rtol


def values_close(recorded: Any, now: Any, rtol: float) -> bool:
    """
    Compare two recorded values with relative tolerance (module documentation).

    Parameters
    ----------
    recorded, now : float
        A value of each answer (NaN: not computed).
    rtol : float
        Relative tolerance; no absolute tolerance.

    Returns
    -------
    bool
        Whether they are equal under the comparison rules.

    """
    a, b = float(recorded), float(now)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if a == b:
        return True
    if math.isinf(a) or math.isinf(b):
        return False
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def _same(a: Any, b: Any) -> bool:
    """Exact equality in which NaN equals NaN (a measure not computed on both sides)."""
    return a == b or (a != a and b != b)


def compare_answers(recorded: np.ndarray, now: np.ndarray, query_index: Optional[int],
                    rtol: float = DEFAULT_RTOL, stamp: Optional[Stamp] = None
                    ) -> Tuple[int, int, List[Mismatch]]:
    """
    Compare two answers of one query, row by row (module documentation).

    Parameters
    ----------
    recorded, now : ndarray of :func:`~grasp_quality.service.answer.answer_dtype`
        The rows of the recorded answer and of the answer now.
    query_index : int or None
        Put into each :class:`Mismatch`.
    rtol : float
        Relative tolerance of the qualities.
    stamp : (int, int), optional
        The query's stamp, put into each :class:`Mismatch`.

    Returns
    -------
    compared : int
        Rows compared (those of the recorded answer, plus extra ones now).
    matches : int
        Rows equal in every field.
    mismatches : list of Mismatch

    """
    mismatches: List[Mismatch] = []
    # A refused query's one row (no contacts) is compared with the one row now as it is.
    refused = (len(recorded) == 1 and len(now) == 1
               and 0 in (int(recorded['n_contacts'][0]), int(now['n_contacts'][0])))
    old_ids = [None] * len(recorded) if refused else recorded['grasp_id'].tolist()
    new_ids = [None] * len(now) if refused else now['grasp_id'].tolist()
    now_by_id = dict(zip(new_ids, now.tolist()))
    names = recorded.dtype.names
    exact = [names.index(name) for name in EXACT_FIELDS]
    close = [names.index(name) for name in CLOSE_FIELDS]
    matches = 0
    for grasp_id, old in zip(old_ids, recorded.tolist()):
        new = now_by_id.get(grasp_id)
        if new is None:
            mismatches.append(Mismatch(query_index, grasp_id, 'grasp', 'present', 'missing',
                                       stamp))
            continue
        found = [Mismatch(query_index, grasp_id, names[k], old[k], new[k], stamp)
                 for k in exact if not _same(old[k], new[k])]
        found += [Mismatch(query_index, grasp_id, names[k], old[k], new[k], stamp)
                  for k in close if not values_close(old[k], new[k], rtol)]
        mismatches.extend(found)
        matches += not found
    known = set(old_ids)
    extra = [grasp_id for grasp_id in new_ids if grasp_id not in known]
    for grasp_id in extra:
        mismatches.append(Mismatch(query_index, grasp_id, 'grasp', 'missing', 'present', stamp))
    return len(recorded) + len(extra), matches, mismatches
