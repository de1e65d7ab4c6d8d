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

Against perturbing into (G S, n, d) arrays and running the batched kernels on them (the path
for the other primary methods), it saves the arrays, a second validation pass and the exact
test's wrenches of the samples p3 rejects.  Inside the exact test's marginal band the
verdict is *not force closure* and ``m_s = 0`` whatever the band's further classification
(marginal or in equilibrium only), which is therefore not run.
"""

import numba
import numpy as np

from .kernels import (CLOSURE, complete, cone_edges_into, cone_table, moments_about,
                      NEEDS_REFERENCE, workspace)
from .qr_rank import basis_proves_full_rank, fast_rank, frobenius
from .simplex import INFEASIBLE, OPTIMAL, solve_standard_lp
from .tolerances import MAGNITUDE_LIMIT, MARGIN_TOL
from .uncertainty import contact_frames, DRAWS_PER_CONTACT, perturb_sample, sample_draws


@numba.njit(cache=True, nogil=True)
def _prepare(points, normals, friction, sign, origin, object_radius, unit):
    """
    Validate and normalise one sample as :func:`.batched.prepare_group`.

    Returns (layout, radius): layout 1 all frictional, 0 all frictionless, -1 for the
    reference (mixed, or rejected).
    """
    count, dimension = points.shape
    largest = 0.0
    frictional = 0
    for i in range(count):
        length = 0.0
        distance = 0.0
        for a in range(dimension):
            if not (abs(points[i, a]) <= MAGNITUDE_LIMIT
                    and abs(normals[i, a]) <= MAGNITUDE_LIMIT):
                return -1, 1.0
            length += normals[i, a] * normals[i, a]
            offset = points[i, a] - origin[a]
            distance += offset * offset
        length = np.sqrt(length)
        if not length >= 1e-12:
            return -1, 1.0
        mu = friction[i]
        if not (0.0 <= mu <= MAGNITUDE_LIMIT):
            return -1, 1.0
        if mu > 0.0:
            frictional += 1
        for a in range(dimension):
            unit[i, a] = sign * (normals[i, a] / length)
        largest = max(largest, distance)
    if object_radius > 0.0:
        radius = object_radius
    else:
        radius = np.sqrt(largest) if largest > 0.0 else 1.0
    if frictional == count:
        return 1, radius
    if frictional == 0:
        return 0, radius
    return -1, radius


@numba.njit(cache=True, nogil=True)
def _decide(points, unit, friction, radius, origin, cone_edges, cosines, sines, primary_exact,
            edges, matrix, lp, contact_of, tableau, basis, x, target):
    """
    Decide one prepared sample; return (verdict, m_s, undecided).

    The workspaces are :func:`.kernels.workspace`'s for the sample's width N.
    """
    count, dimension = points.shape
    rows, columns = matrix.shape
    cone_edges_into(unit, friction, cone_edges, cosines, sines, edges, contact_of)
    if columns < rows + 1:
        return False, 0.0, False                 # too few wrenches: neither test passes
    if not primary_exact:
        moments_about(points, edges, contact_of, points[0], radius, lp, 0)
        for a in range(rows):
            target[a] = -unit[0, a] if a < dimension else 0.0
        status, _ = solve_standard_lp(lp, target, tableau, basis, x)
        if status == INFEASIBLE:
            return False, 0.0, False
        if status != OPTIMAL:
            return False, 0.0, True
        code, _ = complete(lp, x, 0, contact_of, dimension, friction[0] > 0.0)
        if code == NEEDS_REFERENCE:
            return False, 0.0, True
        if code != CLOSURE:
            return False, 0.0, False
    moments_about(points, edges, contact_of, origin, radius, matrix, -1)
    for a in range(rows):
        centroid = matrix[a].mean()
        target[a] = -centroid
        for j in range(columns):
            lp[a, j] = matrix[a, j] - centroid
    status, objective = solve_standard_lp(lp, target, tableau, basis, x)
    if status == INFEASIBLE:
        return not primary_exact, 0.0, False
    if status != OPTIMAL:
        return False, 0.0, True
    gap = 1.0 - objective                        # N t* = 1 - z*
    closure = gap > MARGIN_TOL and (basis_proves_full_rank(lp, basis, frobenius(matrix))
                                    or fast_rank(matrix) == rows)
    margin = gap if closure else 0.0
    return (closure if primary_exact else True), margin, False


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
    g = np.empty((count, DRAWS_PER_CONTACT))
    verdict = np.zeros((grasps, samples), dtype=np.bool_)
    margin = np.zeros((grasps, samples))
    undecided = np.zeros((grasps, samples), dtype=np.bool_)
    for b in range(grasps):
        contact_frames(normals[b], sign, frames, lengths)
        for s in range(samples):
            sample_draws(states[b], s, g)
            perturb_sample(points[b], normals[b], friction[b], sign, frames, lengths, g,
                           position_sigma, normal_sigma_rad, friction_sigma, sample_points,
                           sample_normals, sample_friction)
            layout, radius = _prepare(sample_points, sample_normals, sample_friction, sign,
                                      origin, object_radius, unit)
            if layout < 0 or (dimension == 3 and layout == 1 and cone_edges < 3):
                undecided[b, s] = True
                continue
            work = cone if layout == 1 else bare
            verdict[b, s], margin[b, s], undecided[b, s] = _decide(
                sample_points, unit, sample_friction, radius, origin, cone_edges, cosines,
                sines, primary_exact, *work)
    return verdict, margin, undecided
