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

* ``engine='fast'``: a safeguarded secant search on ``g(mu) = N t*(mu) - MARGIN_TOL``,
  grasp by grasp in one compiled loop (:func:`search_kernel`), each trial the exact test's LP
  (the centroid form of :mod:`.kernels`' margin LP) at that mu.  g is close to ``a - C / mu``
  (measured on the Fig. 3 grasps), so secants are taken in 1 / mu, through two trials on
  the same side of the root (g is usually kinked at the root, where the LP's optimal basis
  changes), with regula falsi and bisection as safeguards (see :func:`_bracket`).  First,
  though, each trial's optimal basis proposes the threshold itself: kept to that basis,
  g is a smooth function of mu whose root Newton finds in a few 6 x 6 solves
  (:func:`_basis_root`), and next to the threshold that root is the threshold; two trials a
  quarter of the tolerance either side of it then close the bracket.  About 7 exact LPs per
  Fig. 3 grasp (14 with the secants alone, about 30 for bisection), each trial's W(mu) built
  as A + mu B from the grasp's two parts (:func:`_wrench_parts`).  Each trial's LP starts from
  the previous trial's optimal basis (:mod:`.warm_start`), and a certified optimal basis
  stands in for the rank test where it proves ``rank(W) = D``.
* ``engine='reference'``: bisection with the scipy exact test (:func:`.exact.exact`), the
  straightforward way.
"""

import math
from typing import Optional

import numba
import numpy as np
from numpy.typing import ArrayLike

from . import batched
from .contacts import inward_sign, make_grasp, validate_group, validate_shared_arguments
from .defaults import DEFAULT_CONE_EDGES, DEFAULT_NORMAL_DIRECTION
from .exact import exact
from .kernels import grasp_wrenches, moments_about, workspace
from .qr_rank import basis_proves_full_rank, fast_rank, frobenius
from .simplex import INFEASIBLE, OPTIMAL, solve_standard_lp
from .tolerances import MARGIN_TOL
from .warm_start import factor_in_place, solve_basis, warm_solve, warm_workspace
from .wrenches import primitive_wrenches

#: Friction above which the search gives up: ``min_friction`` is inf if not force closure here.
MU_MAX = 10.0
#: Width of the final bracket, relative to its upper end (1e-6 is promised; 1e-7 leaves
#: room for the reference's own LP tolerance when the two are compared: HiGHS's t* can be off
#: by ~1e-7 / N at the boundary, which moves its threshold by ~5e-7 on some grasps).
RELATIVE_TOL = 1e-7
#: Pivots a warm start may take before the cold solver takes over.
WARM_PIVOTS = 6
#: A warm optimum's g this close to 0 is solved cold.
GAP_GUARD = 1e-12
#: |N t*| below which a trial is taken as flat (equilibrium only, t* = 0 over a range of mu).
FLAT_MARGIN = 1e-12
#: Newton steps of :func:`_basis_root`, and the relative step at which it has converged.
ROOT_STEPS = 6
ROOT_TOL = 1e-9


@numba.njit(cache=True, nogil=True)
def _closure_at(edges, matrix, lp, contact_of, tableau, basis, x, target, warm, known):
    """
    Decide the exact test on a :func:`.kernels.workspace` whose ``matrix`` holds W(mu).

    Returns (status, closure, g): status 0, or 1 when the LP hit the iteration cap; g is
    ``N t* - MARGIN_TOL`` (-inf when no null vector sums to one).  Within the marginal band
    the verdict is *not force closure*, as the exact test's; unlike the batched exact kernel
    this one does not classify such grasps further (marginal or robustly in equilibrium),
    which costs N more LPs and does not change the verdict.  ``warm`` (a
    :func:`.warm_start.warm_workspace`) holds the grasp's last optimal basis where
    ``known[0]``: the trials of one search are LPs a small step of mu apart, so the LP first
    starts from it (:func:`.warm_start.warm_solve`), then cold.
    """
    rows, columns = matrix.shape
    if columns < rows + 1:
        return 0, False, -np.inf                 # too few wrenches to positively span
    for a in range(rows):
        centroid = matrix[a].mean()
        target[a] = -centroid
        for j in range(columns):
            lp[a, j] = matrix[a, j] - centroid
    if known[0]:
        # Buys min_friction_grasps_per_s x1.5 (p3_grasps_per_s / 14 instead of / 22).
        status, objective, _ = warm_solve(lp, target, False, WARM_PIVOTS, warm)
        if status == OPTIMAL:
            gap = (1.0 - objective) - MARGIN_TOL
            if abs(gap) > GAP_GUARD:
                if gap <= 0.0:
                    return 0, False, gap
                return 0, (basis_proves_full_rank(lp, warm[0], frobenius(matrix))
                           or fast_rank(matrix) == rows), gap
    status, objective = solve_standard_lp(lp, target, tableau, basis, x)
    if status == OPTIMAL:
        known[0] = 1
        for k in range(rows):
            warm[0][k] = basis[k]
            if basis[k] >= columns:
                known[0] = 0                     # a redundant row: no warm start
    if status == INFEASIBLE:
        return 0, False, -np.inf
    if status != OPTIMAL:
        return 1, False, np.nan
    gap = (1.0 - objective) - MARGIN_TOL       # N t* = 1 - z*
    if gap <= 0.0:
        return 0, False, gap
    return 0, (basis_proves_full_rank(lp, basis, frobenius(matrix))
               or fast_rank(matrix) == rows), gap


@numba.njit(cache=True, nogil=True)
def _wrench_parts(points, normals, cone_edges, origin, radius, friction, normal, tangent,
                  edges, matrix, contact_of):
    """
    Split one grasp's W(mu) into ``normal`` + mu ``tangent`` (A and B, each (D, N)).

    The edges are z + mu t, and a wrench is linear in its force, so every trial's W is
    A + mu B: A's columns are the contacts' normal wrenches, B's their edges' tangential
    parts.  Building W so instead of from the cones: min_friction_grasps_per_s x1.1.
    """
    friction[:] = 1.0
    grasp_wrenches(points, normals, friction, cone_edges, origin, radius, edges, matrix,
                   contact_of)
    for j in range(edges.shape[0]):
        edges[j] = normals[contact_of[j]]
    moments_about(points, edges, contact_of, origin, radius, normal, -1)
    for a in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            tangent[a, j] = matrix[a, j] - normal[a, j]


@numba.njit(cache=True, nogil=True)
def _friction_wrenches(mu, normal, tangent, matrix):
    """Fill ``matrix`` with W(mu) = A + mu B (:func:`_wrench_parts`)."""
    for a in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            matrix[a, j] = normal[a, j] + mu * tangent[a, j]


@numba.njit(cache=True, nogil=True)
def root_workspace(rows):
    """Return :func:`_basis_root`'s arrays for D = ``rows``: three (D, D), three (D,), (D,) int."""
    return (np.empty((rows, rows)), np.empty((rows, rows)), np.empty((rows, rows)),
            np.empty(rows), np.empty(rows), np.empty(rows), np.empty(rows, dtype=np.int64))


@numba.njit(cache=True, nogil=True)
def _basis_root(mu, lp, target, tangent, basis, low, high, work):
    """
    Return the mu in (low, high) at which the LP kept to ``basis`` has g = 0, else NaN.

    ``lp`` is the last trial's LP matrix at ``mu``, ``basis`` its optimal basis and
    ``tangent`` the B of W(mu) = A + mu B (:func:`_wrench_parts`).  With the basis fixed
    z(mu) = 1' x_B(mu), x_B = (L_B + (mu - mu_t) B_B)^-1 b, is smooth in mu: Newton finds
    where 1 - z - MARGIN_TOL = 0.  Where the basis stays optimal up to it (as it does next to
    the threshold, on either side of the kink there) that is the threshold itself; elsewhere
    it is a guess, often a better one than a secant's.  Either way the search only proposes
    trials there, each decided by the exact test like any other, so the basis's feasibility
    at the root is not checked (checking it: 7.18 against 6.92 exact LPs a grasp).
    """
    shifted, slope, lu, values, right, change, order = work
    rows, columns = lp.shape
    for k in range(rows):
        if basis[k] >= columns:
            return np.nan
    for a in range(rows):
        for k in range(rows):
            shifted[a, k] = lp[a, basis[k]]
            slope[a, k] = tangent[a, basis[k]]
    root = mu
    for _ in range(ROOT_STEPS):
        for a in range(rows):
            for k in range(rows):
                lu[a, k] = shifted[a, k] + (root - mu) * slope[a, k]
        if not factor_in_place(lu, order):
            return np.nan
        solve_basis(lu, order, target, values)
        gap = 1.0 - MARGIN_TOL
        for k in range(rows):
            gap -= values[k]
        for a in range(rows):
            total = 0.0
            for k in range(rows):
                total -= slope[a, k] * values[k]
            right[a] = total
        solve_basis(lu, order, right, change)       # d x_B / d mu
        derivative = 0.0
        for k in range(rows):
            derivative -= change[k]
        if not derivative > 0.0:                    # g grows with mu
            return np.nan
        step = gap / derivative
        root -= step
        if not low < root < high:
            return np.nan                           # of no use to the search
        if abs(step) <= ROOT_TOL * root:
            return root
    return np.nan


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
    cone = workspace(rows, columns, dimension) + (warm_workspace(rows, columns),
                                                  np.zeros(1, dtype=np.int64))
    bare = workspace(rows, count, dimension) + (warm_workspace(rows, count),
                                                np.zeros(1, dtype=np.int64))
    normal, tangent = np.empty((rows, columns)), np.empty((rows, columns))
    roots = root_workspace(rows)
    value = np.full(batch, np.inf)
    status = np.zeros(batch, dtype=np.int64)
    rounds = np.zeros(batch, dtype=np.int64)
    for b in range(batch):
        p, z, r = points[b], normals[b], radius[b]
        cone[-1][0] = 0
        bare[-1][0] = 0
        friction[:] = 0.0
        grasp_wrenches(p, z, friction, cone_edges, origin, r, bare[0], bare[1], bare[3])
        failed, closure, _ = _closure_at(*bare)
        rounds[b] = 1
        if failed or closure:
            status[b] = failed
            value[b] = 0.0
            continue
        _wrench_parts(p, z, cone_edges, origin, r, friction, normal, tangent, cone[0], cone[1],
                      cone[3])
        _friction_wrenches(mu_max, normal, tangent, cone[1])
        failed, closure, high_gap = _closure_at(*cone)
        rounds[b] = 2
        if failed or not closure:
            status[b] = failed
            continue
        value[b], status[b], steps = _bracket(normal, tangent, cone, mu_max, high_gap,
                                              relative_tol, roots)
        rounds[b] += steps
    return value, status, rounds


@numba.njit(cache=True, nogil=True)
def _secant(mu_a, gap_a, mu_b, gap_b):
    """Return the root of the line through (1/mu_a, g_a) and (1/mu_b, g_b), as a mu (or NaN)."""
    if gap_b == gap_a or mu_a == 0.0 or mu_b == 0.0:
        return np.nan
    inverse = 1.0 / mu_b - gap_b * (1.0 / mu_b - 1.0 / mu_a) / (gap_b - gap_a)
    return 1.0 / inverse if inverse > 0.0 else np.inf


@numba.njit(cache=True, nogil=True)
def _side_step(mu_a, gap_a, mu_b, gap_b, high):
    """Return the secant root of two trials on one side; a short step is doubled, to cross."""
    if not (np.isfinite(gap_a) and np.isfinite(gap_b)):
        return np.nan
    candidate = _secant(mu_a, gap_a, mu_b, gap_b)
    if abs(candidate - mu_b) < 0.05 * high:
        candidate = mu_b + 2.0 * (candidate - mu_b)
    return candidate


@numba.njit(cache=True, nogil=True)
def _bracket(normal, tangent, cone, mu_max, high_gap, relative_tol, roots):
    """
    Narrow [0, mu_max] to the force-closure threshold; return (high, status, trials).

    A trial is the root of the last optimal basis (:func:`_basis_root`) plus, or when
    ``high`` is already that close, minus a quarter of the tolerance; the root is kept while
    the trials land on the side foreseen.  Else, g being smooth on each side of the root but
    usually kinked at it (the LP's optimal basis changes there), the secant, in 1/mu, through
    the last two force-closure trials, else through the last two trials below the root (a
    short step is doubled, to land across), whichever falls inside the bracket; else regula
    falsi between the bracket's ends (Illinois: an end kept twice has its g halved); else a
    bisection; and a bisection whenever the bracket has not halved in three trials.  Trials
    with N t* ~ 0 over a range of mu (equilibrium only, flat) or an infeasible LP carry no
    slope and take no part in secants.
    """
    _, matrix, lp, _, _, _, _, target, warm, known = cone
    low, high, low_gap = 0.0, mu_max, np.nan
    above_mu, above_gap = np.nan, np.nan          # the force-closure trial before ``high``
    high_raw = high_gap
    below_mu, below_gap = np.nan, np.nan          # the informative trial before ``low``
    low_raw = np.nan
    last = 0
    step, since_halved, reference_width = 0, 0, high
    root, kept = np.nan, False
    offset = 0.25 * relative_tol
    while high - low > relative_tol * high:
        margin = 0.5 * relative_tol * high
        trial = np.nan
        side = 0
        if (since_halved < 3 or kept) and low < root < high:
            # Both sides of the basis's root, a quarter of the tolerance away: the bracket
            # closes in two trials when the root is the threshold (6.9 exact LPs a Fig. 3
            # grasp instead of 13.7: min_friction_grasps_per_s x1.7).  The second trial is
            # taken even where bisections have taken over.
            side = 1 if high > root * (1.0 + 2.0 * offset) else -1
            trial = root * (1.0 + side * offset)
            if not low < trial < high:
                side, trial = 0, np.nan
        if side == 0 and since_halved < 3:
            trial = _side_step(above_mu, above_gap, high, high_raw, high)
            if not (low + margin < trial < high - margin):
                trial = _side_step(below_mu, below_gap, low, low_raw, high)
            if not (low + margin < trial < high - margin) and low > 0.0 and np.isfinite(
                    low_gap):
                trial = _secant(low, low_gap, high, high_gap)
        if not (low < trial < high):
            trial = 0.5 * (low + high) if low > 0.0 else 0.1 * high
        trial = min(max(trial, low + margin), high - margin)
        _friction_wrenches(trial, normal, tangent, matrix)
        failed, closure, gap = _closure_at(*cone)
        step += 1
        if failed:
            return high, 1, step
        kept = side == (1 if closure else -1)  # a root's trial on the side foreseen keeps it
        if closure:
            if last == 1:
                low_gap *= 0.5
            above_mu, above_gap = high, high_raw
            high, high_gap, high_raw, last = trial, max(gap, 0.0), gap, 1
        else:
            if last == -1:
                high_gap *= 0.5
            informative = np.isfinite(gap) and abs(gap + MARGIN_TOL) > FLAT_MARGIN
            below_mu, below_gap = low, low_raw
            low, last = trial, -1
            low_gap = low_raw = gap if informative else np.nan
        if high - low <= 0.5 * reference_width:
            reference_width, since_halved = high - low, 0
        elif low > 0.0:
            since_halved += 1
        if not kept and high - low > relative_tol * high and np.isfinite(gap) and known[0]:
            root = _basis_root(trial, lp, target, tangent, warm[0], low, high, roots)
        elif not kept:
            root = np.nan
    return high, 0, step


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


def min_friction(points: ArrayLike, normals: ArrayLike, cone_edges: int = DEFAULT_CONE_EDGES,
                 normal_direction: str = DEFAULT_NORMAL_DIRECTION,
                 torque_origin: Optional[ArrayLike] = None,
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
    points, normals = validate_group(points, normals, normal_direction)
    count, n, dimension = points.shape
    cone_edges, origin, radius = validate_shared_arguments(cone_edges, torque_origin,
                                                           object_radius, dimension)
    if engine == 'reference':
        return np.array([_reference_one(points[b], normals[b], cone_edges, normal_direction,
                                        origin, radius) for b in range(count)])
    if engine != 'fast':
        raise ValueError(f"engine must be 'fast' or 'reference', got {engine!r}")
    sign = inward_sign(normal_direction)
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
