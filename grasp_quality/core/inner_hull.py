"""
The facet of a convex hull nearest an inner point, found without building the whole hull.

Ferrari-Canny epsilon is the distance from the origin to the nearest facet of
``P = conv(points)``.  qhull builds every facet of P (thousands for a 4-contact grasp) to use
one.  :func:`nearest_facet_distance` grows an inner hull ``Q = conv(S)``, ``S`` a subset of
the points, only where it is nearest the origin, as the expanding-polytope algorithm of
collision libraries computes a penetration depth:

1. S starts as a simplex of D + 1 points spread as far apart as the points allow; its
   centroid ``c`` stays inside Q.
2. The facet of Q nearest the origin gives a lower bound ``L``; the support of P in its
   normal direction a, ``U = max_j a . x_j``, an upper bound (every unit vector's support
   bounds epsilon from above).
3. While ``U - L > NEAREST_FACET_TOL * U``, the support point p joins S: the facets of Q
   it sees are replaced by the cone from p over their horizon (beneath-beyond), and the
   nearest facet is taken again.

**The certificate.**  Each facet of Q keeps, with its unit normal a (pointing away from
c), ``low = min a . v`` over its vertices v: the simplex lies in ``a . x >= low``, however
inaccurate a is.  Facets are made only with ``a . c < low``, and only facets with
``a . p > high`` (their farthest vertex) are replaced from a new point p, so the region
between the old and the new facets never holds c: the facets stay a closed surface (every
ridge in exactly two facets, which the neighbour links check) that encloses c, as the first
simplex did.  When every ``low`` is positive, c and the origin lie on the inner side of
every facet's plane, so the segment between them crosses no facet and the origin is
enclosed too: every ray from it meets the surface, at a distance of at least the least
``low``, so the ball of that radius lies in Q, inside P.  ``L <= epsilon <= U`` thus holds
up to the rounding of the dot products, however the facets' normals were rounded, and the
search stops when the two meet.  Whatever breaks
the bookkeeping (a degenerate facet, a ridge that does not close, a support point already
in S) ends the search with :data:`SEARCH_FAILED`, and the caller falls back to qhull; more
facets than the workspace holds end it with :data:`WORKSPACE_FULL`.
"""

import numba
import numpy as np

from .tolerances import DEGENERATE_TOL, NEAREST_FACET_TOL, VISIBLE_TOL

#: Outcomes of :func:`nearest_facet_distance`: WORKSPACE_FULL asks for a larger workspace.
FOUND, SEARCH_FAILED, WORKSPACE_FULL = 0, 1, 2
# States of a facet within one step, stored as 3 * step + state so that no step has to
# clear the previous one's.
_REPLACED, _KEPT, _NEW = 0, 1, 2


@numba.njit(cache=True, nogil=True)
def hull_workspace(count, dimension, capacity):
    """
    Allocate the arrays of :func:`nearest_facet_distance` once, for many point sets.

    Parameters
    ----------
    count : int
        Points N of each set.
    dimension : int
        D.
    capacity : int
        Facets the inner hull may hold (those of one step's replaced region included).

    Returns
    -------
    tuple
        The workspace, passed on unchanged.

    """
    return (np.empty((capacity, dimension), dtype=np.int64),   # vertices of each facet
            np.empty((capacity, dimension), dtype=np.int64),   # neighbour opposite each
            np.empty((capacity, dimension)),                   # unit normals
            np.empty((capacity, 2)),                           # low and high offsets
            np.zeros(capacity, dtype=np.int64),                # generation: even if alive
            np.full(capacity, -1, dtype=np.int64),             # 3 * step + state
            np.empty((capacity, dimension), dtype=np.int64),   # new facet of each ridge
            np.empty((capacity, 2), dtype=np.int64),           # ridge a new facet is from
            np.empty(capacity, dtype=np.int64),                # free facets
            np.empty(2 * capacity),                            # heap: keys
            np.empty((2 * capacity, 2), dtype=np.int64),       # heap: facet, generation
            np.empty(capacity, dtype=np.int64),                # a step's replaced facets
            np.empty((capacity, 2), dtype=np.int64),           # a step's horizon ridges
            np.zeros(count, dtype=np.bool_),                   # point in S
            np.empty((dimension, dimension)),                  # elimination, simplex basis
            np.empty(dimension + 1, dtype=np.int64),           # column order, simplex
            np.empty(dimension))                               # the centre c


