"""
The compiled sampler of :mod:`.robustness`: perturb, test and measure every sample in one loop.

For a primary method of p3 or exact, :func:`robust_kernel` draws each sample of each grasp
(:func:`.uncertainty.perturb_sample`), validates it as :func:`.batched.prepare_group` does,
builds its cone edges (:func:`.kernels.cone_edges_into`) and decides it exactly as
:func:`.kernels.p3_kernel` (LP (11) about contact 0, then Prop. 5's completion,
:func:`.kernels.complete`) and, where the primary method calls it force closure, solves the
exact test's LP (the centroid form of :func:`.kernels.margin_kernel`) for ``m_s = N t*``.
The arithmetic is that of the batched kernels, operation for operation, so the verdicts are
theirs; what they would leave undecided (NEEDS_REFERENCE, an LP at its iteration cap, a
sample mixing frictional and frictionless contacts or one :func:`.contacts.make_grasp` would
reject) is flagged for the reference functions.

The samples of one grasp share work where the answer is certain:

* Once a sample is found not force closure, the nominal grasp's widest separating plane is
  sought (:func:`.separating_plane.widest_plane`); each later sample that it separates
  (:func:`.separating_plane.plane_separates`) is not force closure without its cone edges,
  wrenches or LPs.  About 87 % of the not-force-closure samples of grasps with
  ``p_force_closure`` 0 are certified so at the speed figure's noise.
* After a sample with ``N t* > CLEAR_MARGIN`` the next sample runs the exact test first.
  Its margin, with the LP basis's bound on the wrenches' smallest singular value, can prove
  that Prop. 5's completion finds the wrenches on both sides of every hyperplane beyond its
  band (:func:`_settles_p3`); P3 would then call the sample force closure, so its LP and
  completion are not run.  Anything else goes on to P3 as above.

Without the planes ``robust_p3_grasps_per_s`` is 19 % lower, without the margin-first order
16 %.  The verdicts and margins are those of the plain order of
tests; the few samples the plain order leaves to the reference functions and these decide
get the reference's answers.

Against perturbing into (G S, n, d) arrays and running the batched kernels on them (the path
for the other primary methods), it saves the arrays, a second validation pass and the exact
test's wrenches of the samples p3 rejects.  Inside the exact test's marginal band the
verdict is *not force closure* and ``m_s = 0`` whatever the band's further classification
(marginal or in equilibrium only), which is therefore not run.
"""

import numba
import numpy as np

from .batched import prepare_grasp
from .kernels import (CLOSURE, complete, cone_edges_into, cone_table, moments_about,
                      NEEDS_REFERENCE, NOT_CLOSURE, workspace)
from .qr_rank import basis_inverse_norm, fast_rank, frobenius, norm_proves_full_rank
from .separating_plane import plane_separates, widest_plane
from .simplex import INFEASIBLE, OPTIMAL, solve_standard_lp
from .tolerances import MARGIN_TOL, SETTLING_FACTOR
from .uncertainty import contact_frames, DRAWS_PER_CONTACT, perturb_sample, sample_draws

#: A sample whose exact margin N t* exceeds this is clearly force closure (ten thousand times
#: MARGIN_TOL): the next sample of its grasp runs the exact test first.
CLEAR_MARGIN = 1e-3


@numba.njit(cache=True, nogil=True)
def _prepare(points, normals, friction, sign, origin, object_radius, cone_edges, unit):
    """
    Validate and normalise one sample (:func:`.batched.prepare_grasp`).

    Returns (layout, radius): layout 1 all frictional, 0 all frictionless, -1 for the
    reference (mixed, or rejected as :func:`.batched.prepare_group` rejects it).
    """
    count, dimension = points.shape
    valid, frictional, radius = prepare_grasp(points, normals, friction, sign, origin,
                                              object_radius, unit)
    if not valid:
        return -1, radius
    if frictional == count:
        return (-1 if dimension == 3 and cone_edges < 3 else 1), radius
    if frictional == 0:
        return 0, radius
    return -1, radius


@numba.njit(cache=True, nogil=True)
def _p3(points, unit, friction, radius, edges, lp, contact_of, tableau, basis, x, target):
    """Run Alg. 1 on a sample with its cone edges: CLOSURE, NOT_CLOSURE or NEEDS_REFERENCE."""
    rows = lp.shape[0]
    dimension = points.shape[1]
    moments_about(points, edges, contact_of, points[0], radius, lp, 0)
    for a in range(rows):
        target[a] = -unit[0, a] if a < dimension else 0.0
    status, _ = solve_standard_lp(lp, target, tableau, basis, x)
    if status == INFEASIBLE:
        return NOT_CLOSURE
    if status != OPTIMAL:
        return NEEDS_REFERENCE
    code, _ = complete(lp, x, 0, contact_of, dimension, friction[0] > 0.0, basis)
    if code == CLOSURE or code == NEEDS_REFERENCE:
        return code
    return NOT_CLOSURE


