"""
The public entry points: :func:`evaluate` (one grasp) and :func:`evaluate_batch` (many).

Data flows one way: arguments -> validation -> primitive wrenches -> the requested
methods -> a result.  Two engines compute the same verdicts:

* ``engine='fast'`` (default): grasps are grouped by shape, validated and turned into
  wrenches with vectorised numpy, and their LPs solved by the compiled kernels of
  :mod:`.batched`, in chunks of ``chunk_size`` grasps so memory stays bounded.  Grasps the
  kernels leave undecided (near a boundary, Prop. 5's m_ball case, mixed frictional and
  frictionless contacts) and epsilon go through the reference functions.
* ``engine='reference'``: one :func:`~.contacts.make_grasp` and one
  ``scipy.optimize.linprog`` call per LP, per grasp - the straightforward implementation
  the tests compare the fast engine against.
"""

import functools
import math
import time
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from . import batched
from .central_axis import p3, p4
from .contacts import (Grasp, InvalidGraspError, make_grasp, NORMAL_DIRECTIONS,
                       validate_cone_edges, validate_shared_arguments)
from .epsilon import epsilon
from .exact import exact
from .ray_shooting import ray_shooting
from .results import (BatchResult, construct, GraspResult, MethodOutcome, METHODS,
                      VALUE_FIELDS)
from .wrenches import primitive_wrenches

_METHOD_FUNCTIONS: Dict[str, Callable] = {
    'p3': p3,
    'p4': p4,
    'exact': exact,
    'ray_shooting': ray_shooting,
    'epsilon': epsilon,
}

MethodSpec = Union[str, Sequence[str]]
# Position of each method's value column in METHODS order.
_METHOD_INDEX = {method: k for k, method in enumerate(METHODS)}
_VALUE_COLUMNS = tuple(VALUE_FIELDS[method] for method in METHODS)
ProgressCallback = Callable[[int, int], None]


def resolve_methods(method: MethodSpec) -> Tuple[str, ...]:
    """
    Turn a method specification into a tuple of method names, primary first.

    Parameters
    ----------
    method : str or sequence of str
        One name, a comma-separated list, ``'all'``, or a sequence of names.

    Returns
    -------
    tuple of str
        Distinct method names in the order given.

    Raises
    ------
    ValueError
        For an empty specification or an unknown name.

    """
    names = method.split(',') if isinstance(method, str) else list(method)
    resolved: List[str] = []
    for name in (n.strip() for n in names):
        expanded = METHODS if name == 'all' else (name,)
        for item in expanded:
            if item not in _METHOD_FUNCTIONS:
                raise ValueError(f'unknown method {item!r}; choose from '
                                 f"{', '.join(METHODS)} or 'all'")
            if item not in resolved:
                resolved.append(item)
    if not resolved:
        raise ValueError('no method given')
    return tuple(resolved)


def _result(grasp: Grasp, methods: Tuple[str, ...],
            outcomes: Dict[str, MethodOutcome], elapsed_s: float) -> GraspResult:
    primary = outcomes[methods[0]]
    friction = grasp.friction.tolist()
    uniform = friction.count(friction[0]) == len(friction)
    values = {VALUE_FIELDS[m]: float(o.value) for m, o in outcomes.items()}
    return GraspResult(
        method=methods[0], force_closure=primary.force_closure,
        quality=float(primary.value),
        marginal=any(o.marginal for o in outcomes.values()),
        verdicts={m: o.force_closure for m, o in outcomes.items()},
        reasons={m: o.reason for m, o in outcomes.items()},
        n_contacts=grasp.n_contacts, dimension=grasp.dimension,
        friction=friction[0] if uniform else tuple(friction),
        cone_edges=grasp.cone_edges, torque_origin=tuple(grasp.torque_origin.tolist()),
        object_radius=grasp.object_radius, eval_time_us=elapsed_s * 1e6, **values)


def evaluate_grasp(grasp: Grasp, methods: Tuple[str, ...]) -> GraspResult:
    """
    Run the given methods on a validated grasp.

    Parameters
    ----------
    grasp : Grasp
        Output of :func:`~.contacts.make_grasp`.
    methods : tuple of str
        Method names, primary first (see :func:`resolve_methods`).

    Returns
    -------
    GraspResult
        Verdicts and values of every method.

    """
    start = time.perf_counter()
    wrenches = primitive_wrenches(grasp)
    outcomes = {m: _METHOD_FUNCTIONS[m](wrenches) for m in methods}
    return _result(grasp, methods, outcomes, time.perf_counter() - start)


ENGINES = ('fast', 'reference')
DEFAULT_CHUNK = 2048

