"""
The vocabulary of a query's answer: status names, value keys, messages, a status read back.

A result ``diagnostic_msgs/DiagnosticArray`` has one status per grasp, named
``grasp_quality/grasp/<id>`` (:data:`GRASP_STATUS_PREFIX`), level OK (force closure), WARN
(not force closure) or ERROR (invalid input), ``hardware_id`` the object frame, and the
:data:`VALUE_KEYS` values in that order: floats as ``repr`` (``'inf'``, ``'nan'``),
booleans ``'true'``/``'false'``, per-contact friction as ``'[0.5, 0.6, ...]'``, and ``''``
for values not computed (also ``quality``, ``friction`` and ``cone_edges`` of an invalid
grasp).  A query whose cloud could not be used is answered with one ERROR status named
:data:`QUERY_STATUS_NAME`.  :class:`GraspStatus` is one status as read back.
"""

import math
from typing import Any, Dict, Mapping, Optional, Tuple

from ..core.results import GraspResult, MEASURE_FIELDS

__all__ = ['GraspStatus', 'QueryError', 'GRASP_STATUS_PREFIX', 'QUERY_STATUS_NAME',
           'VALUE_KEYS', 'MEASURE_KEYS', 'VALUE_LABELS', 'FORCE_CLOSURE_PREFIX',
           'NOT_FORCE_CLOSURE_PREFIX',
           'NOT_CLOSURE_TEXT', 'MARGINAL_NOT_CLOSURE_TEXT', 'INVALID_PREFIX', 'status_reason',
           'status_result']

#: Status name of one grasp is this prefix followed by its id.
GRASP_STATUS_PREFIX = 'grasp_quality/grasp/'

#: Status name of a whole query whose cloud could not be used.
QUERY_STATUS_NAME = 'grasp_quality/query'

#: Keys of every status' ``values``, in this order.
VALUE_KEYS: Tuple[str, ...] = (
    'grasp_id', 'force_closure', 'method', 'quality', 'q_p3', 'q_p4', 'epsilon', 'margin',
    'marginal', 'n_contacts', 'friction', 'cone_edges', 'eval_time_us', 'error')

#: Keys of the planner measures, after :data:`VALUE_KEYS` in a status that carries them:
#: floats as ``repr``, written only when the query computed them ('' for an invalid grasp).
MEASURE_KEYS: Tuple[str, ...] = MEASURE_FIELDS

#: The label of each method's value in the human status message.
VALUE_LABELS: Mapping[str, str] = {
    'p3': 'Q_P3', 'p4': 'Q_P4', 'exact': 't*', 'ray_shooting': 'z*', 'epsilon': 'epsilon'}

#: How a status' message starts: force closure, not (a reason may follow), invalid input.
FORCE_CLOSURE_PREFIX = 'force closure'
NOT_FORCE_CLOSURE_PREFIX = 'not force closure'
NOT_CLOSURE_TEXT = f'{NOT_FORCE_CLOSURE_PREFIX}: '
MARGINAL_NOT_CLOSURE_TEXT = f'{NOT_FORCE_CLOSURE_PREFIX} (marginal): '
INVALID_PREFIX = 'invalid input: '