@numba.njit(cache=True, nogil=True)
def facet_normal(points, vertices, facet, work, order, normals):
    """
    Write the unit normal of the hyperplane through a facet's vertices into ``normals``.

    Gaussian elimination with full pivoting of the D - 1 edges from the first vertex of
    ``vertices[facet]``; returns False when a pivot falls to :data:`DEGENERATE_TOL` times
    the first (the normal is then not determined).
    """
    dimension = points.shape[1]
    first = vertices[facet, 0]
    for i in range(dimension - 1):
        other = vertices[facet, i + 1]
        for a in range(dimension):
            work[i, a] = points[other, a] - points[first, a]
    for a in range(dimension):
        order[a] = a
    largest = 0.0
    for step in range(dimension - 1):
        best, row, column = -1.0, step, step
        for i in range(step, dimension - 1):
            for j in range(step, dimension):
                size = abs(work[i, order[j]])
                if size > best:
                    best, row, column = size, i, j
        if step == 0:
            largest = best
        if not best > DEGENERATE_TOL * largest:       # also 0 and NaN
            return False
        if row != step:
            for a in range(dimension):
                work[step, a], work[row, a] = work[row, a], work[step, a]
        order[step], order[column] = order[column], order[step]
        pivot = work[step, order[step]]
        for i in range(step + 1, dimension - 1):
            factor = work[i, order[step]] / pivot
            for j in range(step + 1, dimension):
                work[i, order[j]] -= factor * work[step, order[j]]
    free = order[dimension - 1]
    normals[facet, free] = 1.0
    for step in range(dimension - 2, -1, -1):
        total = work[step, free]
        for j in range(step + 1, dimension - 1):
            total += work[step, order[j]] * normals[facet, order[j]]
        normals[facet, order[step]] = -total / work[step, order[step]]
    length = 0.0
    for a in range(dimension):
        length += normals[facet, a] * normals[facet, a]
    length = 1.0 / np.sqrt(length)
    for a in range(dimension):
        normals[facet, a] *= length
    return True


@numba.njit(cache=True, nogil=True)
def _set_facet(points, facet, vertices, normals, offsets, work, order, centre):
    """Give a facet its normal (away from the centre) and offsets; False if it cannot be."""
    dimension = points.shape[1]
    if not facet_normal(points, vertices, facet, work, order, normals):
        return False
    first = vertices[facet, 0]
    outward = 0.0
    for a in range(dimension):
        outward += normals[facet, a] * (points[first, a] - centre[a])
    if outward < 0.0:
        for a in range(dimension):
            normals[facet, a] = -normals[facet, a]
    low, high = np.inf, -np.inf
    for i in range(dimension):
        vertex = vertices[facet, i]
        offset = 0.0
        for a in range(dimension):
            offset += normals[facet, a] * points[vertex, a]
        low, high = min(low, offset), max(high, offset)
    offsets[facet, 0], offsets[facet, 1] = low, high
    at_centre = 0.0
    for a in range(dimension):
        at_centre += normals[facet, a] * centre[a]
    return at_centre < low


@numba.njit(cache=True, nogil=True)
def _push(keys, entries, size, key, facet, generation):
    """Add a facet to the binary heap ordered by ``key``; return the new size."""
    position = size
    while position > 0:
        parent = (position - 1) // 2
        if keys[parent] <= key:
            break
        keys[position] = keys[parent]
        entries[position, 0], entries[position, 1] = entries[parent, 0], entries[parent, 1]
        position = parent
    keys[position] = key
    entries[position, 0], entries[position, 1] = facet, generation
    return size + 1


@numba.njit(cache=True, nogil=True)
def _pop(keys, entries, size):
    """Remove the heap's least entry; return (facet, generation, new size)."""
    facet, generation = entries[0, 0], entries[0, 1]
    size -= 1
    key, last_facet, last_generation = keys[size], entries[size, 0], entries[size, 1]
    position = 0
    while True:
        child = 2 * position + 1
        if child >= size:
            break
        if child + 1 < size and keys[child + 1] < keys[child]:
            child += 1
        if key <= keys[child]:
            break
        keys[position] = keys[child]
        entries[position, 0], entries[position, 1] = entries[child, 0], entries[child, 1]
        position = child
    if size > 0:
        keys[position] = key
        entries[position, 0], entries[position, 1] = last_facet, last_generation
    return facet, generation, size


