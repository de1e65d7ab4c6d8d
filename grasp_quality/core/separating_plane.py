"""
Separating planes: a certificate that a grasp is not force closure, reused across its samples.

A grasp is not force closure when a plane through the origin of wrench space has every
primitive wrench strictly on one side: ``y'w > 0`` for all w.  The perturbed samples of one
grasp (:mod:`.robust_kernel`) differ from it by millimetres and degrees, so one plane of the
nominal grasp certifies most of the samples that are not force closure, at a few dozen
flops a contact, without the sample's cone edges, wrenches or LP.

The plane is written ``y = (y_f, y_t)`` against forces and unscaled torques about contact 0,
so that it does not depend on a sample's torque scale r: for contact c at point p_c the
wrench of a force f has ``y'w = f . v_c`` with ``v_c = y_f + y_t x (p_c - p_0)`` (planar:
``y_t (-(p_c - p_0)_y, (p_c - p_0)_x)``).  Every edge of a friction cone (z_c, mu_c) is
``f = z_c + mu_c t`` with t a unit tangent, so

    min over the cone of f . v_c  >=  v_c . z_c - mu_c |v_c - (v_c . z_c) z_c|

(planar: ``v_c . z_c - mu_c |v_c . t_c|``), which :func:`plane_separates` requires to be at
least ``PLANE_CLEARANCE (|y_f| + |y_t| |p_c - p_0|)`` for every contact (the sizes v_c is
made of, as v_c itself can cancel), far above the rounding of the edges and of v_c.

Why the cold LPs agree.  LP (11) of Alg. 1 (``A x = b``, b = (-z_0, 0) in the kernels'
scaling) is then infeasible by a certain amount: for x >= 0, ``y'(b - A x) <= y'b < 0``, so
``|b - A x|_1 >= y_f . z_0 / |y|_inf`` (y in the LP's row scaling, torque rows divided by
r), and the plane is accepted only when that bound exceeds ``CERTAIN_INFEASIBILITY *
FEASIBILITY_TOL``, where the cold solver finds the LP infeasible too (:mod:`.warm_start`).
The exact test's LP cannot find a margin either: ``sum x_j w_j = -(1 - 1'x) c`` with c the
wrenches' centroid and ``y'c > 0`` forces ``1 - 1'x <= 0`` (in exact arithmetic; every
wrench clears the plane by PLANE_CLEARANCE of its sizes, far above the LP's rounding).

:func:`widest_plane` finds the plane of the nominal grasp by Gilbert's algorithm on its
normalised wrenches (the nearest point of their convex hull to the origin is the normal of
the widest plane), for ``GILBERT_STEPS`` steps at most, keeping the widest plane seen.
"""

import numba
import numpy as np

from .tolerances import FEASIBILITY_TOL, PLANE_CLEARANCE
from .warm_start import CERTAIN_INFEASIBILITY

#: Steps of Gilbert's algorithm per nominal grasp.
GILBERT_STEPS = 64


