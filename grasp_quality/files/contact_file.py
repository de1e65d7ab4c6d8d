"""
Read contact files: the YAML / JSON grasp queries of ``grasp-quality evaluate``.

A contact file holds one grasp (top-level ``contacts:``) or many (``grasps:``)::

    friction: 0.5            # optional (default 0.5)
    cone_edges: 12           # optional (default 12)
    normals: outward         # or inward; optional (default outward)
    torque_origin: [0, 0, 0] # optional (default: the object frame origin)
    object_radius: 0         # optional; 0 or absent = automatic
    grasps:
      - id: 0                # optional; defaults to the position in the list
        friction: 0.8        # optional per-grasp override
        expect: {status: ok, force_closure: true}   # optional, ignored by evaluation
        contacts:
          - {point: [2, 0, 0], normal: [1, 0, 0]}

Files ending in ``.json`` are read as JSON, every other file as YAML (``yaml.safe_load``
rules, plus YAML 1.2 exponent floats such as ``1e-3``, which YAML 1.1 reads as strings).
Both allow non-finite numbers: ``.nan`` / ``.inf`` in YAML, ``NaN`` / ``Infinity`` in
JSON.

Two kinds of problem are told apart:

* *Structural* problems make the whole file unusable and raise :class:`ContactFileError`,
  whose message names the file, the location (path inside the document and, for YAML,
  the line) and the problem: syntax errors, a top level that is not a mapping, missing
  ``point`` / ``normal``, entries that are not numbers, unknown keys (typos such as
  ``frcition``), duplicate keys or grasp ids.
* *Values* that the core validates (NaN or infinite coordinates, zero normals, a point and
  a normal of different dimensions, negative friction, too few cone edges) are not file
  errors: they are passed through, so that only that grasp is reported invalid (an empty
  ``contacts`` list too).  Contacts of one grasp that do not share a dimension cannot be
  stored as an ``(n, d)`` array; such a grasp carries the reason in
  :attr:`GraspSpec.error` and is reported invalid too.

:func:`load_contact_file` reads a file, :func:`evaluate_contact_file` evaluates its grasps
(friction: the caller's override, else the grasp's own, else the file's).  Large files are
much faster to read as JSON than as YAML (PyYAML parses about 1 MB per second).
"""

from dataclasses import dataclass, field
import difflib
import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .document_text import DocumentSyntaxError, load_text, yaml_line
from ..core import evaluate_batch, GraspResult, resolve_methods
from ..core.codes import Code, describe
from ..core.contacts import NORMAL_DIRECTIONS
from ..core.defaults import (DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD,
                             DEFAULT_NORMAL_DIRECTION)

__all__ = ['ContactFile', 'ContactFileError', 'GraspSpec', 'evaluate_contact_file',
           'load_contact_file', 'parse_contact_document']

GraspId = Union[int, str]
_Path = Tuple[Union[str, int], ...]

_FILE_KEYS = ('friction', 'cone_edges', 'normals', 'torque_origin', 'object_radius', 'grasps',
              'contacts')
#: Keys allowed beside top-level ``contacts`` (a file holding a single grasp).
_SINGLE_GRASP_KEYS = ('id', 'expect')
_GRASP_KEYS = ('id', 'friction', 'expect', 'contacts')
_CONTACT_KEYS = ('point', 'normal')


class ContactFileError(ValueError):
    """
    Raised for a contact file that cannot be read or is malformed.

    The message is ``"<path>: [line L[, column C]: ][<location>: ]<problem>"``; the parts
    are also available as attributes.

    Attributes
    ----------
    path : str
        The file (``'<string>'`` for a document given as a string).
    location : str
        Where in the document, e.g. ``'grasps[2].contacts[1].normal'``; empty for the top
        level or the file as a whole.
    line, column : int or None
        1-based position in the file, when known.
    problem : str
        What is wrong.

    """

    def __init__(self, path: str, problem: str, location: str = '',
                 line: Optional[int] = None, column: Optional[int] = None) -> None:
        self.path = path
        self.problem = problem
        self.location = location
        self.line = line
        self.column = column
        parts = [path]
        if line is not None:
            parts.append(f'line {line}' if column is None else f'line {line}, column {column}')
        if location:
            parts.append(location)
        parts.append(problem)
        super().__init__(': '.join(parts))