@numba.njit(cache=True, nogil=True)
def _initial_simplex(points, scale, basis, simplex, centre):
    """Choose D + 1 points spread far apart and their centroid; False if they are flat."""
    count, dimension = points.shape
    best, first = -1.0, 0
    for j in range(count):
        length = 0.0
        for a in range(dimension):
            length += points[j, a] * points[j, a]
        if length > best:
            best, first = length, j
    simplex[0] = first
    for k in range(dimension):
        # Each next vertex as far from the others' affine hull as possible: a fat simplex
        # keeps its centroid far from every facet made later.
        best, chosen = -1.0, -1
        for j in range(count):
            for a in range(dimension):
                centre[a] = points[j, a] - points[first, a]
            for b in range(k):
                dot = 0.0
                for a in range(dimension):
                    dot += basis[b, a] * centre[a]
                for a in range(dimension):
                    centre[a] -= dot * basis[b, a]
            residual = 0.0
            for a in range(dimension):
                residual += centre[a] * centre[a]
            if residual > best:
                best, chosen = residual, j
        if not np.sqrt(best) > 1e-9 * scale:
            return False
        simplex[k + 1] = chosen
        for a in range(dimension):
            basis[k, a] = points[chosen, a] - points[first, a]
        for b in range(k):
            dot = 0.0
            for a in range(dimension):
                dot += basis[b, a] * basis[k, a]
            for a in range(dimension):
                basis[k, a] -= dot * basis[b, a]
        length = 0.0
        for a in range(dimension):
            length += basis[k, a] * basis[k, a]
        length = np.sqrt(length)
        for a in range(dimension):
            basis[k, a] /= length
    for a in range(dimension):
        total = 0.0
        for k in range(dimension + 1):
            total += points[simplex[k], a]
        centre[a] = total / (dimension + 1)
    return True


@numba.njit(cache=True, nogil=True)
def _link(facet, slot, vertices, neighbours, state, ridge_facet, source, step, replaced):
    """
    Join a new facet to its neighbour across the ridge opposite ``slot``; False if none.

    The new facet was made from the horizon ridge (g, k) of a replaced facet g, with the
    new point in slot k.  The ridge opposite ``slot`` is the new point with a (D - 2)-face
    f of that horizon ridge.  Walking around f through replaced facets, from g, reaches
    the other horizon ridge holding f; the new facet made from it is the neighbour.
    """
    dimension = vertices.shape[1]
    current = source[facet, 0]
    entering = vertices[current, slot]            # we came in over f + {entering}
    remaining = vertices[current, source[facet, 1]]
    for _ in range(replaced + 1):
        across = -1
        for s in range(dimension):
            if vertices[current, s] == entering:
                across = s
        following = neighbours[current, across]
        if state[following] == 3 * step + _KEPT:
            # (current, across) is a horizon ridge; its new facet holds f + {remaining}.
            partner = ridge_facet[current, across]
            back = -1
            for s in range(dimension):
                if vertices[partner, s] == remaining:
                    back = s
            if back < 0 or (neighbours[partner, back] >= 0
                            and neighbours[partner, back] != facet):
                return False
            neighbours[facet, slot] = partner
            neighbours[partner, back] = facet
            return True
        if state[following] != 3 * step + _REPLACED:
            return False
        beyond = -1
        for s in range(dimension):
            if neighbours[following, s] == current:
                beyond = s
        if beyond < 0:
            return False
        entering, remaining = remaining, vertices[following, beyond]
        current = following
    return False


