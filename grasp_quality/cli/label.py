"""
``grasp-quality label``: label a Parquet contact dataset, on every core or a Dask cluster.

Runs :func:`grasp_quality.dataset.label`; no ROS is imported.  Exit status: 0 when every
partition is labelled (also when some grasps are invalid), 2 for bad arguments, an
unreadable or unsorted input or an output holding another run, 130 when interrupted.
"""

import argparse
import sys
import time
from typing import Optional, TextIO

from . import arguments, PROG
from .measures import add_measure_arguments, measures_from_arguments
from .progress import ProgressLine
from ..core.contacts import NORMAL_DIRECTIONS
from ..core.defaults import (DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD,
                             DEFAULT_NORMAL_DIRECTION)
from ..dataset import DEFAULT_PARTITION_GRASPS, label, LabelSummary

__all__ = ['add_parser', 'run', 'LabelProgress']

DESCRIPTION = f"""\
Label every grasp of INPUT into OUTPUT, on the cores of this machine (an embedded Dask
LocalCluster of --workers processes) or on an existing Dask cluster (--scheduler).

INPUT is a Parquet file or a directory of Parquet files (taken in name order) with one row
per contact: grasp_id (integer), x y z normal_x normal_y normal_z (float32 or float64) and
optionally friction (that contact's coefficient; --friction is used where there is none).
The contacts must be sorted by grasp_id (a grasp's rows together, ids non-decreasing from
file to file); a grasp may continue from the end of one file into the next. Unsorted input
is refused, naming the file and row.

OUTPUT is a directory of Parquet files, part-NNNNNN.parquet, one per partition of at most
--partition-grasps grasps (default {DEFAULT_PARTITION_GRASPS}), one row per grasp: grasp_id,
valid, error, force_closure, quality, marginal, n_contacts, code, detail, each method's value
and the planner measures asked for. Each
file is written under a temporary name and renamed when complete; _manifest.json records
the options, the input and the plan. Running the same command again after a crash resumes:
finished partitions are skipped, and every grasp ends up in exactly one row. A run with
other options into the same OUTPUT is refused (--overwrite starts over).

Bad rows (NaN, a zero normal, a negative friction) make their grasp invalid, with its error
in the row; they do not stop the run. With --scheduler, INPUT and OUTPUT must be at the same
paths on every worker (shared storage).
"""


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``label`` command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        The command's parser (its ``handler`` default is :func:`run`).

    """
    parser = subparsers.add_parser(
        'label', help='label a Parquet contact dataset (every core, or a Dask cluster)',
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('input', metavar='INPUT', help='a Parquet file or directory of them')
    parser.add_argument('output', metavar='OUTPUT', help='the output directory')
    parser.add_argument(
        '--method', type=arguments.methods, default=(DEFAULT_METHOD,), metavar='M[,M...]',
        help="method, comma-separated methods (the first is the primary one) or 'all'; "
             'default p3')
    parser.add_argument('--friction', type=arguments.friction, default=DEFAULT_FRICTION,
                        metavar='F', help='friction of contacts without a friction column '
                                          f'(default {DEFAULT_FRICTION})')
    parser.add_argument('--cone-edges', type=arguments.cone_edges, default=DEFAULT_CONE_EDGES,
                        metavar='M', help='edges of each linearised friction cone '
                                          f'(default {DEFAULT_CONE_EDGES})')
    parser.add_argument('--normals', choices=NORMAL_DIRECTIONS, default=DEFAULT_NORMAL_DIRECTION,
                        help='direction of the normals (default outward)')
    parser.add_argument('--partition-grasps', type=arguments.positive_int,
                        default=DEFAULT_PARTITION_GRASPS, metavar='K',
                        help=f'grasps per partition (default {DEFAULT_PARTITION_GRASPS})')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--workers', type=arguments.positive_int, metavar='N',
                       help="worker processes of an embedded cluster (default: the machine's "
                            'cores)')
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='address of a running Dask scheduler, e.g. '
                            'tcp://scheduler.example:8786')
    parser.add_argument('--overwrite', action='store_true',
                        help='when OUTPUT holds a run with other options or input, start over')
    add_measure_arguments(parser, 'planner measures (columns p_force_closure, '
                          'p_force_closure_low, p_force_closure_high, expected_margin, '
                          'min_friction, task_force)')
    parser.set_defaults(handler=run)
    return parser


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes = f'{rest // 60:02d}' if hours else f'{rest // 60}'
    return f'{hours}:' * bool(hours) + f'{minutes}:{rest % 60:02d}'


class LabelProgress:
    """
    A progress bar of grasps done, rate and time left, on ``stream``.

    Written through a :class:`.progress.ProgressLine`: rewritten in place on a terminal,
    whole lines elsewhere.  The rate counts only the grasps labelled by this run, not those
    skipped.

    Parameters
    ----------
    stream : text stream
        Where to write (stderr).

    """

    WIDTH = 24

    def __init__(self, stream: TextIO) -> None:
        self._line = ProgressLine(stream)
        self._first: Optional[int] = None

    def __call__(self, done: int, total: int) -> None:
        """Take the grasps done so far (skipped ones included) and the total."""
        if self._first is None:
            self._first = done
        if not self._line.due(done, total):
            return
        elapsed = time.monotonic() - self._line.start
        rate = (done - self._first) / elapsed if elapsed > 0 else 0.0
        left = f'{_duration((total - done) / rate)} left' if rate > 0 else '--:-- left'
        share = done / total if total else 1.0
        text = (f'label: {done:,}/{total:,} grasps {share:6.1%} '
                f'{rate:,.0f} grasps/s {left}')
        if self._line.tty:
            filled = int(round(share * self.WIDTH))
            text = f'[{"#" * filled}{"." * (self.WIDTH - filled)}] {text}'
        self._line.write(text)

    def finish(self) -> None:
        """End the bar's line on a terminal."""
        self._line.finish()


def _summary_line(summary: LabelSummary) -> str:
    labelled = summary.grasps - summary.skipped_grasps
    text = (f'{summary.output}: {summary.grasps:,} grasps in {summary.partitions:,} '
            f'partitions; labelled {labelled:,} in {summary.seconds:.1f} s '
            f'({summary.valid:,} valid, {summary.force_closure:,} force closure)')
    if summary.skipped_partitions:
        text += (f'; {summary.skipped_partitions:,} partitions ({summary.skipped_grasps:,} '
                 f'grasps) were done before and skipped')
    return text


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality label``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of :func:`add_parser`.

    Returns
    -------
    int
        The exit status: 0, or 2 for an unusable input, output or option.

    """
    progress = LabelProgress(sys.stderr)
    try:
        summary = label(args.input, args.output, method=tuple(args.method),
                        friction=args.friction, cone_edges=args.cone_edges,
                        normal_direction=args.normals, partition_grasps=args.partition_grasps,
                        workers=args.workers, scheduler=args.scheduler, progress=progress,
                        overwrite=args.overwrite, **measures_from_arguments(args))
    except ValueError as error:
        progress.finish()
        print(f'{PROG} label: {error}', file=sys.stderr)
        return 2
    progress.finish()
    print(_summary_line(summary), flush=True)
    return 0
