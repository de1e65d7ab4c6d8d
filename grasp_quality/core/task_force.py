"""
The task force: the least total normal force with which the contacts balance a task wrench.

For a task wrench ``(f, tau)`` (object frame, torque about the torque origin o, not scaled by
the object radius) and the grasp's m-edge cones (edges v_ij with unit normal component)::

    task_force = min 1'lambda  s.t.  sum_ij lambda_ij v_ij = -f,
                                     sum_ij lambda_ij (c_i - o) x v_ij = -tau,  lambda >= 0

(``inf`` when no contact forces balance it).  It is defined whether or not the grasp is force
closure: a grasp from below holds a cup against gravity.  Multiply by the weight to get the
grip force needed.  Planar grasps take the task wrench ``(fx, fy, tau_z)``, three numbers, with
``(c - o) x v`` the planar moment about z.

The LP is already the standard form of the compiled simplex (:mod:`.simplex`), ``min 1'x,
A x = b, x >= 0`` with ``A = [v ; (c - o) x v]`` (the wrench matrix W at radius 1) and
``b = -(f, tau)``: one LP per grasp, in one compiled loop (``engine='fast'``), or one
``scipy.optimize.linprog`` call per grasp (``engine='reference'``).
"""

from typing import List, Optional, Tuple, Union

import numba
import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

from . import batched
from .contacts import (InvalidGraspError, inward_sign, make_grasp, validate_group,
                       validate_shared_arguments)
from .defaults import DEFAULT_CONE_EDGES, DEFAULT_NORMAL_DIRECTION
from .kernels import grasp_wrenches
from .simplex import INFEASIBLE, OPTIMAL, solve_standard_lp, tableau_workspace
from .wrenches import cone_edges as grasp_cone_edges, torques

#: Status codes of :func:`task_force_kernel` beyond the simplex's own.
SOLVED, NO_BALANCE, UNDECIDED = 0, 1, 2


