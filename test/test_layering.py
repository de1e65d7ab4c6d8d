"""
Check the package's architecture from its sources, with the standard library only.

The subpackages are layers, each importing only itself and the layers below it::

    core < files < dataset < bag < service < ros < replay < bench < cli

Imports inside functions count as much as those at the top of a module: a lazy import
still ties the two layers together.  ``grasp_quality/__init__.py`` re-exports the core, so
it belongs to the core's layer, and an import of ``grasp_quality`` itself counts as one of
the core.  The core computes: it imports no ROS package and touches no file.  The query
service imports no ROS package either: the ROS layer above it holds the endpoints, and the
two together stay within :data:`ROS_AND_SERVICE_LINES`.  Modules stay small enough to read:
none over 600 lines.
"""

import ast
import os
from pathlib import Path
import subprocess
import sys
from typing import Dict, Iterator, List, Optional, Tuple

REPO_ROOT = Path(__file__).resolve().parent.parent
PACKAGE = 'grasp_quality'
PACKAGE_DIR = REPO_ROOT / PACKAGE

#: The layers, lowest first.
LAYERS = ('core', 'files', 'dataset', 'bag', 'service', 'ros', 'replay', 'bench', 'cli')
RANK = {name: rank for rank, name in enumerate(LAYERS)}

#: Top-level modules of ROS 2 (the client library and the message packages the project uses
#: or could reach for); the core imports none of them.
ROS_MODULES = frozenset((
    'rclpy', 'rcl_interfaces', 'rosidl_runtime_py', 'rosidl_parser', 'rosbag2_py',
    'builtin_interfaces', 'std_msgs', 'std_srvs', 'sensor_msgs', 'geometry_msgs',
    'diagnostic_msgs', 'visualization_msgs', 'service_msgs', 'unique_identifier_msgs',
    'type_description_interfaces', 'action_msgs', 'rosgraph_msgs'))

#: Calls that read or write files: the builtin ``open``, pathlib's and numpy's readers and
#: writers, ``os.open``.
FILE_CALL_ATTRIBUTES = frozenset((
    'open', 'read_text', 'read_bytes', 'write_text', 'write_bytes', 'loadtxt', 'savetxt',
    'genfromtxt', 'fromfile', 'tofile', 'savez', 'savez_compressed'))
NUMPY_FILE_FUNCTIONS = frozenset(('load', 'save'))

MAX_LINES = 600
#: Lines of the query service and the ROS endpoints together, at most.
ROS_AND_SERVICE_LINES = 4800


def _modules() -> List[Path]:
    return sorted(path for path in PACKAGE_DIR.rglob('*.py') if '__pycache__' not in path.parts)


def _name(path: Path) -> str:
    """Return a module's dotted name, e.g. ``grasp_quality.cli.evaluate``."""
    parts = path.relative_to(REPO_ROOT).with_suffix('').parts
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join(parts)


def _is_package(path: Path) -> bool:
    return path.name == '__init__.py'


def _layer(module: str) -> Optional[str]:
    """
    Return the layer of a dotted module name inside the package.

    ``grasp_quality`` itself is the core's layer (it re-exports the core); a name outside the
    package gives None.
    """
    parts = module.split('.')
    if parts[0] != PACKAGE:
        return None
    if len(parts) == 1:
        return 'core'
    return parts[1]


def _absolute(path: Path, node: ast.ImportFrom) -> str:
    """Resolve the module of a ``from ... import`` to an absolute dotted name."""
    if node.level == 0:
        return node.module or ''
    package = _name(path).split('.')
    if not _is_package(path):
        package = package[:-1]
    base = package[:len(package) - (node.level - 1)]
    return '.'.join(base + ([node.module] if node.module else []))


def _imports(path: Path, tree: ast.AST) -> Iterator[Tuple[int, str]]:
    """
    Yield (line, module) for every import in a module, wherever it is.

    ``from X import name`` yields ``X.name`` when X is the package or one of its
    subpackages and ``name`` is a submodule (so ``from .. import ros`` is an import of
    ``grasp_quality.ros``), else X.  ``importlib.import_module('...')`` with a literal name
    counts too.
    """
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            module = _absolute(path, node)
            for alias in node.names:
                candidate = f'{module}.{alias.name}'
                relative = Path(*candidate.split('.'))
                if ((REPO_ROOT / relative).is_dir()
                        or (REPO_ROOT / relative).with_suffix('.py').is_file()):
                    yield node.lineno, candidate
                else:
                    yield node.lineno, module
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == 'import_module')
                   or (isinstance(node.func, ast.Name) and node.func.id == 'import_module'))):
            yield node.lineno, node.args[0].value


def _parsed() -> Dict[Path, ast.AST]:
    return {path: ast.parse(path.read_text(), filename=str(path)) for path in _modules()}


def _where(path: Path, line: int) -> str:
    return f'{path.relative_to(REPO_ROOT)}:{line}'


