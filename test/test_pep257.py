"""Check the package's docstrings with the ament pep257 convention."""

from pathlib import Path

from ament_pep257.main import main
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent

# Explicit paths, relative to the repository root: never .venv, build/, install/ or log/.
LINTED = ['grasp_quality', 'test', 'setup.py']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch, capsys):
    monkeypatch.chdir(REPO_ROOT)
    rc = main(argv=LINTED)
    # ament_pep257 prints one line per problem on stderr; repeat them in the failure message.
    problems = capsys.readouterr().err
    assert rc == 0, 'Found code style errors / warnings:\n' + problems