_EQUILIBRIUM_REASON = ('equilibrium only: the wrenches balance within a '
                       '{detail}-dimensional subspace, and the others lie on one side of it')
#: Reasons of the compiled decisions, by method and outcome code.
_FAST_REASONS = {
    'p3': {
        batched.CLOSURE: 'LP (11) feasible, rank(M) = {detail}; torques positively span',
        batched.ONE_SIDED: 'LP (11) feasible, rank(M) = {detail}; all moments about N_P '
                           'of one sign: torques do not positively span',
        batched.IN_SUBSPACE: 'LP (11) feasible, rank(M) = {detail}; all wrenches lie in a '
                             'proper subspace: torques do not positively span',
        batched.LP_INFEASIBLE: 'LP (11) infeasible: no pure force -z through contact 0',
    },
    'p4': {
        batched.CLOSURE: 'all LPs feasible, rank(W) = {detail}',
        batched.LP_INFEASIBLE: 'LP (11) infeasible at contact {detail}',
        batched.RANK_DEFICIENT: 'all LPs feasible but rank(W) = {detail} < D (contacts '
                                'collinear or degenerate)',
    },
    'exact': {
        batched.CLOSURE: 'strictly positive null vector, N t* = {gap:.6g}',
        batched.NOT_CLOSURE: 'no strictly positive null vector, N t* = {gap:.3g}',
        batched.RANK_DEFICIENT: 'rank(W) = {detail} < D',
        batched.EQUILIBRIUM: _EQUILIBRIUM_REASON,
    },
    'ray_shooting': {
        batched.CLOSURE: 'z* = {z:.6g} < 1',
        batched.NOT_CLOSURE: 'z* = {z:.6g} >= 1',
        batched.RANK_DEFICIENT: 'rank(W) = {detail} < D',
        batched.EQUILIBRIUM: 'z* = 1: ' + _EQUILIBRIUM_REASON,
    },
}
_TOO_FEW_REASON = 'too few primitive wrenches to positively span wrench space'


class _Columns:
    """Output columns of a batch, filled group by group."""

    def __init__(self, count: int, methods: Tuple[str, ...]) -> None:
        self.methods = methods
        nan = np.full(count, np.nan)
        self.values = {VALUE_FIELDS[m]: nan.copy() for m in METHODS}
        self.verdicts = {m: np.zeros(count, dtype=bool) for m in methods}
        self.reasons: Dict[str, List[str]] = {m: [''] * count for m in methods}
        self.marginal = np.zeros(count, dtype=bool)
        self.valid = np.zeros(count, dtype=bool)
        self.object_radius = nan.copy()
        self.eval_time_us = np.zeros(count)
        self.n_contacts = np.zeros(count, dtype=np.int64)
        self.dimension = np.zeros(count, dtype=np.int64)
        self.friction: List = [np.nan] * count
        self.errors: List[Optional[str]] = [None] * count

    def put_result(self, index: int, result: GraspResult) -> None:
        """Store a reference-path result (valid or not) at ``index``."""
        self.n_contacts[index] = result.n_contacts
        self.dimension[index] = result.dimension
        self.eval_time_us[index] = result.eval_time_us
        if not result.valid:
            self.errors[index] = result.error
            return
        self.valid[index] = True
        self.marginal[index] = result.marginal
        self.object_radius[index] = result.object_radius
        self.friction[index] = result.friction
        for method in self.methods:
            self.put_outcome(index, method, MethodOutcome(
                result.verdicts[method], result.value(method), False,
                result.reasons[method]))

    def put_outcome(self, index: int, method: str, outcome: MethodOutcome) -> None:
        """Store one method's reference outcome for grasp ``index``."""
        self.verdicts[method][index] = outcome.force_closure
        self.values[VALUE_FIELDS[method]][index] = outcome.value
        self.reasons[method][index] = outcome.reason
        self.marginal[index] |= outcome.marginal

    def result(self, shared_fields: Dict[str, Any]) -> BatchResult:
        """Build the BatchResult; ``shared_fields``: its cone_edges and torque_origin."""
        primary = self.methods[0]
        quality = self.values[VALUE_FIELDS[primary]].copy()
        quality[~self.valid] = np.nan
        return BatchResult(
            method=primary, methods=self.methods,
            force_closure=self.verdicts[primary] & self.valid, quality=quality,
            marginal=self.marginal, valid=self.valid, object_radius=self.object_radius,
            eval_time_us=self.eval_time_us, n_contacts=self.n_contacts,
            dimension=self.dimension, friction=self.friction,
            verdicts=self.verdicts, reasons=self.reasons, errors=self.errors,
            **shared_fields, **self.values)


