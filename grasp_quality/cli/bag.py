"""
``grasp-quality bag``: look at, repair and create bags (rosbag2 directories, MCAP storage).

``bag info`` and ``bag recover`` read and rewrite bags through :mod:`grasp_quality.bag`;
``bag record-examples`` records the regression bag (:mod:`grasp_quality.replay.regression_bag`).
Each imports what it needs when it runs.  Exit status of ``bag info`` and ``bag recover``:
0, or 2 for a missing or unreadable bag (1 for a bag another process is still writing).
"""

import argparse
import json
import sys

from . import PROG

__all__ = ['add_parser', 'run', 'run_info', 'run_recover', 'run_record_examples']


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``bag`` command and its ``info``, ``recover``, ``record-examples``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        The ``bag`` parser; each of its subcommands sets ``handler``.

    """
    parser = subparsers.add_parser(
        'bag', help='inspect, recover or record bags (rosbag2, MCAP storage)',
        description='Inspect, recover or record bags (rosbag2 directories, MCAP storage).')
    commands = parser.add_subparsers(title='bag commands', dest='bag_command',
                                     metavar='COMMAND')
    info = commands.add_parser(
        'info', help='topics, types, message counts, time span and size of a bag',
        description='Print the topics, types, message counts, time span and size of a bag '
                    '(like ros2 bag info); a file that was never closed is scanned and '
                    'reported as such.')
    info.add_argument('bag', metavar='BAG', help='the bag directory')
    info.add_argument('--json', action='store_true', help='print the information as JSON')
    info.set_defaults(handler=run_info)

    recover = commands.add_parser(
        'recover', help='close a bag whose writer was killed',
        description='Rewrite the unfinished .mcap file(s) of a bag whose writer was killed '
                    'into closed, indexed files (the original is kept aside until the '
                    'rewrite succeeded) and write metadata.yaml; report how many messages '
                    'were kept.  A bag that was closed properly is not changed.')
    recover.add_argument('bag', metavar='DIR', help='the bag directory')
    recover.set_defaults(handler=run_recover)

    record = commands.add_parser(
        'record-examples', help='record the regression bag (examples + random grasps)',
        description='Start the node in this process, record its answers to every example '
                    'query and a few hundred random grasps into OUT, and check that OUT '
                    'replays.  Regenerates the committed regression bag with: '
                    'grasp-quality bag record-examples test/data/regression_bag --replace')
    record.add_argument('out', metavar='OUT', help='bag directory to create')
    record.add_argument('--replace', action='store_true',
                        help='replace an existing bag at OUT (once the new one replays)')
    record.set_defaults(handler=run_record_examples)

    parser.set_defaults(handler=run, bag_parser=parser)
    return parser


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality bag`` without a bag command: print its usage.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``bag_parser``, the ``bag`` command's parser.

    Returns
    -------
    int
        2, as for any missing argument.

    """
    args.bag_parser.print_help(sys.stderr)
    return 2


def run_info(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality bag info``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``bag``, ``json``.

    Returns
    -------
    int
        0, or 2 when the bag is missing or unreadable.

    """
    from ..bag import bag_info
    try:
        info = bag_info(args.bag)
    except Exception as error:  # noqa: B902 - any failure to read means "unreadable"
        print(f'{PROG} bag info: cannot read {args.bag}: {error}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(info.to_dict()), flush=True)
    else:
        print(info.to_text(), flush=True)
    return 0


def run_recover(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality bag recover``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``bag``.

    Returns
    -------
    int
        0 when the bag is closed (now or already), 1 when a running process still writes
        it, 2 when it is missing or cannot be recovered.

    """
    from ..bag import BagInUseError, recover
    name = f'{PROG} bag recover'
    try:
        report = recover(args.bag)
    except BagInUseError as error:
        print(f'{name}: {error}; stop it first', file=sys.stderr)
        return 1
    except Exception as error:  # noqa: B902 - reported; the original stays aside
        print(f'{name}: {args.bag}: {error}', file=sys.stderr)
        return 2
    print(report.to_text(), flush=True)
    return 0


def run_record_examples(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality bag record-examples``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``out``, ``replace``.

    Returns
    -------
    int
        0 when the bag was recorded and replays cleanly, 1 otherwise.

    """
    from ..replay.regression_bag import record_examples
    from ..ros.environment import keep_discovery_local
    keep_discovery_local()
    try:
        path = record_examples(args.out, replace=args.replace)
    except (OSError, RuntimeError) as error:
        print(f'{PROG} bag record-examples: {error}', file=sys.stderr)
        return 1
    print(f'wrote {path}', flush=True)
    return 0