class GraspStatus:
    """
    One status of a result DiagnosticArray, read back.

    Attributes
    ----------
    name : str
        ``grasp_quality/grasp/<id>`` or, for an unusable cloud, ``grasp_quality/query``.
    level : int
        0 (OK, force closure), 1 (WARN, not force closure) or 2 (ERROR, invalid input).
    message : str
        The human message.
    hardware_id : str
        The object frame.
    grasp_id : int or None
        The grasp id; None for a query-level error.
    values : dict of str to object
        The parsed values, a key for each of :data:`VALUE_KEYS` and any other key sent:
        floats (``inf``/``nan`` included), ints, bools, str, a tuple of floats for
        per-contact friction, None for empty (absent) values.
    result : GraspResult
        The values as a core result (``reasons`` holds the reason given in the message;
        values the message does not carry keep their defaults), built when first read.

    """

    __slots__ = ('name', 'level', 'message', 'hardware_id', 'grasp_id', 'values', '_result')

    def __init__(self, name: str, level: int, message: str, hardware_id: str,
                 grasp_id: Optional[int], values: Dict[str, Any]) -> None:
        self.name = name
        self.level = level
        self.message = message
        self.hardware_id = hardware_id
        self.grasp_id = grasp_id
        self.values = values
        self._result: Optional[GraspResult] = None

    @property
    def is_query_error(self) -> bool:
        """Whether this status reports a cloud that could not be used at all."""
        return self.name == QUERY_STATUS_NAME

    @property
    def result(self) -> GraspResult:
        """Return the status as a :class:`~grasp_quality.core.GraspResult`."""
        if self._result is None:
            self._result = status_result(self.values, self.message)
        return self._result

    def _key(self) -> Tuple:
        return (self.name, self.level, self.message, self.hardware_id, self.grasp_id,
                self.values)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GraspStatus):
            return NotImplemented
        return _same_values(self._key(), other._key())

    def __repr__(self) -> str:
        return (f'GraspStatus(name={self.name!r}, level={self.level}, '
                f'message={self.message!r}, values={self.values!r})')


def _same_values(a: Any, b: Any) -> bool:
    """Equality in which NaN equals NaN (a status that says 'nan' reads back equal)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_values(a[k], b[k]) for k in a)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(map(_same_values, a, b))
    return a == b


def _or(value: Any, default: Any) -> Any:
    return default if value is None else value


def status_result(values: Mapping[str, Any], message: str) -> GraspResult:
    """
    Return the GraspResult a grasp status carries.

    Parameters
    ----------
    values : mapping of str to object
        The status' parsed values (:attr:`GraspStatus.values`; a key not sent may be absent).
    message : str
        Its message, which gives the reason of a verdict that is not force closure.

    Returns
    -------
    GraspResult
        ``reasons`` holds the message's reason; values the status does not carry keep their
        defaults (NaN quality and friction, 0 contacts, cone edges and time).

    """
    method = values.get('method') or ''
    error = values.get('error')
    force_closure = bool(values.get('force_closure'))
    reason = status_reason(message, error)
    return GraspResult(
        method=method, force_closure=force_closure,
        quality=_or(values.get('quality'), math.nan), marginal=bool(values.get('marginal')),
        verdicts={} if error is not None or not method else {method: force_closure},
        reasons={method: reason} if reason else {}, q_p3=values.get('q_p3'),
        q_p4=values.get('q_p4'), margin=values.get('margin'), epsilon=values.get('epsilon'),
        n_contacts=int(_or(values.get('n_contacts'), 0)),
        friction=_or(values.get('friction'), math.nan),
        cone_edges=int(_or(values.get('cone_edges'), 0)),
        eval_time_us=float(_or(values.get('eval_time_us'), 0.0)), error=error,
        **{key: values.get(key) for key in MEASURE_KEYS})


def status_reason(message: str, error: Optional[str]) -> str:
    """Return the reason a status' message gives for a verdict that is not force closure."""
    if error is not None:
        return ''
    for prefix in (NOT_CLOSURE_TEXT, MARGINAL_NOT_CLOSURE_TEXT):
        if message.startswith(prefix):
            return message[len(prefix):]
    return ''


class QueryError(ValueError):
    """
    Raised when the node could not use a query at all (an unparseable cloud).

    The message is the node's.

    Attributes
    ----------
    status : GraspStatus
        The node's ``grasp_quality/query`` ERROR status.
    stamp : tuple of int
        ``(sec, nanosec)`` of the query.

    """

    def __init__(self, message: str, status: GraspStatus, stamp: Tuple[int, int]) -> None:
        super().__init__(message)
        self.status = status
        self.stamp = stamp
