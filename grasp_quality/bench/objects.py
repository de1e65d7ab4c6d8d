"""
The six objects of the paper's Table I as analytic surfaces, with vectorised ray casting.

The paper grasps polyhedral models (sphere, cube, cylinder, glass, flask, lamp) in GraspIt!;
their dimensions are not given.  Here each object is an exact analytic solid sized for a
Barrett-like hand (fingers 0.07 m + 0.058 m), with its frame origin at the solid's centroid
(taken as the centre of mass and the torque origin) and the axis of revolution along z:

==========  =================================================================================
sphere      radius 0.04 m
cube        side 0.07 m (half-extents 0.035 m), faces normal to x, y, z
cylinder    radius 0.035 m, height 0.12 m, flat caps
glass       a slightly conical cup, treated as solid: r(z) from 0.028 m at the bottom to
            0.038 m at the top, height 0.12 m, flat bottom and top
flask       a round body and a neck: r(z) = sqrt(0.045^2 - (z - 0.04)^2) (a sphere of radius
            0.045 m cut flat at z = 0, where r = 0.0206 m) up to where it meets the neck,
            r = 0.013 m, up to z = 0.15 m; flat bottom and top
lamp        a base, a stem and a shade: base r = 0.05 m for z in [0, 0.010], a chamfer to the
            stem over [0.010, 0.016], stem r = 0.008 m up to z = 0.13 m, the shade's underside
            from r = 0.008 m to 0.06 m over [0.13, 0.134], the shade narrowing linearly to
            r = 0.035 m at z = 0.19 m; flat bottom and top
==========  =================================================================================

Profile heights are measured from the object's bottom; the solids are then shifted along z
so that the frame origin is the centroid of the solid (:attr:`Surface.centroid_height` says
by how much).  Every surface offers

* :meth:`Surface.implicit`: an implicit function, negative inside, zero on the surface,
  positive outside.  For the surfaces of revolution it is
  ``f = max(sqrt(x^2 + y^2) - r(z), z_bottom - z, z - z_top)`` (the lateral surface and the
  two caps);
* :meth:`Surface.normals`: the outward unit normal of the term that decides ``f``;
* :meth:`Surface.intersect`: the first hit of many rays at once.  The sphere, the cube and
  the cylinder are intersected analytically; surfaces of revolution by marching along the
  ray (inside its chord through a bounding cylinder) with a fixed step until ``f <= 0``,
  then bisecting to machine precision, so that hit points satisfy ``|f| < 1e-12``.  A
  feature thinner than the step along the ray (a grazing hit) can be missed; the thinnest
  feature here, the lamp's stem, is 32 steps wide;
* :meth:`Surface.wireframe`: polylines for drawing.

A ray that starts inside (or on) a solid hits it at ``t = 0``: this is what collision tests
of finger links need.
"""

from dataclasses import dataclass
import math
from typing import Dict, List, NamedTuple, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

#: Bisection steps of the marched ray casting (the step shrinks below 1e-16 m).
BISECTION_STEPS = 44

#: Default marching step along a ray for surfaces of revolution, in metres.
MARCH_STEP = 0.0005


class RayHits(NamedTuple):
    """
    First intersections of N rays with a surface.

    Attributes
    ----------
    hit : (N,) ndarray of bool
        The ray meets the solid at a distance ``t <= t_max``.
    t : (N,) ndarray of float
        Distance along the (unit) direction; ``inf`` for a miss, 0 for a ray that starts
        inside the solid.
    points : (N, 3) ndarray
        Hit points (NaN for a miss).
    normals : (N, 3) ndarray
        Outward unit normals at the hit points (NaN for a miss).

    """

    hit: np.ndarray
    t: np.ndarray
    points: np.ndarray
    normals: np.ndarray


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


def _rays(origins: ArrayLike, directions: ArrayLike, t_max: ArrayLike
          ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, Tuple[int, ...]]:
    """Flatten rays to (N, 3) arrays with unit directions and (N,) limits."""
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    shape = np.broadcast_shapes(o.shape, d.shape)[:-1]
    o = np.broadcast_to(o, shape + (3,)).reshape(-1, 3)
    d = _unit(np.broadcast_to(d, shape + (3,)).reshape(-1, 3))
    limit = np.broadcast_to(np.asarray(t_max, dtype=np.float64), shape).reshape(-1)
    return o, d, limit, shape


