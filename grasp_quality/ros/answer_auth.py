"""
Authenticated answers: an HMAC-SHA256 over a result message's bytes, carried in it.

Fast DDS in the PyPI wheels has no DDS Security, so any process on the domain can publish
on the result topic.  With a shared key (a file the node and its clients read,
:func:`read_key_file`) the node appends to each answer a last status named
:data:`AUTH_STATUS_NAME` whose one value, :data:`AUTH_KEY`, is the hex MAC of every byte
before that value's text (:func:`sign_result`); a client accepts an answer only when
:func:`verify_result` finds that MAC (``hmac.compare_digest``).  The stamp that names the
query is covered, so an answer cannot be replayed for another query.
"""

import hashlib
import hmac
from pathlib import Path
import struct
from typing import Union

from .cdr import CdrError
from .diagnostic_cdr import scan_diagnostic_array, write_diagnostic_array

__all__ = ['AnswerAuthenticationError', 'AUTH_STATUS_NAME', 'AUTH_KEY', 'read_key_file',
           'sign_result', 'verify_result']

#: Status name of an answer's MAC; its one value is :data:`AUTH_KEY`.
AUTH_STATUS_NAME = 'grasp_quality/auth'
#: Key of the hex HMAC-SHA256 in the :data:`AUTH_STATUS_NAME` status.
AUTH_KEY = 'hmac_sha256'


class AnswerAuthenticationError(ValueError):
    """An answer's MAC is missing or does not match the shared key; the message says which."""


_MAC_HEX_LENGTH = 2 * hashlib.sha256().digest_size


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


def _mac(key: bytes, signed: bytes) -> str:
    return hmac.new(key, signed, hashlib.sha256).hexdigest()


def sign_result(data: bytes, key: bytes) -> bytes:
    """
    Append the HMAC-SHA256 of a serialized result message to it, as one more status.

    The status, named :data:`AUTH_STATUS_NAME`, comes last and holds one value,
    :data:`AUTH_KEY`: the hex MAC of every byte of the message before that value's text
    (header, stamp, every status, the MAC status' own name and key).

    Parameters
    ----------
    data : bytes
        What :func:`~.result_message.results_to_cdr` or
        :func:`~.result_message.query_error_to_cdr` wrote.
    key : bytes
        The shared key (:func:`read_key_file`).

    Returns
    -------
    bytes
        The signed message; :func:`~.result_message.cdr_to_statuses` reads the same
        statuses from it.

    """
    frame_length = struct.unpack_from('<I', data, 12)[0]
    count_at = 16 + frame_length + (-(16 + frame_length) & 3)
    count = struct.unpack_from('<I', data, count_at)[0]
    # The status written after an empty frame: its level byte at payload offset 20, its
    # name from 24 on (4 + 8 + 8 + 4 bytes of encapsulation, stamp, frame and count).
    alone = write_diagnostic_array((0, 0), '', [0], [AUTH_STATUS_NAME], [''], '',
                                   (AUTH_KEY,), [['0' * _MAC_HEX_LENGTH]])
    # The level byte follows the last status directly; the name starts 4-aligned after it.
    level = b'\x00' + b'\x00' * (-(len(data) - 4 + 1) & 3)
    body = (data[:count_at] + struct.pack('<I', count + 1) + data[count_at + 4:] + level
            + alone[28:-(_MAC_HEX_LENGTH + 1)])
    return body + _mac(key, body).encode() + b'\x00'


def verify_result(data: bytes, key: bytes) -> None:
    """
    Check the MAC of a signed result message (:func:`sign_result`).

    Parameters
    ----------
    data : bytes
        The CDR bytes received on ``~/result``.
    key : bytes
        The shared key.

    Raises
    ------
    AnswerAuthenticationError
        The message has no MAC status last, or its MAC does not match.

    """
    try:
        scanned = scan_diagnostic_array(data)
    except CdrError as error:
        raise AnswerAuthenticationError(f'the answer cannot be read: {error}') from None
    last = len(scanned.levels) - 1
    pairs = scanned.values[scanned.first_value[last]:] if last >= 0 else scanned.values[:0]
    name = scanned.text(*scanned.texts[last, 0].tolist()) if last >= 0 else ''
    if name != AUTH_STATUS_NAME or len(pairs) != 1 or scanned.text(
            *pairs[0, 0].tolist()) != AUTH_KEY:
        raise AnswerAuthenticationError(
            f'the answer carries no {AUTH_KEY} status ({AUTH_STATUS_NAME}) last: the node '
            'has no key, or someone else sent it')
    start, length = pairs[0, 1].tolist()
    sent = scanned.text(start, length)
    # The MAC covers every byte before its text, its length field included.
    if length != _MAC_HEX_LENGTH or not hmac.compare_digest(
            _mac(key, bytes(scanned.data[:start])), sent):
        raise AnswerAuthenticationError(
            f"the answer's {AUTH_KEY} does not match the shared key: it was not sent by a "
            'node with this key, or was changed on the way')
