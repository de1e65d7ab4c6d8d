"""The machine a benchmark ran on, as its reports name it."""

from pathlib import Path
import platform


def cpu_name() -> str:
    """
    Return the processor's model name (``/proc/cpuinfo``), else what ``platform`` knows.

    Returns
    -------
    str
        E.g. ``'Intel(R) Xeon(R) Processor @ 2.60GHz'``; reports compare runs by it, since
        the same code runs at different speeds on different hosts.

    """
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