@dataclass
class GraspSpec:
    """
    One grasp read from a contact file.

    Attributes
    ----------
    id : int or str
        The grasp's ``id``, or its position in the list when the file gives none.
    points : (n, d) ndarray of float64
        Contact points, object frame.
    normals : (n, d') ndarray of float64
        Contact normals, in the file's direction convention (:attr:`ContactFile.normals`);
        not normalised, not validated (the core does that).
    friction : float or None
        The grasp's own friction coefficient, None to use the file-level one.
    expect : dict or None
        The ``expect:`` block (expected outcome, used by tests of the examples).
    location : str
        Where the grasp is in the file: ``'grasps[2]'``, or ``'top level'``.
    error_code, error_detail : int
        A problem found while reading that makes the grasp invalid without making the
        file malformed (:data:`~grasp_quality.core.codes.Code.DIMENSIONS_DIFFER`), and
        its detail; the arrays are then empty.  0 when there is none.

    """

    id: GraspId  # noqa: A003 (the file's key)
    points: np.ndarray
    normals: np.ndarray
    friction: Optional[float] = None
    expect: Optional[Dict[str, Any]] = None
    location: str = ''
    error_code: int = 0
    error_detail: int = 0

    @property
    def error(self) -> Optional[str]:
        """Return the problem found while reading, as text; None when there is none."""
        return describe(self.error_code, self.error_detail) if self.error_code else None


@dataclass
class ContactFile:
    """
    A contact file's parameters and grasps.

    Attributes
    ----------
    path : str
        The file it was read from.
    friction : float
        File-level friction coefficient (:data:`DEFAULT_FRICTION` when absent).
    cone_edges : int
        Cone edges (:data:`DEFAULT_CONE_EDGES` when absent).
    normals : str
        ``'outward'`` or ``'inward'``.
    torque_origin : (d,) ndarray of float64 or None
        Torque origin, None for the object frame origin.
    object_radius : float or None
        Torque scale r, None (file value 0 or absent) for automatic.
    grasps : list of GraspSpec
        The grasps, in file order.

    """

    path: str
    friction: float = DEFAULT_FRICTION
    cone_edges: int = DEFAULT_CONE_EDGES
    normals: str = DEFAULT_NORMAL_DIRECTION
    torque_origin: Optional[np.ndarray] = None
    object_radius: Optional[float] = None
    grasps: List[GraspSpec] = field(default_factory=list)


class _Problem(Exception):
    """A structural problem at a path of the parsed document."""

    def __init__(self, path: _Path, problem: str) -> None:
        super().__init__(problem)
        self.path = path
        self.problem = problem


# --------------------------------------------------------------------------- validation

def _format_path(path: _Path) -> str:
    text = ''
    for step in path:
        if isinstance(step, int):
            text += f'[{step}]'
        else:
            text += f'.{step}' if text else str(step)
    return text


def _describe(value: Any) -> str:
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return 'a mapping'
    if isinstance(value, list):
        return f'a list of {len(value)} item' + ('' if len(value) == 1 else 's')
    if isinstance(value, (int, float)):
        return repr(value)
    return f'a {type(value).__name__} ({value!s})'


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value: Any, path: _Path) -> float:
    if _is_number(value):
        return float(value)
    hint = ''
    if isinstance(value, str) and value.strip().lower().lstrip('+-') in ('nan', 'inf',
                                                                         'infinity'):
        hint = ' (write .nan / .inf in YAML, NaN / Infinity in JSON)'
    raise _Problem(path, f'expected a number, got {_describe(value)}{hint}')


def _vector(value: Any, path: _Path) -> np.ndarray:
    if not isinstance(value, list) or len(value) not in (2, 3):
        raise _Problem(path, f'expected a list of 2 or 3 numbers, got {_describe(value)}')
    return np.array([_number(v, path + (i,)) for i, v in enumerate(value)], dtype=np.float64)


