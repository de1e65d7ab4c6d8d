"""
``grasp-quality bench``: the benchmarks, on one thread.

``bench`` (or ``bench engine``) measures the batched engine against the scipy reference
and, with ``--node``, the ROS node (:mod:`grasp_quality.bench.engine`); ``bench paper``
reruns the paper's experiments (:mod:`grasp_quality.bench.paper`).  Benchmarks are not
tests: nothing here judges a time, the report states each figure beside its target.
"""

import argparse
import os
from pathlib import Path
import sys

__all__ = ['add_parser', 'run']


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``bench`` command.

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
        'bench', help='benchmarks: the batched engine (default) or the paper experiments',
        description='engine: the batched engine against the scipy reference, and with '
                    '--node the ROS node;\n'
                    "paper: the paper's Fig. 2, Fig. 3, Table I and Fig. 5;\n"
                    'robustness: the planner measures on the Fig. 3 and Table I '
                    'grasps.',
        formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument('suite', nargs='?', choices=('engine', 'paper', 'robustness'),
                        default='engine', help='what to measure (default: engine)')
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory (default: bench-out/ for engine, '
                             'docs/results/ for paper and robustness)')
    parser.add_argument('--quick', action='store_true',
                        help='small batches: a smoke run, not figures to report')
    parser.add_argument('--node', action='store_true',
                        help='also measure the ROS node (starts it in subprocesses)')
    parser.add_argument('--seed', type=int, default=2008, help='seed of the random grasps')
    parser.add_argument('--label', action='store_true',
                        help='also measure grasp-quality label on 1 and 2 workers (5,000,000 '
                             'grasps; figures label_scaling, label_overhead)')
    parser.set_defaults(handler=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality bench``, re-executing once with every thread count pinned to 1.

    The thread variables only take effect before numpy and its BLAS load, hence the
    re-execution (:func:`grasp_quality.bench.engine.pin_threads`).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``suite``, ``out``, ``quick``, ``node``, ``seed``, ``label``.

    Returns
    -------
    int
        0 once the report is written.

    """
    from ..bench import engine
    if engine.pin_threads():
        os.execv(sys.executable, [sys.executable, '-m', 'grasp_quality.cli'] + sys.argv[1:])
    from .compile import drop_and_report_stale_caches
    drop_and_report_stale_caches()     # measure the sources as they are
    if args.suite == 'paper':
        from ..bench import paper
        out = args.out or Path('docs/results')
        paper.run(out, quick=args.quick)
        print(f"wrote {out / 'paper.md'} and its figures")
        return 0
    if args.suite == 'robustness':
        from ..bench import robustness
        out = args.out or Path('docs/results')
        robustness.run(out, quick=args.quick, seed=args.seed)
        print(f"wrote {out / 'robustness.md'} and its figures")
        return 0
    out = args.out or Path('bench-out')
    report = engine.run(out, quick=args.quick, node=args.node, seed=args.seed,
                        label=args.label)
    print((out / 'bench.md').read_text())
    print(f"wrote {out / 'bench.json'}, {out / 'bench.md'} and "
          f"{', '.join(report['plots']) or 'no plots (matplotlib missing)'} "
          f"in {report['seconds']:.0f} s")
    return 0
