"""
Files that appear complete or not at all: write beside, flush to disk, rename, sync the directory.

The labels' partitions and manifest (:mod:`grasp_quality.dataset.store`) and a bag's
``metadata.yaml`` (:mod:`grasp_quality.bag.metadata`) are written this way, so that a crash
leaves the old file or the new one, and a finished rename survives a power loss.
"""

import os
from pathlib import Path
from typing import BinaryIO, Callable, Union
import uuid

__all__ = ['fsync_directory', 'write_atomically']


def fsync_directory(path: Union[str, 'os.PathLike[str]']) -> None:
    """Make a directory's entries (new, renamed, removed files) durable."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory handles
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def write_atomically(target: Path, write: Callable[[BinaryIO], object]) -> None:
    """
    Write a file so that it appears complete or not at all.

    Parameters
    ----------
    target : pathlib.Path
        The final path.
    write : callable(file)
        Writes the content to a binary file object, ``.<stem>.<random>.tmp`` beside
        ``target`` (removed if the write fails).

    """
    target = Path(target)
    temporary = target.with_name(f'.{target.stem}.{uuid.uuid4().hex}.tmp')
    try:
        with open(temporary, 'wb') as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    fsync_directory(target.parent)
