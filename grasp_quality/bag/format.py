"""
Constants of the rosbag2 MCAP format, and the test of whether a ``.mcap`` file was closed.

A file is closed when it ends with a footer record and the MCAP magic and its summary
section can be read; a writer that was killed leaves neither (docs/bag-format.md).
"""

import os
import re
from typing import Any, Tuple

from mcap.reader import make_reader

__all__ = ['DEFAULT_CHUNK_SIZE', 'MESSAGE_ENCODING', 'METADATA_KEY', 'METADATA_RECORD',
           'PROFILE', 'SCHEMA_ENCODING', 'has_footer', 'is_closed', 'natural_key']

#: Chunk size of the ``.mcap`` files (bytes): the rosbag2 / MCAP C++ default.
DEFAULT_CHUNK_SIZE = 768 * 1024
#: MCAP header profile; ROS 2 readers check it.
PROFILE = 'ros2'
#: Schema encoding: ``.msg`` texts with their dependencies appended.
SCHEMA_ENCODING = 'ros2msg'
#: Message encoding of every channel rosbag2 records.
MESSAGE_ENCODING = 'cdr'
#: Name of the metadata record that carries the bag's metadata document in each file.
METADATA_RECORD = 'rosbag2'
#: Key of that record's one entry.
METADATA_KEY = 'serialized_metadata'

_MAGIC = b'\x89MCAP0\r\n'
_FOOTER_OPCODE = 0x02
_FOOTER_BODY = 20  # summary start, summary offset start, summary CRC
_FOOTER_TAIL = 1 + 8 + _FOOTER_BODY + len(_MAGIC)  # opcode, length, footer body, magic


def natural_key(name: str) -> Tuple[Any, ...]:
    """Sort key that puts ``bag_2.mcap`` before ``bag_10.mcap``."""
    return tuple(int(part) if part.isdigit() else part for part in re.split(r'(\d+)', name))


def has_footer(path: str) -> bool:
    """Tell whether an ``.mcap`` file ends with a footer record and the magic."""
    try:
        with open(path, 'rb') as stream:
            stream.seek(0, os.SEEK_END)
            if stream.tell() < len(_MAGIC) + _FOOTER_TAIL:
                return False
            stream.seek(-_FOOTER_TAIL, os.SEEK_END)
            tail = stream.read(_FOOTER_TAIL)
    except OSError:
        return False
    return (tail[-len(_MAGIC):] == _MAGIC and tail[0] == _FOOTER_OPCODE
            and int.from_bytes(tail[1:9], 'little') == _FOOTER_BODY)


def is_closed(path: str) -> bool:
    """Tell whether a file was closed properly: footer, magic, summary section readable."""
    if not has_footer(path):
        return False
    try:
        with open(path, 'rb') as stream:
            make_reader(stream).get_summary()
    except Exception:  # noqa: B902 - any failure to read the summary means "not closed"
        return False
    return True
