"""
Run one task per item on Dask: an embedded LocalCluster, an existing scheduler or a Client.

Generic: :func:`cluster_map` knows nothing of grasps, files or bags; labelling and the fleet
replay both run on it.  ``distributed`` is imported when a cluster is first needed, so that
labelling a table in a notebook does not pay for it.
"""

from contextlib import contextmanager
import os
from typing import Any, Callable, Iterator, List, Optional, Sequence, Tuple, TypeVar

__all__ = ['THREAD_VARIABLES', 'WORKER_ENVIRONMENT', 'machine_cores', 'dask_client',
           'finished_tasks', 'cluster_map']

#: The variables that set how many threads BLAS, numexpr and numba start.
THREAD_VARIABLES = ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS',
                    'NUMEXPR_NUM_THREADS', 'NUMBA_NUM_THREADS')

Item = TypeVar('Item')
Outcome = TypeVar('Outcome')

#: Set in every embedded worker process before it imports numpy: one thread each for BLAS,
#: numexpr and numba, so that N workers use N cores and not N times the machine.  ``dask worker``
#: sets the BLAS variables itself (``distributed.nanny.pre-spawn-environ``).
WORKER_ENVIRONMENT = dict.fromkeys(THREAD_VARIABLES, '1')
_TRIM_THRESHOLD = 'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_'


def machine_cores() -> int:
    """Return the cores this process may run on (its CPU affinity, else the CPU count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:          # not Linux
        return os.cpu_count() or 1


@contextmanager
def dask_client(workers: Optional[int] = None, scheduler: Optional[str] = None,
                client: Optional[Any] = None) -> Iterator[Any]:
    """
    Give a ``distributed.Client``: the one passed, one of a scheduler, or of a LocalCluster.

    Parameters
    ----------
    workers : int, optional
        Worker processes of an embedded ``LocalCluster`` (default: the machine's cores), one
        thread each, listening on 127.0.0.1 only (its dashboard on a free port there).
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``) to connect to instead.
    client : distributed.Client, optional
        A client to use as it is (not closed on exit).

    Yields
    ------
    distributed.Client
        Closed on exit, with its LocalCluster, unless it was passed in.

    Raises
    ------
    ValueError
        More than one of the three is given, or ``workers`` is below 1.

    """
    if sum(value is not None for value in (workers, scheduler, client)) > 1:
        raise ValueError('give at most one of workers, scheduler and client')
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster
    if scheduler is not None:
        with Client(scheduler) as connected:
            yield connected
        return
    count = machine_cores() if workers is None else int(workers)
    if count < 1:
        raise ValueError(f'workers must be at least 1, got {workers!r}')
    import dask
    # Dask's nanny gives its workers MALLOC_TRIM_THRESHOLD_, and any such setting turns off
    # glibc's adaptive mmap threshold: each large array is then mapped afresh and faulted in
    # page by page.  Unset, a worker allocates as one process does: label_overhead 1.05 and
    # 0.98 instead of 1.38 (docs/results/engine/notes.md).  The nanny reads the setting when it is
    # made; a value in this process's own environment is still inherited, as set.
    with dask.config.set({_TRIM_THRESHOLD: None}), \
            LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                         host='127.0.0.1', dashboard_address='127.0.0.1:0',
                         env=dict(WORKER_ENVIRONMENT)) as cluster, Client(cluster) as local:
        yield local


def finished_tasks(client: Any, function: Callable[[Item], Outcome],
                   items: Sequence[Item]) -> Iterator[Tuple[int, Outcome]]:
    """
    Submit ``function(item)`` for every item; yield (index, result) as each finishes.

    Parameters
    ----------
    client : distributed.Client
        Where to run.
    function : callable(item)
        Importable by the workers (a module-level function, or a partial of one).
    items : sequence
        One task each.

    Yields
    ------
    (int, object)
        The item's index and its result, in the order the tasks finish.

    Raises
    ------
    Exception
        The first task's failure, re-raised here; the tasks not yet finished are cancelled.

    """
    from distributed import as_completed
    futures = [client.submit(function, item, pure=False) for item in items]
    index_of = {future.key: index for index, future in enumerate(futures)}
    try:
        for future in as_completed(futures):
            yield index_of[future.key], future.result()
    finally:
        pending = [future for future in futures if not future.done()]
        if pending:
            client.cancel(pending)


def cluster_map(function: Callable[[Item], Outcome], items: Sequence[Item], *,
                workers: Optional[int] = None, scheduler: Optional[str] = None,
                client: Optional[Any] = None,
                progress: Optional[Callable[[int, int], None]] = None) -> List[Outcome]:
    """
    Map a callable over items on Dask, one task per item.

    Parameters
    ----------
    function : callable(item)
        Importable by the workers (a module-level function, or a partial of one).
    items : sequence
        The inputs, e.g. paths on storage every worker sees.
    workers, scheduler, client
        Where to run, as for :func:`dask_client`.
    progress : callable(done, total), optional
        Called after each task finishes.

    Returns
    -------
    list
        The results, in the order of ``items``.

    Raises
    ------
    Exception
        The first task's failure (the others are cancelled).

    """
    results: List[Any] = [None] * len(items)
    if not items:
        return results
    with dask_client(workers, scheduler, client) as connected:
        for done, (index, result) in enumerate(finished_tasks(connected, function, items), 1):
            results[index] = result
            if progress is not None:
                progress(done, len(items))
    return results
