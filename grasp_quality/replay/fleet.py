"""
Replay a fleet's bags: one Dask task per bag, a table of what each one gave.

``grasp-quality replay BAG [BAG ...]`` with several bags, a directory of bags, ``--workers``
or ``--scheduler`` replays each bag offline (:func:`grasp_quality.replay.replay_bag`) as one
task of :func:`grasp_quality.dataset.cluster_map`: on an embedded ``LocalCluster`` of
``--workers`` processes on 127.0.0.1 (default: the machine's cores) or on a running Dask
cluster, whose workers must see the same paths (shared storage).

Each bag keeps replay's exit status (:data:`STATUS_OK` 0: every result matches;
:data:`STATUS_MISMATCH` 1: a mismatch; :data:`STATUS_UNREADABLE` 2: nothing of it can be
read; :data:`STATUS_NO_QUERIES` 3: no query to compare), and the fleet's is the worst of
them, in the order 0 < 3 < 1 < 2: a bag that cannot be read at all hides less than it
fails, and a mismatch outweighs a bag with nothing to compare.
"""

from dataclasses import dataclass, field
from functools import partial
import os
from typing import Any, Callable, Dict, List, Optional, Sequence

from .compare import check_rtol, DEFAULT_RTOL, ReplayReport
from .offline import replay_bag
from .recorded import UnreadableBagError
from ..dataset import cluster_map

__all__ = ['BagReplay', 'FleetReport', 'STATUS_MISMATCH', 'STATUS_NO_QUERIES', 'STATUS_OK',
           'STATUS_UNREADABLE', 'find_bags', 'is_bag_directory', 'replay_bags',
           'replay_one_bag', 'worst_status']

STATUS_OK = 0
STATUS_MISMATCH = 1
STATUS_UNREADABLE = 2
STATUS_NO_QUERIES = 3
_SEVERITY = {STATUS_OK: 0, STATUS_NO_QUERIES: 1, STATUS_MISMATCH: 2, STATUS_UNREADABLE: 3}
_STATUS_WORDS = {STATUS_OK: 'ok', STATUS_MISMATCH: 'MISMATCH', STATUS_UNREADABLE: 'UNREADABLE',
                 STATUS_NO_QUERIES: 'NO QUERIES'}


def worst_status(statuses: Sequence[int]) -> int:
    """Return the worst of replay exit statuses (module documentation); 0 for none."""
    return max(statuses, key=_SEVERITY.__getitem__, default=STATUS_OK)


def is_bag_directory(path: str) -> bool:
    """Tell whether ``path`` is a bag directory: it holds a metadata.yaml or .mcap files."""
    try:
        names = os.listdir(path)
    except OSError:
        return False
    return any(name == 'metadata.yaml' or name.endswith('.mcap') for name in names)


def find_bags(paths: Sequence[Any]) -> List[str]:
    """
    Expand the command line's paths into bags.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        Bag directories, directories holding bag directories (at any depth), or anything
        else (kept as it is: replaying it reports it unreadable).

    Returns
    -------
    list of str
        A bag directory is itself; any other directory gives every bag directory below it
        (a bag's own subdirectories are not searched), sorted, or itself when it holds
        none (then it is reported unreadable); each path once, in order.

    """
    found: List[str] = []
    for path in map(os.fspath, paths):
        if is_bag_directory(path) or not os.path.isdir(path):
            found.append(path)
            continue
        below = []
        for root, directories, _ in os.walk(path):
            directories.sort()
            for name in list(directories):
                candidate = os.path.join(root, name)
                if is_bag_directory(candidate):
                    below.append(candidate)
                    directories.remove(name)
        found.extend(sorted(below) or [path])
    return list(dict.fromkeys(found))


@dataclass
class BagReplay:
    """
    What replaying one bag gave.

    Attributes
    ----------
    bag : str
        The bag directory.
    status : int
        Its exit status (module documentation).
    report : ReplayReport or None
        The replay's report; None when the bag could not be read.
    error : str
        Why it could not be read, else ''.

    """

    bag: str
    status: int
    report: Optional[ReplayReport] = None
    error: str = ''

    def to_dict(self) -> Dict[str, Any]:
        """Return the bag's outcome as strict-JSON data (``--json``)."""
        return {'bag': self.bag, 'status': self.status, 'error': self.error,
                'report': None if self.report is None else self.report.to_dict()}


