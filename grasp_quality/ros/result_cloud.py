"""
The result cloud: a query's answer rows as a ``sensor_msgs/msg/PointCloud2``, and back.

One writer, :func:`answer_to_cdr`, and one reader, :func:`cdr_to_answer`.  The cloud has
the query's header, ``height`` 1 and one point per grasp, whose fields are the answer's
(:data:`~grasp_quality.service.answer.ANSWER_FIELDS`): the rows' bytes are its data as they
are.  The reader takes the fields by name, at any offsets and of any numeric type, and
returns rows of the answer's dtype: a cloud laid out as the writer lays it out is a view of
the message's bytes, any other layout is converted.  ``docs/result-format.md`` describes
the fields for readers in any language.

With a key (the node's ``auth_key_file``), the writer adds one last PointField whose name
carries the answer's HMAC (:mod:`.answer_auth`).
"""

from typing import Dict, Optional, Tuple

import numpy as np
from sensor_msgs.msg import PointField

from .answer_auth import MAC_PLACEHOLDER, sign_answer
from .cdr import CdrError, encode_fields, known_fields, read_point_cloud2, write_point_cloud2
from .cloud_layout import DATATYPE_CODES, field_records, SIGNED_TYPES
from ..service.answer import answer_dtype, ANSWER_FIELDS
from ..service.outcome import QueryOutcome

__all__ = ['AnswerFormatError', 'answer_to_cdr', 'cdr_to_answer', 'outcome_to_cdr',
           'answer_fields']

_DATATYPES = {np.dtype('<' + code).str: datatype for datatype, code in DATATYPE_CODES.items()}
_NAMES = tuple(name for name, _, _ in ANSWER_FIELDS)


class AnswerFormatError(ValueError):
    """The bytes are not a result cloud: not a PointCloud2, or fields missing; says which."""


def answer_fields(signed_ids: bool = False) -> Tuple[Tuple[str, int, int, int], ...]:
    """Return the writer's ``(name, offset, datatype, 1)`` fields (INT32 ``grasp_id``: signed)."""
    dtype = answer_dtype(signed_ids)
    return tuple((name, dtype.fields[name][1], _DATATYPES[dtype.fields[name][0].str], 1)
                 for name in _NAMES)


# The writer's fields, encoded once: (signed ids, signed answer) -> bytes.
_FIELD_BYTES: Dict[Tuple[bool, bool], bytes] = {
    (signed, keyed): encode_fields(answer_fields(signed) + (
        ((MAC_PLACEHOLDER, 0, PointField.UINT8, 0),) if keyed else ()))
    for signed in (False, True) for keyed in (False, True)}


# The writer's layouts, recognised in one comparison and viewed without a copy, buy about
# 10 % of node_roundtrip_ratio: building the dtype from the PointFields and copying by field
# is 43 us of a one-grasp answer's 87.
_WRITTEN = {answer_fields(signed): answer_dtype(signed) for signed in (False, True)}
_KNOWN = known_fields(_FIELD_BYTES.values())


def answer_to_cdr(rows: np.ndarray, stamp: Tuple[int, int], frame_id: str,
                  key: Optional[bytes] = None) -> bytes:
    """
    Write an answer's rows as a serialized result cloud.

    Parameters
    ----------
    rows : (G,) ndarray of :func:`~grasp_quality.service.answer.answer_dtype`
        The answer.
    stamp, frame_id
        The query's header: ``(sec, nanosec)`` and frame.
    key : bytes, optional
        The shared answer key: the cloud then carries its HMAC (:mod:`.answer_auth`).

    Returns
    -------
    bytes
        A CDR-serialized ``sensor_msgs/msg/PointCloud2`` (little endian, ``height`` 1,
        ``width`` G, ``is_dense`` when every centroid is finite).

    """
    signed = rows.dtype == answer_dtype(True)
    width = len(rows)
    step = rows.dtype.itemsize
    dense = bool(np.isfinite(rows['x']).all())
    data = write_point_cloud2((int(stamp[0]), int(stamp[1])), str(frame_id), 1, width,
                              _FIELD_BYTES[signed, key is not None], False, step,
                              width * step, rows.tobytes(), dense)
    return data if key is None else sign_answer(data, key)


def outcome_to_cdr(outcome: QueryOutcome, key: Optional[bytes] = None) -> bytes:
    """Write a query outcome's answer: :func:`answer_to_cdr` of its rows and header."""
    return answer_to_cdr(outcome.rows, outcome.stamp, outcome.frame_id, key)


def cdr_to_answer(data: bytes) -> Tuple[Tuple[int, int], str, np.ndarray]:
    """
    Read a serialized result cloud.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes received on ``~/result``.

    Returns
    -------
    stamp, frame_id
        Its header: the query's ``(sec, nanosec)`` and frame.
    rows : (G,) ndarray of :func:`~grasp_quality.service.answer.answer_dtype`
        One per point, row-major over ``height x width``; read-only.

    Raises
    ------
    AnswerFormatError
        The bytes are not a PointCloud2, a field of the answer is missing or has a count
        other than 1 or a non-numeric datatype, or the data does not hold the points.

    """
    try:
        cloud = read_point_cloud2(data, _KNOWN)
    except CdrError as error:
        raise AnswerFormatError(f'not a result cloud: {error}') from None
    height, width, step, row_step = cloud.height, cloud.width, cloud.point_step, cloud.row_step
    written = _WRITTEN.get(cloud.fields[:len(_NAMES)])
    if (written is not None and not cloud.is_bigendian and step == written.itemsize
            and row_step == width * step and len(cloud.data) == height * row_step):
        return cloud.stamp, cloud.frame_id, np.frombuffer(cloud.data, written, height * width)
    fields = {field.name: field for field in cloud.fields}
    missing = [name for name in _NAMES if name not in fields]
    if missing:
        raise AnswerFormatError(f"not a result cloud: fields {', '.join(missing)} missing")
    bad = [name for name in _NAMES
           if fields[name].count != 1 or fields[name].datatype not in DATATYPE_CODES]
    if bad:
        raise AnswerFormatError(f"not a result cloud: fields {', '.join(bad)} are not one "
                                'number each')
    order = '>' if cloud.is_bigendian else '<'
    extent = max((fields[name].offset + np.dtype(DATATYPE_CODES[fields[name].datatype]).itemsize
                  for name in _NAMES), default=0)
    if extent > step or row_step < width * step or len(cloud.data) != height * row_step:
        raise AnswerFormatError(
            f'not a result cloud: its fields end at byte {extent} of a point_step of {step}, '
            f'or its {len(cloud.data)} bytes are not height*row_step = {height}*{row_step} '
            f'rows of width*point_step = {width}*{step}')
    view = field_records({name: fields[name] for name in _NAMES}, cloud.data, height, width,
                         step, row_step, order)
    signed = fields['grasp_id'].datatype in SIGNED_TYPES
    rows = np.zeros(height * width, answer_dtype(signed))     # padding zero, as written
    for name in _NAMES:
        rows[name] = view[name].reshape(-1)
    return cloud.stamp, cloud.frame_id, rows