def _shared_fields(cone_edges, torque_origin) -> Dict[str, Any]:
    """
    Return the ``cone_edges`` and ``torque_origin`` of a BatchResult, as given.

    Values that are no number of edges or no point read as 0 and (): every grasp is then
    invalid, and its error says what is wrong with them.
    """
    try:
        edges = validate_cone_edges(cone_edges)
    except InvalidGraspError:
        edges = 0
    try:
        origin = () if torque_origin is None else tuple(
            float(c) for c in np.asarray(torque_origin, dtype=np.float64).reshape(-1))
    except (TypeError, ValueError):
        origin = ()
    return {'cone_edges': edges, 'torque_origin': origin}


class _Settings:
    """The batch-wide arguments, and the reference evaluation of one grasp."""

    def __init__(self, cone_edges, normal_direction, torque_origin, object_radius,
                 methods) -> None:
        self.cone_edges = cone_edges
        self.normal_direction = normal_direction
        self.torque_origin = torque_origin
        self.object_radius = object_radius
        self.methods = methods
        self.sign = -1.0 if normal_direction == 'outward' else 1.0
        self.result_fields = _shared_fields(cone_edges, torque_origin)
        self._shared: Dict[int, Optional[tuple]] = {}

    def grasp(self, points, normals, friction) -> Grasp:
        return make_grasp(points, normals, friction, self.cone_edges,
                          self.normal_direction, self.torque_origin, self.object_radius)

    def reference(self, points, normals, friction) -> GraspResult:
        try:
            grasp = self.grasp(points, normals, friction)
        except InvalidGraspError as error:
            shape = np.shape(points)
            return GraspResult.invalid(
                self.methods[0], str(error), n_contacts=shape[0] if len(shape) else 0,
                dimension=shape[1] if len(shape) == 2 else 0)
        return evaluate_grasp(grasp, self.methods)

    def shared(self, dimension: int) -> Optional[tuple]:
        """
        Return the validated shared arguments for this dimension, None if they are invalid.

        ``(cone_edges, origin, radius)`` as :func:`~.contacts.validate_shared_arguments`
        returns them, memoised; when None, make_grasp explains each grasp's rejection.
        """
        if dimension not in self._shared:
            try:
                self._shared[dimension] = validate_shared_arguments(
                    self.cone_edges, self.torque_origin, self.object_radius, dimension)
            except (TypeError, ValueError):
                self._shared[dimension] = None
        return self._shared[dimension]


def _regular_groups(points, normals, friction, count: int):
    """
    Split the batch into groups of equal shape, and grasps that fit no array.

    Returns
    -------
    groups : list of (indices, points, normals, friction)
        ``(G,)`` indices into the batch and float64 arrays (G, n, d), (G, n, d), (G, n).
    irregular : list of int
        Grasps whose arrays could not be formed (the reference path explains why).

    """
    if isinstance(points, np.ndarray) and points.ndim == 3 and \
            isinstance(normals, np.ndarray) and normals.shape == points.shape and \
            points.shape[1] > 0 and points.shape[2] in (2, 3):
        shape = points.shape[:2]
        try:
            friction_array = np.asarray(friction, dtype=np.float64)
            if friction_array.ndim == 1 and friction_array.shape[0] == count:
                friction_array = friction_array[:, None]
            friction_array = np.broadcast_to(friction_array, shape)
        except (TypeError, ValueError):
            pass
        else:
            return [(np.arange(count), points.astype(np.float64, copy=False),
                     normals.astype(np.float64, copy=False), friction_array)], []
    friction_list = _per_grasp(friction, count, 'friction')
    normal_list = _per_grasp(normals, count, 'normals')
    by_shape: Dict[tuple, List[int]] = {}
    arrays = []
    irregular = []
    for index in range(count):
        try:
            p = np.asarray(points[index], dtype=np.float64)
            q = np.asarray(normal_list[index], dtype=np.float64)
            f = np.asarray(friction_list[index], dtype=np.float64)
        except (TypeError, ValueError):
            irregular.append(index)
            arrays.append(None)
            continue
        if (p.ndim != 2 or p.shape != q.shape or p.shape[0] == 0
                or p.shape[1] not in (2, 3) or f.shape not in ((), (p.shape[0],))):
            irregular.append(index)
            arrays.append(None)
            continue
        arrays.append((p, q, np.broadcast_to(f, p.shape[:1])))
        by_shape.setdefault(p.shape, []).append(index)
    groups = []
    for indices in by_shape.values():
        groups.append((np.array(indices), np.stack([arrays[i][0] for i in indices]),
                       np.stack([arrays[i][1] for i in indices]),
                       np.stack([arrays[i][2] for i in indices])))
    return groups, irregular


