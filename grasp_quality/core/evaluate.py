"""
The public entry points: :func:`evaluate` (one grasp) and :func:`evaluate_batch` (many).

Data flows one way: arguments -> validation -> primitive wrenches -> the requested
methods -> a result.  Both are a :class:`~.evaluator.BatchEvaluator` of their arguments
(see there for the two engines): :func:`evaluate_batch` calls one, :func:`evaluate` keeps
one per set of arguments and asks it for one grasp.
"""

import functools
from typing import Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike

from .contacts import InvalidGraspError, make_grasp
from .defaults import (DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD,
                       DEFAULT_NORMAL_DIRECTION)
from .evaluator import BatchEvaluator, DEFAULT_SLICE, ENGINES, ProgressCallback
from .measures import PlannerMeasures
from .methods import MethodSpec, resolve_methods
from .reference import evaluate_grasp
from .results import BatchResult, GraspResult
from .uncertainty import Uncertainty


def evaluate_batch(points: Union[ArrayLike, Sequence[ArrayLike]],
                   normals: Union[ArrayLike, Sequence[ArrayLike]],
                   friction: Union[ArrayLike, Sequence[ArrayLike]] = DEFAULT_FRICTION,
                   cone_edges: int = DEFAULT_CONE_EDGES, method: MethodSpec = DEFAULT_METHOD,
                   normal_direction: str = DEFAULT_NORMAL_DIRECTION,
                   torque_origin: Optional[ArrayLike] = None,
                   object_radius: Optional[float] = None,
                   progress: Optional[ProgressCallback] = None, engine: str = 'fast',
                   slice_size: int = DEFAULT_SLICE, *,
                   uncertainty: Optional[Uncertainty] = None, min_friction: bool = False,
                   task_wrench: Optional[ArrayLike] = None) -> BatchResult:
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
        Called after each slice with the number of grasps evaluated so far.
    engine : {'fast', 'reference'}
        The compiled batched engine (default) or the per-grasp scipy reference.
    slice_size : int
        Grasps per kernel call at most on the fast engine; bounds memory.
    uncertainty, min_friction, task_wrench
        The planner measures, as for :func:`evaluate`, of every valid grasp.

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
                               object_radius, engine, slice_size, uncertainty=uncertainty,
                               min_friction=min_friction, task_wrench=task_wrench)
    return evaluator(points, normals, friction, progress)


def evaluate(points: ArrayLike, normals: ArrayLike, friction: ArrayLike = DEFAULT_FRICTION,
             cone_edges: int = DEFAULT_CONE_EDGES, method: MethodSpec = DEFAULT_METHOD,
             normal_direction: str = DEFAULT_NORMAL_DIRECTION,
             torque_origin: Optional[ArrayLike] = None,
             object_radius: Optional[float] = None, engine: str = 'fast', *,
             uncertainty: Optional[Uncertainty] = None, min_friction: bool = False,
             task_wrench: Optional[ArrayLike] = None) -> GraspResult:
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
    uncertainty : Uncertainty, optional
        Evaluate ``uncertainty.samples`` perturbed copies of the grasp
        (:mod:`.uncertainty`): ``p_force_closure`` (the fraction the primary method calls
        force closure), its Wilson 95 % interval ``p_force_closure_low`` /
        ``p_force_closure_high`` and ``expected_margin`` (the mean of the exact test's N t*,
        0 where not force closure), see :mod:`.robustness`.
    min_friction : bool
        Also compute ``min_friction``, the least common friction coefficient at which the
        grasp is force closure by the exact test (:mod:`.min_friction`).
    task_wrench : (6,) array_like, optional
        ``[fx, fy, fz, tx, ty, tz]`` (``[fx, fy, tz]`` for planar grasps), object frame,
        torque about the torque origin: compute ``task_force``, the least total normal
        force that balances it (:mod:`.task_force`).

    Returns
    -------
    GraspResult
        ``force_closure`` and ``quality`` of the primary method, plus every computed
        method's verdict, value and reason, and the planner measures asked for (None
        otherwise).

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
    measures = {'uncertainty': uncertainty, 'min_friction': min_friction,
                'task_wrench': None if task_wrench is None else tuple(
                    np.asarray(task_wrench, dtype=np.float64).reshape(-1).tolist())}
    if engine == 'reference':
        result = evaluate_grasp(make_grasp(points, normals, friction, cone_edges,
                                           normal_direction, torque_origin, object_radius),
                                methods)
        return PlannerMeasures(method=methods[0], cone_edges=cone_edges,
                               normal_direction=normal_direction, torque_origin=torque_origin,
                               object_radius=object_radius, engine=engine,
                               **measures).add_to_one(result, points, normals, friction)
    try:
        evaluator = _kept_evaluator(cone_edges, methods, normal_direction, torque_origin,
                                    object_radius, **measures)
    except TypeError:           # an unhashable argument (an array): not kept
        evaluator = BatchEvaluator(cone_edges, methods, normal_direction, torque_origin,
                                   object_radius, **measures)
    result = evaluator.evaluate_one(points, normals, friction)
    if not result.valid:
        raise InvalidGraspError(result.error_code, result.error_detail)
    return result


# Kept for single_p3_median_us: a new evaluator per call costs 3.7 us of checks, 18 % of
# the 21 us of a Fig. 2 p3 grasp (24.6 us against 20.9 us, 2-core VM).
@functools.lru_cache(maxsize=32, typed=True)
def _kept_evaluator(cone_edges, methods, normal_direction, torque_origin, object_radius,
                    **measures) -> BatchEvaluator:
    """
    Return the evaluator of these arguments, made once.

    ``typed``: 12 and 12.0, or True and 1, are different keys, so that an argument the
    evaluator would refuse is never taken for an equal one it accepted.
    """
    return BatchEvaluator(cone_edges, methods, normal_direction, torque_origin, object_radius,
                          **measures)
