"""
The output directory of a labelling run: its manifest and its partition files.

Nothing lost, nothing twice:

* a partition's labels are written under a temporary name in the output directory
  (``.part-000012.<random>.tmp``), flushed to disk, then renamed to ``part-000012.parquet``
  (:func:`grasp_quality.files.atomic.write_atomically`; the rename is atomic on one file
  system, and the directory is synced after it): a partition file either does
  not exist or is complete.  A task that Dask runs twice (its worker was lost) replaces the
  file with the same rows.
* the manifest (``_manifest.json``, written the same way, before any partition) records the
  options, the input files (path, size, modification time), K and every partition's rows.
  A rerun with the same input and options finds it, keeps the plan it records and skips the
  partitions whose file exists; a rerun with other options or a changed input is refused,
  or with ``overwrite`` starts over.  Temporary files of a run that died are removed.

Readers of Parquet datasets (pyarrow, Dask, pandas, Spark, DuckDB) skip names starting with
'.' or '_', so they see the partition files only.
"""

import json
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Set

import pyarrow as pa
import pyarrow.parquet as pq

from .schema import DatasetError
from ..files.atomic import write_atomically

__all__ = ['MANIFEST', 'FORMAT', 'partition_name', 'partition_path', 'write_partition',
           'read_manifest', 'write_manifest', 'prepare_output', 'finished_partitions']

MANIFEST = '_manifest.json'
#: The manifest's ``format``; a manifest of another format is not this package's.
FORMAT = 'grasp_quality label 1'
_PREFIX = 'part-'
_SUFFIX = '.parquet'


def partition_name(index: int) -> str:
    """Return the file name of partition ``index`` (``part-000012.parquet``)."""
    return f'{_PREFIX}{index:06d}{_SUFFIX}'


def partition_path(output: Path, index: int) -> Path:
    """Return the path of partition ``index``'s file in ``output``."""
    return output / partition_name(index)


def write_partition(output: Path, index: int, table: pa.Table) -> Path:
    """Write partition ``index``'s labels atomically; return the file's path."""
    target = partition_path(output, index)
    # Dictionary encoding only for the errors, which repeat; measured values hardly do, and
    # a dictionary tried on them first costs write time and file size.
    write_atomically(target, lambda stream: pq.write_table(table, stream,
                                                           use_dictionary=['error']))
    return target


def read_manifest(output: Path) -> Optional[Dict[str, Any]]:
    """
    Read the manifest of an output directory.

    Returns
    -------
    dict or None
        None when the directory has no manifest.

    Raises
    ------
    DatasetError
        The manifest is not JSON or not a label manifest.

    """
    path = output / MANIFEST
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        return None
    except OSError as error:
        raise DatasetError(f'{path}: unreadable ({error})') from None
    try:
        manifest = json.loads(text)
    except ValueError as error:
        raise DatasetError(f'{path}: not JSON ({error})') from None
    if not isinstance(manifest, dict) or manifest.get('format') != FORMAT:
        raise DatasetError(f'{path}: not the manifest of a grasp-quality label output')
    return manifest


def _ours(name: str) -> bool:
    return (name == MANIFEST or (name.startswith(_PREFIX) and name.endswith(_SUFFIX))
            or (name.startswith('.' + _PREFIX) and name.endswith('.tmp'))
            or (name.startswith('.' + MANIFEST[:-5]) and name.endswith('.tmp')))


def _differences(old: Any, new: Any, prefix: str = '') -> List[str]:
    """Name what differs between two manifest keys, down to the option (``options.friction``)."""
    if not (isinstance(old, dict) and isinstance(new, dict)):
        return [] if old == new else [prefix or 'everything']
    names = []
    for key in sorted(set(old) | set(new)):
        names += _differences(old.get(key), new.get(key), f'{prefix}.{key}' if prefix else key)
    return names


def prepare_output(output: Path, key: Mapping[str, Any], overwrite: bool) -> Optional[Dict]:
    """
    Make the output directory ready for a run of ``key``; return a manifest to resume.

    Parameters
    ----------
    output : pathlib.Path
        The output directory (made if missing).
    key : mapping
        What identifies the run: options, input files, K (the manifest's ``key``).
    overwrite : bool
        Start over when the directory holds a run of another key (else refuse).

    Returns
    -------
    dict or None
        The manifest of an earlier run of the same key, whose plan the run keeps; None when
        the run starts afresh (the directory is then empty of label files).

    Raises
    ------
    DatasetError
        The directory holds another run and ``overwrite`` is false, or holds files that a
        labelling run did not write.

    """
    if output.exists() and not output.is_dir():
        raise DatasetError(f'{output}: exists and is not a directory')
    output.mkdir(parents=True, exist_ok=True)
    names = [entry.name for entry in os.scandir(output)]
    foreign = sorted(name for name in names if not _ours(name))
    if foreign:
        raise DatasetError(f'{output}: holds files that grasp-quality label did not write '
                           f'({", ".join(foreign[:3])}{", ..." if len(foreign) > 3 else ""});'
                           f' give an empty or new directory')
    for name in names:
        if name.endswith('.tmp'):
            (output / name).unlink(missing_ok=True)
    manifest = read_manifest(output)
    if manifest is not None and manifest.get('key') == dict(key):
        return manifest
    if manifest is not None or any(name.startswith(_PREFIX) for name in names):
        if not overwrite:
            changed = _differences(manifest.get('key', {}), key) if manifest else ['manifest']
            raise DatasetError(
                f'{output}: holds labels of another run (it differs in: {", ".join(changed)});'
                f' rerun with the same input and options to resume, or overwrite to start '
                f'over')
        for name in names:
            if _ours(name):
                (output / name).unlink(missing_ok=True)
    return None


def write_manifest(output: Path, manifest: Mapping[str, Any]) -> None:
    """Write the manifest atomically (strict JSON)."""
    text = json.dumps(dict(manifest, format=FORMAT), allow_nan=False, indent=1)
    write_atomically(output / MANIFEST, lambda stream: stream.write(text.encode('utf-8')))


def finished_partitions(output: Path, count: int) -> Set[int]:
    """Return the indices below ``count`` whose partition file exists (and is so complete)."""
    return {index for index in range(count) if partition_path(output, index).is_file()}
