"""
Label a Parquet contact dataset on Dask: one task per partition, one output file each.

:func:`label` plans the partitions (one planning task per input file: see
:mod:`grasp_quality.dataset.partitions` for the guarantee that a grasp lies in exactly one),
records the plan in the output's manifest, and runs :func:`label_partition` for every
partition whose file does not exist yet (see :mod:`grasp_quality.dataset.store` for the
atomic writes and the resume).  Each task reads its rows from the input, evaluates them
with :func:`~grasp_quality.dataset.labels.contacts_to_labels` and writes its file itself, so
no contact or label travels through the scheduler or the client: workers and client must see
INPUT and OUTPUT at the same paths (one machine, or shared storage).
"""

import contextlib
from dataclasses import dataclass
import functools
import os
from pathlib import Path
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

from .cluster import dask_client, finished_tasks
from .labels import contacts_to_labels, LabelOptions
from .partitions import (assemble_plan, fingerprint, input_files, PartitionPlan, plan_file,
                         read_partition, Segment)
from .schema import DatasetError
from .store import finished_partitions, prepare_output, write_manifest, write_partition
from ..core.defaults import (DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD,
                             DEFAULT_NORMAL_DIRECTION)

__all__ = ['DEFAULT_PARTITION_GRASPS', 'LabelSummary', 'PartitionTask', 'label',
           'label_partition']

#: Grasps per partition by default: a second or two of p3 work for 4 contacts, some 250 MB
#: of a worker's memory; with 4 contacts, 1,000,000 rows, about a row group of pyarrow's
#: default size (a partition decodes its first row group from the group's start).
DEFAULT_PARTITION_GRASPS = 250_000

PathLike = Union[str, 'os.PathLike[str]']


@dataclass(frozen=True)
class PartitionTask:
    """
    What a worker needs to label one partition.

    Attributes
    ----------
    index : int
        The partition's number (its file is ``part-<index>.parquet``).
    files : tuple of str
        The input files its segments read (absolute paths).
    segments : tuple of Segment
        Its rows; file indices index ``files``.
    grasps : int
        Grasps the plan found in these rows.
    options : LabelOptions
        What to evaluate.
    output : str
        The output directory (absolute path).

    """

    index: int
    files: Tuple[str, ...]
    segments: Tuple[Segment, ...]
    grasps: int
    options: LabelOptions
    output: str


def label_partition(task: PartitionTask) -> Tuple[int, int, int]:
    """
    Label one partition and write its file atomically (runs on a worker).

    Parameters
    ----------
    task : PartitionTask
        The partition's rows, options and output directory.

    Returns
    -------
    (int, int, int)
        Grasps, valid grasps and force-closure grasps of the partition.

    Raises
    ------
    DatasetError
        An input file is unreadable, or no longer holds the rows the plan found.

    """
    files = [Path(path) for path in task.files]
    contacts = read_partition(files, task.segments, task.options.friction)
    source = ', '.join(task.files)
    labels = contacts_to_labels(contacts, task.options, source)
    if labels.num_rows != task.grasps:
        raise DatasetError(f'{source}: partition {task.index} holds {labels.num_rows} grasps, '
                           f'the plan found {task.grasps}; the input changed since it was '
                           f'planned')
    write_partition(Path(task.output), task.index, labels)
    valid = labels.column('valid').to_numpy(zero_copy_only=False)
    closure = labels.column('force_closure').to_numpy(zero_copy_only=False)
    return labels.num_rows, int(valid.sum()), int(closure.sum())


@dataclass(frozen=True)
class LabelSummary:
    """
    What a labelling run did.

    Attributes
    ----------
    output : pathlib.Path
        The output directory.
    grasps : int
        Grasps of the whole dataset (= rows of the output).
    partitions : int
        Partitions of the dataset (= files of the output).
    skipped_partitions, skipped_grasps : int
        Partitions (and their grasps) an earlier run had labelled.
    valid, force_closure : int
        Valid and force-closure grasps among those labelled by this run.
    seconds : float
        Wall time of the run, planning included.

    """

    output: Path
    grasps: int
    partitions: int
    skipped_partitions: int
    skipped_grasps: int
    valid: int
    force_closure: int
    seconds: float


def _plan(client: Any, files: Sequence[Path], partition_grasps: int) -> List[PartitionPlan]:
    plans: List[Any] = [None] * len(files)
    planner = functools.partial(plan_file, partition_grasps=partition_grasps)
    for index, plan in finished_tasks(client, planner, [str(path) for path in files]):
        plans[index] = plan
    return assemble_plan(files, plans, partition_grasps)


def _task(index: int, partition: PartitionPlan, files: Sequence[Path],
          options: LabelOptions, output: Path) -> PartitionTask:
    used = sorted({file_index for file_index, _, _ in partition.segments})
    local = {file_index: position for position, file_index in enumerate(used)}
    return PartitionTask(index, tuple(str(files[file_index]) for file_index in used),
                         tuple((local[f], first, end) for f, first, end in partition.segments),
                         partition.grasps, options, str(output))


