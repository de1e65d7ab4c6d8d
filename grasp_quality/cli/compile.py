"""
``grasp-quality compile``: compile every kernel the node can reach into numba's cache.

numba compiles each kernel on its first call and caches it beside the sources; a process that
finds it there loads it in milliseconds.  This command evaluates the node's warm-up queries
with every primary method, epsilon and every planner measure, and with frictionless contacts
(:func:`grasp_quality.ros.warm_up.every_kernel_settings`), printing one line per setting and
its time.  ``make install`` runs it, so that neither a node's start nor a parameter changed at
run time waits for the compiler.  Cache files older than a core module are deleted first
(:mod:`grasp_quality.files.kernel_cache`).  It needs rclpy (the queries are message bytes).
"""

import argparse
import sys
import time

__all__ = ['add_parser', 'drop_and_report_stale_caches', 'run']


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``compile`` command.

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
        'compile', help="compile the node's kernels into numba's cache",
        description=__doc__.split('\n\n', 1)[1].strip())
    parser.set_defaults(handler=run)
    return parser


def drop_and_report_stale_caches() -> None:
    """Drop stale kernel caches (:mod:`grasp_quality.files.kernel_cache`), saying so."""
    from ..files.kernel_cache import drop_stale_caches
    dropped = drop_stale_caches()
    if dropped:
        print(f'deleted {dropped} numba cache files older than the core sources: the kernels '
              'compile first', file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality compile``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (none).

    Returns
    -------
    int
        0.

    """
    from ..ros.warm_up import every_kernel_settings, warm_up
    drop_and_report_stale_caches()
    print("compiling the kernels into numba's cache (a minute or two the first time, "
          'then a second)', flush=True)
    started = time.monotonic()
    for settings in every_kernel_settings():
        start = time.monotonic()
        print(f"  {', '.join(settings.methods)} with every planner measure, friction "
              f'{settings.friction:g} ...', end='', flush=True)
        warm_up(settings)
        print(f' {time.monotonic() - start:.1f} s', flush=True)
    print(f'done in {time.monotonic() - started:.1f} s')
    return 0
