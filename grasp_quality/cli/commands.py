"""
The ``grasp-quality`` command line.

Each subcommand is a pair of functions: ``add_<name>_parser(subparsers)``, which declares
its arguments and sets ``handler``, and the handler ``run_<name>(args) -> int``.
``evaluate`` (the core, no ROS), ``node`` (run the ROS 2 node) and ``send`` (query a running
node) live here, ``demo`` in :mod:`grasp_quality.cli.demo`; later subcommands (``replay``,
``bag``, ``bench``) register the same way, from their own modules, in :data:`SUBCOMMANDS`.
ROS modules are imported only by the subcommands that need them.

Exit status: 0 on success (also when some grasps are invalid), 2 for bad arguments or an
unreadable / malformed contact file, 1 when a node does not answer (``send``), 130 when
interrupted.
"""

import argparse
import math
import os
import sys
import threading
import time
from typing import Any, Callable, List, Optional, Sequence, TextIO, Tuple

import numpy as np

from .bag import add_bag_parser, add_replay_parser
from .demo import add_demo_parser
from ..bench.engine import add_parser as add_bench_parser
from ..core import GraspResult, METHODS, resolve_methods
from ..files.contact_file import (ContactFile, ContactFileError, DEFAULT_CONE_EDGES,
                                  DEFAULT_FRICTION, evaluate_contact_file, GraspSpec,
                                  load_contact_file)
from ..files.report import format_summary, format_table, results_document, to_json

__all__ = ['build_parser', 'main', 'add_evaluate_parser', 'run_evaluate', 'add_node_parser',
           'run_node', 'add_send_parser', 'run_send', 'SUBCOMMANDS']

PROG = 'grasp-quality'

#: Seconds an evaluation runs before progress is shown on stderr.
PROGRESS_DELAY_S = 1.5
#: Seconds between progress updates on a terminal, and between progress lines otherwise.
PROGRESS_INTERVAL_TTY_S = 0.1
PROGRESS_INTERVAL_LOG_S = 5.0


# --------------------------------------------------------------------------- arguments

