"""
The minimum friction coefficient at which a grasp is force closure.

``min_friction`` is the smallest mu, common to all contacts, at which the grasp with m-edge
cones is force closure by the exact test (``rank(W) = D`` and ``N t*(mu) > MARGIN_TOL``),
within ``RELATIVE_TOL`` (1e-7) relative: 0 when the grasp is force closure without friction,
``inf`` when it is not at ``MU_MAX`` = 10.  Force closure is monotone in mu (the cone at mu_1
< mu_2 lies inside the cone at mu_2: its edges are convex combinations of z and mu_2's
edges), so the set of force-closure mu is an interval ``(mu*, inf)`` and the answer is the
upper end of a bracket ``[low, high]``, ``high - low <= RELATIVE_TOL * high``, with the grasp
force closure at ``high`` and not at ``low``.

* ``engine='fast'``: a safeguarded Illinois (regula falsi) search on ``g(mu) = N t*(mu) -
  MARGIN_TOL``, grasp by grasp in one compiled loop (:func:`search_kernel`), each trial the
  exact test's LP (:mod:`.kernels`' margin LP) at that mu.  The secant step of the bracket's
  two ends is taken in 1 / mu, in which g is nearly linear, and converges superlinearly; a trial is
  kept ``RELATIVE_TOL / 2`` inside the bracket so that a good estimate closes it, and every
  fourth round bisects, so the bracket at least halves every four rounds.  About 8 to 12
  exact LPs per grasp, against about 27 for bisection.
* ``engine='reference'``: bisection with the scipy exact test (:func:`.exact.exact`), the
  straightforward way.
"""

import math
from typing import Optional

import numba
import numpy as np
from numpy.typing import ArrayLike

from . import batched
from .contacts import InvalidGraspError, make_grasp, NORMAL_DIRECTIONS
from .contacts import validate_shared_arguments
from .exact import exact
from .kernels import grasp_wrenches, workspace
from .qr_rank import fast_rank
from .simplex import INFEASIBLE, OPTIMAL, solve_standard_lp
from .tolerances import MARGIN_TOL
from .wrenches import primitive_wrenches

#: Friction above which the search gives up: ``min_friction`` is inf if not force closure here.
MU_MAX = 10.0
#: Width of the final bracket, relative to its upper end.
RELATIVE_TOL = 1e-7
#: |N t*| below which a trial is taken as flat (equilibrium only, t* = 0 over a range of mu).
FLAT_MARGIN = 1e-12


@numba.njit(cache=True, nogil=True)
def _closure_at(points, normals, mu, cone_edges, origin, radius, friction, edges, matrix, lp,
                contact_of, tableau, basis, x, target):
    """
    Decide the exact test at common friction mu on workspaces of the right width.

    Returns (status, closure, g): status 0, or 1 when the LP hit the iteration cap; g is
    ``N t* - MARGIN_TOL`` (-inf when no null vector sums to one).  Within the marginal band
    the verdict is *not force closure*, as the exact test's; unlike the batched exact kernel
    this one does not classify such grasps further (marginal or robustly in equilibrium),
    which costs N more LPs and does not change the verdict.
    """
    rows, columns = matrix.shape
    friction[:] = mu
    grasp_wrenches(points, normals, friction, cone_edges, origin, radius, edges, matrix,
                   contact_of)
    for a in range(rows):
        centroid = matrix[a].mean()
        target[a] = -centroid
        for j in range(columns):
            lp[a, j] = matrix[a, j] - centroid
    status, objective = solve_standard_lp(lp, target, tableau, basis, x)
    if status == INFEASIBLE:
        return 0, False, -np.inf
    if status != OPTIMAL:
        return 1, False, np.nan
    gap = (1.0 - objective) - MARGIN_TOL       # N t* = 1 - z*
    if gap <= 0.0 or columns < rows + 1:
        return 0, False, gap
    return 0, fast_rank(matrix) == rows, gap


