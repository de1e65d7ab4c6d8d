"""
The public entry points: :func:`evaluate` (one grasp) and :func:`evaluate_batch` (many).

Data flows one way: arguments -> :func:`~.contacts.make_grasp` (validation) ->
:func:`~.wrenches.primitive_wrenches` -> the requested methods -> a result.
"""

import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from .central_axis import p3, p4
from .contacts import Grasp, InvalidGraspError, make_grasp, NORMAL_DIRECTIONS
from .epsilon import epsilon
from .exact import exact
from .ray_shooting import ray_shooting
from .results import BatchResult, GraspResult, MethodOutcome, METHODS, VALUE_FIELDS
from .wrenches import primitive_wrenches

_METHOD_FUNCTIONS: Dict[str, Callable] = {
    'p3': p3,
    'p4': p4,
    'exact': exact,
    'ray_shooting': ray_shooting,
    'epsilon': epsilon,
}

MethodSpec = Union[str, Sequence[str]]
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
    friction = grasp.friction
    uniform = bool(np.all(friction == friction[0]))
    values = {VALUE_FIELDS[m]: float(o.value) for m, o in outcomes.items()}
    return GraspResult(
        method=methods[0], force_closure=primary.force_closure,
        quality=float(primary.value),
        marginal=any(o.marginal for o in outcomes.values()),
        verdicts={m: o.force_closure for m, o in outcomes.items()},
        reasons={m: o.reason for m, o in outcomes.items()},
        n_contacts=grasp.n_contacts, dimension=grasp.dimension,
        friction=float(friction[0]) if uniform else tuple(float(f) for f in friction),
        cone_edges=grasp.cone_edges,
        torque_origin=tuple(float(c) for c in grasp.torque_origin),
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


def evaluate(points: ArrayLike, normals: ArrayLike, friction: ArrayLike = 0.5,
             cone_edges: int = 12, method: MethodSpec = 'p3',
             normal_direction: str = 'outward', torque_origin: Optional[ArrayLike] = None,
             object_radius: Optional[float] = None) -> GraspResult:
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
        For an unknown method.

    """
    methods = resolve_methods(method)
    grasp = make_grasp(points, normals, friction, cone_edges, normal_direction,
                       torque_origin, object_radius)
    return evaluate_grasp(grasp, methods)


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


def evaluate_batch(points: Union[ArrayLike, Sequence[ArrayLike]],
                   normals: Union[ArrayLike, Sequence[ArrayLike]],
                   friction: Union[ArrayLike, Sequence[ArrayLike]] = 0.5,
                   cone_edges: int = 12, method: MethodSpec = 'p3',
                   normal_direction: str = 'outward',
                   torque_origin: Optional[ArrayLike] = None,
                   object_radius: Optional[float] = None,
                   progress: Optional[ProgressCallback] = None) -> BatchResult:
    """
    Evaluate many grasps; invalid ones are marked, the rest evaluated.

    Parameters
    ----------
    points : (B, n, d) array_like or sequence of (n_b, d) array_like
        Contact points of each grasp (grasps may differ in n).
    normals : like ``points``
        Surface normals of each grasp.
    friction : float, (B,) array_like, (B, n) array_like or sequence
        One coefficient for all, one per grasp, or one per contact of each grasp.
    cone_edges, method, normal_direction, torque_origin, object_radius
        As for :func:`evaluate`, shared by all grasps.
    progress : callable(done, total), optional
        Called from time to time with the number of grasps evaluated so far.

    Returns
    -------
    BatchResult
        Column-wise results; ``valid[b]`` is False and ``errors[b]`` says why for each
        rejected grasp.

    Raises
    ------
    ValueError
        Only for an unknown method or normal direction, or batch arguments whose lengths
        do not match; per-grasp problems are reported in the result instead.

    """
    methods = resolve_methods(method)
    if normal_direction not in NORMAL_DIRECTIONS:
        raise ValueError(
            f"normal_direction must be 'outward' or 'inward', got {normal_direction!r}")
    point_list = list(points)
    count = len(point_list)
    normal_list = _per_grasp(list(normals), count, 'normals')
    friction_list = _per_grasp(friction, count, 'friction')
    results: List[GraspResult] = []
    report_every = max(1, min(256, count // 100))
    for index in range(count):
        try:
            grasp = make_grasp(point_list[index], normal_list[index], friction_list[index],
                               cone_edges, normal_direction, torque_origin, object_radius)
        except InvalidGraspError as error:
            shape = np.shape(point_list[index])
            results.append(GraspResult.invalid(
                methods[0], str(error), n_contacts=shape[0] if len(shape) else 0,
                dimension=shape[1] if len(shape) == 2 else 0))
        else:
            results.append(evaluate_grasp(grasp, methods))
        if progress is not None and ((index + 1) % report_every == 0 or index + 1 == count):
            progress(index + 1, count)
    return BatchResult.from_results(methods[0], methods, results)
