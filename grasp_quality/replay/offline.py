"""
Offline replay (``grasp-quality replay BAG``): re-evaluate every recorded query, compare.

Each query of the bag (:mod:`grasp_quality.replay.recorded`) is evaluated again, in this
process and without ROS communication, on the node's own path: its recorded bytes through
:func:`grasp_quality.ros.query.evaluate_query` (the node's :class:`QueryEvaluation` steps,
run to the end) and :func:`~grasp_quality.ros.query.outcome_to_cdr`, with the settings
recorded for each of its results: ``method`` (and whether epsilon was computed),
``cone_edges`` and ``friction`` are read from the result's own statuses, as far as they
tell; ``normal_direction``, ``torque_origin``, ``object_radius``, the planner measures
(``uncertainty_samples``, ...) and the query limits from the latest ``<ns>/parameters``
message logged before the result (the node's defaults, with a note in the report, when the
bag has none).  The two results are compared as
:mod:`grasp_quality.replay.compare` says.

What each recorded answer gives:

* a query refused for a limit (:mod:`grasp_quality.ros.limits`): evaluated again with the
  recorded limits, it is refused again with the same text, and compared like any answer;
* an ``interrupted: ...`` answer (the node was stopping and did not finish the query): not
  compared, listed as ``not compared (interrupted)``, and not a mismatch: the answer says
  nothing about the grasps, and evaluating them again would compare an evaluation with a
  stop request;
* no answer at all (a query without a result, e.g. the last one of a bag the node did not
  close), an answer that cannot be read, a status with a value the reader does not accept,
  an answer without its query: each is a mismatch naming the query (index and stamp), the
  grasp and what was wrong.
"""

import dataclasses
from functools import partial
import math
from typing import Any, Callable, Optional, Sequence

from .compare import (check_rtol, compare_statuses, DEFAULT_RTOL, Mismatch, ReplayReport)
from .recorded import (is_interrupted, load_bag, RecordedAnswer, RecordedBag, RecordedQuery)
from ..ros.parameters import default_settings
from ..ros.query import evaluate_query, EvaluationSettings, outcome_to_cdr, QueryOutcome
from ..ros.result_message import cdr_to_statuses, GraspStatus

__all__ = ['compare_answer', 'new_report', 'no_result', 'replay_bag', 'settings_for_result']


def settings_for_result(statuses: Sequence[GraspStatus],
                        recorded: Optional[EvaluationSettings]) -> EvaluationSettings:
    """
    Work out the settings a recorded result was computed with.

    Parameters
    ----------
    statuses : sequence of GraspStatus
        The recorded result.
    recorded : EvaluationSettings or None
        The latest settings recorded on ``<ns>/parameters`` before the result (None: the
        node's defaults are assumed).

    Returns
    -------
    EvaluationSettings
        ``recorded``, with ``methods``, ``cone_edges`` and ``friction`` taken from the
        statuses where they tell (module documentation); limits as recorded.

    """
    base = recorded if recorded is not None else default_settings()
    method = next((str(s.values['method']) for s in statuses if s.values.get('method')),
                  base.methods[0])
    valid = [s for s in statuses if s.grasp_id is not None and s.values.get('error') is None]
    if valid:
        with_epsilon = any(s.values.get('epsilon') is not None for s in valid)
    else:
        with_epsilon = 'epsilon' in base.methods
    methods = (method,) + (('epsilon',) if with_epsilon and method != 'epsilon' else ())
    edges = next((int(s.values['cone_edges']) for s in valid
                  if s.values.get('cone_edges')), base.cone_edges)
    friction = next((float(s.values['friction']) for s in valid
                     if isinstance(s.values.get('friction'), float)
                     and math.isfinite(s.values['friction'])), base.friction)
    return dataclasses.replace(base, friction=friction, cone_edges=edges, methods=methods)