#: Where each key is allowed, for hints about keys written at the wrong level.
_KEY_LEVELS = {
    'friction': 'a grasp or the top level', 'cone_edges': 'the top level',
    'normals': 'the top level', 'torque_origin': 'the top level',
    'object_radius': 'the top level', 'grasps': 'the top level', 'id': 'a grasp',
    'expect': 'a grasp', 'contacts': 'a grasp or the top level', 'point': 'a contact',
    'normal': 'a contact',
}


def _check_keys(mapping: Dict[Any, Any], allowed: Sequence[str], path: _Path,
                what: str) -> None:
    for key in mapping:
        if key in allowed:
            continue
        hint = ''
        close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
        elsewhere = difflib.get_close_matches(str(key), list(_KEY_LEVELS), n=1, cutoff=0.6)
        if close:
            hint = f" (did you mean '{close[0]}'?)"
        elif elsewhere:
            hint = f" ('{elsewhere[0]}' belongs in {_KEY_LEVELS[elsewhere[0]]})"
        raise _Problem(path + (str(key),),
                       f'unknown key {key!r} in {what}{hint}; allowed keys: '
                       + ', '.join(allowed))


def _grasp_id(value: Any, path: _Path) -> GraspId:
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise _Problem(path, f'expected an integer or a string, got {_describe(value)}')
    return value


def _contacts(value: Any, path: _Path) -> Tuple[np.ndarray, np.ndarray, int]:
    if not isinstance(value, list):
        raise _Problem(path, f'expected a list of contacts, got {_describe(value)}')
    points, normals = [], []
    for i, contact in enumerate(value):
        where = path + (i,)
        if not isinstance(contact, dict):
            raise _Problem(where, "expected a mapping with keys 'point' and 'normal', got "
                           + _describe(contact))
        _check_keys(contact, _CONTACT_KEYS, where, 'a contact')
        for key in _CONTACT_KEYS:
            if key not in contact:
                raise _Problem(where, f"missing '{key}'")
        points.append(_vector(contact['point'], where + ('point',)))
        normals.append(_vector(contact['normal'], where + ('normal',)))
    if not points:  # the core reports this grasp invalid
        return np.empty((0, 3)), np.empty((0, 3)), -1
    first = (points[0].size, normals[0].size)
    for index, (point, normal) in enumerate(zip(points, normals)):
        if (point.size, normal.size) != first:
            return np.empty((0, 3)), np.empty((0, 3)), index
    return np.stack(points), np.stack(normals), -1


def _friction(value: Any, path: _Path) -> float:
    # Negative or NaN friction is passed through: the core rejects it per grasp.
    return _number(value, path)


def _expect(value: Any, path: _Path) -> Optional[Dict[str, Any]]:
    if value is None:
        return None
    if not isinstance(value, dict):
        raise _Problem(path, f'expected a mapping, got {_describe(value)}')
    return dict(value)


def _grasp(data: Dict[str, Any], path: _Path, default_id: GraspId, location: str,
           own_friction: bool) -> GraspSpec:
    points, normals, differs = _contacts(data['contacts'], path + ('contacts',))
    grasp_id = _grasp_id(data['id'], path + ('id',)) if 'id' in data else default_id
    friction = None
    if own_friction and data.get('friction') is not None:
        friction = _friction(data['friction'], path + ('friction',))
    return GraspSpec(id=grasp_id, points=points, normals=normals, friction=friction,
                     expect=_expect(data.get('expect'), path + ('expect',)),
                     location=location,
                     error_code=Code.DIMENSIONS_DIFFER if differs >= 0 else 0,
                     error_detail=max(differs, 0))


