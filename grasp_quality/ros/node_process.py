"""
Run the node as a process of its own: the command that starts it, and a clean stop.

Used by ``grasp-quality demo`` and by the node benchmarks, which measure a node that
shares nothing with the measuring process.  Nothing here imports ROS.
"""

from pathlib import Path
import signal
import subprocess
import sys
from typing import List

__all__ = ['STOP_TIMEOUT_S', 'console_command', 'node_command', 'stop_process']

#: Seconds a process gets to exit after SIGINT before it is killed.
STOP_TIMEOUT_S = 10.0


def console_command(script: str, module: str) -> List[str]:
    """Return console ``script`` beside the interpreter (``make install``), else ``-m module``."""
    path = Path(sys.executable).parent / script
    return [str(path)] if path.exists() else [sys.executable, '-m', module]


def node_command() -> List[str]:
    """Return the command that starts the node (:func:`console_command`)."""
    return console_command('grasp_quality_node', 'grasp_quality.ros.node_main')


def stop_process(process: 'subprocess.Popen', timeout: float = STOP_TIMEOUT_S) -> int:
    """
    Stop a process with SIGINT, as Ctrl-C would; kill it if it does not exit in time.

    Parameters
    ----------
    process : subprocess.Popen
        The process (already exited is fine).
    timeout : float
        Seconds to wait after SIGINT before SIGKILL.

    Returns
    -------
    int
        Its exit status (negative: killed by that signal).

    """
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            return process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
    return process.wait()
