"""
Compare a recorded result with a fresh one; the report of a replay.

Both results are read with :func:`grasp_quality.ros.result_message.cdr_to_statuses` and
compared status by status (matched by name, i.e. grasp id):

* exactly: the level, ``force_closure``, ``marginal``, ``method``, ``error``,
  ``n_contacts``, ``cone_edges``, the object frame (``hardware_id``) and the planner
  measures ``p_force_closure``, ``p_force_closure_low`` and ``p_force_closure_high`` (a
  count of samples and its Wilson interval: the same seed gives the same numbers);
* with relative tolerance ``rtol`` (default ``1e-9``): ``quality``, ``q_p3``, ``q_p4``,
  ``epsilon``, ``margin``, ``friction`` and the planner measures ``expected_margin``,
  ``min_friction`` and ``task_force``, i.e. ``|a - b| <= rtol * max(|a|, |b|)``, no
  absolute tolerance; ``inf`` equals only ``inf`` of the same sign, ``nan`` equals ``nan``,
  and an empty value (not computed) equals only an empty value.

Timing (``eval_time_us``) and the human message are not compared.  A grasp present on one
side only is a mismatch too.

A :class:`Mismatch` is either two values that differ (``recorded`` and ``now``) or a
``problem``: something replay could not compare (an unreadable message, a value it does
not expect, a query without a result, ...).  Either names the query (index and stamp) and
the grasp where they are known.
"""

from dataclasses import dataclass, field
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

from ..files.report import json_number
from ..ros.result_message import GraspStatus

__all__ = ['DEFAULT_RTOL', 'Mismatch', 'ReplayReport', 'check_rtol', 'compare_statuses',
           'stamp_text', 'values_close']

#: Relative tolerance of the quality comparison.
DEFAULT_RTOL = 1e-9

EXACT_FIELDS = ('force_closure', 'marginal', 'method', 'error', 'n_contacts', 'cone_edges',
                'p_force_closure', 'p_force_closure_low', 'p_force_closure_high')
CLOSE_FIELDS = ('quality', 'q_p3', 'q_p4', 'epsilon', 'margin', 'friction',
                'expected_margin', 'min_friction', 'task_force')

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
        The grasp; None for a query-level status or the whole result.
    field : str
        The value that differs (``'status'``: a grasp on one side only), or what kind of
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
        Statuses compared (one per grasp, or one for a rejected query).
    matches : int
        Statuses equal in every compared field.
    mismatches : list of Mismatch
        Every difference and every problem found.
    unanswered : list of int
        Indices of queries without a recorded result (each is also a mismatch).
    orphan_results : int
        Recorded results without a recorded query (each is also a mismatch).
    interrupted : list of int
        Indices of queries the node answered ``interrupted: ...`` (it was stopping): not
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
        """Count one compared result: :func:`compare_statuses`' return value."""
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
    if isinstance(value, float):
        return json_number(value)
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value


def _text(value: Any) -> str:
    if value is None:
        return "''"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, tuple):
        return '[' + ', '.join(_text(v) for v in value) + ']'
    return repr(value) if isinstance(value, str) else str(value)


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
    recorded, now : float, tuple of float or None
        A value of each result (a tuple: per-contact friction; None: not computed).
    rtol : float
        Relative tolerance; no absolute tolerance.

    Returns
    -------
    bool
        Whether they are equal under the comparison rules.

    """
    if recorded is None or now is None:
        return recorded is None and now is None
    if isinstance(recorded, tuple) or isinstance(now, tuple):
        if not (isinstance(recorded, tuple) and isinstance(now, tuple)):
            return False
        return len(recorded) == len(now) and all(
            values_close(a, b, rtol) for a, b in zip(recorded, now))
    try:
        a, b = float(recorded), float(now)
    except (TypeError, ValueError):  # a value of another writer's: compared as it is
        return recorded == now
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if a == b:
        return True
    if math.isinf(a) or math.isinf(b):
        return False
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def compare_statuses(recorded: Sequence[GraspStatus], now: Sequence[GraspStatus],
                     query_index: Optional[int], rtol: float = DEFAULT_RTOL,
                     stamp: Optional[Stamp] = None, skip: Sequence[str] = ()
                     ) -> Tuple[int, int, List[Mismatch]]:
    """
    Compare two results of one query, status by status (module documentation).

    Parameters
    ----------
    recorded, now : sequence of GraspStatus
        The statuses of the recorded result and of the result now.
    query_index : int or None
        Put into each :class:`Mismatch`.
    rtol : float
        Relative tolerance of the qualities.
    stamp : (int, int), optional
        The query's stamp, put into each :class:`Mismatch`.
    skip : sequence of str
        Status names not compared (recorded statuses that could not be read, and are
        reported as such).

    Returns
    -------
    compared : int
        Statuses compared (those of the recorded result, plus extra ones now).
    matches : int
        Statuses equal in every field.
    mismatches : list of Mismatch

    """
    skipped = set(skip)
    now_by_name = {s.name: s for s in now}
    recorded_names = {s.name for s in recorded}
    mismatches: List[Mismatch] = []
    matches = 0

    def differ(grasp_id: Optional[int], key: str, old: Any, new: Any) -> Mismatch:
        return Mismatch(query_index, grasp_id, key, old, new, stamp)

    for old in recorded:
        new = now_by_name.get(old.name)
        if new is None:
            mismatches.append(differ(old.grasp_id, 'status', 'present', 'missing'))
            continue
        found = []
        if old.level != new.level:
            found.append(differ(old.grasp_id, 'level', old.level, new.level))
        if old.hardware_id != new.hardware_id:
            found.append(differ(old.grasp_id, 'frame_id', old.hardware_id, new.hardware_id))
        for key in EXACT_FIELDS:
            if old.values.get(key) != new.values.get(key):
                found.append(differ(old.grasp_id, key, old.values.get(key),
                                    new.values.get(key)))
        for key in CLOSE_FIELDS:
            if not values_close(old.values.get(key), new.values.get(key), rtol):
                found.append(differ(old.grasp_id, key, old.values.get(key),
                                    new.values.get(key)))
        mismatches.extend(found)
        matches += not found
    extra = [s for s in now if s.name not in recorded_names and s.name not in skipped]
    for status in extra:
        mismatches.append(differ(status.grasp_id, 'status', 'missing', 'present'))
    return len(recorded) + len(extra), matches, mismatches