def _document(data: Any, path: str) -> ContactFile:
    if data is None:
        raise _Problem((), 'the file is empty; the top level must be a mapping containing '
                       "'grasps' or 'contacts'")
    if not isinstance(data, dict):
        raise _Problem((), "the top level must be a mapping containing 'grasps' or "
                       f"'contacts', got {_describe(data)}")
    if 'grasps' in data and 'contacts' in data:
        raise _Problem((), "the top level must contain 'grasps' or 'contacts', not both")
    if 'grasps' not in data and 'contacts' not in data:
        raise _Problem((), "the top level must contain 'grasps' or 'contacts'")
    single = 'contacts' in data
    _check_keys(data, _FILE_KEYS + (_SINGLE_GRASP_KEYS if single else ()), (), 'the top level')

    result = ContactFile(path=path)
    if data.get('friction') is not None:
        result.friction = _friction(data['friction'], ('friction',))
    if data.get('cone_edges') is not None:
        edges = data['cone_edges']
        if isinstance(edges, float) and edges.is_integer():
            edges = int(edges)
        if not isinstance(edges, int) or isinstance(edges, bool):
            raise _Problem(('cone_edges',), f'expected an integer, got {_describe(edges)}')
        result.cone_edges = edges
    if data.get('normals') is not None:
        normals = data['normals']
        if normals not in NORMAL_DIRECTIONS:
            raise _Problem(('normals',), "expected 'outward' or 'inward', got "
                           + _describe(normals))
        result.normals = normals
    if data.get('torque_origin') is not None:
        result.torque_origin = _vector(data['torque_origin'], ('torque_origin',))
    if data.get('object_radius') is not None:
        radius = _number(data['object_radius'], ('object_radius',))
        result.object_radius = None if radius == 0 else radius

    if single:
        result.grasps.append(_grasp(data, (), 0, 'top level', own_friction=False))
        return result

    grasps = data['grasps']
    if not isinstance(grasps, list):
        raise _Problem(('grasps',), f'expected a list of grasps, got {_describe(grasps)}')
    first_seen: Dict[Tuple[type, GraspId], int] = {}
    for i, grasp in enumerate(grasps):
        where: _Path = ('grasps', i)
        if not isinstance(grasp, dict):
            raise _Problem(where, "expected a mapping with key 'contacts', got "
                           + _describe(grasp))
        _check_keys(grasp, _GRASP_KEYS, where, 'a grasp')
        if 'contacts' not in grasp:
            raise _Problem(where, "missing 'contacts'")
        spec = _grasp(grasp, where, i, _format_path(where), own_friction=True)
        key = (type(spec.id), spec.id)
        if key in first_seen:
            how = '' if 'id' in grasp else ' (its position, as it has no id)'
            raise _Problem(where + (('id',) if 'id' in grasp else ()),
                           f'id {spec.id!r}{how} is also the id of grasps[{first_seen[key]}]')
        first_seen[key] = i
        result.grasps.append(spec)
    return result


# --------------------------------------------------------------------------- public API

def parse_contact_document(text: str, path: str = '<string>',
                           as_json: Optional[bool] = None) -> ContactFile:
    """
    Parse the text of a contact file.

    Parameters
    ----------
    text : str
        The document.
    path : str
        Name used in error messages and stored in the result.
    as_json : bool or None
        Parse as JSON (True) or YAML (False); None chooses by ``path``'s extension.

    Returns
    -------
    ContactFile
        The file's parameters and grasps.

    Raises
    ------
    ContactFileError
        The document is malformed.

    """
    if as_json is None:
        as_json = path.lower().endswith('.json')
    try:
        data = load_text(text, as_json)
    except DocumentSyntaxError as error:
        raise ContactFileError(path, error.problem, line=error.line,
                               column=error.column) from None
    try:
        return _document(data, path)
    except _Problem as problem:
        line = None if as_json else yaml_line(text, problem.path)
        raise ContactFileError(path, problem.problem, location=_format_path(problem.path),
                               line=line) from None