@numba.njit(cache=True, nogil=True)
def nearest_facet_distance(points, scale, workspace):
    """
    Find the distance from the origin to the nearest facet of ``conv(points)``.

    Parameters
    ----------
    points : (N, D) float64 ndarray
        The points; the origin should be inside their hull.
    scale : float
        Their largest absolute coordinate.
    workspace : tuple
        From :func:`hull_workspace` for N points in D dimensions.

    Returns
    -------
    status : int
        FOUND; SEARCH_FAILED when the search cannot certify a distance; WORKSPACE_FULL
        when it needs more facets than ``workspace`` holds.
    upper : float
        U of the module's text, the distance: the support of the points in the direction
        of a facet of the inner hull (<= 0 when the origin is not inside).
    lower : float
        L, when FOUND: the least offset of the inner hull's facets, within
        ``NEAREST_FACET_TOL * U`` of U unless U <= 0; ``-inf`` otherwise.
    steps : int
        Points the search added to its first simplex.

    """
    (vertices, neighbours, normals, offsets, generation, state, ridge_facet, source, free,
     keys, entries, replaced, horizon, in_hull, work, order, centre) = workspace
    count, dimension = points.shape
    capacity = vertices.shape[0]
    in_hull[:] = False
    if capacity <= dimension + 1:
        return WORKSPACE_FULL, np.inf, -np.inf, 0
    if count <= dimension or not _initial_simplex(points, scale, work, order, centre):
        return SEARCH_FAILED, np.inf, -np.inf, 0
    for k in range(dimension + 1):
        slot = 0
        for other in range(dimension + 1):
            if other != k:
                vertices[k, slot] = order[other]
                neighbours[k, slot] = other
                slot += 1
        in_hull[order[k]] = True
    size = 0
    for k in range(dimension + 1):
        generation[k] = 0
        state[k] = -1
        if not _set_facet(points, k, vertices, normals, offsets, work, order, centre):
            return SEARCH_FAILED, np.inf, -np.inf, 0
        size = _push(keys, entries, size, offsets[k, 0], k, 0)
    used, free_count, upper, step = dimension + 1, 0, np.inf, 0
    visible = VISIBLE_TOL * scale
    while size > 0:
        facet, stamp, size = _pop(keys, entries, size)
        if generation[facet] != stamp:
            continue                      # replaced since it was pushed
        support, point = -np.inf, -1
        for j in range(count):
            along = 0.0
            for a in range(dimension):
                along += normals[facet, a] * points[j, a]
            if along > support:
                support, point = along, j
        upper = min(upper, support)
        lower = offsets[facet, 0]
        if upper <= 0.0 or upper - lower <= NEAREST_FACET_TOL * upper:
            return FOUND, upper, lower, step
        if in_hull[point] or not support > offsets[facet, 1] + visible:
            return SEARCH_FAILED, upper, -np.inf, step
        step += 1
        replaced_state, kept_state = 3 * step + _REPLACED, 3 * step + _KEPT
        # Only facets reached from the nearest one are replaced: the certificate needs each
        # to be seen (a . p > high), not the whole visible set.
        state[facet] = replaced_state
        replaced[0] = facet
        replaced_count, horizon_count, position = 1, 0, 0
        while position < replaced_count:
            current = replaced[position]
            position += 1
            for s in range(dimension):
                neighbour = neighbours[current, s]
                if state[neighbour] == replaced_state:
                    continue
                if state[neighbour] != kept_state:
                    along = 0.0
                    for a in range(dimension):
                        along += normals[neighbour, a] * points[point, a]
                    if along > offsets[neighbour, 1] + visible:
                        state[neighbour] = replaced_state
                        replaced[replaced_count] = neighbour
                        replaced_count += 1
                        continue
                    state[neighbour] = kept_state
                if horizon_count == capacity:
                    return WORKSPACE_FULL, upper, -np.inf, step
                horizon[horizon_count, 0], horizon[horizon_count, 1] = current, s
                horizon_count += 1
        if horizon_count == 0:
            return SEARCH_FAILED, upper, -np.inf, step
        # New facets take fresh or freed slots, never this step's replaced ones, whose
        # vertices and links the walks in _link still read.
        for e in range(horizon_count):
            current, s = horizon[e, 0], horizon[e, 1]
            if free_count > 0:
                free_count -= 1
                new = free[free_count]
                generation[new] += 1
            elif used < capacity:
                new = used
                used += 1
                generation[new] = 0
            else:
                return WORKSPACE_FULL, upper, -np.inf, step
            for a in range(dimension):
                vertices[new, a] = vertices[current, a]
                neighbours[new, a] = -1
            vertices[new, s] = point
            outside = neighbours[current, s]
            neighbours[new, s] = outside
            for a in range(dimension):
                if neighbours[outside, a] == current:
                    neighbours[outside, a] = new
            state[new] = 3 * step + _NEW
            source[new, 0], source[new, 1] = current, s
            ridge_facet[current, s] = new
            if not _set_facet(points, new, vertices, normals, offsets, work, order, centre):
                return SEARCH_FAILED, upper, -np.inf, step
        for e in range(horizon_count):
            new = ridge_facet[horizon[e, 0], horizon[e, 1]]
            for s in range(dimension):
                if neighbours[new, s] < 0 and not _link(
                        new, s, vertices, neighbours, state, ridge_facet, source, step,
                        replaced_count):
                    return SEARCH_FAILED, upper, -np.inf, step
        for e in range(replaced_count):
            generation[replaced[e]] += 1
            free[free_count] = replaced[e]
            free_count += 1
        if size + horizon_count > keys.shape[0]:
            size = 0                      # drop the replaced facets' entries
            for f in range(used):
                if generation[f] % 2 == 0:
                    size = _push(keys, entries, size, offsets[f, 0], f, generation[f])
        else:
            for e in range(horizon_count):
                new = ridge_facet[horizon[e, 0], horizon[e, 1]]
                size = _push(keys, entries, size, offsets[new, 0], new, generation[new])
        in_hull[point] = True
    return SEARCH_FAILED, upper, -np.inf, step
