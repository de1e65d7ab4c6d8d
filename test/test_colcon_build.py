"""Build the package with colcon in a scratch workspace and check what it installs."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
PACKAGE = 'grasp_quality'
VENV_BIN = Path(sys.executable).parent
BUILD_TIMEOUT = 600.0
RUN_TIMEOUT = 120.0

# What goes into the workspace's src/grasp_quality: the files colcon and setup.py need, and the
# optional ones when they exist. Never .venv, build/, install/ or log/.
REQUIRED_SOURCES = ['package.xml', 'setup.py', 'setup.cfg', 'resource', PACKAGE]
OPTIONAL_SOURCES = ['msg_examples', 'config', 'README.md', 'LICENSE']


def _copy_sources(destination):
    destination.mkdir(parents=True)
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '*.egg-info')
    for name in REQUIRED_SOURCES + OPTIONAL_SOURCES:
        source = REPO_ROOT / name
        if not source.exists():
            assert name not in REQUIRED_SOURCES, 'missing package source %s' % source
            continue
        if source.is_dir():
            shutil.copytree(source, destination / name, ignore=ignore)
        else:
            shutil.copy2(source, destination / name)


def _environment(workspace, **extra):
    env = dict(os.environ)
    env['PATH'] = str(VENV_BIN) + os.pathsep + env.get('PATH', '')
    # No user-level colcon defaults or mixins, no colcon state outside the scratch workspace.
    env['COLCON_HOME'] = str(workspace / '.colcon')
    env.pop('PYTHONPATH', None)
    env.update(extra)
    return env


def _describe(completed, workspace=None):
    text = 'command: %s\nexit code: %s\n--- stdout ---\n%s\n--- stderr ---\n%s' % (
        ' '.join(str(arg) for arg in completed.args), completed.returncode,
        completed.stdout, completed.stderr)
    if workspace is not None:
        log = workspace / 'log' / 'latest_build' / PACKAGE / 'stdout_stderr.log'
        if log.is_file():
            text += '\n--- %s ---\n%s' % (log, log.read_text(errors='replace'))
    return text


def _run(command, *, cwd, env, timeout):
    try:
        return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True,
                              timeout=timeout, check=False)
    except subprocess.TimeoutExpired as error:
        pytest.fail('%s timed out after %.0f s\n--- stdout ---\n%s\n--- stderr ---\n%s' % (
            ' '.join(str(arg) for arg in command), timeout, error.stdout, error.stderr))


@pytest.mark.slow
def test_colcon_build_installs_package(tmp_path):
    colcon = VENV_BIN / 'colcon'
    assert colcon.is_file(), 'colcon is not installed beside %s (make install)' % sys.executable

    workspace = tmp_path / 'ws'
    _copy_sources(workspace / 'src' / PACKAGE)
    env = _environment(workspace)

    build = _run([str(colcon), 'build', '--base-paths', 'src'],
                 cwd=workspace, env=env, timeout=BUILD_TIMEOUT)
    assert build.returncode == 0, 'colcon build failed\n' + _describe(build, workspace)

    prefix = workspace / 'install' / PACKAGE
    expected = [
        prefix / 'share' / PACKAGE / 'package.xml',
        prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE,
        prefix / 'lib' / PACKAGE / 'grasp-quality',
        prefix / 'lib' / PACKAGE / 'grasp_quality_node',
    ]
    missing = [str(path.relative_to(workspace)) for path in expected if not path.exists()]
    assert not missing, 'colcon did not install %s\n%s' % (missing, _describe(build, workspace))

    site_packages = sorted(prefix.glob('lib/python3*/site-packages'))
    assert len(site_packages) == 1, 'no single python dir under %s: %s' % (prefix, site_packages)
    run_env = _environment(workspace, PYTHONPATH=str(site_packages[0]))

    # The installed copy, not the editable one in the venv, is what the script must run.
    where = _run([sys.executable, '-c', 'import %s; print(%s.__file__)' % (PACKAGE, PACKAGE)],
                 cwd=tmp_path, env=run_env, timeout=RUN_TIMEOUT)
    assert where.returncode == 0, _describe(where)
    assert Path(where.stdout.strip()).is_relative_to(site_packages[0]), _describe(where)
    # Fast DDS reads the profile from a file path: it must be installed beside the modules.
    assert (site_packages[0] / PACKAGE / 'ros' / 'fastdds_localhost.xml').is_file(), \
        _describe(build, workspace)

    script = prefix / 'lib' / PACKAGE / 'grasp-quality'
    assert os.access(script, os.X_OK), '%s is not executable' % script
    helped = _run([str(script), '--help'], cwd=tmp_path, env=run_env, timeout=RUN_TIMEOUT)
    assert helped.returncode == 0, 'grasp-quality --help failed\n' + _describe(helped)
    assert 'usage' in helped.stdout.lower(), _describe(helped)


def test_every_ros_package_imported_is_an_exec_depend():
    import ast
    import xml.etree.ElementTree as ElementTree

    declared = {e.text.strip() for e in ElementTree.parse(REPO_ROOT / 'package.xml').getroot()
                if e.tag in ('exec_depend', 'depend')}
    imported = set()
    for path in (REPO_ROOT / PACKAGE).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            imported.update(name.split('.')[0] for name in names)
    ros = {name for name in imported
           if name == 'rclpy' or name.endswith(('_msgs', '_srvs', '_interfaces'))}
    assert 'sensor_msgs' in ros and 'rclpy' in ros          # the scan sees the node's imports
    assert ros <= declared, f'imported but not in package.xml: {sorted(ros - declared)}'