def _methods_argument(text: str) -> Tuple[str, ...]:
    try:
        return resolve_methods(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _friction_argument(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f'must be a finite number >= 0, got {text!r}')
    return value


def _cone_edges_argument(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
    if value < 3:
        raise argparse.ArgumentTypeError(f'must be at least 3, got {value}')
    return value


_EVALUATE_DESCRIPTION = """\
Decide whether the grasps of contact files are force closure and compute their qualities.

FILE is YAML or JSON (by extension: .json is JSON):

  friction: 0.5            # optional (default 0.5)
  cone_edges: 12           # optional (default 12)
  normals: outward         # or inward; optional (default outward)
  torque_origin: [0, 0, 0] # optional
  object_radius: 0         # optional; 0 or absent = largest contact distance
  grasps:                  # or a single grasp as top-level 'contacts:'
    - id: 0                # optional; defaults to the position in the list
      friction: 0.8        # optional per-grasp override
      contacts:
        - {point: [2, 0, 0], normal: [1, 0, 0]}
"""

_EVALUATE_EPILOG = f"""\
methods: {', '.join(METHODS)} (Q_P3 of Alg. 1, Q_P4 of Alg. 2, the exact LP margin t*,
Liu's ray shooting z*, Ferrari-Canny epsilon).

friction: --friction overrides everything; otherwise a grasp's own 'friction:' overrides
the file's 'friction:', which overrides the default {DEFAULT_FRICTION}. --cone-edges
overrides the file's 'cone_edges:' (default {DEFAULT_CONE_EDGES}).

output: a table per file, headed by the file name and parameters; with --json one strict
JSON document per file, one per line, in the order of the files (non-finite values, such
as q_p3 of a grasp that is not force closure, an infeasible t* or an unbounded z*, are
null). Progress goes to stderr when an evaluation takes more than {PROGRESS_DELAY_S:g} s.

All files are read before any is evaluated: if one is unreadable or malformed, the
problems are printed on stderr and nothing is evaluated.

exit status: 0 when the files were read (even if some grasps are invalid), 2 for an
unreadable or malformed file (the message names the problem and its location) or bad
arguments.
"""


def add_evaluate_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``evaluate`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser (its ``handler`` default is :func:`run_evaluate`).

    """
    parser = subparsers.add_parser(
        'evaluate', help='evaluate the grasps of contact files (YAML or JSON)',
        description=_EVALUATE_DESCRIPTION, epilog=_EVALUATE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('files', nargs='+', metavar='FILE', help='contact file (YAML or JSON)')
    parser.add_argument(
        '--method', type=_methods_argument, default=('p3',), metavar='M[,M...]',
        help="method, comma-separated methods (the first is the primary one) or 'all'; "
             'default p3')
    parser.add_argument(
        '--friction', type=_friction_argument, metavar='F',
        help="friction coefficient for every grasp, overriding the file's and each "
             "grasp's 'friction:'")
    parser.add_argument('--cone-edges', type=_cone_edges_argument, metavar='K',
                        help='edges of each linearised friction cone, overriding the file')
    parser.add_argument('--json', action='store_true',
                        help='print one JSON document per file (one per line)')
    parser.set_defaults(handler=run_evaluate)
    return parser


_NODE_DESCRIPTION = """\
Run the grasp_quality ROS 2 node (the same as the grasp_quality_node command) until Ctrl-C
or SIGTERM. Everything after --ros-args goes to ROS, e.g.

  grasp-quality node --ros-args -p method:=p4 -p friction_coefficient:=0.8
  grasp-quality node --ros-args --params-file config/grasp_quality.yaml
  grasp-quality node --ros-args -r __ns:=/left_hand

Topics: ~/contacts (PointCloud2 in), ~/result (DiagnosticArray out), ~/markers,
/diagnostics; service ~/evaluate (std_srvs/Trigger). Discovery follows ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE (set it to LOCALHOST to stay on this machine).
"""


def add_node_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``node`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser (its ``handler`` default is :func:`run_node`).

    """
    parser = subparsers.add_parser(
        'node', help='run the grasp_quality ROS 2 node', description=_NODE_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    # REMAINDER on the option itself: argparse would refuse '-p', '--params-file', ... as
    # unknown options of this subcommand otherwise.
    parser.add_argument(
        '--ros-args', dest='ros_args', nargs=argparse.REMAINDER, metavar='ROS_ARG',
        help='ROS arguments: -p NAME:=VALUE, --params-file FILE, -r FROM:=TO, '
             '--log-level LEVEL, ...')
    parser.set_defaults(handler=run_node)
    return parser


def _timeout_argument(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number of seconds, got {text!r}'
                                         ) from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text!r}')
    return value


#: Seconds ``send`` waits for the node, by default (for the query and for the service each).
SEND_TIMEOUT_S = 5.0

_SEND_DESCRIPTION = """\
Send the grasps of a contact file (the evaluate format) to a running grasp_quality node as
one PointCloud2 on <namespace>/contacts, print the results like evaluate does, then call
the node's <namespace>/evaluate service and print its answer.
"""

_SEND_EPILOG = f"""\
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


def add_send_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``send`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser (its ``handler`` default is :func:`run_send`).

    """
    parser = subparsers.add_parser(
        'send', help='send a contact file to a running grasp_quality node',
        description=_SEND_DESCRIPTION, epilog=_SEND_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('file', metavar='FILE', help='contact file (YAML or JSON)')
    parser.add_argument('--json', action='store_true',
                        help='print the results document and the service answer as JSON, '
                             'one line each')
    parser.add_argument(
        '--timeout', type=_timeout_argument, default=SEND_TIMEOUT_S, metavar='S',
        help=f'seconds to wait for the node, for the query and for the service each '
             f'(default {SEND_TIMEOUT_S:g})')
    parser.add_argument('--namespace', default='/grasp_quality', metavar='NS',
                        help="the node's namespace: topics NS/contacts, NS/result, service "
                             'NS/evaluate (default /grasp_quality)')
    parser.set_defaults(handler=run_send)
    return parser


#: Functions that add a subcommand to the parser, in ``--help`` order.
SUBCOMMANDS: List[Callable[['argparse._SubParsersAction'], argparse.ArgumentParser]] = [
    add_evaluate_parser,
    add_send_parser,
    add_node_parser,
    add_demo_parser,
    add_bench_parser,
    add_replay_parser,
    add_bag_parser,
]


def build_parser() -> argparse.ArgumentParser:
    """
    Build the ``grasp-quality`` argument parser with every subcommand.

    Returns
    -------
    argparse.ArgumentParser
        The top-level parser.

    """
    parser = argparse.ArgumentParser(
        prog=PROG, description='Force-closure grasp analysis (central-axis approach).')
    subparsers = parser.add_subparsers(title='subcommands', dest='command', metavar='COMMAND')
    for add in SUBCOMMANDS:
        add(subparsers)
    return parser


# --------------------------------------------------------------------------- evaluate

class _Progress:
    """Progress callback that writes to ``stream`` once the evaluation is slow."""

    def __init__(self, label: str, stream: TextIO) -> None:
        self.label = label
        self.stream = stream
        self.tty = bool(getattr(stream, 'isatty', lambda: False)())
        self.start = time.monotonic()
        self.last: Optional[float] = None
        self.width = 0

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if now - self.start < PROGRESS_DELAY_S and self.last is None:
            return
        interval = PROGRESS_INTERVAL_TTY_S if self.tty else PROGRESS_INTERVAL_LOG_S
        if self.last is not None and now - self.last < interval and done < total:
            return
        self.last = now
        text = f'{self.label}: evaluated {done}/{total} grasps'
        if self.tty:
            self.stream.write('\r' + text.ljust(self.width))
            self.width = len(text)
        else:
            self.stream.write(text + '\n')
        self.stream.flush()

    def finish(self) -> None:
        if self.tty and self.last is not None:
            self.stream.write('\n')
            self.stream.flush()


def _print_reading(path: str, stream: TextIO) -> None:
    stream.write(f'{path}: reading...\n')
    stream.flush()


def _ascii_only(stream: TextIO) -> bool:
    try:
        '—ε…'.encode(getattr(stream, 'encoding', None) or 'ascii')
    except (UnicodeEncodeError, LookupError):
        return True
    return False


def _heading(contact_file: ContactFile, friction: float, cone_edges: int,
             methods: Sequence[str]) -> str:
    return (f'{contact_file.path}: friction {friction:g}, cone_edges {cone_edges}, '
            f'normals {contact_file.normals}, methods {",".join(methods)}')


def run_evaluate(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality evaluate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``files``, ``method`` (tuple), ``friction``, ``cone_edges``,
        ``json``.

    Returns
    -------
    int
        The exit status: 0, or 2 if a file is unreadable or malformed.

    """
    files: List[ContactFile] = []
    failed = False
    for path in args.files:
        # Large YAML files take a while to parse (about 1 s per 1 MB): say so if it is slow.
        notice = threading.Timer(PROGRESS_DELAY_S, _print_reading, (path, sys.stderr))
        notice.daemon = True
        notice.start()
        try:
            files.append(load_contact_file(path))
        except ContactFileError as error:
            print(f'{PROG} evaluate: {error}', file=sys.stderr)
            failed = True
        finally:
            notice.cancel()
    if failed:
        return 2

    methods = tuple(args.method)
    ascii_only = _ascii_only(sys.stdout)
    for number, contact_file in enumerate(files):
        friction = contact_file.friction if args.friction is None else args.friction
        cone_edges = contact_file.cone_edges if args.cone_edges is None else args.cone_edges
        progress = _Progress(contact_file.path, sys.stderr)
        try:
            results = evaluate_contact_file(contact_file, methods, friction=args.friction,
                                            cone_edges=args.cone_edges, progress=progress)
        finally:
            progress.finish()
        if args.json:
            document = results_document(results, friction, cone_edges, contact_file.normals,
                                        methods)
            print(to_json(document), flush=True)
            continue
        if number:
            print()
        print(_heading(contact_file, friction, cone_edges, methods))
        print(format_table(results, ascii_only=ascii_only))
        print(format_summary(results), flush=True)
    return 0


# --------------------------------------------------------------------------- node

def run_node(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality node``: :func:`grasp_quality.ros.node.main` with the ROS arguments.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``ros_args`` (list of str after ``--ros-args``, or None).

    Returns
    -------
    int
        The node's exit status (0 on a clean shutdown).

    """
    from ..ros.node import main as node_main
    argv = [f'{PROG} node']
    if args.ros_args is not None:
        argv += ['--ros-args', *args.ros_args]
    status = node_main(argv)
    return 0 if status is None else int(status)


# --------------------------------------------------------------------------- send

def _send_problem(spec: GraspSpec) -> Optional[str]:
    """Say why a grasp cannot go into a contacts cloud, or return None if it can."""
    if spec.error is not None:
        return f'cannot be sent: {spec.error}'
    if spec.points.shape[0] == 0:
        return 'has no contacts: a PointCloud2 cannot carry an empty grasp'
    if spec.points.shape[1] == 2 and spec.normals.shape[1] == 2:
        return ('is planar (2-D contacts): skipped, the node evaluates spatial contacts '
                'only (grasp-quality evaluate handles planar grasps)')
    if spec.points.shape[1] != 3 or spec.normals.shape[1] != 3:
        return (f'has {spec.points.shape[1]}-D points and {spec.normals.shape[1]}-D '
                'normals: a contacts cloud needs 3-D points and normals')
    return None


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


def run_send(args: argparse.Namespace) -> int:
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

    positions, points, normals, friction = [], [], [], []
    sign = -1.0 if contact_file.normals == 'inward' else 1.0
    for position, spec in enumerate(contact_file.grasps):
        problem = _send_problem(spec)
        if problem is not None:
            print(f'{name}: {contact_file.path}: grasp {spec.id!r} {problem}', file=sys.stderr)
            continue
        mu = contact_file.friction if spec.friction is None else spec.friction
        positions.append(position)
        points.append(spec.points)
        normals.append(sign * spec.normals)  # inward -> outward, exactly (a sign flip)
        friction.append(np.full(spec.points.shape[0], float(mu)))

    ascii_only = _ascii_only(sys.stdout)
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
            pairs = client.evaluate_batch(points, normals, friction=friction,
                                          grasp_ids=positions, timeout=args.timeout)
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
            print(_heading(contact_file, contact_file.friction, cone_edges, methods)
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


# --------------------------------------------------------------------------- main

def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Run the ``grasp-quality`` command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        The exit status (argparse errors give 2, ``--help`` gives 0).

    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 2)
    if getattr(args, 'handler', None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted', file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (e.g. '| head'): stop quietly, and keep the interpreter's
        # final flush of stdout from failing again (Python documentation, 'SIGPIPE').
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 1


if __name__ == '__main__':
    sys.exit(main())
