"""
Cut a contact dataset into partitions on grasp boundaries, and read one partition.

The guarantee that every grasp lies in exactly one partition rests on one requirement: the
dataset is sorted by ``grasp_id``.  Within a file the ids must not decrease (so the rows of a
grasp are together), and across the files, taken in name order, each file's first id must not
be below the previous file's last id.  :func:`plan_file` reads a file's ``grasp_id`` column,
checks the order and records the row where every K-th grasp starts; :func:`assemble_plan`
cuts the files there.  A grasp whose rows run from the end of one file into the next (the
next file starts with the id the previous one ended with) stays whole: the partition that
holds its first rows also reads its remaining rows from the next file.  Unsorted input is
refused with the file and row where the order breaks; nothing is sorted silently.

A partition is a list of segments ``(file index, first row, end row)``, so it is identified
by the input alone, and reading it reads only the row groups those rows lie in, batch by
batch: a worker's memory is bounded by the partition, not the dataset.
"""

from dataclasses import dataclass
import os
from pathlib import Path
from typing import Any, Dict, List, Sequence, Tuple, Union

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .schema import (check_contact_schema, CONTACT_COLUMNS, DatasetError, FRICTION,
                     GRASP_ID)

__all__ = ['Segment', 'FilePlan', 'PartitionPlan', 'input_files', 'fingerprint', 'plan_file',
           'assemble_plan', 'read_partition']

#: A run of rows of one input file: (index of the file, first row, end row (exclusive)).
Segment = Tuple[int, int, int]

#: Rows decoded at a time while planning and reading.
_BATCH_ROWS = 1 << 16


def input_files(source: Union[str, 'os.PathLike[str]']) -> List[Path]:
    """
    List the Parquet files of a dataset: the file itself, or a directory's files by name.

    In a directory, the files ending in ``.parquet`` are taken, in name order; names that
    start with '.' or '_' are skipped, as Parquet readers skip them.

    Parameters
    ----------
    source : path
        A Parquet file or a directory of Parquet files.

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    DatasetError
        ``source`` does not exist or is a directory without Parquet files.

    """
    path = Path(source)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise DatasetError(f'{path}: no such file or directory')
    files = sorted(child for child in path.iterdir()
                   if child.name.endswith('.parquet') and child.name[0] not in '._'
                   and child.is_file())
    if not files:
        raise DatasetError(f'{path}: the directory holds no .parquet files')
    return files


def fingerprint(files: Sequence[Path], root: Path) -> List[Dict[str, Any]]:
    """
    Describe the input files for the manifest: path under ``root``, size, modification time.

    Parameters
    ----------
    files : sequence of pathlib.Path
        The dataset's files.
    root : pathlib.Path
        The dataset (a file or a directory); paths are stored relative to its directory.

    Returns
    -------
    list of dict
        ``{'path': str, 'size': int, 'mtime_ns': int}`` per file.

    """
    base = root if root.is_dir() else root.parent
    entries = []
    for path in files:
        status = path.stat()
        entries.append({'path': path.relative_to(base).as_posix(), 'size': status.st_size,
                        'mtime_ns': status.st_mtime_ns})
    return entries


def _open(path: Path) -> pq.ParquetFile:
    try:
        return pq.ParquetFile(path)
    except (OSError, pa.ArrowException) as error:
        raise DatasetError(f'{path}: not a readable Parquet file ({error})') from None


@dataclass(frozen=True)
class FilePlan:
    """
    What planning learnt of one file.

    Attributes
    ----------
    rows : int
        Contacts in the file.
    grasps : int
        Distinct grasp ids (runs of equal ids) in the file.
    first_id, last_id : int
        The ids of its first and last rows (0 for an empty file).
    cuts : tuple of int
        The rows where grasps 0, K, 2K, ... start (K = grasps per partition).
    second_start : int
        The row where grasp 1 starts (``rows`` if the file holds one grasp).

    """

    rows: int
    grasps: int
    first_id: int
    last_id: int
    cuts: Tuple[int, ...]
    second_start: int


def plan_file(path: Union[str, 'os.PathLike[str]'], partition_grasps: int) -> FilePlan:
    """
    Read a file's grasp ids, check their order and find where its partitions start.

    Parameters
    ----------
    path : path
        A Parquet file of contacts.
    partition_grasps : int
        Grasps per partition K.

    Returns
    -------
    FilePlan

    Raises
    ------
    DatasetError
        The file is unreadable, lacks a contact column, has a null id or ids that decrease.

    """
    path = Path(path)
    parquet = _open(path)
    check_contact_schema(parquet.schema_arrow, str(path))
    rows = grasps = 0
    first_id = last_id = 0
    cuts: List[int] = []
    second_start = -1
    try:
        for batch in parquet.iter_batches(batch_size=_BATCH_ROWS, columns=[GRASP_ID]):
            column = batch.column(0)
            if column.null_count:
                raise DatasetError(f'{path}: column {GRASP_ID} has a null near row {rows}; '
                                   f'every contact needs the id of its grasp')
            ids = np.asarray(column.to_numpy(), dtype=np.int64)
            if not ids.size:
                continue
            previous = np.r_[ids[:1] - 1 if rows == 0 else last_id, ids[:-1]]
            falls = np.flatnonzero(ids < previous)
            if falls.size:
                row = rows + int(falls[0])
                raise DatasetError(
                    f'{path}: grasp_id decreases at row {row} ({ids[falls[0]]} after '
                    f'{previous[falls[0]]}); label needs the contacts sorted by grasp_id '
                    f'(the rows of a grasp together, ids non-decreasing)')
            starts = np.flatnonzero(ids != previous)
            numbers = grasps + np.arange(starts.size)
            cuts.extend((rows + starts[numbers % partition_grasps == 0]).tolist())
            second = np.flatnonzero(numbers == 1)
            if second.size:
                second_start = rows + int(starts[second[0]])
            if rows == 0:
                first_id = int(ids[0])
            grasps += starts.size
            rows += ids.size
            last_id = int(ids[-1])
    except (OSError, pa.ArrowException) as error:
        raise DatasetError(f'{path}: not a readable Parquet file ({error})') from None
    return FilePlan(rows, grasps, first_id, last_id, tuple(cuts),
                    rows if second_start < 0 else second_start)


