"""
The ``grasp-quality`` command line.

Each subcommand is a pair of functions: ``add_<name>_parser(subparsers)``, which declares
its arguments and sets ``handler``, and the handler ``run_<name>(args) -> int``.  Only
``evaluate`` exists so far; later subcommands (``send``, ``replay``, ``bag``, ``bench``,
``node``) register the same way, from their own modules, in :data:`SUBCOMMANDS`.

Exit status: 0 on success (also when some grasps are invalid), 2 for bad arguments or an
unreadable / malformed contact file, 130 when interrupted.
"""

import argparse
import math
import os
import sys
import threading
import time
from typing import Callable, List, Optional, Sequence, TextIO, Tuple

from .contact_file import (ContactFile, ContactFileError, DEFAULT_CONE_EDGES,
                           DEFAULT_FRICTION, evaluate_contact_file, load_contact_file)
from .core import METHODS, resolve_methods
from .report import format_summary, format_table, results_document, to_json

__all__ = ['build_parser', 'main', 'add_evaluate_parser', 'run_evaluate', 'SUBCOMMANDS']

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


#: Functions that add a subcommand to the parser, in ``--help`` order.
SUBCOMMANDS: List[Callable[['argparse._SubParsersAction'], argparse.ArgumentParser]] = [
    add_evaluate_parser,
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
