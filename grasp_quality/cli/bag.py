"""
The ``grasp-quality replay`` and ``grasp-quality bag`` subcommands.

``replay BAG`` re-evaluates a recorded bag (:mod:`grasp_quality.replay.replay`); ``bag info``,
``bag recover`` and ``bag record-examples`` look at, repair and create bags
(:mod:`grasp_quality.bag.recording`, :mod:`grasp_quality.replay.regression_bag`).  The modules that
need ROS are imported only when a subcommand runs.

Exit status of ``replay``: 0 when every result matches, 1 on any mismatch (or when no node
answers ``--publish``), 2 when the bag cannot be read.  ``bag info`` and ``bag recover``:
0, or 2 for a missing or unreadable bag (1 for a bag another process is still writing).
"""

import argparse
import json
import sys

from ..ros.environment import keep_discovery_local

__all__ = ['add_replay_parser', 'run_replay', 'add_bag_parser', 'run_bag_info',
           'run_bag_recover', 'run_bag_record_examples']

PROG = 'grasp-quality'


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not value > 0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text}')
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not value >= 0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f'must be a finite number >= 0, got {text}')
    return value


# --------------------------------------------------------------------------- replay

_REPLAY_DESCRIPTION = """\
Re-evaluate every query recorded in BAG (a bag the node wrote with its record_bag
parameter) with the settings recorded for its result, and compare the verdicts exactly and
the qualities with relative tolerance RTOL (inf equals inf, nan equals nan, an empty value
an empty value). Prints queries, grasps, matches and each mismatch (query index, grasp id,
field, recorded value, value now). With --publish the recorded queries are instead played
into a running node, at the recorded pace or RATE times faster, and its answers compared;
that node evaluates with its own parameters (the report notes when they differ from those
recorded), so start it with the recorded ones.

Exit status: 0 when everything matches, 1 on any mismatch, 2 when BAG cannot be read.
"""


def add_replay_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``replay`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser (its ``handler`` default is :func:`run_replay`).

    """
    parser = subparsers.add_parser(
        'replay', help='re-evaluate a recorded bag and compare with the recorded results',
        description=_REPLAY_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', metavar='BAG', help='the bag directory')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--rtol', type=_non_negative_float, default=1e-9, metavar='X',
                        help='relative tolerance of the qualities (default 1e-9)')
    parser.add_argument('--publish', action='store_true',
                        help='play the queries into a running node instead')
    parser.add_argument('--rate', type=_non_negative_float, default=1.0, metavar='R',
                        help='with --publish: R times the recorded pace (default 1; 0 = '
                             'as fast as possible)')
    parser.add_argument('--timeout', type=_positive_float, default=10.0, metavar='S',
                        help='with --publish: seconds to wait for the node and for its last '
                             'answer (default 10)')
    parser.set_defaults(handler=run_replay)
    return parser


def run_replay(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality replay``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``bag``, ``json``, ``rtol``, ``publish``, ``rate``, ``timeout``.

    Returns
    -------
    int
        0 when every result matches, 1 on a mismatch or an absent node, 2 for an
        unreadable bag.

    """
    name = f'{PROG} replay'
    if args.publish:
        keep_discovery_local()
    from ..replay.replay import (NodeNotAnsweringError, replay_bag, replay_bag_publish,
                                 UnreadableBagError)
    try:
        if args.publish:
            report = replay_bag_publish(args.bag, rate=args.rate, timeout=args.timeout,
                                        rtol=args.rtol)
        else:
            report = replay_bag(args.bag, rtol=args.rtol)
    except UnreadableBagError as error:
        print(f'{name}: {error}', file=sys.stderr)
        return 2
    except NodeNotAnsweringError as error:
        print(f'{name}: {error}', file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(report.to_dict(), allow_nan=False), flush=True)
    else:
        print(report.to_text(), flush=True)
    return 0 if report.ok else 1


# --------------------------------------------------------------------------- bag

def add_bag_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``bag`` subcommand and its ``info``, ``recover``, ``record-examples``.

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
    info.set_defaults(handler=run_bag_info)

    recover = commands.add_parser(
        'recover', help='close a bag whose writer was killed',
        description='Rewrite the unfinished .mcap file(s) of a bag whose writer was killed '
                    'into closed, indexed files (the original is kept aside until the '
                    'rewrite succeeded) and write metadata.yaml; report how many messages '
                    'were kept.  A bag that was closed properly is not changed.')
    recover.add_argument('bag', metavar='DIR', help='the bag directory')
    recover.set_defaults(handler=run_bag_recover)

    record = commands.add_parser(
        'record-examples', help='record the regression bag (examples + random grasps)',
        description='Start the node in this process, record its answers to every example '
                    'query and a few hundred random grasps into OUT, and check that OUT '
                    'replays.  Regenerates the committed regression bag with: '
                    'grasp-quality bag record-examples test/data/regression_bag --replace')
    record.add_argument('out', metavar='OUT', help='bag directory to create')
    record.add_argument('--replace', action='store_true',
                        help='replace an existing bag at OUT (once the new one replays)')
    record.set_defaults(handler=run_bag_record_examples)

    parser.set_defaults(handler=lambda args: _bag_usage(parser))
    return parser


def _bag_usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def run_bag_info(args: argparse.Namespace) -> int:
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
    from ..bag.recording import bag_info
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


def run_bag_recover(args: argparse.Namespace) -> int:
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
    from ..bag.recording import BagInUseError, recover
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


def run_bag_record_examples(args: argparse.Namespace) -> int:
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
    keep_discovery_local()
    from ..replay.regression_bag import record_examples
    try:
        path = record_examples(args.out, replace=args.replace)
    except (OSError, RuntimeError) as error:
        print(f'{PROG} bag record-examples: {error}', file=sys.stderr)
        return 1
    print(f'wrote {path}', flush=True)
    return 0