@dataclass(frozen=True)
class PartitionPlan:
    """
    One partition: where its rows are, and how many grasps they hold.

    Attributes
    ----------
    segments : tuple of Segment
        Its rows, in order; more than one only when a grasp continues into the next file.
    grasps : int
        Grasps in the partition (at most K).

    """

    segments: Tuple[Segment, ...]
    grasps: int


def assemble_plan(files: Sequence[Path], plans: Sequence[FilePlan],
                  partition_grasps: int) -> List[PartitionPlan]:
    """
    Cut the files into partitions of at most K grasps, each grasp in exactly one.

    Parameters
    ----------
    files : sequence of pathlib.Path
        The dataset's files, in order (for errors).
    plans : sequence of FilePlan
        Their plans, from :func:`plan_file` with this K.
    partition_grasps : int
        Grasps per partition K.

    Returns
    -------
    list of PartitionPlan
        In dataset order.

    Raises
    ------
    DatasetError
        A file's first grasp id is below the previous file's last one.

    """
    partitions: List[PartitionPlan] = []
    previous = None
    for index, plan in enumerate(plans):
        if plan.rows == 0:
            continue
        continued = 0
        if previous is not None:
            if plan.first_id < plans[previous].last_id:
                raise DatasetError(
                    f'{files[index]}: its first grasp_id {plan.first_id} is below the last '
                    f'grasp_id {plans[previous].last_id} of {files[previous]}; label needs '
                    f'the files, in name order, sorted by grasp_id')
            if plan.first_id == plans[previous].last_id:
                # The previous file's last grasp continues here: its partition reads on.
                last = partitions[-1]
                partitions[-1] = PartitionPlan(
                    last.segments + ((index, 0, plan.second_start),), last.grasps)
                continued = 1
        ends = plan.cuts[1:] + (plan.rows,)
        for block, (low, high) in enumerate(zip(plan.cuts, ends)):
            grasps = min(partition_grasps, plan.grasps - block * partition_grasps)
            if block == 0 and continued:
                low, grasps = plan.second_start, grasps - 1
            if grasps > 0:
                partitions.append(PartitionPlan(((index, low, high),), grasps))
        previous = index
    return partitions


def read_partition(files: Sequence[Path], segments: Sequence[Segment],
                   friction: float) -> pa.Table:
    """
    Read a partition's contacts, decoding only the row groups its rows lie in.

    Parameters
    ----------
    files : sequence of pathlib.Path
        The dataset's files (segments index them).
    segments : sequence of Segment
        The partition's rows.
    friction : float
        The coefficient given to contacts of a file without a ``friction`` column when
        another of the partition's files has one.

    Returns
    -------
    pyarrow.Table
        The contact columns as int64 / float64, and ``friction`` when a file has it.

    Raises
    ------
    DatasetError
        A file is unreadable or no longer has the rows the plan found.

    """
    tables = []
    for index, first, end in segments:
        path = files[index]
        parquet = _open(path)
        has_friction = check_contact_schema(parquet.schema_arrow, str(path))
        columns = list(CONTACT_COLUMNS) + ([FRICTION] if has_friction else [])
        metadata = parquet.metadata
        offsets = np.cumsum([0] + [metadata.row_group(g).num_rows
                                   for g in range(metadata.num_row_groups)])
        if end > offsets[-1]:
            raise DatasetError(f'{path}: has {offsets[-1]} rows, the plan reads up to row '
                               f'{end}; the input changed since it was planned')
        groups = [g for g in range(metadata.num_row_groups)
                  if offsets[g] < end and offsets[g + 1] > first]
        row = int(offsets[groups[0]]) if groups else first
        pieces = []
        try:
            for batch in parquet.iter_batches(batch_size=_BATCH_ROWS, row_groups=groups,
                                              columns=columns):
                low, high = max(first - row, 0), min(end - row, batch.num_rows)
                if high > low:
                    pieces.append(batch.slice(low, high - low))
                row += batch.num_rows
                if row >= end:
                    break
        except (OSError, pa.ArrowException) as error:
            raise DatasetError(f'{path}: not a readable Parquet file ({error})') from None
        if sum(piece.num_rows for piece in pieces) != end - first:
            raise DatasetError(f'{path}: rows {first}-{end} could not be read; the input '
                               f'changed since it was planned')
        tables.append(_normalised(pa.Table.from_batches(pieces)))
    if any(FRICTION in table.schema.names for table in tables):
        tables = [table if FRICTION in table.schema.names else
                  table.append_column(FRICTION, pa.array(np.full(table.num_rows, friction)))
                  for table in tables]
    return pa.concat_tables(tables)


def _normalised(table: pa.Table) -> pa.Table:
    """Cast the ids to int64 and the numbers to float64, so that files of any types concat."""
    return table.cast(pa.schema([pa.field(name, pa.int64() if name == GRASP_ID
                                          else pa.float64()) for name in table.schema.names]))
