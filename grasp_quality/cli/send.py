"""
``grasp-quality send``: query a running node with the grasps of a contact file.

The grasps go out as one contacts cloud through the ROS client
(:class:`grasp_quality.ros.client.GraspQualityClient`) and come back as results printed
like ``evaluate`` prints them; then the node's evaluate service is called and its answer
printed.  ROS is imported only when something is sent.
"""

import argparse
import sys
from typing import Any, List, Sequence, Tuple

import numpy as np

from . import arguments, PROG
from .evaluate import heading, needs_ascii
from ..core import GraspResult
from ..core.defaults import DEFAULT_CONE_EDGES, DEFAULT_FRICTION
from ..files.cloud_grasps import cloud_grasps
from ..files.contact_file import ContactFile, ContactFileError, load_contact_file
from ..files.report import format_summary, format_table, results_document, to_json
from ..ros.interface import DEFAULT_NAMESPACE

__all__ = ['add_parser', 'run', 'SEND_TIMEOUT_S']

#: Seconds ``send`` waits for the node, by default (for the query and for the service each).
SEND_TIMEOUT_S = 5.0

DESCRIPTION = """\
Send the grasps of a contact file (the evaluate format) to a running grasp_quality node as
one PointCloud2 on <namespace>/contacts, print the results like evaluate does, then call
the node's <namespace>/evaluate service and print its answer.
"""

EPILOG = f"""\
what is sent: every spatial grasp of the file in one cloud (FLOAT64, so the node evaluates
exactly the file's numbers), with grasp_id = the grasp's position in the file; results are
printed with the file's grasp ids. Normals go out as the node's default expects them,
outward: a file with 'normals: inward' has its normals negated. Friction goes per contact
in the cloud's 'friction' field (the grasp's own 'friction:', else the file's, else
{DEFAULT_FRICTION}), so the file's friction applies exactly. cone_edges, torque_origin and
object_radius cannot travel in the cloud: the node's parameters apply (a warning says so
when the file sets other values). Planar (2-D) grasps are skipped with a message, as are
grasps a cloud cannot carry (no contacts, contacts of mixed dimensions); invalid values
(NaN, zero normals, negative friction) are sent as they are and the node reports them.

output: the heading, table and summary of evaluate (or with --json its document, one
line), then the service's success flag and JSON message (with --json a second line:
{{"service": ..., "success": ..., "message": {{...}}}}). When nothing can be sent, nothing
is sent and the service is not called.

exit status: 0 when the node answered (even if grasps are invalid or not force closure),
1 when no node answered within the timeout or the node rejected the whole query, 2 for an
unreadable or malformed file or bad arguments.
"""


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``send`` command.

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
        'send', help='send a contact file to a running grasp_quality node',
        description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('file', metavar='FILE', help='contact file (YAML or JSON)')
    parser.add_argument('--json', action='store_true',
                        help='print the results document and the service answer as JSON, '
                             'one line each')
    parser.add_argument(
        '--timeout', type=arguments.positive_seconds, default=SEND_TIMEOUT_S, metavar='S',
        help=f'seconds to wait for the node, for the query and for the service each '
             f'(default {SEND_TIMEOUT_S:g})')
    parser.add_argument('--namespace', default=DEFAULT_NAMESPACE, metavar='NS',
                        help="the node's namespace: topics NS/contacts, NS/result, service "
                             f'NS/evaluate (default {DEFAULT_NAMESPACE})')
    parser.set_defaults(handler=run)
    return parser


def _file_settings(contact_file: ContactFile) -> List[Tuple[str, str, str]]:
    """List (parameter, file value, node parameter name) that the cloud cannot carry."""
    differ = []
    if contact_file.cone_edges != DEFAULT_CONE_EDGES:
        differ.append(('cone_edges', str(contact_file.cone_edges), 'cone_edges'))
    if contact_file.torque_origin is not None and np.any(contact_file.torque_origin != 0):
        differ.append(('torque_origin', str(contact_file.torque_origin.tolist()),
                       'torque_origin'))
    if contact_file.object_radius is not None:
        differ.append(('object_radius', f'{contact_file.object_radius:g}', 'object_radius'))
    return differ


