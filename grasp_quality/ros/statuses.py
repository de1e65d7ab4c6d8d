"""
``~/statuses``: an answer as text for people, a ``diagnostic_msgs/DiagnosticArray``.

Built with rclpy's message classes from the answer's rows, and only while someone
subscribes; not recorded (the result cloud holds everything it says).  The first status sums
the query up; one status per grasp follows, for at most ``max_status_grasps`` grasps, with
the texts of :func:`~grasp_quality.service.answer.row_text`.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np

from .header import stamp_to_header
from ..core.codes import summary_text
from ..service.answer import FORCE_CLOSURE, INVALID, row_text
from ..service.outcome import QueryOutcome

__all__ = ['outcome_to_statuses', 'SUMMARY_NAME', 'GRASP_PREFIX']

#: Name of the summary status; a grasp's status is :data:`GRASP_PREFIX` and its id.
SUMMARY_NAME = 'grasp_quality/query'
GRASP_PREFIX = 'grasp_quality/grasp/'
# Diagnostic levels of the statuses: force closure, not, invalid or refused.
_LEVELS = {FORCE_CLOSURE: DiagnosticStatus.OK, INVALID: DiagnosticStatus.ERROR}


def outcome_to_statuses(outcome: QueryOutcome, max_grasps: int) -> DiagnosticArray:
    """
    Write an answer as statuses people read.

    Parameters
    ----------
    outcome : QueryOutcome
        The answered query.
    max_grasps : int
        Grasps given a status of their own, at most (the first ones, by grasp id).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
        The query's header; a summary status (OK when every grasp is force closure, WARN
        when some are not, ERROR when the query was refused or a grasp is invalid) with
        ``grasps``, ``force_closure``, ``not_force_closure``, ``invalid``, ``eval_time_us``;
        then one status per grasp: OK force closure, WARN not, ERROR invalid or refused,
        its text as message and ``grasp_id``, ``quality``, ``code``, ``detail`` as values.

    """
    rows = outcome.rows
    refusal = outcome.refusal
    status = rows['status']
    closure = int(np.count_nonzero(status == FORCE_CLOSURE))
    invalid = int(np.count_nonzero(status == INVALID))
    count = 0 if refusal is not None else len(rows)
    summary = DiagnosticStatus(
        name=SUMMARY_NAME, hardware_id=outcome.frame_id,
        level=(DiagnosticStatus.ERROR if invalid else DiagnosticStatus.WARN
               if closure < count else DiagnosticStatus.OK),
        message=(row_text(rows[0]) if refusal is not None else summary_text(
            count, closure, invalid, int(np.count_nonzero(rows['marginal'][status != INVALID])))),
        values=[KeyValue(key=key, value=str(value)) for key, value in (
            ('grasps', count), ('force_closure', closure),
            ('not_force_closure', count - closure - invalid), ('invalid', invalid),
            ('eval_time_us', repr(float(np.sum(rows['eval_time_us'], dtype=np.float64)))))])
    statuses = [summary]
    if refusal is None:
        for row in rows[:max(max_grasps, 0)]:
            statuses.append(DiagnosticStatus(
                name=f"{GRASP_PREFIX}{int(row['grasp_id'])}", hardware_id=outcome.frame_id,
                level=_LEVELS.get(int(row['status']), DiagnosticStatus.WARN),
                message=row_text(row),
                values=[KeyValue(key='grasp_id', value=str(int(row['grasp_id']))),
                        KeyValue(key='quality', value=repr(float(row['quality']))),
                        KeyValue(key='code', value=str(int(row['code']))),
                        KeyValue(key='detail', value=str(int(row['detail'])))]))
    return DiagnosticArray(header=stamp_to_header(outcome.frame_id, outcome.stamp),
                           status=statuses)
