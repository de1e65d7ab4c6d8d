"""
Offline replay (``grasp-quality replay BAG``): re-evaluate every recorded query, compare.

Each query of the bag (:mod:`grasp_quality.replay.recorded`) is evaluated again, in this
process and without ROS communication, on the node's own path: its recorded bytes through
:func:`grasp_quality.ros.query_message.read_query` and
:func:`grasp_quality.service.evaluation.evaluate_query` (the node's steps, run to the end),
with the settings recorded for each of its results: ``method`` (and whether epsilon was
computed), ``cone_edges`` and ``friction`` are read from the result's own rows, as far as
they tell; ``normal_direction``, ``torque_origin``, ``object_radius``, the planner measures
(``uncertainty_samples``, ...) and the query limits from the latest ``<ns>/parameters``
message logged before the result (the node's defaults, with a note in the report, when the
bag has none).  The two results are compared as
:mod:`grasp_quality.replay.compare` says.

What each recorded answer gives:

* a query refused for a limit (:mod:`grasp_quality.service.limits`): evaluated again with
  the recorded limits, it is refused again with the same code, and compared like any answer;
* an INTERRUPTED answer (the node was stopping and did not finish the query): not
  compared, listed as ``not compared (interrupted)``, and not a mismatch: the answer says
  nothing about the grasps, and evaluating them again would compare an evaluation with a
  stop request;
* no answer at all (a query without a result, e.g. the last one of a bag the node did not
  close), an answer that cannot be read, an answer without its query: each is a mismatch
  naming the query (index and stamp), the grasp and what was wrong.
"""

import dataclasses
from functools import partial
from typing import Any, Callable, Optional

import numpy as np

from .compare import check_rtol, compare_answers, DEFAULT_RTOL, Mismatch, ReplayReport
from .recorded import (is_interrupted, load_bag, RecordedAnswer, RecordedBag, RecordedQuery)
from ..core.codes import Code
from ..core.results import METHODS
from ..ros.parameters import default_settings
from ..ros.query_message import read_query
from ..service.answer import INVALID
from ..service.evaluation import evaluate_query
from ..service.outcome import QueryOutcome
from ..service.settings import EvaluationSettings

__all__ = ['compare_answer', 'new_report', 'no_result', 'replay_bag', 'settings_for_result']


def settings_for_result(rows: np.ndarray,
                        recorded: Optional[EvaluationSettings]) -> EvaluationSettings:
    """
    Work out the settings a recorded result was computed with.

    Parameters
    ----------
    rows : ndarray of :func:`~grasp_quality.service.answer.answer_dtype`
        The recorded answer.
    recorded : EvaluationSettings or None
        The latest settings recorded on ``<ns>/parameters`` before the result (None: the
        node's defaults are assumed).

    Returns
    -------
    EvaluationSettings
        ``recorded``, with ``methods``, ``cone_edges`` and ``friction`` taken from the
        rows where they tell (module documentation); limits as recorded.

    """
    base = recorded if recorded is not None else default_settings()
    if not len(rows):
        return base
    method = METHODS[int(rows['method'][0])]
    valid = rows['status'] != INVALID
    if valid.any():
        with_epsilon = bool((~np.isnan(rows['epsilon'][valid])).any())
    else:
        with_epsilon = 'epsilon' in base.methods
    methods = (method,) + (('epsilon',) if with_epsilon and method != 'epsilon' else ())
    edges = rows['cone_edges'][rows['cone_edges'] > 0]
    friction = rows['friction'][valid & np.isfinite(rows['friction'])]
    return dataclasses.replace(
        base, methods=methods, cone_edges=int(edges[0]) if edges.size else base.cone_edges,
        friction=float(friction[0]) if friction.size else base.friction)


def _evaluate(query: RecordedQuery, settings: EvaluationSettings,
              answer: RecordedAnswer) -> np.ndarray:
    """Answer a query again on the node's path; its clock reads the recorded answer's stamp."""
    sec, nanosec = answer.result.stamp or (0, 0)
    try:
        outcome = evaluate_query(read_query(query.data, settings,
                                            lambda: sec * 1_000_000_000 + nanosec), settings)
    except Exception:  # noqa: B902 - reported as a mismatch, never raised
        outcome = QueryOutcome.refused((sec, nanosec), answer.result.frame_id or '', settings,
                                       Code.INTERNAL_ERROR)
    return outcome.rows


def compare_answer(report: ReplayReport, query: RecordedQuery, answer: RecordedAnswer,
                   now: Callable[[], np.ndarray]) -> None:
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
        Returns the answer now (rows); called only when the recorded answer is compared.

    """
    stamp = query.stamp or answer.result.stamp
    read = answer.result
    if read.error is not None:
        report.mismatches.append(Mismatch(query.index, None, 'unreadable', stamp=stamp,
                                          problem=f'unreadable result ({read.error})'))
        return
    if is_interrupted(read):
        report.interrupted.append(query.index)
        return
    report.add(compare_answers(read.rows, now(), query.index, report.rtol, stamp))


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
            settings = settings_for_result(answer.result.rows, answer.settings)
            compare_answer(report, query, answer, partial(_evaluate, query, settings, answer))
    return report