def _document_settings(results: Sequence[Tuple[object, GraspResult]],
                       client: Any) -> Tuple[int, Tuple[str, ...]]:
    """Return (cone_edges, methods) the node used, from its results (or its parameters)."""
    valid = [r for _, r in results if r.valid]
    methods: Tuple[str, ...] = ()
    if results:
        primary = results[0][1].method
        methods = (primary,)
        if primary != 'epsilon' and any(r.epsilon is not None for r in valid):
            methods += ('epsilon',)
    edges = [r.cone_edges for r in valid if r.cone_edges > 0]
    if edges:
        return int(edges[0]), methods
    try:  # every grasp invalid: ask the node
        value = client.get_parameters(['cone_edges'], timeout=1.0).get('cone_edges')
        return int(value), methods
    except Exception:  # noqa: B902 - only a label in the output; the default is fine
        return DEFAULT_CONE_EDGES, methods


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality send``: query a running node with a contact file.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``file``, ``json``, ``timeout`` (seconds), ``namespace``.

    Returns
    -------
    int
        0 when the node answered, 1 when it did not (or rejected the whole query), 2 for
        an unreadable or malformed file.

    """
    name = f'{PROG} send'
    try:
        contact_file = load_contact_file(args.file)
    except ContactFileError as error:
        print(f'{name}: {error}', file=sys.stderr)
        return 2

    positions, points, normals, friction, skipped = cloud_grasps(contact_file)
    for position, problem in skipped:
        print(f'{name}: {contact_file.path}: grasp {contact_file.grasps[position].id!r} '
              f'{problem}', file=sys.stderr)

    ascii_only = needs_ascii(sys.stdout)
    if not positions:
        print(f'{name}: {contact_file.path}: no grasp can be sent over ROS; nothing sent',
              file=sys.stderr)
        if args.json:
            print(to_json(results_document([], contact_file.friction, contact_file.cone_edges,
                                           contact_file.normals, [])), flush=True)
        else:
            print(f'{contact_file.path}: nothing sent ({len(contact_file.grasps)} grasps '
                  'skipped)', flush=True)
        return 0

    from ..ros.client import ClientTimeoutError, GraspQualityClient, QueryError
    with GraspQualityClient(namespace=args.namespace, timeout=args.timeout) as client:
        differ = _file_settings(contact_file)
        if differ:
            node_values = {}
            try:
                if client.wait_for_node(args.timeout):
                    node_values = client.get_parameters([n for _, _, n in differ],
                                                        timeout=min(args.timeout, 2.0))
            except ClientTimeoutError:
                pass
            for key, value, parameter in differ:
                used = node_values.get(parameter)
                now = f' ({used})' if used is not None else ''
                print(f'{name}: warning: {contact_file.path} sets {key} {value}, which a '
                      f"contacts cloud cannot carry: the node's parameter {parameter}{now} "
                      f'applies (start it with --ros-args -p {parameter}:=... to match)',
                      file=sys.stderr)
        try:
            pairs = list(zip(positions, client.evaluate_batch(
                points, normals, friction=friction, grasp_ids=positions, timeout=args.timeout)))
        except ClientTimeoutError as error:
            print(f'{name}: {error}', file=sys.stderr)
            return 1
        except QueryError as error:
            print(f'{name}: the node rejected the query: {error}', file=sys.stderr)
            return 1
        results = [(contact_file.grasps[position].id, result) for position, result in pairs]
        cone_edges, methods = _document_settings(results, client)
        if args.json:
            print(to_json(results_document(results, contact_file.friction, cone_edges,
                                           contact_file.normals, methods)), flush=True)
        else:
            print(heading(contact_file, contact_file.friction, cone_edges, methods)
                  + f' (node {client.namespace})')
            print(format_table(results, ascii_only=ascii_only))
            print(format_summary(results), flush=True)

        try:
            success, answer = client.trigger(timeout=args.timeout)
        except ClientTimeoutError as error:
            print(f'{name}: {error}', file=sys.stderr)
            return 1
        stamp = answer.get('stamp') if isinstance(answer.get('stamp'), dict) else {}
        if client.last_stamp is not None and (stamp.get('sec'), stamp.get('nanosec')) != (
                client.last_stamp):
            print(f'{name}: warning: {client.evaluate_service} answered about another query '
                  f'(stamp {stamp}), sent by someone else after this one', file=sys.stderr)
        if args.json:
            print(to_json({'service': client.evaluate_service, 'success': success,
                           'message': answer}), flush=True)
        else:
            print(f'{client.evaluate_service}: success {str(success).lower()}')
            print(f'message: {to_json(answer)}', flush=True)
    return 0
