"""
The batched engine's entry points: validate a group of grasps, run one method's kernel on it.

:func:`prepare_group` checks and normalises a group of grasps of one shape (B, n, d) as
:func:`.contacts.make_grasp` does (:func:`prepare_grasp` one grasp) and :func:`friction_layout`
tells each grasp's cone layout; :func:`run_group` runs one method's kernel of :mod:`.kernels`
on the grasps of one cone layout; :func:`one_grasp` does both for a single grasp in one
compiled call.  Their verdicts are the reference path's.  What they leave undecided the caller
sends to the reference functions grasp by grasp: the kernels' NEEDS_REFERENCE, grasps
:func:`prepare_group` rejects (make_grasp then says why), and contacts mixing frictional and
frictionless cones.
"""

import numba
import numpy as np

from .epsilon_kernel import epsilon_kernel, first_capacity
from .kernels import margin_kernel, p3_kernel, p4_kernel, TOO_FEW
from .tolerances import MAGNITUDE_LIMIT, ZERO_NORMAL_TOL


# Inlined into its callers: as a call it makes prepare_group 1.6 times as slow (32 ns a grasp).
@numba.njit(cache=True, nogil=True, inline='always')
def prepare_grasp(points, normals, friction, sign, origin, object_radius, unit):
    """
    Validate, normalise and scale one grasp, as :func:`.contacts.make_grasp` does.

    Parameters
    ----------
    points, normals : (n, d) float64 ndarray
        Contact points and normals as given.
    friction : (n,) float64 ndarray
        Friction coefficients.
    sign : float
        -1 for outward normals (they are flipped), +1 for inward ones.
    origin : (d,) float64 ndarray
        Torque origin (already validated).
    object_radius : float
        Torque scale, or 0 for the largest contact distance from the origin.
    unit : (n, d) float64 ndarray
        Output: unit inward normals.

    Returns
    -------
    valid : bool
        Whether the grasp passes make_grasp's checks of its numbers.
    frictional : int
        How many contacts have a coefficient > 0.
    radius : float
        Torque scale.

    """
    count, dimension = points.shape
    valid = True
    largest = 0.0
    frictional = 0
    for i in range(count):
        length = 0.0
        distance = 0.0
        for a in range(dimension):
            # The test is false for NaN too.
            if not (abs(points[i, a]) <= MAGNITUDE_LIMIT
                    and abs(normals[i, a]) <= MAGNITUDE_LIMIT):
                valid = False
            length += normals[i, a] * normals[i, a]
            offset = points[i, a] - origin[a]
            distance += offset * offset
        length = np.sqrt(length)
        if not length >= ZERO_NORMAL_TOL:
            valid = False
            length = 1.0         # the row is rejected; avoid dividing by zero
        mu = friction[i]
        if not (0.0 <= mu <= MAGNITUDE_LIMIT):
            valid = False
        if mu > 0.0:
            frictional += 1
        for a in range(dimension):
            unit[i, a] = sign * (normals[i, a] / length)
        largest = max(largest, distance)
    if object_radius > 0.0:
        radius = object_radius
    else:
        radius = np.sqrt(largest) if largest > 0.0 else 1.0
    return valid, frictional, radius


