"""The ``std_msgs/Header`` of the node's messages: a stamp that names a query, and its frame."""

from typing import Any, Tuple, Union

from builtin_interfaces.msg import Time
from std_msgs.msg import Header

__all__ = ['StampLike', 'stamp_to_header', 'stamp_to_tuple']

#: A stamp as a message or as ``(sec, nanosec)``; None is zero.
StampLike = Union[Time, Tuple[int, int], None]


def stamp_to_tuple(stamp: Any) -> Tuple[int, int]:
    """Return a :data:`StampLike` (or anything with sec and nanosec) as (sec, nanosec)."""
    if stamp is None:
        return 0, 0
    sec, nanosec = (stamp.sec, stamp.nanosec) if hasattr(stamp, 'sec') else stamp
    return int(sec), int(nanosec)


def stamp_to_header(frame_id: str = 'object', stamp: StampLike = None) -> Header:
    """
    Build the ``std_msgs/msg/Header`` of a query or its answer.

    Parameters
    ----------
    frame_id : str
        The object frame.
    stamp : builtin_interfaces.msg.Time or (sec, nanosec) tuple, optional
        The query stamp; zero when omitted.

    Returns
    -------
    std_msgs.msg.Header

    """
    sec, nanosec = stamp_to_tuple(stamp)
    return Header(frame_id=str(frame_id), stamp=Time(sec=sec, nanosec=nanosec))
