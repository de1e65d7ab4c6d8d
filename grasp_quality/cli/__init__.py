"""
The ``grasp-quality`` command line: one module per command.

A command is a module of this package with two functions: ``add_parser(subparsers)``,
which declares its arguments and sets ``handler=run``, and ``run(args) -> int``, which runs
it and returns the exit status.  :data:`COMMANDS` names them in ``--help`` order: a new
command is a new module and its name added there.  Command modules import ROS only inside
``run``, so building the parser, ``--help`` and ``grasp-quality evaluate`` need no ROS.

Exit status: 0 on success (also when some grasps are invalid), 2 for bad arguments or an
unreadable / malformed input file, 1 when a node does not answer or a check fails, 130 when
interrupted.
"""

import argparse
import importlib
import os
import sys
from typing import Optional, Sequence

__all__ = ['PROG', 'COMMANDS', 'build_parser', 'main']

PROG = 'grasp-quality'

#: The command modules of this package, in ``--help`` order (the registration point).
COMMANDS = ('evaluate', 'send', 'node', 'compile', 'demo', 'bench', 'replay', 'bag', 'label')


def build_parser() -> argparse.ArgumentParser:
    """
    Build the ``grasp-quality`` argument parser with every command of :data:`COMMANDS`.

    Returns
    -------
    argparse.ArgumentParser
        The top-level parser.

    """
    parser = argparse.ArgumentParser(
        prog=PROG, description='Force-closure grasp analysis (central-axis approach).')
    subparsers = parser.add_subparsers(title='commands', dest='command', metavar='COMMAND')
    for name in COMMANDS:
        importlib.import_module(f'{__name__}.{name}').add_parser(subparsers)
    return parser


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