@numba.njit(cache=True, nogil=True)
def search_kernel(points, normals, cone_edges, origin, radius, mu_max, relative_tol):
    """
    Search every grasp's min_friction (see the module docstring).

    Parameters
    ----------
    points, normals : (B, n, d) float64 ndarray
        Contact points and unit inward normals.
    cone_edges : int
        Edges of a spatial frictional cone.
    origin : (d,) float64 ndarray
        Torque origin.
    radius : (B,) float64 ndarray
        Torque scale of each grasp.
    mu_max, relative_tol : float
        MU_MAX and RELATIVE_TOL.

    Returns
    -------
    value : (B,) float64 ndarray
        min_friction.
    status : (B,) int64 ndarray
        0, or 1 where an LP hit the iteration cap (the reference path's).
    rounds : (B,) int64 ndarray
        Exact LPs solved per grasp.

    """
    batch, count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    friction = np.empty(count)
    columns = count * (cone_edges if dimension == 3 else 2)
    cone = workspace(rows, columns, dimension)
    bare = workspace(rows, count, dimension)
    value = np.full(batch, np.inf)
    status = np.zeros(batch, dtype=np.int64)
    rounds = np.zeros(batch, dtype=np.int64)
    for b in range(batch):
        p, z, r = points[b], normals[b], radius[b]
        failed, closure, _ = _closure_at(p, z, 0.0, cone_edges, origin, r, friction, *bare)
        rounds[b] = 1
        if failed or closure:
            status[b] = failed
            value[b] = 0.0
            continue
        failed, closure, high_gap = _closure_at(p, z, mu_max, cone_edges, origin, r, friction,
                                                *cone)
        rounds[b] = 2
        if failed or not closure:
            status[b] = failed
            continue
        low, high, low_gap, last = 0.0, mu_max, np.nan, 0
        previous, previous_gap = np.nan, np.nan     # the high before this one
        step, since_halved, reference_width = 0, 0, high
        while high - low > relative_tol * high:
            if low > 0.0 and np.isfinite(low_gap) and high_gap > low_gap and since_halved < 3:
                # Regula falsi in 1 / mu: g is close to a - C / mu (measured on the Fig. 3
                # grasps), so the step lands near the root at once.
                inverse = 1.0 / high + high_gap * (1.0 / low - 1.0 / high) / (high_gap - low_gap)
                trial = 1.0 / inverse
            elif np.isfinite(previous_gap) and previous_gap > high_gap and since_halved < 3:
                # No informative lower end: extrapolate the last two force-closure trials in
                # 1 / mu (below the root g can be flat at N t* = 0, equilibrium only).
                inverse = 1.0 / high + high_gap * (1.0 / high - 1.0 / previous) / (
                    previous_gap - high_gap)
                trial = max(1.0 / inverse, 0.0625 * high)
            elif low > 0.0:
                trial = 0.5 * (low + high)
            else:
                trial = 0.1 * high
            margin = 0.5 * relative_tol * high
            trial = min(max(trial, low + margin), high - margin)
            failed, closure, gap = _closure_at(p, z, trial, cone_edges, origin, r, friction,
                                               *cone)
            step += 1
            if failed:
                status[b] = 1
                break
            if closure:
                if last == 1:
                    low_gap *= 0.5        # Illinois: the end kept twice has its g halved
                previous, previous_gap = high, high_gap
                high, high_gap, last = trial, max(gap, 0.0), 1
            else:
                if last == -1:
                    high_gap *= 0.5
                # A trial with N t* ~ 0 (flat: equilibrium only) or not force closure with
                # g > 0 (rank-deficient) tells the secant nothing.
                informative = abs(gap + MARGIN_TOL) > FLAT_MARGIN
                low, low_gap, last = trial, (gap if informative else np.nan), -1
            if high - low <= 0.5 * reference_width:
                reference_width, since_halved = high - low, 0
            else:
                since_halved += 1
        rounds[b] += step
        value[b] = high
    return value, status, rounds


def _reference_one(points, normals, cone_edges, normal_direction, torque_origin,
                   object_radius) -> float:
    """Bisection with the scipy exact test, for one grasp."""
    def closure(mu: float) -> bool:
        grasp = make_grasp(points, normals, mu, cone_edges, normal_direction, torque_origin,
                           object_radius or None)
        return exact(primitive_wrenches(grasp)).force_closure

    if closure(0.0):
        return 0.0
    if not closure(MU_MAX):
        return math.inf
    low, high = 0.0, MU_MAX
    while high - low > RELATIVE_TOL * high:
        middle = 0.5 * (low + high)
        if closure(middle):
            high = middle
        else:
            low = middle
    return high


def min_friction(points: ArrayLike, normals: ArrayLike, cone_edges: int = 12,
                 normal_direction: str = 'outward', torque_origin: Optional[ArrayLike] = None,
                 object_radius: Optional[float] = None, engine: str = 'fast') -> np.ndarray:
    """
    Return the minimum common friction coefficient of each grasp of a group.

    Parameters
    ----------
    points, normals : (G, n, d) array_like
        Contact points and normals of valid grasps (their own friction plays no part).
    cone_edges, normal_direction, torque_origin, object_radius
        As for :func:`grasp_quality.evaluate`.
    engine : {'fast', 'reference'}
        The compiled search or scipy bisection.

    Returns
    -------
    (G,) float64 ndarray
        min_friction per grasp (see the module docstring); NaN for a grasp whose contacts
        are invalid.

    Raises
    ------
    InvalidGraspError
        For invalid shared arguments or arrays of the wrong shape.

    """
    if normal_direction not in NORMAL_DIRECTIONS:
        raise InvalidGraspError(
            f"normal_direction must be 'outward' or 'inward', got {normal_direction!r}")
    points = np.ascontiguousarray(points, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64)
    if points.ndim != 3 or normals.shape != points.shape or points.shape[2] not in (2, 3):
        raise InvalidGraspError(f'points and normals must have one shape (G, n, 2 or 3), got '
                                f'{points.shape} and {normals.shape}')
    count, n, dimension = points.shape
    cone_edges, origin, radius = validate_shared_arguments(cone_edges, torque_origin,
                                                           object_radius, dimension)
    if engine == 'reference':
        return np.array([_reference_one(points[b], normals[b], cone_edges, normal_direction,
                                        origin, radius) for b in range(count)])
    if engine != 'fast':
        raise ValueError(f"engine must be 'fast' or 'reference', got {engine!r}")
    sign = -1.0 if normal_direction == 'outward' else 1.0
    good, unit, scale = batched.prepare_group(points, normals, np.ones((count, n)), cone_edges,
                                              sign, origin, radius)
    result = np.full(count, np.nan)
    rows = np.flatnonzero(good)
    value, status, _ = search_kernel(points[rows], unit[rows], cone_edges, origin, scale[rows],
                                     MU_MAX, RELATIVE_TOL)
    for k in np.flatnonzero(status).tolist():
        value[k] = _reference_one(points[rows[k]], normals[rows[k]], cone_edges,
                                  normal_direction, origin, radius)
    result[rows] = value
    return result
