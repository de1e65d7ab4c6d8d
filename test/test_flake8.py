"""Check the package's Python sources with the ament flake8 configuration."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent

# Explicit paths, relative to the repository root: never .venv, build/, install/ or log/.
LINTED = ['grasp_quality', 'test', 'setup.py']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    # ament_flake8 scans the working directory for AMENT_IGNORE markers: make that the
    # repository, wherever pytest was started from.
    monkeypatch.chdir(REPO_ROOT)
    rc, errors = main_with_errors(argv=LINTED)
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