@numba.njit(cache=True, nogil=True)
def prepare_group(points, normals, friction, cone_edges, sign, origin, object_radius):
    """
    Validate, normalise and scale a group of grasps, as :func:`.contacts.make_grasp` does.

    Parameters
    ----------
    points, normals : (B, n, d) float64 ndarray
        Contact points and normals as given.
    friction : (B, n) float64 ndarray
        Friction coefficients.
    cone_edges : int
        Edges of a spatial frictional cone.
    sign : float
        -1 for outward normals (they are flipped), +1 for inward ones.
    origin : (d,) float64 ndarray
        Torque origin (already validated).
    object_radius : float
        Torque scale, or 0 for the largest contact distance from the origin.

    Returns
    -------
    valid : (B,) bool ndarray
        Whether each grasp passes every check of make_grasp.
    unit : (B, n, d) float64 ndarray
        Unit inward normals.
    radius : (B,) float64 ndarray
        Torque scale of each grasp.

    """
    batch, count, dimension = points.shape
    valid = np.ones(batch, dtype=np.bool_)
    unit = np.empty_like(normals)
    radius = np.empty(batch)
    for b in range(batch):
        good, frictional, radius[b] = prepare_grasp(points[b], normals[b], friction[b], sign,
                                                    origin, object_radius, unit[b])
        valid[b] = good and not (dimension == 3 and cone_edges < 3 and frictional > 0)
    return valid, unit, radius


@numba.njit(cache=True, nogil=True)
def friction_layout(friction):
    """
    Tell each grasp's cone layout and whether its contacts share one coefficient.

    Parameters
    ----------
    friction : (B, n) float64 ndarray
        Friction coefficients, C-contiguous.

    Returns
    -------
    frictional, frictionless : (B,) bool ndarray
        Every contact's coefficient is > 0, or every one is 0 (neither: mixed cones).
    same : (B,) bool ndarray
        Every other contact has the first one's coefficient (compared with ``==``, as a
        list's ``count`` compares floats: a NaN after the first equals nothing).

    """
    batch, count = friction.shape
    frictional = np.ones(batch, dtype=np.bool_)
    frictionless = np.ones(batch, dtype=np.bool_)
    same = np.ones(batch, dtype=np.bool_)
    for b in range(batch):
        first = friction[b, 0]
        for i in range(count):
            mu = friction[b, i]
            frictional[b] = frictional[b] and mu > 0.0
            frictionless[b] = frictionless[b] and mu == 0.0
            same[b] = same[b] and (i == 0 or mu == first)
    return frictional, frictionless, same


@numba.njit(cache=True, nogil=True)
def edge_count(count: int, dimension: int, frictional: bool, cone_edges: int) -> int:
    """Return N, the primitive wrenches of a grasp of ``count`` contacts."""
    if not frictional:
        return count
    return count * (cone_edges if dimension == 3 else 2)


def run_group(method: str, points: np.ndarray, normals: np.ndarray, friction: np.ndarray,
              cone_edges: int, origin: np.ndarray, radius: np.ndarray):
    """
    Run one method's kernel on a group of grasps with one cone layout.

    Parameters
    ----------
    method : {'p3', 'p4', 'exact', 'ray_shooting', 'epsilon'}
        The method.
    points, normals : (B, n, d) ndarray
        Contact points and unit inward normals.
    friction : (B, n) ndarray
        Friction, all positive or all zero.
    cone_edges : int
        Edges of a spatial frictional cone.
    origin : (d,) ndarray
        Torque origin.
    radius : (B,) ndarray
        Torque scale of each grasp.

    Returns
    -------
    code : (B,) int64 ndarray
        Outcome codes; NEEDS_REFERENCE rows are the caller's to redo.
    value : (B,) float64 ndarray
        The method's own value.
    detail : (B,) int64 ndarray
        rank(M), the infeasible contact, rank(W) or a subspace's dimension, for the
        explanation.
    z_star : (B,) float64 ndarray
        z* (exact and ray shooting), else zeros.

    """
    batch, count, dimension = points.shape
    frictional = bool(friction.size) and bool(friction[0, 0] > 0)
    columns = edge_count(count, dimension, frictional, int(cone_edges))
    arguments = (np.ascontiguousarray(points), np.ascontiguousarray(normals),
                 np.ascontiguousarray(friction), int(cone_edges),
                 np.ascontiguousarray(origin, dtype=np.float64), radius, columns)
    rows = 6 if dimension == 3 else 3
    if method in ('exact', 'ray_shooting'):
        code, z_star, t_star, detail = margin_kernel(*arguments)
        value = t_star if method == 'exact' else z_star
    elif method == 'epsilon':
        margin_code, _, _, margin_detail = margin_kernel(*arguments)
        code, value, detail = epsilon_kernel(*arguments, margin_code, margin_detail,
                                             first_capacity(columns))
        z_star = np.zeros(batch)
    else:
        kernel = p3_kernel if method == 'p3' else p4_kernel
        code, value, detail = kernel(*arguments)
        z_star = np.zeros(batch)
    if columns < rows + 1:
        code[:] = TOO_FEW
        if method in ('p3', 'p4'):
            value[:] = np.inf
    return code, value, detail, z_star


