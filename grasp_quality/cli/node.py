"""``grasp-quality node``: run the grasp_quality ROS 2 node in this process."""

import argparse

from . import PROG

__all__ = ['add_parser', 'run']

DESCRIPTION = """\
Run the grasp_quality ROS 2 node (the same as the grasp_quality_node command) until Ctrl-C
or SIGTERM. Everything after --ros-args goes to ROS, e.g.

  grasp-quality node --ros-args -p method:=p4 -p friction_coefficient:=0.8
  grasp-quality node --ros-args --params-file config/grasp_quality.yaml
  grasp-quality node --ros-args -r __ns:=/left_hand

Topics: ~/contacts (PointCloud2 in), ~/result (PointCloud2 out, one point per grasp),
~/statuses (DiagnosticArray text, while subscribed), ~/markers, ~/parameters, /diagnostics;
service ~/evaluate (std_srvs/Trigger). Discovery follows ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE (set it to LOCALHOST to stay on this machine).
"""


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``node`` command.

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
        'node', help='run the grasp_quality ROS 2 node', description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    # REMAINDER on the option itself: argparse would refuse '-p', '--params-file', ... as
    # unknown options of this command otherwise.
    parser.add_argument(
        '--ros-args', dest='ros_args', nargs=argparse.REMAINDER, metavar='ROS_ARG',
        help='ROS arguments: -p NAME:=VALUE, --params-file FILE, -r FROM:=TO, '
             '--log-level LEVEL, ...')
    parser.set_defaults(handler=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality node``: :func:`grasp_quality.ros.node_main.main` with the ROS arguments.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``ros_args`` (list of str after ``--ros-args``, or None).

    Returns
    -------
    int
        The node's exit status (0 on a clean shutdown).

    """
    from ..ros.node_main import main as node_main
    argv = [f'{PROG} node']
    if args.ros_args is not None:
        argv += ['--ros-args', *args.ros_args]
    status = node_main(argv)
    return 0 if status is None else int(status)
