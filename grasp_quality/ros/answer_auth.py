"""
Authenticated answers: an HMAC-SHA256 over a result cloud's bytes, carried in it.

Fast DDS in the PyPI wheels has no DDS Security, so any process on the domain can publish
on the result topic.  With a shared key (a file the node and its clients read,
:func:`read_key_file`) the node's result cloud ends its ``fields`` with one more
``PointField``, of count 0 (it takes no bytes of any point, so readers by name, RViz and
``sensor_msgs::PointCloud2ConstIterator`` pass over it), named ``hmac_sha256:`` followed by
the 64 hex digits of the MAC (:func:`sign_answer`).  The MAC is taken over every byte of the
message, up to its last field (``is_dense``: DDS may pad a sample's end), with those 64 digits
written as ``0``: header and stamp (so an answer cannot be replayed for another query), every
field, every point.  A client accepts an answer only when
:func:`verify_answer` finds that MAC (``hmac.compare_digest``).
"""

import hashlib
import hmac
from pathlib import Path
from typing import Union

from .cdr import CdrError, read_point_cloud2

__all__ = ['AnswerAuthenticationError', 'MAC_FIELD_PREFIX', 'MAC_PLACEHOLDER',
           'read_key_file', 'sign_answer', 'verify_answer']

#: How the name of the MAC's PointField starts; 64 hex digits follow.
MAC_FIELD_PREFIX = 'hmac_sha256:'
_DIGITS = 2 * hashlib.sha256().digest_size
#: The name the writer gives the field before the MAC is known.
MAC_PLACEHOLDER = MAC_FIELD_PREFIX + '0' * _DIGITS
_PLACEHOLDER = MAC_PLACEHOLDER.encode()


class AnswerAuthenticationError(ValueError):
    """An answer's MAC is missing or does not match the shared key; the message says which."""


def read_key_file(path: Union[str, Path]) -> bytes:
    """
    Read a shared answer key: the file's bytes, surrounding whitespace removed.

    Parameters
    ----------
    path : str or pathlib.Path
        A file only the node and its clients can read.

    Returns
    -------
    bytes

    Raises
    ------
    ValueError
        The file is empty (or only whitespace).
    OSError
        The file cannot be read.

    """
    key = Path(path).read_bytes().strip()
    if not key:
        raise ValueError(f'the key file {path} is empty')
    return key


def _mac(key: bytes, unsigned: bytes) -> str:
    return hmac.new(key, unsigned, hashlib.sha256).hexdigest()


def sign_answer(data: bytes, key: bytes) -> bytes:
    """
    Write the MAC of a result cloud into its last field's name.

    Parameters
    ----------
    data : bytes
        A result cloud whose last field is named :data:`MAC_PLACEHOLDER`
        (:func:`~.result_cloud.answer_to_cdr` with a key writes it so).
    key : bytes
        The shared key (:func:`read_key_file`).

    Returns
    -------
    bytes
        The same message, the placeholder's zeros replaced by the MAC.

    """
    at = data.rindex(_PLACEHOLDER, 0, read_point_cloud2(data).data_offset) + len(
        MAC_FIELD_PREFIX)
    return data[:at] + _mac(key, data).encode() + data[at + _DIGITS:]


def verify_answer(data: bytes, key: bytes) -> None:
    """
    Check the MAC of a signed result cloud (:func:`sign_answer`).

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/result``.
    key : bytes
        The shared key.

    Raises
    ------
    AnswerAuthenticationError
        The message cannot be read, has no MAC field last, or its MAC does not match.

    """
    try:
        cloud = read_point_cloud2(data)
    except CdrError as error:
        raise AnswerAuthenticationError(f'the answer cannot be read: {error}') from None
    name = cloud.fields[-1].name if cloud.fields else ''
    if not name.startswith(MAC_FIELD_PREFIX) or len(name) != len(MAC_PLACEHOLDER):
        raise AnswerAuthenticationError(
            f'the answer carries no {MAC_FIELD_PREFIX} field last: the node has no key, or '
            'someone else sent it')
    sent = name[len(MAC_FIELD_PREFIX):]
    data = bytes(data)
    at = data.rindex(name.encode(), 0, cloud.data_offset) + len(MAC_FIELD_PREFIX)
    end = cloud.data_offset + len(cloud.data) + 1          # is_dense, the last byte written
    unsigned = data[:at] + b'0' * _DIGITS + data[at + _DIGITS:end]
    if not hmac.compare_digest(_mac(key, unsigned), sent):
        raise AnswerAuthenticationError(
            "the answer's MAC does not match the shared key: it was not sent by a node with "
            'this key, or was changed on the way')