#: Method codes of :func:`one_grasp`.
METHOD_CODES = {'p3': 0, 'p4': 1, 'exact': 2, 'ray_shooting': 3, 'epsilon': 4}
#: What :func:`one_grasp` returns for a grasp it leaves to the general path.
UNPREPARED = -1


@numba.njit(cache=True, nogil=True)
def one_grasp(method, points, normals, friction, cone_edges, sign, origin, object_radius):
    """
    Validate and decide one grasp in one compiled call, as :func:`run_group` would.

    The planner's one-grasp query: one dispatch instead of one per step, and no (B, ...)
    bookkeeping in Python.  A grasp :func:`prepare_group` rejects, or one mixing frictional
    and frictionless contacts, is not decided (code UNPREPARED): the general path explains
    or routes it.

    Parameters
    ----------
    method : int
        A :data:`METHOD_CODES` value.
    points, normals : (n, d) float64 ndarray
        Contact points and normals as given, C-contiguous.
    friction : (n,) float64 ndarray
        Friction coefficients.
    cone_edges, sign, origin, object_radius
        As for :func:`prepare_group`.

    Returns
    -------
    code : int
        The outcome code, or UNPREPARED.
    value : float
        The method's own value (t* for exact, z* for ray shooting).
    detail : int
        As :func:`run_group`'s.
    z_star : float
        z* for exact and ray shooting, else 0.
    radius : float
        The torque scale used.
    first_friction : float
        The first contact's friction coefficient.
    same_friction : bool
        Whether every contact has that coefficient (compared as a list's ``count`` compares
        floats: NaN equals nothing, not even itself).
    wrenches : int
        N, the grasp's primitive wrenches.

    """
    count, dimension = points.shape
    p = points.reshape((1, count, dimension))
    f = friction.reshape((1, count))
    good, unit, radius = prepare_group(p, normals.reshape((1, count, dimension)), f,
                                       cone_edges, sign, origin, object_radius)
    frictional, frictionless, same_friction = friction_layout(f)
    same = same_friction[0]
    if not good[0] or not (frictional[0] or frictionless[0]):
        return UNPREPARED, 0.0, 0, 0.0, radius[0], friction[0], same, 0
    columns = edge_count(count, dimension, frictional[0], cone_edges)
    z_star = 0.0
    if method == 0:
        codes, values, details = p3_kernel(p, unit, f, cone_edges, origin, radius, columns)
        value = values[0]
    elif method == 1:
        codes, values, details = p4_kernel(p, unit, f, cone_edges, origin, radius, columns)
        value = values[0]
    else:
        codes, z_values, t_values, details = margin_kernel(p, unit, f, cone_edges, origin,
                                                           radius, columns)
        z_star = z_values[0]
        value = t_values[0] if method == 2 else z_star
        if method == 4:
            codes, values, details = epsilon_kernel(p, unit, f, cone_edges, origin, radius,
                                                    columns, codes, details,
                                                    first_capacity(columns))
            z_star, value = 0.0, values[0]
    code = codes[0]
    if columns < (6 if dimension == 3 else 3) + 1:
        code = TOO_FEW
        if method <= 1:
            value = np.inf
    return code, value, details[0], z_star, radius[0], friction[0], same, columns
