"""The core's numba caches are dropped when a core module is newer than any of them."""

import os

from grasp_quality.files.kernel_cache import CORE_DIR, drop_stale_caches
import pytest


def _core(tmp_path, cache_age_s: float):
    """Lay out a core of two modules and two cache files, ``cache_age_s`` older than them."""
    core = tmp_path / 'core'
    (core / '__pycache__').mkdir(parents=True)
    modules = [core / 'kernels.py', core / 'robust_kernel.py']
    caches = [core / '__pycache__' / 'robust_kernel.robust_kernel-1.py311.nbi',
              core / '__pycache__' / 'robust_kernel.robust_kernel-1.py311.1.nbc']
    for path in modules + caches:
        path.write_text('x')
    now = 1_700_000_000.0
    for path in modules:
        os.utime(path, (now, now))
    for path in caches:
        os.utime(path, (now - cache_age_s, now - cache_age_s))
    return core, caches


def test_caches_older_than_a_module_are_all_deleted(tmp_path, monkeypatch):
    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    core, caches = _core(tmp_path, cache_age_s=60.0)
    assert drop_stale_caches(core) == 2
    assert not any(path.exists() for path in caches)
    assert (core / 'kernels.py').exists()


@pytest.mark.parametrize('cache_age_s', [0.0, -60.0])
def test_caches_as_new_as_the_modules_are_kept(tmp_path, monkeypatch, cache_age_s):
    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    core, caches = _core(tmp_path, cache_age_s)
    assert drop_stale_caches(core) == 0
    assert all(path.exists() for path in caches)


def test_a_cache_kept_elsewhere_is_left_to_its_owner(tmp_path, monkeypatch):
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path / 'elsewhere'))
    core, caches = _core(tmp_path, cache_age_s=60.0)
    assert drop_stale_caches(core) == 0
    assert all(path.exists() for path in caches)


def test_one_old_cache_among_new_ones_drops_them_all(tmp_path, monkeypatch):
    # A new cache of one kernel says nothing of an old one that calls into the same modules.
    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    core, caches = _core(tmp_path, cache_age_s=-60.0)
    os.utime(caches[0], (1_600_000_000.0, 1_600_000_000.0))
    assert drop_stale_caches(core) == 2
    assert not any(path.exists() for path in caches)


def test_the_package_keeps_its_caches_beside_its_core_modules():
    assert (CORE_DIR / 'kernels.py').exists() and (CORE_DIR / 'robust_kernel.py').exists()