def _per_grasp(value, count: int, name: str) -> list:
    """Broadcast a batch argument to one entry per grasp."""
    # Test for sequences first: np.ndim cannot look at a ragged list of arrays.
    if not isinstance(value, (list, tuple, np.ndarray)):
        return [value] * count
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return [value] * count
    if len(value) != count:
        raise ValueError(f'{name} has {len(value)} entries for {count} grasps')
    return list(value)


def _fast_reason(method: str, code: int, detail: int, gap: float, z_star: float) -> str:
    """Explain a compiled decision."""
    if code == batched.TOO_FEW:
        return _TOO_FEW_REASON
    template = _FAST_REASONS[method][code]
    if code in (batched.CLOSURE, batched.NOT_CLOSURE) and method in ('exact',
                                                                     'ray_shooting'):
        return template.format(gap=gap, z=z_star)
    return template.format(detail=detail)


def _fill_fast(columns: _Columns, indices, method: str, code, value, detail, gap, z_star):
    """Store the compiled decisions of one method; return the chunk rows left undecided."""
    decided = code != batched.NEEDS_REFERENCE
    rows = indices[decided]
    columns.verdicts[method][rows] = code[decided] == batched.CLOSURE
    columns.values[VALUE_FIELDS[method]][rows] = value[decided]
    reasons = columns.reasons[method]
    cache: Dict[tuple, str] = {}
    exact_like = method in ('exact', 'ray_shooting')
    for row, c, d, g, z in zip(rows.tolist(), code[decided].tolist(),
                               detail[decided].tolist(), gap[decided].tolist(),
                               z_star[decided].tolist()):
        if exact_like and c in (batched.CLOSURE, batched.NOT_CLOSURE):
            reasons[row] = _fast_reason(method, c, d, g, z)
            continue
        text = cache.get((c, d))
        if text is None:
            text = cache[(c, d)] = _fast_reason(method, c, d, g, z)
        reasons[row] = text
    return np.flatnonzero(~decided)


def _evaluate_chunk(columns: _Columns, indices, points, unit_normals, friction, radius,
                    origin, settings: _Settings) -> None:
    """Evaluate a chunk of valid, prepared grasps sharing shape and cone layout."""
    start = time.perf_counter()
    count = points.shape[0]
    zeros = np.zeros(count)
    pending: Dict[int, List[str]] = {}
    for method in settings.methods:
        if method == 'epsilon':
            undecided = np.arange(count)
        else:
            code, value, detail, z_star = batched.run_group(
                method, points, unit_normals, friction, int(settings.cone_edges), origin,
                radius)
            gap = 1.0 - z_star if method in ('exact', 'ray_shooting') else zeros
            undecided = _fill_fast(columns, indices, method, code, value, detail, gap,
                                   z_star)
        for row in undecided.tolist():
            pending.setdefault(row, []).append(method)
    elapsed = time.perf_counter() - start
    columns.eval_time_us[indices] = elapsed / count * 1e6
    columns.valid[indices] = True
    columns.object_radius[indices] = radius
    uniform = (friction == friction[:, :1]).all(axis=1)
    first = friction[:, 0].tolist()
    for row, index in enumerate(indices.tolist()):
        columns.friction[index] = (first[row] if uniform[row]
                                   else tuple(friction[row].tolist()))
    for row, methods in pending.items():
        started = time.perf_counter()
        wrenches = primitive_wrenches(_prepared_grasp(
            points[row], unit_normals[row], friction[row], settings.cone_edges, origin,
            radius[row]))
        for method in methods:
            columns.put_outcome(int(indices[row]), method, _METHOD_FUNCTIONS[method](wrenches))
        columns.eval_time_us[indices[row]] += (time.perf_counter() - started) * 1e6


def _evaluate_group(columns: _Columns, indices, points, normals, friction,
                    settings: _Settings, chunk_size: int, report) -> None:
    count, n, dimension = points.shape
    columns.n_contacts[indices] = n
    columns.dimension[indices] = dimension
    shared = settings.shared(dimension)
    if shared is None:
        for row in range(count):
            columns.put_result(int(indices[row]), settings.reference(
                points[row], normals[row], friction[row]))
        report(count)
        return
    cone_edges, origin, given_radius = shared
    sign = -1.0 if settings.normal_direction == 'outward' else 1.0
    good, unit, radius = batched.prepare_group(
        points, normals, np.ascontiguousarray(friction), cone_edges, sign, origin,
        given_radius)
    frictional = (friction > 0).all(axis=1)
    if good.all() and frictional.all():            # the common case: one layout
        layouts = [np.arange(count)]
    else:
        for row in np.flatnonzero(~good):
            columns.put_result(int(indices[row]),
                               settings.reference(points[row], normals[row], friction[row]))
        report(int((~good).sum()))
        frictionless = (friction == 0).all(axis=1)
        for row in np.flatnonzero(good & ~frictional & ~frictionless):
            columns.put_result(int(indices[row]),
                               settings.reference(points[row], normals[row], friction[row]))
        report(int((good & ~frictional & ~frictionless).sum()))
        layouts = [np.flatnonzero(good & frictional), np.flatnonzero(good & frictionless)]
    for rows in layouts:
        for start in range(0, rows.size, chunk_size):
            chunk = rows[start:start + chunk_size]
            _evaluate_chunk(columns, indices[chunk], points[chunk], unit[chunk],
                            np.ascontiguousarray(friction[chunk]), radius[chunk], origin,
                            settings)
            report(chunk.size)