@numba.njit(cache=True, nogil=True)
def _margin(points, radius, origin, edges, matrix, lp, contact_of, tableau, basis, x, target):
    """
    Run the exact test on a sample with its cone edges.

    Returns
    -------
    code : int
        CLOSURE, NOT_CLOSURE (N t* is then 0) or NEEDS_REFERENCE.
    margin : float
        N t*.
    inverse_norm : float
        ``||B^-1||_F`` of the LP's final basis (:func:`.qr_rank.basis_inverse_norm`).

    """
    rows, columns = matrix.shape
    moments_about(points, edges, contact_of, origin, radius, matrix, -1)
    for a in range(rows):
        centroid = matrix[a].mean()
        target[a] = -centroid
        for j in range(columns):
            lp[a, j] = matrix[a, j] - centroid
    status, objective = solve_standard_lp(lp, target, tableau, basis, x)
    if status == INFEASIBLE:
        return NOT_CLOSURE, 0.0, np.inf
    if status != OPTIMAL:
        return NEEDS_REFERENCE, 0.0, np.inf
    gap = 1.0 - objective                        # N t* = 1 - z*
    inverse_norm = basis_inverse_norm(lp, basis)
    if gap > MARGIN_TOL and (norm_proves_full_rank(inverse_norm, frobenius(matrix))
                             or fast_rank(matrix) == rows):
        return CLOSURE, gap, inverse_norm
    return NOT_CLOSURE, 0.0, inverse_norm


@numba.njit(cache=True, nogil=True)
def _settles_p3(margin, inverse_norm, points, origin, radius, matrix):
    """
    Tell whether an exact margin proves that Alg. 1 calls a sample force closure itself.

    With N t* = ``margin``, the weights ``lambda_j >= t* = margin / N`` (summing to 1) of
    ``W lambda = 0`` give every hyperplane through the origin, of unit normal n, columns on
    both of its sides by at least ``t* max_j |n . w_j| >= t* s_D(W') / sqrt(N)`` in P3's
    wrenches W' (torques about contact 0; ``s_D(W') >= s_D(W) / (1 + delta)`` and
    ``|w'_j| <= (1 + delta) |w_j|``, delta = ``|p_0 - o| / r``; ``s_D(W) >= 1 /
    ||B^-1||_F``).  So when that bound, over P3's column scale, exceeds
    ``SETTLING_FACTOR * MARGIN_TOL``, Prop. 5's one-sided test finds both sides beyond its
    band, and LP (11) is feasible (``-z_0`` is a positive combination of the columns): P3
    cannot return anything but force closure, except by deferring to the reference
    functions, which are the same tests.
    """
    rows, columns = matrix.shape
    largest = 0.0
    for j in range(columns):
        size = 0.0
        for a in range(rows):
            size += matrix[a, j] * matrix[a, j]
        largest = max(largest, size)
    distance = 0.0
    for a in range(points.shape[1]):
        distance += (points[0, a] - origin[a]) ** 2
    stretch = 1.0 + np.sqrt(distance) / radius
    bound = margin / columns / (inverse_norm * stretch * stretch * np.sqrt(columns * largest))
    return bound > SETTLING_FACTOR * MARGIN_TOL


@numba.njit(cache=True, nogil=True)
def _decide(points, unit, friction, radius, origin, cone_edges, cosines, sines, primary_exact,
            margin_first, edges, matrix, lp, contact_of, tableau, basis, x, target):
    """
    Decide one prepared sample; return (verdict, m_s, undecided).

    The workspaces are :func:`.kernels.workspace`'s for the sample's width N.  With
    ``margin_first`` (the grasp's last sample was clearly force closure) the exact test runs
    first, and a margin that :func:`_settles_p3` settles P3's verdict as force closure.
    """
    rows, columns = matrix.shape
    cone_edges_into(unit, friction, cone_edges, cosines, sines, edges, contact_of)
    if columns < rows + 1:
        return False, 0.0, False                 # too few wrenches: neither test passes
    if primary_exact:
        code, margin, _ = _margin(points, radius, origin, edges, matrix, lp, contact_of,
                                  tableau, basis, x, target)
        return code == CLOSURE, margin, code == NEEDS_REFERENCE
    measured = False
    if margin_first:                             # buys 16 % of robust_p3_grasps_per_s
        code, margin, inverse_norm = _margin(points, radius, origin, edges, matrix, lp,
                                             contact_of, tableau, basis, x, target)
        if code == CLOSURE and _settles_p3(margin, inverse_norm, points, origin, radius,
                                           matrix):
            return True, margin, False
        measured = True
    verdict = _p3(points, unit, friction, radius, edges, lp, contact_of, tableau, basis, x,
                  target)
    if verdict != CLOSURE:
        return False, 0.0, verdict == NEEDS_REFERENCE
    if not measured:
        code, margin, _ = _margin(points, radius, origin, edges, matrix, lp, contact_of,
                                  tableau, basis, x, target)
    return True, margin, code == NEEDS_REFERENCE