def _evaluate(query: RecordedQuery, settings: EvaluationSettings,
              answer: RecordedAnswer) -> Sequence[GraspStatus]:
    """Answer a query again on the node's path; its clock reads the recorded answer's stamp."""
    sec, nanosec = answer.result.stamp or (0, 0)
    try:
        outcome = evaluate_query(query.data, settings,
                                 clock_ns=lambda: sec * 1_000_000_000 + nanosec)
    except Exception as error:  # noqa: B902 - reported as a mismatch, never raised
        outcome = QueryOutcome((sec, nanosec), answer.result.frame_id or '', settings, None,
                               None, f'internal error: {error!r}')
    return cdr_to_statuses(outcome_to_cdr(outcome))[2]


def compare_answer(report: ReplayReport, query: RecordedQuery, answer: RecordedAnswer,
                   now: Callable[[], Sequence[GraspStatus]]) -> None:
    """
    Compare one recorded answer of a query with the answer now; count it in ``report``.

    Parameters
    ----------
    report : ReplayReport
        Receives the counts, mismatches and problems (``report.rtol`` applies).
    query : RecordedQuery
        The query.
    answer : RecordedAnswer
        Its recorded answer (one that :func:`is_interrupted` or that could not be read is
        reported, not compared).
    now : callable
        Returns the answer now (statuses); called only when the recorded answer is compared.

    """
    stamp = query.stamp or answer.result.stamp
    read = answer.result
    if read.error is not None:
        report.mismatches.append(Mismatch(query.index, None, 'unreadable', stamp=stamp,
                                          problem=f'unreadable result ({read.error})'))
        return
    if is_interrupted(read.statuses):
        report.interrupted.append(query.index)
        return
    for grasp_id, name, why in read.unreadable:
        report.mismatches.append(Mismatch(query.index, grasp_id, 'value', stamp=stamp,
                                          problem=f'unexpected value in {name}: {why}'))
    report.add(compare_statuses(read.statuses, now(), query.index, report.rtol, stamp,
                                skip=[name for _, name, _ in read.unreadable]))


def new_report(path: Any, mode: str, rtol: float, bag: RecordedBag) -> ReplayReport:
    """Start the report of a replay of ``bag``: its counts, problems and notes."""
    return ReplayReport(bag=str(path), mode=mode, rtol=rtol, queries=len(bag.queries),
                        orphan_results=bag.orphans, mismatches=list(bag.mismatches),
                        topics=list(bag.topics), notes=list(bag.notes))


def no_result(report: ReplayReport, query: RecordedQuery) -> None:
    """Report a query without a recorded result."""
    report.unanswered.append(query.index)
    report.mismatches.append(Mismatch(query.index, None, 'result', stamp=query.stamp,
                                      problem='no recorded result'))


def replay_bag(path: Any, rtol: float = DEFAULT_RTOL) -> ReplayReport:
    """
    Re-evaluate every recorded query and compare with its recorded result(s).

    Parameters
    ----------
    path : str or os.PathLike
        The bag directory (a bag with a file that was never closed is read from a recovered
        copy, and the loss reported as a mismatch).
    rtol : float
        Relative tolerance of the qualities (:mod:`grasp_quality.replay.compare`).

    Returns
    -------
    ReplayReport
        ``mode='offline'``; ``report.ok`` when the bag has queries and nothing differs;
        ``report.compared_nothing`` when it has no query.

    Raises
    ------
    UnreadableBagError
        Nothing of the bag can be read (missing, not a bag, no complete message).
    ValueError
        ``rtol`` is negative or not finite.

    """
    rtol = check_rtol(rtol)
    bag = load_bag(path)
    report = new_report(path, 'offline', rtol, bag)
    for query in bag.queries:
        if not query.answers:
            no_result(report, query)
        for answer in query.answers:
            settings = settings_for_result(answer.result.statuses, answer.settings)
            compare_answer(report, query, answer, partial(_evaluate, query, settings, answer))
    return report
