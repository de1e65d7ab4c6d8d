"""
``grasp-quality replay``: re-evaluate recorded bags and compare with what they recorded.

Without ``--publish`` the queries of one bag are evaluated in this process through the
query path (:mod:`grasp_quality.replay.offline`); with it they are played into a running
node (:mod:`grasp_quality.replay.live`).  Several bags, a directory of bags, ``--workers``
or ``--scheduler`` replay each bag as one Dask task (:mod:`grasp_quality.replay.fleet`) and
print a table, one row per bag.

Exit status of one bag: 0 when every result matches; 1 on any mismatch (a value that
differs, a message that cannot be read, a query without a result, a result without a query,
a truncated bag, a foreign type on the node's topics; also when no node answers
``--publish``); 2 when nothing of the bag can be read; 3 when the bag holds no grasp_quality
query to compare (the report names the topics it found).  Of a fleet: the worst bag's, in
the order 2, 1, 3, 0.
"""

import argparse
import json
import os
import sys

from . import arguments, PROG

__all__ = ['add_parser', 'run']


DESCRIPTION = """\
Re-evaluate every query recorded in BAG (a bag the node wrote with its record_bag
parameter) with the settings recorded for its result, and compare the verdicts exactly and
the qualities with relative tolerance RTOL (inf equals inf, nan equals nan, an empty value
an empty value). Prints queries, grasps, matches and each mismatch (query index, grasp id,
field, recorded value, value now). With --publish the recorded queries are instead played
into a running node, at the recorded pace or RATE times faster, and its answers compared;
that node evaluates with its own parameters (the report notes when they differ from those
recorded), so start it with the recorded ones, and in the same ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE as this command (both follow the environment).

Whatever cannot be compared is a mismatch too, naming the query (index and stamp), the
grasp and what was wrong: a recorded message that cannot be read, a value the result
reader does not accept, a query without a result, a result without a query, a foreign type
on the node's topics, a bag file that was never closed (what it holds is read from a
recovered copy; BAG itself is not changed). An answer the node gave as "interrupted: ..."
(it was stopping) is listed as not compared, and is not a mismatch.

A fleet: several BAGs, or a directory holding bag directories (a directory with a
metadata.yaml or .mcap files, at any depth), are replayed offline, one Dask task per bag, on
an embedded cluster of --workers processes on 127.0.0.1 (default: the machine's cores) or on
a running cluster (--scheduler; its workers must see the same paths). One bag with
--workers or --scheduler runs there too; one bag without them runs in this process. The
table has a row per bag (bag, queries, grasps, mismatches, status), a total row, then the
mismatches or the error of each bag that did not match.

Exit status: 0 when everything matches; 1 on any mismatch (or when no node answers
--publish); 2 when nothing of BAG can be read; 3 when BAG holds no grasp_quality query to
compare (e.g. only other nodes' topics; the report names the topics it found). For a fleet,
each bag has its status and the command exits with the worst: 2, then 1, then 3, then 0.
"""


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``replay`` command.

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
        'replay', help='re-evaluate a recorded bag and compare with the recorded results',
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', metavar='BAG', nargs='+',
                        help='a bag directory, or a directory of bag directories')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--rtol', type=arguments.non_negative_float, default=1e-9, metavar='X',
                        help='relative tolerance of the qualities (default 1e-9)')
    parser.add_argument('--publish', action='store_true',
                        help='play the queries into a running node instead')
    parser.add_argument('--rate', type=arguments.non_negative_float, default=1.0, metavar='R',
                        help='with --publish: R times the recorded pace (default 1; 0 = '
                             'as fast as possible)')
    parser.add_argument('--timeout', type=arguments.positive_float, default=10.0, metavar='S',
                        help='with --publish: seconds to wait for the node and for its last '
                             'answer (default 10)')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--workers', type=arguments.positive_int, metavar='N',
                       help='replay the bags on an embedded Dask cluster of N processes '
                            "(default for several bags: the machine's cores)")
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='replay the bags on a running Dask scheduler, e.g. '
                            'tcp://scheduler.example:8786')
    parser.set_defaults(handler=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality replay``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``bag`` (a list), ``json``, ``rtol``, ``publish``, ``rate``,
        ``timeout``, ``workers``, ``scheduler``.

    Returns
    -------
    int
        0 when every result matches, 1 on a mismatch or an absent node, 2 for an
        unreadable bag, 3 for a bag without a query (module documentation); for a fleet,
        the worst bag's.

    """
    name = f'{PROG} replay'
    from ..replay.fleet import is_bag_directory, replay_bags
    fleet = (len(args.bag) > 1 or args.workers is not None or args.scheduler is not None
             or (os.path.isdir(args.bag[0]) and not is_bag_directory(args.bag[0])))
    if fleet and args.publish:
        print(f'{name}: --publish plays one bag into a node; several bags, a directory of '
              'bags, --workers and --scheduler replay offline', file=sys.stderr)
        return 2
    if fleet:
        report = replay_bags(args.bag, rtol=args.rtol, workers=args.workers,
                             scheduler=args.scheduler)
        if args.json:
            print(json.dumps(report.to_dict(), allow_nan=False), flush=True)
        else:
            print(report.to_text(), flush=True)
        return report.status
    bag = args.bag[0]
    from ..replay import (NodeNotAnsweringError, replay_bag, replay_bag_publish,
                          UnreadableBagError)
    try:
        if args.publish:
            report = replay_bag_publish(bag, rate=args.rate, timeout=args.timeout,
                                        rtol=args.rtol)
        else:
            report = replay_bag(bag, rtol=args.rtol)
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
    if report.compared_nothing:
        return 3
    return 0 if report.ok else 1
