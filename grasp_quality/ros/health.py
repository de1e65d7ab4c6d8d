"""The node's health: the /diagnostics status built from its counters."""

from typing import Mapping, Union

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from ..service.counters import Statistics


def health_status(name: str, statistics: Statistics, recording: Mapping[str, Union[str, int]],
                  queued: int = 0) -> DiagnosticStatus:
    """
    Build the node's /diagnostics status.

    Parameters
    ----------
    name : str
        The node's name (the status is ``<name>: node``).
    statistics : Statistics
        What the node answered so far.
    recording : mapping
        ``recorder`` (state, ``error: ...`` when it failed), ``bag``, ``recorded_messages``,
        ``recorder_dropped``.
    queued : int
        Queries waiting or in progress (``queued_queries``).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticStatus
        OK; WARN after an internal error or a dropped bag message; ERROR when the
        recorder failed.

    """
    mean = (statistics.eval_time_total_us / statistics.grasps if statistics.grasps else 0.0)
    values = {
        'queries': statistics.queries, 'grasps': statistics.grasps,
        'invalid_inputs': statistics.invalid_inputs,
        'internal_errors': statistics.internal_errors,
        'interrupted_queries': statistics.interrupted,
        'mean_eval_time_us': mean, 'max_eval_time_us': statistics.eval_time_max_us,
        'last_query_busy_s': statistics.busy_last_s, 'max_query_busy_s': statistics.busy_max_s,
        'max_callback_s': statistics.callback_max_s, 'queued_queries': queued,
        **recording,
    }
    message = f'{statistics.queries} queries, {statistics.grasps} grasps'
    level = DiagnosticStatus.OK
    if statistics.internal_errors or recording['recorder_dropped']:
        level = DiagnosticStatus.WARN
    if str(recording['recorder']).startswith('error'):
        level = DiagnosticStatus.ERROR
        message += f"; recorder {recording['recorder']}"
    elif recording['recorder_dropped']:
        message += f"; recorder dropped {recording['recorder_dropped']} messages"
    return DiagnosticStatus(
        level=level, name=f'{name}: node', hardware_id='', message=message,
        values=[KeyValue(key=k, value=repr(v) if isinstance(v, float) else str(v))
                for k, v in values.items()])