@numba.njit(cache=True, nogil=True)
def widest_plane(lp, radius, dimension, plane):
    """
    Find a plane that separates the columns of a grasp's LP (11) from the origin.

    Parameters
    ----------
    lp : (D, N) float64 ndarray
        The grasp's wrenches about contact 0, torque rows divided by ``radius``
        (:func:`.kernels.moments_about` with ``skip`` = 0).
    radius : float
        The torque scale of ``lp``.
    dimension : int
        d: rows below it are forces, the rest torques.
    plane : (D,) float64 ndarray
        Output: ``(y_f, y_t)`` with unscaled torques (module docstring), unit length in the
        LP's scaling.

    Returns
    -------
    bool
        Whether a plane with every normalised column strictly on its positive side was found.

    """
    rows, columns = lp.shape
    # Row-wise loops (over the columns) vectorise; a column's dot product is a chain of
    # dependent additions.
    sizes = np.zeros(columns)
    for a in range(rows):
        for j in range(columns):
            sizes[j] += lp[a, j] * lp[a, j]
    for j in range(columns):
        if not sizes[j] > 0.0:
            return False
        sizes[j] = 1.0 / np.sqrt(sizes[j])
    unit = np.empty((rows, columns))
    point = np.zeros(rows)
    for a in range(rows):
        for j in range(columns):
            unit[a, j] = lp[a, j] * sizes[j]
            point[a] += unit[a, j]
        point[a] /= columns
    dots = np.empty(columns)
    best = 0.0
    for _ in range(GILBERT_STEPS):
        length2 = 0.0
        for a in range(rows):
            length2 += point[a] * point[a]
        if not length2 > 1e-24:
            break                     # the origin is in the hull: no plane
        dots[:] = 0.0
        for a in range(rows):
            for j in range(columns):
                dots[j] += unit[a, j] * point[a]
        nearest = np.argmin(dots)
        lowest = dots[nearest]
        width = lowest / np.sqrt(length2)
        if width > best:
            best = width
            for a in range(rows):
                plane[a] = point[a]
        if length2 - lowest <= 1e-9 * length2:
            break                     # point is the hull's nearest point
        step2 = 0.0
        step_dot = 0.0
        for a in range(rows):
            step = unit[a, nearest] - point[a]
            step2 += step * step
            step_dot -= point[a] * step
        fraction = min(1.0, step_dot / step2) if step2 > 0.0 else 0.0
        for a in range(rows):
            point[a] += fraction * (unit[a, nearest] - point[a])
    if not best > 0.0:
        return False
    size = 0.0
    for a in range(rows):
        size += plane[a] * plane[a]
    size = np.sqrt(size)
    for a in range(rows):
        plane[a] /= size
        if a >= dimension:
            plane[a] /= radius
    return True


@numba.njit(cache=True, nogil=True)
def plane_separates(points, unit, friction, radius, plane):
    """
    Tell whether ``plane`` proves a prepared sample not force closure (module docstring).

    Parameters
    ----------
    points, unit : (n, d) float64 ndarray
        The sample's contact points and unit inward normals.
    friction : (n,) float64 ndarray
        Its friction per contact.
    radius : float
        Its torque scale.
    plane : (D,) float64 ndarray
        ``(y_f, y_t)`` of :func:`widest_plane`.

    Returns
    -------
    bool
        True when every contact's cone clears the plane and LP (11) is infeasible by more
        than the cold solver's threshold: the sample is not force closure.

    """
    count, dimension = points.shape
    force = 0.0
    torque = 0.0
    for a in range(plane.shape[0]):
        if a < dimension:
            force += plane[a] * plane[a]
        else:
            torque += plane[a] * plane[a]
    force, torque = np.sqrt(force), np.sqrt(torque)
    first = 0.0                                  # y_f . z_0
    for c in range(count):
        dx = points[c, 0] - points[0, 0]
        dy = points[c, 1] - points[0, 1]
        z0, z1 = unit[c, 0], unit[c, 1]
        if dimension == 3:
            dz = points[c, 2] - points[0, 2]
            z2 = unit[c, 2]
            v0 = plane[0] + plane[4] * dz - plane[5] * dy
            v1 = plane[1] + plane[5] * dx - plane[3] * dz
            v2 = plane[2] + plane[3] * dy - plane[4] * dx
            along = v0 * z0 + v1 * z1 + v2 * z2
            # |v x z|, not sqrt(|v|^2 - along^2), which cancels for v near z.
            c0 = v1 * z2 - v2 * z1
            c1 = v2 * z0 - v0 * z2
            c2 = v0 * z1 - v1 * z0
            across = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            distance = np.sqrt(dx * dx + dy * dy + dz * dz)
        else:
            v0 = plane[0] - plane[2] * dy
            v1 = plane[1] + plane[2] * dx
            along = v0 * z0 + v1 * z1
            across = abs(z0 * v1 - z1 * v0)
            distance = np.sqrt(dx * dx + dy * dy)
        # v's own size can cancel; the clearance is against the sizes it is made of.
        if not along - friction[c] * across >= PLANE_CLEARANCE * (force + torque * distance):
            return False
        if c == 0:
            first = along
    largest = 0.0
    for a in range(plane.shape[0]):
        largest = max(largest, abs(plane[a] * radius if a >= dimension else plane[a]))
    return first >= CERTAIN_INFEASIBILITY * FEASIBILITY_TOL * largest
