"""
``grasp-quality demo``: run the node, send it every example query, stop it.

The demo starts ``grasp_quality_node`` in the background
(:func:`grasp_quality.ros.node_process.node_command`), waits until it subscribes to
``/grasp_quality/contacts`` and publishes ``/grasp_quality/result``, runs ``grasp-quality
send FILE`` for each contact file (``msg_examples/*.yaml`` by default) and finally stops the
node with SIGINT and waits for it, also when a send failed or the demo was interrupted.  The
node records everything into a bag (``--bag``, default :data:`DEFAULT_BAG`, or ``<bag>_1``,
``_2``, ... when that exists), which the demo replays once the node has stopped
(:func:`grasp_quality.replay.replay_bag`), printing the summary.
Discovery stays on this machine: ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to
``LOCALHOST`` and ``ROS_DOMAIN_ID`` to one derived from the process id.
"""

import argparse
import os
import subprocess
import sys
import time
from typing import List, Optional, Sequence

from ..files.examples import example_files

__all__ = ['add_parser', 'run', 'cli_command']

#: Seconds the demo waits for the node to come up.
START_TIMEOUT_S = 90.0
#: Bag directory the demo's node records into (a fresh name is chosen if it exists).
DEFAULT_BAG = os.path.join('bench-out', 'demo_bag')


def cli_command() -> List[str]:
    """Return the command that runs ``grasp-quality`` (the console script if installed)."""
    from ..ros.node_process import console_command
    return console_command('grasp-quality', 'grasp_quality.cli')


def _wait_for_node(process: 'subprocess.Popen', timeout: float) -> Optional[str]:
    """Wait until the node is up; return None, or why it is not."""
    from ..ros.client import GraspQualityClient
    deadline = time.monotonic() + timeout
    with GraspQualityClient() as probe:
        while time.monotonic() < deadline:
            if process.poll() is not None:
                return f'the node exited with status {process.returncode} before it was up'
            if probe.wait_for_node(timeout=0.2):
                return None
    return f'the node did not come up within {timeout:g} s'


def _fresh_bag_path(directory: str) -> str:
    """Return ``directory``, or ``<directory>_1``, ``_2``, ... if it exists (as the node)."""
    base = os.path.abspath(directory)
    candidate, index = base, 0
    while os.path.exists(candidate):
        index += 1
        candidate = f'{base}_{index}'
    return candidate


def _replay_demo_bag(bag: str) -> List[str]:
    """Replay the bag the demo's node recorded; return the failures (none if it matches)."""
    from ..replay import replay_bag, UnreadableBagError
    print(f'\n$ grasp-quality replay {bag}', flush=True)
    try:
        report = replay_bag(bag)
    except UnreadableBagError as error:
        print(f'grasp-quality demo: {error}', file=sys.stderr)
        return [f'replay {bag} (unreadable)']
    print(report.to_text(), flush=True)
    return [] if report.ok else [f'replay {bag} ({len(report.mismatches)} mismatches)']


def run(args: argparse.Namespace) -> int:
    """
    Run ``grasp-quality demo``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``files`` (list of str, empty for the examples), ``timeout``,
        ``bag`` (the bag directory to record into).

    Returns
    -------
    int
        0 when the node came up, every send succeeded, the node stopped cleanly and its bag
        replays without a mismatch, else 1.

    """
    from ..ros.environment import keep_discovery_local
    from ..ros.node_process import node_command, stop_process
    keep_discovery_local()
    files: Sequence[str] = [str(f) for f in (args.files or example_files())]
    if not files:
        print('grasp-quality demo: no contact files given and no msg_examples found',
              file=sys.stderr)
        return 1
    env = dict(os.environ)
    bag = _fresh_bag_path(args.bag)
    command = node_command() + ['--ros-args', '-p', f'record_bag:={bag}']
    print(f"$ {' '.join(command)} &   # ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} "
          f"ROS_AUTOMATIC_DISCOVERY_RANGE={env['ROS_AUTOMATIC_DISCOVERY_RANGE']}", flush=True)
    failures: List[str] = []
    process = subprocess.Popen(command, env=env)
    try:
        problem = _wait_for_node(process, args.timeout)
        if problem is not None:
            print(f'grasp-quality demo: {problem}', file=sys.stderr)
            failures.append('node start')
        else:
            for path in files:
                send = cli_command() + ['send', path]
                print(f'\n$ grasp-quality send {path}', flush=True)
                done = subprocess.run(send, env=env)
                if done.returncode != 0:
                    failures.append(f'send {path} (exit status {done.returncode})')
    finally:
        print('\n$ kill -INT %1   # stop the node', flush=True)
        status = stop_process(process)
    if status != 0:
        failures.append(f'node exit status {status}')
    if os.path.isdir(bag):
        failures.extend(_replay_demo_bag(bag))
    elif not failures:
        failures.append(f'the node recorded no bag at {bag}')
    if failures:
        print(f"grasp-quality demo: failed: {'; '.join(failures)}", file=sys.stderr)
        return 1
    print(f'demo done: grasp-quality send ran on {len(files)} files, node stopped cleanly, '
          f'its bag {bag} replays', flush=True)
    return 0


def add_parser(subparsers: 'argparse._SubParsersAction') -> argparse.ArgumentParser:
    """
    Declare the ``demo`` command.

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
        'demo', help='start the node, send it the example queries, stop it',
        description='Start grasp_quality_node in the background, wait until it is up, run '
                    '"grasp-quality send FILE" for each file, then stop the node with SIGINT '
                    'and wait for it (also when a send fails); the node records a bag, '
                    'which is then replayed.',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('files', nargs='*', metavar='FILE',
                        help='contact files to send (default: msg_examples/*.yaml)')
    parser.add_argument('--bag', default=DEFAULT_BAG, metavar='DIR',
                        help=f'bag directory the node records into, then replayed (default '
                             f'{DEFAULT_BAG}; DIR_1, DIR_2, ... if it exists)')
    parser.add_argument('--timeout', type=float, default=START_TIMEOUT_S, metavar='S',
                        help=f'seconds to wait for the node to start (default '
                             f'{START_TIMEOUT_S:g})')
    parser.set_defaults(handler=run)
    return parser