def load_contact_file(path: Union[str, 'os.PathLike[str]']) -> ContactFile:
    """
    Read a contact file (``.json``: JSON, anything else: YAML).

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    ContactFile
        The file's parameters and grasps, in file order.

    Raises
    ------
    ContactFileError
        The file cannot be read or is malformed; the message names the file, the location
        and the problem.

    """
    name = os.fspath(path)
    try:
        with open(name, 'rb') as stream:
            raw = stream.read()
    except FileNotFoundError:
        raise ContactFileError(name, 'cannot read file: no such file') from None
    except IsADirectoryError:
        raise ContactFileError(name, 'cannot read file: is a directory') from None
    except OSError as exc:
        raise ContactFileError(name, f'cannot read file: {exc.strerror or exc}') from None
    try:
        text = raw.decode('utf-8-sig')
    except UnicodeDecodeError as exc:
        raise ContactFileError(name, f'cannot read file: not UTF-8 text (byte {exc.start})'
                               ) from None
    return parse_contact_document(text, name)


def evaluate_contact_file(contact_file: ContactFile,
                          method: Union[str, Sequence[str]] = DEFAULT_METHOD,
                          friction: Optional[float] = None, cone_edges: Optional[int] = None,
                          progress: Optional[Callable[[int, int], None]] = None,
                          **measures) -> List[Tuple[GraspId, GraspResult]]:
    """
    Evaluate every grasp of a contact file with :func:`grasp_quality.evaluate_batch`.

    Override order for the friction coefficient of a grasp: ``friction`` (the command
    line's ``--friction``) if given, else the grasp's own ``friction:``, else the file's
    ``friction:``, else :data:`DEFAULT_FRICTION`.  ``cone_edges`` if given overrides the
    file's ``cone_edges:``.

    Parameters
    ----------
    contact_file : ContactFile
        From :func:`load_contact_file`.
    method : str or sequence of str
        Method(s), primary first, as for :func:`grasp_quality.evaluate`.
    friction : float, optional
        Friction coefficient for every grasp, overriding the file.
    cone_edges : int, optional
        Cone edges, overriding the file.
    progress : callable(done, total), optional
        Passed to :func:`grasp_quality.evaluate_batch`.
    **measures
        The planner measures (``uncertainty``, ``min_friction``, ``task_wrench``), passed to
        :func:`grasp_quality.evaluate_batch`.

    Returns
    -------
    list of (id, GraspResult)
        One entry per grasp, in file order; invalid grasps have ``error`` set.

    Raises
    ------
    ValueError
        For an unknown method.

    """
    methods = resolve_methods(method)
    edges = contact_file.cone_edges if cone_edges is None else cone_edges
    results: List[Optional[GraspResult]] = [None] * len(contact_file.grasps)
    # Grasps go to the core in batches of one contact-array shape (usually one batch for
    # the whole file): evaluate_batch then gets (B, n, d) arrays.
    groups: Dict[Tuple[Tuple[int, ...], Tuple[int, ...]], List[int]] = {}
    for index, spec in enumerate(contact_file.grasps):
        if not spec.error_code:
            groups.setdefault((spec.points.shape, spec.normals.shape), []).append(index)
        else:
            results[index] = GraspResult.invalid(methods[0], spec.error_code, spec.error_detail,
                                                 n_contacts=spec.points.shape[0])
    total = sum(len(indices) for indices in groups.values())
    done = 0
    for indices in groups.values():
        specs = [contact_file.grasps[i] for i in indices]
        if friction is not None:
            frictions = np.full(len(specs), float(friction))
        else:
            frictions = np.array([contact_file.friction if spec.friction is None
                                  else spec.friction for spec in specs], dtype=np.float64)

        def report(count: int, _: int, offset: int = done) -> None:
            if progress is not None:
                progress(offset + count, total)

        batch = evaluate_batch(
            np.stack([spec.points for spec in specs]),
            np.stack([spec.normals for spec in specs]), frictions, cone_edges=edges,
            method=methods, normal_direction=contact_file.normals,
            torque_origin=contact_file.torque_origin,
            object_radius=contact_file.object_radius, progress=report, **measures)
        for index, result in zip(indices, batch):
            results[index] = result
        done += len(indices)
    return [(spec.id, result) for spec, result in zip(contact_file.grasps, results)]