def replay_one_bag(path: str, rtol: float = DEFAULT_RTOL) -> BagReplay:
    """
    Replay one bag offline; never raise for a bag that cannot be read.

    Parameters
    ----------
    path : str
        The bag directory.
    rtol : float
        Relative tolerance of the qualities.

    Returns
    -------
    BagReplay
        The report and the bag's exit status.

    """
    try:
        report = replay_bag(path, rtol=rtol)
    except UnreadableBagError as error:
        return BagReplay(path, STATUS_UNREADABLE, None, str(error))
    if report.compared_nothing:
        status = STATUS_NO_QUERIES
    else:
        status = STATUS_OK if report.ok else STATUS_MISMATCH
    return BagReplay(path, status, report)


@dataclass
class FleetReport:
    """
    The outcome of a fleet replay: one :class:`BagReplay` per bag, in the order given.

    Attributes
    ----------
    bags : list of BagReplay
    rtol : float
        Relative tolerance of the qualities.

    """

    bags: List[BagReplay] = field(default_factory=list)
    rtol: float = DEFAULT_RTOL

    @property
    def status(self) -> int:
        """Return the fleet's exit status: the worst bag's (module documentation)."""
        return worst_status([bag.status for bag in self.bags])

    def to_dict(self) -> Dict[str, Any]:
        """Return the fleet's report as strict-JSON data (``--json``)."""
        return {'status': self.status, 'rtol': self.rtol,
                'bags': [bag.to_dict() for bag in self.bags]}

    def to_text(self, limit: int = 10) -> str:
        """
        Render the table of bags, then each failed bag's mismatches or error.

        Parameters
        ----------
        limit : int
            Mismatches listed at most per bag (the counts are always complete).

        Returns
        -------
        str
            ``bag  queries  grasps  mismatches  status``, one row per bag, a total row,
            then details; no trailing newline.

        """
        width = max([len('bag')] + [len(bag.bag) for bag in self.bags])
        lines = [f"{'bag':<{width}}  {'queries':>7}  {'grasps':>7}  {'mismatches':>10}  status"]
        totals = [0, 0, 0]
        for bag in self.bags:
            report = bag.report
            if report is None:
                cells = ['-', '-', '-']
            else:
                counts = [report.queries, report.grasps, len(report.mismatches)]
                totals = [a + b for a, b in zip(totals, counts)]
                cells = [str(count) for count in counts]
            lines.append(f'{bag.bag:<{width}}  {cells[0]:>7}  {cells[1]:>7}  {cells[2]:>10}  '
                         f'{_STATUS_WORDS[bag.status]}')
        lines.append(f"{f'total ({len(self.bags)} bags)':<{width}}  {totals[0]:>7}  "
                     f'{totals[1]:>7}  {totals[2]:>10}  {_STATUS_WORDS[self.status]}')
        for bag in self.bags:
            if bag.status == STATUS_UNREADABLE:
                lines.append(f'{bag.bag}: {bag.error}')
            elif bag.status != STATUS_OK:
                lines.append(bag.report.to_text(limit=limit))
        return '\n'.join(lines)


def replay_bags(paths: Sequence[Any], rtol: float = DEFAULT_RTOL, *,
                workers: Optional[int] = None, scheduler: Optional[str] = None,
                client: Optional[Any] = None,
                progress: Optional[Callable[[int, int], None]] = None) -> FleetReport:
    """
    Replay every bag offline, one Dask task per bag (module documentation).

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        As for :func:`find_bags`.
    rtol : float
        Relative tolerance of the qualities.
    workers, scheduler, client
        Where the tasks run, as for :func:`grasp_quality.dataset.cluster_map` (an
        embedded LocalCluster of ``workers`` processes on 127.0.0.1, default the machine's
        cores; a running scheduler; a ``distributed.Client``).
    progress : callable(done, total), optional
        Called as each bag is done.

    Returns
    -------
    FleetReport
        One :class:`BagReplay` per bag, in the order of :func:`find_bags`.

    Raises
    ------
    ValueError
        ``rtol`` is negative or not finite, or ``paths`` is empty.

    """
    rtol = check_rtol(rtol)
    bags = find_bags(paths)
    if not bags:
        raise ValueError('no bag given')
    outcomes = cluster_map(partial(replay_one_bag, rtol=rtol), bags, workers=workers,
                           scheduler=scheduler, client=client, progress=progress)
    return FleetReport(outcomes, rtol)