class _OneGrasp(NamedTuple):
    """The compiled decisions of one grasp, before they are shaped into a result."""

    values: List[float]             # per METHODS entry, NaN where not computed
    verdicts: Dict[str, bool]
    reasons: Dict[str, str]
    radius: float
    elapsed_us: float
    friction: Union[float, Tuple[float, ...]]
    count: int
    dimension: int


def _decide_one_grasp(points, normals, friction, settings: _Settings) -> Optional[_OneGrasp]:
    """
    Decide one grasp straight from the kernels, or return None.

    The query of a planner's loop: a valid (n, d) grasp with one cone layout, no epsilon, and
    every kernel decided.  One compiled call per method (:func:`.batched.one_grasp`)
    validates and decides it, with none of the group and column bookkeeping, which costs
    more than the kernels for one grasp; anything else returns None and takes the general
    path, which gives the same result.
    """
    methods = settings.methods
    if 'epsilon' in methods:
        return None
    try:
        p = np.ascontiguousarray(points, dtype=np.float64)
        q = np.ascontiguousarray(normals, dtype=np.float64)
        if isinstance(friction, float):
            f = np.full(p.shape[0] if p.ndim else 0, friction)
        else:
            f = np.ascontiguousarray(friction, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if p.ndim != 2 or p.shape != q.shape or p.shape[0] == 0 or p.shape[1] not in (2, 3):
        return None
    count, dimension = p.shape
    if f.ndim == 0:
        f = np.full(count, float(f))
    elif f.shape != (count,):
        return None
    shared = settings.shared(dimension)
    if shared is None:
        return None
    cone_edges, origin, given_radius = shared
    return _decide(batched.one_grasp, (p, q, f, cone_edges, settings.sign, origin, given_radius),
                   settings.methods, count, dimension, lambda: f)


def _decide_rows(rows, friction, settings: _Settings) -> Optional[_OneGrasp]:
    """
    :func:`_decide_one_grasp` for a grasp given as contact rows (see :meth:`evaluate_rows`).

    The rows go to the kernel as they are, split there; a float64 C-contiguous array
    costs no conversion at all.
    """
    if 'epsilon' in settings.methods or not isinstance(friction, (float, int)):
        return None
    count, width = rows.shape
    if count == 0:
        return None
    try:
        rows = np.ascontiguousarray(rows, dtype=np.float64)
    except (TypeError, ValueError):     # not numbers: the general path explains
        return None
    dimension = width // 2
    shared = settings.shared(dimension)
    if shared is None:
        return None
    cone_edges, origin, given_radius = shared
    default = float(friction)
    return _decide(batched.one_grasp_rows,
                   (rows, default, cone_edges, settings.sign, origin, given_radius),
                   settings.methods, count, dimension,
                   lambda: rows[:, 2 * dimension] if width % 2 else np.full(count, default))


def _decide(kernel: Callable[..., tuple], arguments: tuple, methods: Tuple[str, ...],
            count: int, dimension: int, coefficients: Callable[[], np.ndarray]
            ) -> Optional[_OneGrasp]:
    """
    Run each method's one-grasp kernel; None when one of them leaves the grasp undecided.

    ``kernel(method_code, *arguments)`` returns :func:`.batched.one_grasp`'s tuple;
    ``coefficients()`` gives the contacts' friction, read only when they differ.
    """
    start = time.perf_counter()
    values = [math.nan] * len(METHODS)
    verdicts: Dict[str, bool] = {}
    reasons: Dict[str, str] = {}
    radius, first, same = 0.0, math.nan, True
    for method in methods:
        code, value, detail, z, radius, first, same = kernel(batched.METHOD_CODES[method],
                                                             *arguments)
        if code == batched.UNPREPARED or code == batched.NEEDS_REFERENCE:
            return None
        gap = 1.0 - z if method in ('exact', 'ray_shooting') else 0.0
        verdicts[method] = code == batched.CLOSURE
        values[_METHOD_INDEX[method]] = value
        reasons[method] = _fast_reason(method, code, detail, gap, z)
    elapsed_us = (time.perf_counter() - start) * 1e6
    friction = first if same else tuple(coefficients().tolist())
    return _OneGrasp(values, verdicts, reasons, radius, elapsed_us, friction, count, dimension)


def _one_grasp_result(decided: _OneGrasp, settings: _Settings) -> GraspResult:
    """Shape the decisions of one grasp into its GraspResult."""
    methods = settings.methods
    primary = methods[0]
    values: Dict[str, Optional[float]] = dict.fromkeys(_VALUE_COLUMNS)
    for method in methods:
        values[VALUE_FIELDS[method]] = decided.values[_METHOD_INDEX[method]]
    fields = settings.result_fields
    return construct(GraspResult, dict(
        method=primary, force_closure=decided.verdicts[primary],
        quality=decided.values[_METHOD_INDEX[primary]], marginal=False,
        verdicts=decided.verdicts, reasons=decided.reasons, n_contacts=decided.count,
        dimension=decided.dimension, friction=decided.friction,
        cone_edges=fields['cone_edges'],
        torque_origin=fields['torque_origin'] or (0.0,) * decided.dimension,
        object_radius=decided.radius, eval_time_us=decided.elapsed_us, error=None, **values))


def _prepared_grasp(points, unit_normals, friction, cone_edges, origin, radius) -> Grasp:
    """Wrap arrays already validated and normalised by :func:`.batched.prepare_group`."""
    arrays = [np.array(a, dtype=np.float64)
              for a in (points, unit_normals, friction, origin)]
    for array in arrays:
        array.setflags(write=False)
    return Grasp(points=arrays[0], normals=arrays[1], friction=arrays[2],
                 cone_edges=int(cone_edges), torque_origin=arrays[3],
                 object_radius=float(radius))


class BatchEvaluator:
    """
    :func:`evaluate_batch` with its batch-wide arguments checked once, for a loop of calls.

    A planner (or the node) that evaluates grasp after grasp with the same parameters keeps
    one evaluator: each call then pays only for its grasps.  ``BatchEvaluator(**kw)(points,
    normals, friction)`` equals ``evaluate_batch(points, normals, friction, **kw)``.

    Parameters
    ----------
    cone_edges, method, normal_direction, torque_origin, object_radius, engine, chunk_size
        As for :func:`evaluate_batch`.

    Raises
    ------
    ValueError
        For an unknown method, normal direction or engine (an :class:`InvalidGraspError`
        for the normal direction, as :func:`evaluate_batch` raises it).

    """

    def __init__(self, cone_edges: int = 12, method: MethodSpec = 'p3',
                 normal_direction: str = 'outward', torque_origin: Optional[ArrayLike] = None,
                 object_radius: Optional[float] = None, engine: str = 'fast',
                 chunk_size: int = DEFAULT_CHUNK) -> None:
        methods = resolve_methods(method)
        if normal_direction not in NORMAL_DIRECTIONS:
            raise InvalidGraspError(
                f"normal_direction must be 'outward' or 'inward', got {normal_direction!r}")
        if engine not in ENGINES:
            raise ValueError(f"engine must be 'fast' or 'reference', got {engine!r}")
        self.methods = methods
        self.engine = engine
        self.chunk_size = max(1, int(chunk_size))
        self._settings = _Settings(cone_edges, normal_direction, torque_origin, object_radius,
                                   methods)
        # A batch of one goes straight to the kernels, unless epsilon (qhull) is asked for.
        self._one_grasp = engine == 'fast' and 'epsilon' not in methods

    def evaluate_one(self, points: ArrayLike, normals: ArrayLike,
                     friction: ArrayLike = 0.5) -> GraspResult:
        """
        Evaluate one grasp: ``self([points], [normals], [friction])[0]``, built directly.

        A planner's (and the node's) single query: the compiled decisions go straight into
        the GraspResult, with no batch columns in between.

        Parameters
        ----------
        points : (n, d) array_like
            Contact points.
        normals : (n, d) array_like
            Surface normals.
        friction : float or (n,) array_like
            One coefficient, or one per contact.

        Returns
        -------
        GraspResult
            Invalid input gives a result with ``error`` set, as in a batch.

        """
        if self._one_grasp:
            decided = _decide_one_grasp(points, normals, friction, self._settings)
            if decided is not None:
                return _one_grasp_result(decided, self._settings)
        return self([points], [normals], [friction])[0]

    def evaluate_rows(self, rows: np.ndarray, friction: float = 0.5) -> GraspResult:
        """
        Evaluate one grasp given as contact rows, the layout a contact cloud stores.

        Parameters
        ----------
        rows : (n, 2 d) or (n, 2 d + 1) ndarray
            One row per contact: its point, its normal, then its friction coefficient if
            the rows have an odd length (spatial: 6 or 7 columns; planar: 4 or 5).
        friction : float
            The coefficient of every contact when the rows carry none.

        Returns
        -------
        GraspResult
            Equal to :meth:`evaluate_one` of the columns.

        Raises
        ------
        ValueError
            ``rows`` is not a 2-D array of 4 to 7 columns.

        """
        if not isinstance(rows, np.ndarray):
            rows = np.asarray(rows)
        if rows.ndim != 2 or rows.shape[1] not in (4, 5, 6, 7):
            raise ValueError(f'rows must have shape (n, 4 to 7), not {rows.shape}')
        if self._one_grasp:
            decided = _decide_rows(rows, friction, self._settings)
            if decided is not None:
                return _one_grasp_result(decided, self._settings)
        # Contiguous columns: the general path then meets the array layout it always sees.
        dimension = rows.shape[1] // 2
        points, normals, own = (np.ascontiguousarray(rows[:, k * dimension:(k + 1) * dimension])
                                for k in range(3))
        return self.evaluate_one(points, normals, own[:, 0] if own.shape[1] else friction)

    def stack(self, results: Sequence[GraspResult]) -> BatchResult:
        """
        Gather results of this evaluator's methods into the BatchResult a call would give.

        Parameters
        ----------
        results : sequence of GraspResult
            B results, e.g. of :meth:`evaluate_one`.

        Returns
        -------
        BatchResult
            Equal, timing aside, to calling the evaluator on the B grasps.

        """
        columns = _Columns(len(results), self.methods)
        for index, result in enumerate(results):
            columns.put_result(index, result)
        return columns.result(self._settings.result_fields)

    def __call__(self, points: Union[ArrayLike, Sequence[ArrayLike]],
                 normals: Union[ArrayLike, Sequence[ArrayLike]],
                 friction: Union[ArrayLike, Sequence[ArrayLike]] = 0.5,
                 progress: Optional[ProgressCallback] = None) -> BatchResult:
        """
        Evaluate many grasps, as :func:`evaluate_batch` (same arguments and result).

        Parameters
        ----------
        points : (B, n, d) array_like or sequence of (n_b, d) array_like
            Contact points of each grasp.
        normals : like ``points``
            Surface normals of each grasp.
        friction : float, (B,) array_like, (B, n) array_like or sequence
            One coefficient for all, one per grasp, or one per contact of each grasp.
        progress : callable(done, total), optional
            Called after each chunk with the number of grasps evaluated so far.

        Returns
        -------
        BatchResult

        """
        count = len(points)
        if len(normals) != count:
            raise ValueError(f'normals has {len(normals)} entries for {count} grasps')
        settings = self._settings
        if count == 1 and self._one_grasp:
            friction_0 = friction if isinstance(friction, float) else _per_grasp(
                friction, 1, 'friction')[0]
            decided = _decide_one_grasp(points[0], normals[0], friction_0, settings)
            if decided is not None:
                if progress is not None:
                    progress(1, 1)
                return self.stack([_one_grasp_result(decided, settings)])
        columns = _Columns(count, self.methods)
        done = [0]

        def report(amount: int) -> None:
            done[0] += amount
            if progress is not None and amount:
                progress(done[0], count)

        if self.engine == 'reference':
            friction_list = _per_grasp(friction, count, 'friction')
            for index in range(count):
                columns.put_result(index, settings.reference(points[index], normals[index],
                                                             friction_list[index]))
                if (index + 1) % 256 == 0 or index + 1 == count:
                    report((index + 1) - done[0])
            return columns.result(settings.result_fields)
        groups, irregular = _regular_groups(points, normals, friction, count)
        friction_list = None
        for index in irregular:
            if friction_list is None:
                friction_list = _per_grasp(friction, count, 'friction')
            columns.put_result(index, settings.reference(points[index], normals[index],
                                                         friction_list[index]))
        report(len(irregular))
        for indices, group_points, group_normals, group_friction in groups:
            _evaluate_group(columns, indices, group_points, group_normals, group_friction,
                            settings, self.chunk_size, report)
        return columns.result(settings.result_fields)


def evaluate_batch(points: Union[ArrayLike, Sequence[ArrayLike]],
                   normals: Union[ArrayLike, Sequence[ArrayLike]],
                   friction: Union[ArrayLike, Sequence[ArrayLike]] = 0.5,
                   cone_edges: int = 12, method: MethodSpec = 'p3',
                   normal_direction: str = 'outward',
                   torque_origin: Optional[ArrayLike] = None,
                   object_radius: Optional[float] = None,
                   progress: Optional[ProgressCallback] = None, engine: str = 'fast',
                   chunk_size: int = DEFAULT_CHUNK) -> BatchResult:
    """
    Evaluate many grasps; invalid ones are marked, the rest evaluated.

    Parameters
    ----------
    points : (B, n, d) array_like or sequence of (n_b, d) array_like
        Contact points of each grasp (grasps may differ in n and d).
    normals : like ``points``
        Surface normals of each grasp.
    friction : float, (B,) array_like, (B, n) array_like or sequence
        One coefficient for all, one per grasp, or one per contact of each grasp.
    cone_edges, method, normal_direction, torque_origin, object_radius
        As for :func:`evaluate`, shared by all grasps.
    progress : callable(done, total), optional
        Called after each chunk with the number of grasps evaluated so far.
    engine : {'fast', 'reference'}
        The compiled batched engine (default) or the per-grasp scipy reference.
    chunk_size : int
        Grasps per chunk on the fast engine; bounds memory.

    Returns
    -------
    BatchResult
        Column-wise results; ``valid[b]`` is False and ``errors[b]`` says why for each
        rejected grasp.

    Raises
    ------
    ValueError
        Only for an unknown method, normal direction or engine, or batch arguments whose
        lengths do not match; per-grasp problems are reported in the result instead.

    """
    evaluator = BatchEvaluator(cone_edges, method, normal_direction, torque_origin,
                               object_radius, engine, chunk_size)
    return evaluator(points, normals, friction, progress)


def evaluate(points: ArrayLike, normals: ArrayLike, friction: ArrayLike = 0.5,
             cone_edges: int = 12, method: MethodSpec = 'p3',
             normal_direction: str = 'outward', torque_origin: Optional[ArrayLike] = None,
             object_radius: Optional[float] = None, engine: str = 'fast') -> GraspResult:
    """
    Decide whether one grasp is force closure and how good it is.

    Parameters
    ----------
    points : (n, d) array_like
        Contact points in the object frame, d = 3 (spatial) or 2 (planar).
    normals : (n, d) array_like
        Surface normals at the contacts (outward by default; normalised).
    friction : float or (n,) array_like
        Coulomb friction coefficient, >= 0; 0 = frictionless.
    cone_edges : int
        Edges m of each linearised spatial friction cone (>= 3 when friction > 0).
    method : str or sequence of str
        'p3' (Alg. 1), 'p4' (Alg. 2), 'exact', 'ray_shooting', 'epsilon', a
        comma-separated list or sequence (first = primary), or 'all'.
    normal_direction : {'outward', 'inward'}
        Direction of the given normals.
    torque_origin : (d,) array_like, optional
        Torque reference point (default: the object-frame origin).
    object_radius : float, optional
        Torque scale r (default or 0: largest contact distance from the torque origin).
    engine : {'fast', 'reference'}
        The compiled engine (default) or the scipy reference implementation.

    Returns
    -------
    GraspResult
        ``force_closure`` and ``quality`` of the primary method, plus every computed
        method's verdict, value and reason.

    Raises
    ------
    InvalidGraspError
        (a ValueError) for invalid contacts or parameters, saying what was wrong.
    ValueError
        For an unknown method or engine.

    """
    methods = resolve_methods(method)
    if engine not in ENGINES:
        raise ValueError(f"engine must be 'fast' or 'reference', got {engine!r}")
    if engine == 'reference':
        return evaluate_grasp(make_grasp(points, normals, friction, cone_edges,
                                         normal_direction, torque_origin, object_radius),
                              methods)
    try:
        evaluator = _kept_evaluator(cone_edges, methods, normal_direction, torque_origin,
                                    object_radius)
    except TypeError:           # an unhashable argument (an array): not kept
        evaluator = BatchEvaluator(cone_edges, methods, normal_direction, torque_origin,
                                   object_radius)
    result = evaluator.evaluate_one(points, normals, friction)
    if result.error is not None:
        raise InvalidGraspError(result.error)
    return result


@functools.lru_cache(maxsize=32, typed=True)
def _kept_evaluator(cone_edges, methods, normal_direction, torque_origin,
                    object_radius) -> BatchEvaluator:
    """
    Return the evaluator of these arguments, made once.

    ``typed``: 12 and 12.0, or True and 1, are different keys, so that an argument the
    evaluator would refuse is never taken for an equal one it accepted.
    """
    return BatchEvaluator(cone_edges, methods, normal_direction, torque_origin, object_radius)