@numba.njit(cache=True, nogil=True)
def _nominal_plane(points, normals, friction, sign, origin, object_radius, cone_edges,
                   cosines, sines, unit, plane, cone, bare):
    """
    Find the widest separating plane of a grasp as given (:mod:`.separating_plane`).

    ``cone`` and ``bare`` are the frictional and frictionless workspaces: the grasp's own
    layout picks one, which may not be its sample's (friction can underflow to 0).
    """
    layout, radius = _prepare(points, normals, friction, sign, origin, object_radius,
                              cone_edges, unit)
    if layout < 0:
        return False
    work = cone if layout == 1 else bare
    edges, lp, contact_of = work[0], work[2], work[3]
    cone_edges_into(unit, friction, cone_edges, cosines, sines, edges, contact_of)
    moments_about(points, edges, contact_of, points[0], radius, lp, 0)
    return widest_plane(lp, radius, points.shape[1], plane)


@numba.njit(cache=True, nogil=True)
def robust_kernel(points, normals, friction, sign, states, samples, position_sigma,
                  normal_sigma_rad, friction_sigma, cone_edges, origin, object_radius,
                  primary_exact):
    """
    Draw, decide and measure every sample of a group of grasps of one shape.

    Parameters
    ----------
    points, normals : (G, n, d) float64 ndarray
        The grasps as given (canonical, see :func:`.uncertainty.perturb`).
    friction : (G, n) float64 ndarray
        Friction per contact.
    sign : float
        +1 for inward normals, -1 for outward ones.
    states : (G,) uint64 ndarray
        The grasps' draw streams (:func:`.uncertainty.grasp_states`).
    samples : int
        S.
    position_sigma, normal_sigma_rad, friction_sigma : float
        The noise.
    cone_edges : int
        Edges of a spatial frictional cone.
    origin : (d,) float64 ndarray
        Torque origin.
    object_radius : float
        Torque scale, or 0 for each sample's largest contact distance.
    primary_exact : bool
        The primary method is the exact test (else p3).

    Returns
    -------
    verdict : (G, S) bool ndarray
        The primary method's verdict.
    margin : (G, S) float64 ndarray
        m_s.
    undecided : (G, S) bool ndarray
        Samples for the reference functions.

    """
    grasps, count, dimension = points.shape
    rows = 6 if dimension == 3 else 3
    per_contact = cone_edges if dimension == 3 else 2
    cosines, sines = cone_table(cone_edges)
    cone = workspace(rows, count * per_contact, dimension)
    bare = workspace(rows, count, dimension)
    frames = np.zeros((count, 3, dimension))
    lengths = np.empty(count)
    sample_points = np.empty((count, dimension))
    sample_normals = np.empty((count, dimension))
    sample_friction = np.empty(count)
    unit = np.empty((count, dimension))
    nominal_unit = np.empty((count, dimension))
    g = np.empty((count, DRAWS_PER_CONTACT))
    verdict = np.zeros((grasps, samples), dtype=np.bool_)
    margin = np.zeros((grasps, samples))
    undecided = np.zeros((grasps, samples), dtype=np.bool_)
    plane = np.empty(rows)
    for b in range(grasps):
        contact_frames(normals[b], sign, frames, lengths)
        # The nominal grasp's plane is sought once one of its samples is found not force
        # closure: grasps whose samples all close never pay for the search.
        sought = False
        found = False
        clear = False                 # the last sample was force closure by a clear margin
        for s in range(samples):
            sample_draws(states[b], s, g)
            perturb_sample(points[b], normals[b], friction[b], sign, frames, lengths, g,
                           position_sigma, normal_sigma_rad, friction_sigma, sample_points,
                           sample_normals, sample_friction)
            layout, radius = _prepare(sample_points, sample_normals, sample_friction, sign,
                                      origin, object_radius, cone_edges, unit)
            if layout < 0:
                undecided[b, s] = True
                clear = False
                continue
            # The plane buys 19 % of robust_p3_grasps_per_s (module docstring).
            if found and not clear and plane_separates(sample_points, unit, sample_friction,
                                                       radius, plane):
                continue                            # not force closure, m_s = 0
            work = cone if layout == 1 else bare
            verdict[b, s], margin[b, s], undecided[b, s] = _decide(
                sample_points, unit, sample_friction, radius, origin, cone_edges, cosines,
                sines, primary_exact, clear and not primary_exact, *work)
            clear = verdict[b, s] and margin[b, s] > CLEAR_MARGIN
            if not (sought or verdict[b, s] or undecided[b, s]):
                sought = True
                found = _nominal_plane(points[b], normals[b], friction[b], sign, origin,
                                       object_radius, cone_edges, cosines, sines,
                                       nominal_unit, plane, cone, bare)
    return verdict, margin, undecided
