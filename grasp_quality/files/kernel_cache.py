"""
numba's on-disk cache of the core's kernels, kept in step with the sources.

numba caches each compiled kernel beside its module (``grasp_quality/core/__pycache__``) and
keys it on a hash of that module's file alone.  A kernel that calls into another module
therefore keeps its old machine code when only the other module changes: after an edit in a
working tree, or an upgrade that changes one module and leaves its caller's file as it was
(pip leaves the cache files behind).  :func:`drop_stale_caches` deletes the core's caches
whenever a core module is newer than the oldest of them, so the next call compiles the
sources as they are.  ``grasp-quality compile``, ``grasp-quality bench``, the node and the
test suite call it first.
"""

import os
from pathlib import Path

__all__ = ['drop_stale_caches']

#: The core's sources, whose caches this module keeps.
CORE_DIR = Path(__file__).parent.parent / 'core'   # beside the modules, as numba writes


def drop_stale_caches(core_dir: Path = CORE_DIR) -> int:
    """
    Delete the core's numba cache files if a core module is newer than the oldest of them.

    Parameters
    ----------
    core_dir : pathlib.Path
        The directory of the core's modules.

    Returns
    -------
    int
        How many cache files were deleted: 0 when the cache is fresh, empty, or kept elsewhere
        (``NUMBA_CACHE_DIR`` set).

    """
    if os.environ.get('NUMBA_CACHE_DIR'):
        return 0
    try:
        caches = list((core_dir / '__pycache__').glob('*.nb[ic]'))
        sources = list(core_dir.glob('*.py'))
        if not caches or not sources:
            return 0
        newest_source = max(path.stat().st_mtime for path in sources)
        if min(path.stat().st_mtime for path in caches) >= newest_source:
            return 0
    except OSError:                 # another process dropped them meanwhile
        return 0
    dropped = 0
    for path in caches:
        try:
            path.unlink()
            dropped += 1
        except OSError:             # gone already, or a read-only install: numba copes
            pass
    return dropped