def task_wrench_array(task_wrench: ArrayLike, dimension: int) -> np.ndarray:
    """
    Check a task wrench for grasps of a dimension.

    Parameters
    ----------
    task_wrench : array_like
        ``[fx, fy, fz, tx, ty, tz]`` (spatial) or ``[fx, fy, tz]`` (planar).
    dimension : int
        3 or 2.

    Returns
    -------
    (6,) or (3,) float64 ndarray

    Raises
    ------
    InvalidGraspError
        For a wrench that is not 6 (spatial) or 3 (planar) finite numbers.

    """
    length = 6 if dimension == 3 else 3
    names = 'fx, fy, fz, tx, ty, tz' if dimension == 3 else 'fx, fy, tz'
    try:
        wrench = np.array(task_wrench, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InvalidGraspError(f'task_wrench must be numbers: {error}') from None
    if wrench.shape != (length,):
        raise InvalidGraspError(f'task_wrench must have {length} components [{names}] for '
                                f'{"spatial" if dimension == 3 else "planar"} grasps, got '
                                f'{wrench.size}')
    if not np.isfinite(wrench).all():
        raise InvalidGraspError(f'task_wrench must be finite, got {wrench.tolist()}')
    return wrench


@numba.njit(cache=True, nogil=True)
def task_force_kernel(points, normals, friction, cone_edges, origin, wrench):
    """
    Solve the task-force LP of every grasp of a group.

    Parameters
    ----------
    points, normals : (B, n, d) float64 ndarray
        Contact points and unit inward normals.
    friction : (B, n) float64 ndarray
        Friction per contact (0: a single edge z).
    cone_edges : int
        Edges of a spatial frictional cone.
    origin : (d,) float64 ndarray
        Torque origin.
    wrench : (D,) float64 ndarray
        The task wrench.

    Returns
    -------
    value : (B,) float64 ndarray
        The task force (inf unless SOLVED).
    status : (B,) int64 ndarray
        SOLVED, NO_BALANCE (infeasible) or UNDECIDED (iteration cap: the reference's).

    """
    batch, count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    per_contact = cone_edges if dimension == 3 else 2
    most = count * per_contact
    edges = np.empty((most, dimension))
    matrix = np.empty((rows, most))
    contact_of = np.empty(most, dtype=np.int64)
    tableau = tableau_workspace(rows, most)
    basis = np.empty(rows, dtype=np.int64)
    x = np.empty(most)
    target = np.empty(rows)
    for a in range(rows):
        target[a] = -wrench[a]
    value = np.full(batch, np.inf)
    status = np.empty(batch, dtype=np.int64)
    for b in range(batch):
        columns = 0
        for i in range(count):
            columns += per_contact if friction[b, i] > 0.0 else 1
        if columns == most:
            grasp_wrenches(points[b], normals[b], friction[b], cone_edges, origin, 1.0,
                           edges, matrix, contact_of)
            lp_status, objective = solve_standard_lp(matrix, target, tableau, basis, x)
        else:       # some frictionless contacts: fewer columns
            own = np.empty((rows, columns))
            grasp_wrenches(points[b], normals[b], friction[b], cone_edges, origin, 1.0,
                           np.empty((columns, dimension)), own,
                           np.empty(columns, dtype=np.int64))
            lp_status, objective = solve_standard_lp(
                own, target, tableau_workspace(rows, columns), basis,
                np.empty(columns))
        if lp_status == OPTIMAL:
            value[b] = objective
            status[b] = SOLVED
        elif lp_status == INFEASIBLE:
            status[b] = NO_BALANCE
        else:
            status[b] = UNDECIDED
    return value, status


#: HiGHS methods tried in turn on one task-force LP: HiGHS's dual simplex can end with an
#: unknown model status on a nearly singular W (two contacts 1e-9 apart) that its interior
#: point method decides.
REFERENCE_METHODS = ('highs', 'highs-ipm', 'highs-ds')


def _reference_one(points, normals, friction, cone_edges, normal_direction, origin,
                   wrench) -> Tuple[float, str]:
    """
    Solve one grasp's task-force LP with scipy linprog: the straightforward task force.

    The LP's objective is bounded below by 0, so an 'infeasible' answer (HiGHS's
    'unbounded or infeasible' among them) means nothing balances the wrench: inf.  Any other
    ending is retried with the next of :data:`REFERENCE_METHODS`.

    Returns
    -------
    value : float
        The task force, inf when nothing balances the wrench, NaN when no method decided.
    error : str
        '' when decided, else what each method ended with.

    """
    grasp = make_grasp(points, normals, friction, cone_edges, normal_direction, origin)
    edges, contact_index = grasp_cone_edges(grasp.normals, grasp.friction, grasp.cone_edges)
    moments = torques(grasp.points[contact_index] - grasp.torque_origin, edges)
    matrix = np.concatenate([edges.T, moments.T], axis=0)
    endings = []
    for method in REFERENCE_METHODS:
        solution = linprog(np.ones(matrix.shape[1]), A_eq=matrix, b_eq=-wrench,
                           bounds=(0, None), method=method)
        if solution.status == 0:
            return float(solution.fun), ''
        if solution.status == 2:
            return np.inf, ''
        endings.append(f'{method}: status {solution.status} ({solution.message})')
    return np.nan, 'task-force LP undecided by every HiGHS method: ' + '; '.join(endings)


def task_force(points: ArrayLike, normals: ArrayLike, friction: ArrayLike,
               task_wrench: ArrayLike, cone_edges: int = DEFAULT_CONE_EDGES,
               normal_direction: str = DEFAULT_NORMAL_DIRECTION,
               torque_origin: Optional[ArrayLike] = None, engine: str = 'fast',
               return_errors: bool = False
               ) -> Union[np.ndarray, Tuple[np.ndarray, List[str]]]:
    """
    Return the task force of each grasp of a group.

    One grasp's LP that neither the compiled simplex nor any HiGHS method decides gets NaN
    and an error text; it never raises.

    Parameters
    ----------
    points, normals : (G, n, d) array_like
        Contact points and normals of valid grasps.
    friction : float, (G,) or (G, n) array_like
        Friction per grasp or contact.
    task_wrench : (6,) or (3,) array_like
        ``[fx, fy, fz, tx, ty, tz]``, or ``[fx, fy, tz]`` for planar grasps.
    cone_edges, normal_direction, torque_origin
        As for :func:`grasp_quality.evaluate` (the object radius plays no part).
    engine : {'fast', 'reference'}
        The compiled simplex or scipy linprog.
    return_errors : bool
        Also return each grasp's error text.

    Returns
    -------
    (G,) float64 ndarray
        The task force, inf where nothing balances the wrench, NaN for invalid contacts and
        for an LP no solver decided.
    errors : list of G str
        With ``return_errors``: '' for a decided LP, else why the LP is undecided.

    Raises
    ------
    InvalidGraspError
        For a task wrench of the wrong length, invalid shared arguments or arrays of the
        wrong shape.

    """
    points, normals = validate_group(points, normals, normal_direction)
    count, n, dimension = points.shape
    wrench = task_wrench_array(task_wrench, dimension)
    cone_edges, origin, _ = validate_shared_arguments(cone_edges, torque_origin, None,
                                                      dimension)
    friction = np.asarray(friction, dtype=np.float64)
    if friction.ndim == 1 and friction.shape[0] == count:
        friction = friction[:, None]
    friction = np.ascontiguousarray(np.broadcast_to(friction, (count, n)))
    errors = [''] * count
    if engine == 'reference':
        result = np.empty(count)
        for b in range(count):
            result[b], errors[b] = _reference_one(points[b], normals[b], friction[b],
                                                  cone_edges, normal_direction, origin, wrench)
        return (result, errors) if return_errors else result
    if engine != 'fast':
        raise ValueError(f"engine must be 'fast' or 'reference', got {engine!r}")
    sign = inward_sign(normal_direction)
    good, unit, _ = batched.prepare_group(points, normals, friction, cone_edges, sign, origin,
                                          1.0)
    result = np.full(count, np.nan)
    rows = np.flatnonzero(good)
    value, status = task_force_kernel(points[rows], unit[rows], friction[rows], cone_edges,
                                      origin, wrench)
    for k in np.flatnonzero(status == UNDECIDED).tolist():
        b = rows[k]
        value[k], errors[b] = _reference_one(points[b], normals[b], friction[b], cone_edges,
                                             normal_direction, origin, wrench)
    result[rows] = value
    return (result, errors) if return_errors else result