def label(input: PathLike, output: PathLike, *,  # noqa: A002 (the documented name)
          method: Union[str, Sequence[str]] = DEFAULT_METHOD,
          friction: float = DEFAULT_FRICTION, cone_edges: int = DEFAULT_CONE_EDGES,
          normal_direction: str = DEFAULT_NORMAL_DIRECTION,
          partition_grasps: int = DEFAULT_PARTITION_GRASPS, workers: Optional[int] = None,
          scheduler: Optional[str] = None, client: Optional[Any] = None,
          progress: Optional[Callable[[int, int], None]] = None, overwrite: bool = False,
          uncertainty: Optional[Any] = None, min_friction: bool = False,
          task_wrench: Optional[Sequence[float]] = None) -> LabelSummary:
    """
    Label every grasp of a Parquet contact dataset into a Parquet dataset, on Dask.

    Parameters
    ----------
    input : path
        A Parquet file, or a directory of Parquet files (taken in name order), one row per
        contact: ``grasp_id`` (integer), ``x y z normal_x normal_y normal_z`` (float32 or
        float64) and optionally ``friction``.  The contacts must be sorted by ``grasp_id``
        (a grasp's rows together, ids non-decreasing through the files); a grasp may run
        from the end of one file into the next.  Unsorted input is refused, naming the file
        and row.
    output : path
        A directory (made if missing) that receives ``part-NNNNNN.parquet``, one file per
        partition, one row per grasp, and ``_manifest.json``.
    method, cone_edges, normal_direction
        As for :func:`grasp_quality.evaluate_batch`.
    friction : float
        The coefficient of contacts whose file has no ``friction`` column.
    partition_grasps : int
        Grasps per partition K (at most; a partition never splits a grasp).
    workers : int, optional
        Processes of an embedded LocalCluster (default: the machine's cores).
    scheduler : str, optional
        Address of an existing Dask scheduler to run on instead.
    client : distributed.Client, optional
        A client to run on instead (not closed).
    progress : callable(done, total), optional
        Called with the grasps done (skipped ones included) as partitions finish.
    overwrite : bool
        When OUTPUT holds a run with other options or input, start over instead of refusing.
    uncertainty, min_friction, task_wrench
        The planner measures, passed to the core's evaluator when given; their columns are
        added to the output.

    Returns
    -------
    LabelSummary

    Raises
    ------
    DatasetError
        An input file is unreadable (the message names it), lacks a column or is unsorted;
        OUTPUT holds another run (without ``overwrite``) or foreign files.
    ValueError
        Bad options.

    """
    started = time.monotonic()
    options = LabelOptions.build(method, friction, cone_edges, normal_direction,
                                 uncertainty=uncertainty, min_friction=min_friction,
                                 task_wrench=task_wrench)
    if isinstance(partition_grasps, bool) or not isinstance(partition_grasps, int) \
            or partition_grasps < 1:
        raise DatasetError(f'partition_grasps must be an integer >= 1, got {partition_grasps!r}')
    root = Path(input).resolve()
    files = input_files(root)
    output = Path(output).resolve()
    key = {'options': options.to_json(), 'input': fingerprint(files, root),
           'partition_grasps': partition_grasps}
    manifest = prepare_output(output, key, overwrite)
    if sum(value is not None for value in (workers, scheduler, client)) > 1:
        raise ValueError('give at most one of workers, scheduler and client')
    with contextlib.ExitStack() as stack:
        # The cluster starts only if there is work: a rerun of a finished run needs none.
        cluster = functools.lru_cache(maxsize=None)(
            lambda: stack.enter_context(dask_client(workers, scheduler, client)))
        if manifest is None:
            partitions = _plan(cluster(), files, partition_grasps)
            manifest = {'key': key, 'input': str(root),
                        'grasps': sum(partition.grasps for partition in partitions),
                        'partitions': [{'segments': [list(s) for s in partition.segments],
                                        'grasps': partition.grasps}
                                       for partition in partitions]}
            write_manifest(output, manifest)
        partitions = [PartitionPlan(tuple(tuple(segment) for segment in entry['segments']),
                                    entry['grasps']) for entry in manifest['partitions']]
        total = sum(partition.grasps for partition in partitions)
        finished = finished_partitions(output, len(partitions))
        skipped_grasps = sum(partitions[index].grasps for index in finished)
        done = skipped_grasps
        if progress is not None:
            progress(done, total)
        tasks = [_task(index, partition, files, options, output)
                 for index, partition in enumerate(partitions) if index not in finished]
        counts: Dict[str, int] = {'valid': 0, 'force_closure': 0}
        if tasks:
            for _, (grasps, valid, closure) in finished_tasks(cluster(), label_partition,
                                                              tasks):
                done += grasps
                counts['valid'] += valid
                counts['force_closure'] += closure
                if progress is not None:
                    progress(done, total)
    return LabelSummary(output, total, len(partitions), len(finished), skipped_grasps,
                        counts['valid'], counts['force_closure'], time.monotonic() - started)
