"""
Errors of a :class:`~grasp_quality.ros.client.GraspQualityClient` call.

:class:`QueryError` (the node refused the query as a whole); :class:`NodeNotFoundError` (no
node matched the topics in time) and :class:`ResultTimeoutError` (no result in time) are
:class:`ClientTimeoutError`, a ``TimeoutError``; :class:`ResponseError` is an answer that
does not fit its query; :class:`ForeignPublisherError` another publisher on the result topic
(without a key).
"""

from typing import List, Tuple

__all__ = ['ClientTimeoutError', 'NodeNotFoundError', 'ResultTimeoutError', 'ResponseError',
           'ForeignPublisherError', 'QueryError']


class QueryError(ValueError):
    """
    Raised when the node refused a query as a whole (a cloud it could not use, a limit).

    The message is the text of the refusal's code.

    Attributes
    ----------
    code, detail : int
        The refusal (a :class:`~grasp_quality.core.codes.Code`) and its detail.
    stamp : tuple of int
        ``(sec, nanosec)`` of the query.

    """

    def __init__(self, message: str, code: int, detail: int, stamp: Tuple[int, int]) -> None:
        super().__init__(message)
        self.code = code
        self.detail = detail
        self.stamp = stamp


class ClientTimeoutError(TimeoutError):
    """
    Raised when the node does not answer within the timeout.

    Attributes
    ----------
    topic : str
        The topic or service that was waited on.
    timeout : float
        The timeout, seconds.

    """

    def __init__(self, message: str, topic: str, timeout: float) -> None:
        super().__init__(message)
        self.topic = topic
        self.timeout = timeout


class NodeNotFoundError(ClientTimeoutError):
    """Raised when no grasp_quality node matched the client's topics within the timeout."""


class ResultTimeoutError(ClientTimeoutError):
    """Raised when a query was sent but its result did not arrive within the timeout."""


class ResponseError(RuntimeError):
    """Raised when a result does not fit its query (a grasp is missing or extra)."""


class ForeignPublisherError(RuntimeError):
    """
    Raised, without a key, while another node also publishes on the result topic.

    Its answers could not be told from the node's, so none is trusted until it is gone.

    Attributes
    ----------
    publishers : list of str
        Fully qualified names of the other publishers' nodes.

    """

    def __init__(self, message: str, publishers: List[str]) -> None:
        super().__init__(message)
        self.publishers = publishers