def test_every_subpackage_is_a_known_layer():
    unknown = sorted({_layer(_name(path)) for path in _modules()} - set(LAYERS))
    assert not unknown, f'subpackages that are no layer of {LAYERS}: {unknown}'


def test_each_layer_imports_only_itself_and_the_layers_below():
    violations = []  # a list, not a set: the report keeps the modules' order
    for path, tree in _parsed().items():
        own = _layer(_name(path))
        for line, module in sorted(set(_imports(path, tree))):
            target = _layer(module)
            if target is None:
                continue
            if target not in RANK:
                violations.append(f'{_where(path, line)}: {own} imports {module}, which is '
                                  'in no layer')
            elif RANK[target] > RANK[own]:
                violations.append(f'{_where(path, line)}: {own} imports {module} '
                                  f'({target} is above {own})')
    assert not violations, ('imports against the layering '
                            f"{' < '.join(LAYERS)}:\n" + '\n'.join(violations))


def _layer_modules(*layers: str) -> Dict[Path, ast.AST]:
    return {path: tree for path, tree in _parsed().items() if _layer(_name(path)) in layers}


def _core_modules() -> Dict[Path, ast.AST]:
    return _layer_modules('core')


def test_core_and_service_import_no_ros():
    found = [f'{_where(path, line)}: imports {module}'
             for path, tree in _layer_modules('core', 'service').items()
             for line, module in _imports(path, tree)
             if module.split('.')[0] in ROS_MODULES]
    assert not found, 'the core or the query service imports ROS:\n' + '\n'.join(found)


def _file_access(tree: ast.AST) -> Iterator[Tuple[int, str]]:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ''])
            for name in names:
                if name.split('.')[0] == 'pathlib':
                    yield node.lineno, f'imports {name}'
        if not isinstance(node, ast.Call):
            continue
        function = node.func
        if isinstance(function, ast.Name) and function.id == 'open':
            yield node.lineno, 'calls open()'
        elif isinstance(function, ast.Attribute):
            if function.attr in FILE_CALL_ATTRIBUTES:
                yield node.lineno, f'calls .{function.attr}()'
            elif (function.attr in NUMPY_FILE_FUNCTIONS and isinstance(function.value, ast.Name)
                  and function.value.id in ('np', 'numpy')):
                yield node.lineno, f'calls {function.value.id}.{function.attr}()'


def test_core_opens_no_files():
    found = [f'{_where(path, line)}: {what}'
             for path, tree in _core_modules().items()
             for line, what in _file_access(tree)]
    assert not found, 'the core touches files:\n' + '\n'.join(found)


def _loaded_modules_after(code: str) -> List[str]:
    """Run ``code`` in a fresh interpreter; return the ROS modules it left loaded."""
    probe = (f'{code}\n'
             'import sys\n'
             f'ros = {sorted(ROS_MODULES)!r}\n'
             "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in ros)))\n")
    done = subprocess.run([sys.executable, '-c', probe], cwd=REPO_ROOT, capture_output=True,
                          text=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)))
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_importing_the_package_loads_no_ros():
    assert _loaded_modules_after('import grasp_quality') == []


def test_the_query_service_runs_without_ros():
    code = ('from grasp_quality.service import evaluation, query_queue, answer, counters\n'
            'from grasp_quality.service.contact_cloud import ContactCloud\n'
            'from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS\n'
            'import numpy as np\n'
            'from grasp_quality.service.settings import EvaluationSettings\n'
            "settings = EvaluationSettings(0.5, 12, ('p3',), 'outward', (0.0, 0.0, 0.0), 0.0)\n"
            'cloud = ContactCloud(FIG2_POINTS, FIG2_OUTWARD, np.zeros(4, dtype=np.int64), None,'
            " 'o', (1, 2))\n"
            'assert evaluation.evaluate_query(cloud, settings).all_force_closure')
    assert _loaded_modules_after(code) == []


def test_the_command_line_parser_loads_no_ros():
    # Every command registers its arguments; only running one that needs ROS may load it.
    code = 'from grasp_quality.cli import build_parser\nbuild_parser()'
    assert _loaded_modules_after(code) == []


def _line_counts() -> Dict[str, int]:
    return {str(path.relative_to(REPO_ROOT)): len(path.read_text().splitlines())
            for path in _modules()}


def test_no_module_over_the_cap():
    over = {name: lines for name, lines in _line_counts().items() if lines > MAX_LINES}
    assert not over, f'modules over {MAX_LINES} lines: {over}'


def test_the_ros_endpoints_and_the_query_service_stay_small():
    counts = {name: lines for name, lines in _line_counts().items()
              if name.split(os.sep)[1] in ('ros', 'service')}
    total = sum(counts.values())
    assert total <= ROS_AND_SERVICE_LINES, (
        f'grasp_quality/ros and grasp_quality/service hold {total} lines, more than '
        f'{ROS_AND_SERVICE_LINES}: {dict(sorted(counts.items(), key=lambda kv: -kv[1]))}')
