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

__all__ = ['STOP_TIMEOUT_S', 'node_command', 'stop_process']

#: Seconds a process gets to exit after SIGINT before it is killed.
STOP_TIMEOUT_S = 10.0


def node_command() -> List[str]:
    """
    Return the command that starts the node: ``grasp_quality_node`` beside the interpreter.

    Returns
    -------
    list of str
        The console script (``make install`` puts it in ``.venv/bin``), or ``python -m
        grasp_quality.ros.node_main`` when it is not installed.

    """
    script = Path(sys.executable).parent / 'grasp_quality_node'
    if script.exists():
        return [str(script)]
    return [sys.executable, '-m', 'grasp_quality.ros.node_main']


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