def _slab(origin: np.ndarray, direction: np.ndarray, low: float, high: float
          ) -> Tuple[np.ndarray, np.ndarray]:
    """Return the (N,) interval of t where ``low <= origin + t direction <= high``."""
    safe = np.where(np.abs(direction) < 1e-300, 1e-300, direction)
    with np.errstate(over='ignore', invalid='ignore'):
        t1 = (low - origin) / safe
        t2 = (high - origin) / safe
    parallel = np.abs(direction) < 1e-300
    inside = (origin >= low) & (origin <= high)
    t_in = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_out = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return t_in, t_out


def _cylinder_interval(o: np.ndarray, d: np.ndarray, radius: float, z_low: float,
                       z_high: float) -> Tuple[np.ndarray, np.ndarray]:
    """Return the (N,) interval of t inside the solid cylinder of axis z (empty: in > out)."""
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]
    c = o[:, 0] ** 2 + o[:, 1] ** 2 - radius ** 2
    axial = a < 1e-24
    safe_a = np.where(axial, 1.0, a)
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    t_in = np.where(axial, np.where(c <= 0, -np.inf, np.inf), (-b - root) / safe_a)
    t_out = np.where(axial, np.where(c <= 0, np.inf, -np.inf), (-b + root) / safe_a)
    t_in = np.where(~axial & (disc < 0), np.inf, t_in)
    t_out = np.where(~axial & (disc < 0), -np.inf, t_out)
    z_in, z_out = _slab(o[:, 2], d[:, 2], z_low, z_high)
    return np.maximum(t_in, z_in), np.minimum(t_out, z_out)


