"""
A contacts message's bytes as a query of the query service: its contacts, or its refusal.

:func:`read_query` is what the node does with the bytes it receives on ``~/contacts``, and
what :mod:`grasp_quality.replay` does with each recorded one, before the query service
(:mod:`grasp_quality.service.evaluation`) evaluates it: a cloud that can be read is its
contacts, any other is refused at once with the code that says why and the header the
sender can match (the query's own when it can be read, else the time and no frame).
"""

import time
from typing import Callable, Tuple

from .cdr import read_header
from .contact_cloud import cdr_to_contacts, CloudFormatError
from ..service.evaluation import Query
from ..service.outcome import QueryOutcome
from ..service.settings import EvaluationSettings

__all__ = ['answer_header', 'read_query']


def answer_header(data: bytes, clock_ns: Callable[[], int]) -> Tuple[Tuple[int, int], str]:
    """
    Return the header to answer serialized contacts with, even unusable ones.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/contacts``.
    clock_ns : callable
        The current time (ns), for bytes whose header cannot be read.

    Returns
    -------
    stamp : (int, int)
        The query's own stamp, which comes first in the bytes, so that the sender can
        match the answer; else the current time.
    frame_id : str
        Its frame id ('' with the current time).

    """
    peeked = read_header(data)
    if peeked is None:
        return divmod(int(clock_ns()), 1_000_000_000), ''
    return (peeked[0], peeked[1]), peeked[2]


def read_query(data: bytes, settings: EvaluationSettings,
               clock_ns: Callable[[], int] = time.time_ns) -> Query:
    """
    Read a contacts message as the node does.

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/contacts``.
    settings : EvaluationSettings
        What the query will be evaluated with (its ``max_points_per_message`` applies here).
    clock_ns : callable
        The time (ns) to stamp the answer to bytes whose header cannot be read.

    Returns
    -------
    ContactCloud or QueryOutcome
        The contacts, or the query refused with the cloud's defect
        (:class:`~.contact_cloud.CloudFormatError`'s code and detail).

    """
    try:
        return cdr_to_contacts(data, max_points=settings.limits.max_points)
    except CloudFormatError as error:
        stamp, frame_id = answer_header(data, clock_ns)
        return QueryOutcome.refused(stamp, frame_id, settings, error.code, error.detail)
