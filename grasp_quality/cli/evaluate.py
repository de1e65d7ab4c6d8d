"""
``grasp-quality evaluate``: decide force closure and compute qualities of contact files.

Runs the core alone: no ROS is imported.  Every file is read before any is evaluated, so
one malformed file stops the command before it prints a result.
"""

import argparse
import sys
from typing import List, Sequence, TextIO

from . import arguments, PROG
from .measures import add_measure_arguments, measures_from_arguments
from .progress import DELAY_S, notice_when_slow, Progress
from ..core import METHODS
from ..core.defaults import DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD
from ..files.contact_file import (ContactFile, ContactFileError, evaluate_contact_file,
                                  load_contact_file)
from ..files.report import format_summary, format_table, results_document, to_json

__all__ = ['add_parser', 'run', 'heading', 'needs_ascii']

DESCRIPTION = """\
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

EPILOG = f"""\
methods: {', '.join(METHODS)} (Q_P3 of Alg. 1, Q_P4 of Alg. 2, the exact LP margin t*,
Liu's ray shooting z*, Ferrari-Canny epsilon).

friction: --friction overrides everything; otherwise a grasp's own 'friction:' overrides
the file's 'friction:', which overrides the default {DEFAULT_FRICTION}. --cone-edges
overrides the file's 'cone_edges:' (default {DEFAULT_CONE_EDGES}).

output: a table per file, headed by the file name and parameters; with --json one strict
JSON document per file, one per line, in the order of the files (non-finite values, such
as q_p3 of a grasp that is not force closure, an infeasible t* or an unbounded z*, are
null). Progress goes to stderr when an evaluation takes more than {DELAY_S:g} s.

All files are read before any is evaluated: if one is unreadable or malformed, the
problems are printed on stderr and nothing is evaluated.

exit status: 0 when the files were read (even if some grasps are invalid), 2 for an
unreadable or malformed file (the message names the problem and its location) or bad
arguments.
"""


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``evaluate`` command.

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
        'evaluate', help='evaluate the grasps of contact files (YAML or JSON)',
        description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('files', nargs='+', metavar='FILE', help='contact file (YAML or JSON)')
    parser.add_argument(
        '--method', type=arguments.methods, default=(DEFAULT_METHOD,), metavar='M[,M...]',
        help="method, comma-separated methods (the first is the primary one) or 'all'; "
             'default p3')
    parser.add_argument(
        '--friction', type=arguments.friction, metavar='F',
        help="friction coefficient for every grasp, overriding the file's and each "
             "grasp's 'friction:'")
    parser.add_argument('--cone-edges', type=arguments.cone_edges, metavar='K',
                        help='edges of each linearised friction cone, overriding the file')
    parser.add_argument('--json', action='store_true',
                        help='print one JSON document per file (one per line)')
    add_measure_arguments(parser, 'planner measures (in the --json document only)')
    parser.set_defaults(handler=run)
    return parser


def needs_ascii(stream: TextIO) -> bool:
    """Return True when ``stream``'s encoding cannot print the table's symbols (ε, —, …)."""
    try:
        '—ε…'.encode(getattr(stream, 'encoding', None) or 'ascii')
    except (UnicodeEncodeError, LookupError):
        return True
    return False


def heading(contact_file: ContactFile, friction: float, cone_edges: int,
            methods: Sequence[str]) -> str:
    """Return the line above a file's table: its path and the parameters it was run with."""
    return (f'{contact_file.path}: friction {friction:g}, cone_edges {cone_edges}, '
            f'normals {contact_file.normals}, methods {",".join(methods)}')


def run(args: argparse.Namespace) -> int:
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
        with notice_when_slow(f'{path}: reading...', sys.stderr):
            try:
                files.append(load_contact_file(path))
            except ContactFileError as error:
                print(f'{PROG} evaluate: {error}', file=sys.stderr)
                failed = True
    if failed:
        return 2

    methods = tuple(args.method)
    try:
        measures = measures_from_arguments(args)
    except ValueError as error:
        print(f'{PROG} evaluate: {error}', file=sys.stderr)
        return 2
    ascii_only = needs_ascii(sys.stdout)
    for number, contact_file in enumerate(files):
        friction = contact_file.friction if args.friction is None else args.friction
        cone_edges = contact_file.cone_edges if args.cone_edges is None else args.cone_edges
        progress = Progress(contact_file.path, sys.stderr)
        try:
            results = evaluate_contact_file(contact_file, methods, friction=args.friction,
                                            cone_edges=args.cone_edges, progress=progress,
                                            **measures)
        finally:
            progress.finish()
        if args.json:
            document = results_document(results, friction, cone_edges, contact_file.normals,
                                        methods)
            print(to_json(document), flush=True)
            continue
        if number:
            print()
        print(heading(contact_file, friction, cone_edges, methods))
        print(format_table(results, ascii_only=ascii_only))
        print(format_summary(results), flush=True)
    return 0
