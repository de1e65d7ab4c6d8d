"""The example contact files shipped with the package (``msg_examples/*.yaml``)."""

from pathlib import Path
import sys
from typing import List

__all__ = ['example_files']


def example_files() -> List[Path]:
    """
    Find the example contact files: the source tree's, else the installed share copy.

    Returns
    -------
    list of pathlib.Path
        ``msg_examples/*.yaml``, sorted; empty when none is found.

    """
    candidates = [Path(__file__).resolve().parents[2] / 'msg_examples',
                  Path(sys.prefix) / 'share' / 'grasp_quality' / 'msg_examples']
    for directory in candidates:
        files = sorted(directory.glob('*.yaml'))
        if files:
            return files
    return []