class Surface:
    """
    Base class of the analytic objects: implicit function, normals, ray casting, drawing.

    Subclasses set :attr:`name`, :attr:`description`, :attr:`dimensions` (metres) and
    :attr:`bounding_radius` (the largest distance of a surface point from the origin) and
    implement :meth:`implicit`, :meth:`normals` and :meth:`_interval` or :meth:`intersect`.
    """

    name: str = ''
    description: str = ''
    dimensions: Dict[str, float] = {}
    bounding_radius: float = 0.0
    centroid_height: float = 0.0

    def implicit(self, points: ArrayLike) -> np.ndarray:
        """
        Evaluate the implicit function.

        Parameters
        ----------
        points : (..., 3) array_like
            Points in the object frame.

        Returns
        -------
        (...,) ndarray
            Negative inside, zero on the surface, positive outside.

        """
        raise NotImplementedError

    def normals(self, points: ArrayLike) -> np.ndarray:
        """
        Return the outward unit normal of the surface term that decides :meth:`implicit`.

        Parameters
        ----------
        points : (..., 3) array_like
            Points on (or near) the surface.

        Returns
        -------
        (..., 3) ndarray
            Outward unit normals.

        """
        raise NotImplementedError

    def intersect(self, origins: ArrayLike, directions: ArrayLike,
                  t_max: ArrayLike = np.inf) -> RayHits:
        """
        Cast rays and return their first hits with the solid.

        Parameters
        ----------
        origins : (..., 3) array_like
            Ray origins in the object frame.
        directions : (..., 3) array_like
            Ray directions (normalised here).
        t_max : float or (...,) array_like
            Largest distance of interest; farther hits count as misses.

        Returns
        -------
        RayHits
            Flattened to N rays in C order of the broadcast shape.

        """
        o, d, limit, _ = _rays(origins, directions, t_max)
        t_in, t_out = self._interval(o, d)
        t = np.where((t_in <= t_out) & (t_out >= 0.0), np.maximum(t_in, 0.0), np.inf)
        return self._hits(o, d, t, limit)

    def _interval(self, o: np.ndarray, d: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _hits(self, o: np.ndarray, d: np.ndarray, t: np.ndarray,
              limit: np.ndarray) -> RayHits:
        hit = np.isfinite(t) & (t <= limit)
        t = np.where(hit, t, np.inf)
        points = np.full_like(o, np.nan)
        normals = np.full_like(o, np.nan)
        points[hit] = o[hit] + t[hit, None] * d[hit]
        normals[hit] = self.normals(points[hit])
        return RayHits(hit, t, points, normals)

    def wireframe(self) -> List[np.ndarray]:
        """
        Return polylines that outline the object, for drawing.

        Returns
        -------
        list of (k, 3) ndarray
            Points of each polyline, object frame.

        """
        raise NotImplementedError


class Sphere(Surface):
    """A sphere centred at the origin."""

    def __init__(self, radius: float = 0.04, name: str = 'sphere') -> None:
        self.radius = float(radius)
        self.name = name
        self.description = f'sphere of radius {self.radius:g} m'
        self.dimensions = {'radius': self.radius}
        self.bounding_radius = self.radius

    def implicit(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        return np.linalg.norm(np.asarray(points, dtype=np.float64), axis=-1) - self.radius

    def normals(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        return _unit(np.asarray(points, dtype=np.float64))

    def _interval(self, o: np.ndarray, d: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        b = np.einsum('ij,ij->i', o, d)
        c = np.einsum('ij,ij->i', o, o) - self.radius ** 2
        disc = b * b - c
        root = np.sqrt(np.maximum(disc, 0.0))
        t_in = np.where(disc >= 0, -b - root, np.inf)
        t_out = np.where(disc >= 0, -b + root, -np.inf)
        return t_in, t_out

    def wireframe(self) -> List[np.ndarray]:  # noqa: D102
        angle = np.linspace(0.0, 2.0 * math.pi, 73)
        lines = []
        for polar in np.linspace(0.0, math.pi, 7)[1:-1]:
            lines.append(self.radius * np.stack(
                [math.sin(polar) * np.cos(angle), math.sin(polar) * np.sin(angle),
                 np.full_like(angle, math.cos(polar))], axis=1))
        half = np.linspace(0.0, math.pi, 37)
        for azimuth in np.linspace(0.0, math.pi, 6, endpoint=False):
            lines.append(self.radius * np.stack(
                [np.sin(half) * math.cos(azimuth), np.sin(half) * math.sin(azimuth),
                 np.cos(half)], axis=1))
            lines.append(self.radius * np.stack(
                [-np.sin(half) * math.cos(azimuth), -np.sin(half) * math.sin(azimuth),
                 np.cos(half)], axis=1))
        return lines


class Box(Surface):
    """An axis-aligned box centred at the origin."""

    def __init__(self, half_extents: Sequence[float] = (0.035, 0.035, 0.035),
                 name: str = 'cube') -> None:
        self.half = np.asarray(half_extents, dtype=np.float64)
        self.name = name
        sides = ' x '.join(f'{2 * h:g}' for h in self.half)
        self.description = f'box {sides} m'
        self.dimensions = {'half_x': float(self.half[0]), 'half_y': float(self.half[1]),
                           'half_z': float(self.half[2])}
        self.bounding_radius = float(np.linalg.norm(self.half))

    def implicit(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        return (np.abs(np.asarray(points, dtype=np.float64)) - self.half).max(axis=-1)

    def normals(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        p = np.asarray(points, dtype=np.float64)
        axis = (np.abs(p) - self.half).argmax(axis=-1)
        normals = np.zeros_like(p)
        sign = np.take_along_axis(np.sign(p), axis[..., None], axis=-1)
        np.put_along_axis(normals, axis[..., None], np.where(sign == 0, 1.0, sign), axis=-1)
        return normals

    def _interval(self, o: np.ndarray, d: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        t_in = np.full(o.shape[0], -np.inf)
        t_out = np.full(o.shape[0], np.inf)
        for axis in range(3):
            low, high = _slab(o[:, axis], d[:, axis], -self.half[axis], self.half[axis])
            t_in = np.maximum(t_in, low)
            t_out = np.minimum(t_out, high)
        return t_in, t_out

    def wireframe(self) -> List[np.ndarray]:  # noqa: D102
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                            for sz in (-1, 1)], dtype=np.float64) * self.half
        lines = []
        for i in range(8):
            for j in range(i + 1, 8):
                if np.count_nonzero(corners[i] != corners[j]) == 1:
                    lines.append(corners[[i, j]])
        return lines


class Cylinder(Surface):
    """A solid cylinder of axis z, centred at the origin."""

    def __init__(self, radius: float = 0.035, height: float = 0.12,
                 name: str = 'cylinder') -> None:
        self.radius = float(radius)
        self.half_height = 0.5 * float(height)
        self.name = name
        self.description = f'cylinder of radius {self.radius:g} m and height {height:g} m'
        self.dimensions = {'radius': self.radius, 'height': float(height)}
        self.bounding_radius = math.hypot(self.radius, self.half_height)

    def implicit(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        p = np.asarray(points, dtype=np.float64)
        return np.maximum(np.hypot(p[..., 0], p[..., 1]) - self.radius,
                          np.abs(p[..., 2]) - self.half_height)

    def normals(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        p = np.asarray(points, dtype=np.float64)
        rho = np.hypot(p[..., 0], p[..., 1])
        radial = rho - self.radius >= np.abs(p[..., 2]) - self.half_height
        safe = np.where(rho > 0, rho, 1.0)
        side = np.stack([p[..., 0] / safe, p[..., 1] / safe, np.zeros_like(rho)], axis=-1)
        cap = np.zeros_like(p)
        cap[..., 2] = np.where(p[..., 2] >= 0, 1.0, -1.0)
        return np.where(radial[..., None], side, cap)

    def _interval(self, o: np.ndarray, d: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        return _cylinder_interval(o, d, self.radius, -self.half_height, self.half_height)

    def wireframe(self) -> List[np.ndarray]:  # noqa: D102
        return _revolution_wireframe(
            np.array([-self.half_height, self.half_height]),
            np.array([self.radius, self.radius]), -self.half_height, self.half_height)


@dataclass(frozen=True)
class ProfilePiece:
    """
    One piece of a profile r(z) over ``[z_start, z_end]`` (profile heights, metres).

    ``kind='line'``: r goes linearly from ``r_start`` to ``r_end``.  ``kind='arc'``:
    ``r = sqrt(radius^2 - (z - centre)^2)``, a circle of radius ``radius`` centred on the axis
    at height ``centre`` (``r_start``/``r_end`` are then ignored).
    """

    z_start: float
    z_end: float
    kind: str = 'line'
    r_start: float = 0.0
    r_end: float = 0.0
    centre: float = 0.0
    radius: float = 0.0


class SurfaceOfRevolution(Surface):
    """
    A solid of revolution about z with a piecewise profile r(z) and flat caps.

    Parameters
    ----------
    pieces : sequence of ProfilePiece
        Contiguous pieces from the bottom (profile height 0) to the top; r must be
        continuous and positive.
    name, description : str
        Identification.
    march_step : float
        Marching step along rays, metres.

    """

    def __init__(self, pieces: Sequence[ProfilePiece], name: str, description: str,
                 march_step: float = MARCH_STEP) -> None:
        self.pieces = tuple(pieces)
        self.name = name
        self.description = description
        self.march_step = float(march_step)
        starts = np.array([p.z_start for p in self.pieces])
        ends = np.array([p.z_end for p in self.pieces])
        if not np.allclose(starts[1:], ends[:-1]) or not (ends > starts).all():
            raise ValueError('profile pieces must be contiguous and of positive length')
        self._breaks = ends[:-1].copy()
        self._arc = np.array([p.kind == 'arc' for p in self.pieces])
        slope = np.array([(p.r_end - p.r_start) / (p.z_end - p.z_start) for p in self.pieces])
        self._slope = np.where(self._arc, 0.0, slope)
        self._intercept = np.array([p.r_start for p in self.pieces]) - self._slope * starts
        self._centre = np.array([p.centre for p in self.pieces])
        self._radius = np.array([p.radius for p in self.pieces])
        # Centroid of the solid (profile heights): z_c = int z r^2 dz / int r^2 dz.
        z = np.linspace(starts[0], ends[-1], 20001)
        area = self._profile(z)[0] ** 2
        self.centroid_height = float(_integrate(z * area, z) / _integrate(area, z))
        self.z_bottom = float(starts[0]) - self.centroid_height
        self.z_top = float(ends[-1]) - self.centroid_height
        self.r_max = float(self._profile(z)[0].max())
        corners = np.hypot(self._profile(z)[0], z - self.centroid_height)
        self.bounding_radius = float(corners.max())
        self.dimensions = {'height': float(ends[-1] - starts[0]), 'max_radius': self.r_max,
                           'centroid_height': self.centroid_height}

    def _profile(self, z_profile: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Return r and dr/dz at profile heights (clamped to the profile's range)."""
        z = np.clip(z_profile, self.pieces[0].z_start, self.pieces[-1].z_end)
        index = np.searchsorted(self._breaks, z, side='right')
        arc = self._arc[index]
        offset = z - self._centre[index]
        inner = np.maximum(self._radius[index] ** 2 - offset ** 2, 1e-30)
        root = np.sqrt(inner)
        r = np.where(arc, root, self._intercept[index] + self._slope[index] * z)
        dr = np.where(arc, -offset / root, self._slope[index])
        return r, dr

    def _terms(self, p: np.ndarray):
        rho = np.hypot(p[..., 0], p[..., 1])
        r, dr = self._profile(p[..., 2] + self.centroid_height)
        return rho, dr, rho - r, self.z_bottom - p[..., 2], p[..., 2] - self.z_top

    def implicit(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        _, _, side, bottom, top = self._terms(np.asarray(points, dtype=np.float64))
        return np.maximum(side, np.maximum(bottom, top))

    def normals(self, points: ArrayLike) -> np.ndarray:  # noqa: D102
        p = np.asarray(points, dtype=np.float64)
        rho, dr, side, bottom, top = self._terms(p)
        safe = np.where(rho > 0, rho, 1.0)
        lateral = _unit(np.stack([p[..., 0] / safe, p[..., 1] / safe, -dr], axis=-1))
        cap = np.zeros_like(p)
        cap[..., 2] = np.where(top >= bottom, 1.0, -1.0)
        use_side = side >= np.maximum(bottom, top)
        return np.where(use_side[..., None], lateral, cap)

    def intersect(self, origins: ArrayLike, directions: ArrayLike,
                  t_max: ArrayLike = np.inf) -> RayHits:  # noqa: D102
        o, d, limit, _ = _rays(origins, directions, t_max)
        margin = 1e-3
        t_in, t_out = _cylinder_interval(o, d, self.r_max + margin, self.z_bottom - margin,
                                         self.z_top + margin)
        t_in = np.maximum(t_in, 0.0)
        t_out = np.minimum(t_out, limit)
        t = np.full(o.shape[0], np.inf)
        candidates = np.flatnonzero(t_in <= t_out)
        if candidates.size:
            t[candidates] = self._march(o[candidates], d[candidates], t_in[candidates],
                                        t_out[candidates])
        return self._hits(o, d, t, limit)

    def _march(self, o: np.ndarray, d: np.ndarray, t_low: np.ndarray,
               t_high: np.ndarray) -> np.ndarray:
        """Return the first t in [t_low, t_high] with f <= 0 (inf if none), per ray."""
        result = np.full(o.shape[0], np.inf)
        inside = self.implicit(o + t_low[:, None] * d) <= 0.0
        result[inside] = t_low[inside]
        todo = np.flatnonzero(~inside)
        found_rows, found_low, found_high = [], [], []
        step = 1
        while todo.size:
            previous = np.minimum(t_low[todo] + (step - 1) * self.march_step, t_high[todo])
            current = np.minimum(t_low[todo] + step * self.march_step, t_high[todo])
            value = self.implicit(o[todo] + current[:, None] * d[todo])
            found = value <= 0.0
            found_rows.append(todo[found])
            found_low.append(previous[found])
            found_high.append(current[found])
            todo = todo[~found & (current < t_high[todo])]
            step += 1
        rows = np.concatenate(found_rows) if found_rows else np.zeros(0, dtype=np.int64)
        if rows.size:
            low = np.concatenate(found_low)
            high = np.concatenate(found_high)
            for _ in range(BISECTION_STEPS):
                middle = 0.5 * (low + high)
                inner = self.implicit(o[rows] + middle[:, None] * d[rows]) <= 0.0
                high = np.where(inner, middle, high)
                low = np.where(inner, low, middle)
            result[rows] = high
        return result

    def wireframe(self) -> List[np.ndarray]:  # noqa: D102
        z = np.concatenate([np.linspace(p.z_start, p.z_end, 12) for p in self.pieces])
        r = self._profile(z)[0]
        return _revolution_wireframe(z - self.centroid_height, r, self.z_bottom, self.z_top,
                                     [p.z_end - self.centroid_height for p in self.pieces])


def _integrate(values: np.ndarray, z: np.ndarray) -> float:
    """Integrate samples over z with the trapezoidal rule."""
    return float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(z)))


def _revolution_wireframe(z: np.ndarray, r: np.ndarray, z_bottom: float, z_top: float,
                          rings: Sequence[float] = ()) -> List[np.ndarray]:
    """Meridians (with the caps) and parallels of a solid of revolution."""
    lines = []
    meridian_r = np.concatenate([[0.0], r, [0.0]])
    meridian_z = np.concatenate([[z_bottom], z, [z_top]])
    for azimuth in np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False):
        lines.append(np.stack([meridian_r * math.cos(azimuth), meridian_r * math.sin(azimuth),
                               meridian_z], axis=1))
    angle = np.linspace(0.0, 2.0 * math.pi, 61)
    heights = sorted(set([float(z[0]), float(z[-1])] + [float(h) for h in rings]))
    for height in heights:
        radius = float(np.interp(height, z, r))
        lines.append(np.stack([radius * np.cos(angle), radius * np.sin(angle),
                               np.full_like(angle, height)], axis=1))
    return lines


def glass() -> SurfaceOfRevolution:
    """Return the glass: a slightly conical cup, solid, r = 0.028 -> 0.038 m over 0.12 m."""
    return SurfaceOfRevolution(
        [ProfilePiece(0.0, 0.12, 'line', 0.028, 0.038)], 'glass',
        'slightly conical cup (solid): r(z) = 0.028 + 0.010 z / 0.12 m, z in [0, 0.12] m')


def flask() -> SurfaceOfRevolution:
    """Return the flask: a sphere-like body (R = 0.045 m) cut flat, and a neck (r = 0.013 m)."""
    body, centre, neck = 0.045, 0.04, 0.013
    shoulder = centre + math.sqrt(body ** 2 - neck ** 2)
    return SurfaceOfRevolution(
        [ProfilePiece(0.0, shoulder, 'arc', centre=centre, radius=body),
         ProfilePiece(shoulder, 0.15, 'line', neck, neck)], 'flask',
        f'round body r(z) = sqrt(0.045^2 - (z - 0.04)^2) for z in [0, {shoulder:.4f}] m, '
        'neck r = 0.013 m up to z = 0.15 m')


def lamp() -> SurfaceOfRevolution:
    """Return the lamp: a base, a chamfer, a stem, the shade's underside and the shade."""
    return SurfaceOfRevolution(
        [ProfilePiece(0.0, 0.010, 'line', 0.05, 0.05),
         ProfilePiece(0.010, 0.016, 'line', 0.05, 0.008),
         ProfilePiece(0.016, 0.13, 'line', 0.008, 0.008),
         ProfilePiece(0.13, 0.134, 'line', 0.008, 0.06),
         ProfilePiece(0.134, 0.19, 'line', 0.06, 0.035)], 'lamp',
        'base r = 0.05 m (z 0-0.010 m), chamfer to the stem (0.010-0.016 m), stem r = 0.008 m '
        '(to 0.13 m), shade underside to r = 0.06 m (0.13-0.134 m), shade narrowing to '
        'r = 0.035 m at z = 0.19 m')


def paper_objects() -> List[Surface]:
    """
    Return the six objects of Table I, in the paper's order.

    Returns
    -------
    list of Surface
        sphere, cube, cylinder, glass, flask, lamp.

    """
    return [Sphere(), Box(), Cylinder(), glass(), flask(), lamp()]
