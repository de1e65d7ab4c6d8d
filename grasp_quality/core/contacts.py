"""
Validated contact sets.

:func:`make_grasp` turns whatever the caller passed (lists, arrays, outward or inward
normals) into a :class:`Grasp`: float64 arrays, unit *inward* normals and one friction
coefficient per contact.  Everything downstream trusts a :class:`Grasp` and checks nothing.
"""

from dataclasses import dataclass
import math
import numbers
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .codes import Code
from .defaults import DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_NORMAL_DIRECTION
from .results import InvalidGraspError
from .tolerances import MAGNITUDE_LIMIT, ZERO_NORMAL_TOL

#: How a grasp's normals point: out of the object or into it.
NORMAL_DIRECTIONS = ('outward', 'inward')


def inward_sign(normal_direction: str) -> float:
    """Return what turns normals of ``normal_direction`` inward, as the tests use them: -1 or 1."""
    return -1.0 if normal_direction == 'outward' else 1.0


@dataclass(frozen=True)
class Grasp:
    """
    A validated grasp, ready for the force-closure tests.

    Attributes
    ----------
    points : (n, d) ndarray
        Contact points in the object frame, d = 2 (planar) or 3 (spatial).
    normals : (n, d) ndarray
        Unit *inward* surface normals (friction-cone axes).
    friction : (n,) ndarray
        Coulomb friction coefficient of each contact; 0 means frictionless.
    cone_edges : int
        Edges m of each spatial friction cone (planar cones always have 2).
    torque_origin : (d,) ndarray
        Point o about which torques are taken.
    object_radius : float
        Torque scale r > 0.

    """

    points: np.ndarray
    normals: np.ndarray
    friction: np.ndarray
    cone_edges: int
    torque_origin: np.ndarray
    object_radius: float

    @property
    def n_contacts(self) -> int:
        """Return the number of contacts n."""
        return self.points.shape[0]

    @property
    def dimension(self) -> int:
        """Return 2 for planar grasps, 3 for spatial ones."""
        return self.points.shape[1]


# The codes of each array's defects: not numeric, NaN, infinite, too large.
_ARRAY_CODES = {
    'points': (Code.POINTS_NOT_NUMERIC, Code.POINTS_NAN, Code.POINTS_INFINITE,
               Code.POINTS_TOO_LARGE),
    'normals': (Code.NORMALS_NOT_NUMERIC, Code.NORMALS_NAN, Code.NORMALS_INFINITE,
                Code.NORMALS_TOO_LARGE),
    'friction': (Code.FRICTION_NOT_NUMERIC, Code.FRICTION_NAN, Code.FRICTION_INFINITE,
                 Code.FRICTION_TOO_LARGE),
}


def _finite_array(value: ArrayLike, name: str) -> np.ndarray:
    """Return ``value`` as a float64 copy; InvalidGraspError for text, NaN or infinities."""
    codes = _ARRAY_CODES[name]
    try:
        array = np.array(value, dtype=np.float64)  # a copy: flags are set below
    except (TypeError, ValueError):
        raise InvalidGraspError(codes[0]) from None
    if not np.isfinite(array).all():
        where = np.argwhere(~np.isfinite(array))[0]
        code = codes[1] if np.isnan(array[tuple(where)]) else codes[2]
        raise InvalidGraspError(code, int(where[0]) if array.ndim else 0)
    return array


def _check_magnitude(array: np.ndarray, name: str) -> None:
    """Refuse finite values beyond MAGNITUDE_LIMIT, whose wrenches would overflow."""
    beyond = np.abs(array) > MAGNITUDE_LIMIT
    if beyond.any():
        raise InvalidGraspError(_ARRAY_CODES[name][3],
                                int(np.argwhere(beyond)[0][0]) if array.ndim else 0)


def validate_cone_edges(cone_edges: int) -> int:
    """
    Check the number of cone edges is a positive integer.

    Returns
    -------
    int
        ``cone_edges`` as an int.

    """
    # A number only (not a bool, not the text of one), whole and positive.
    if (isinstance(cone_edges, bool) or not isinstance(cone_edges, numbers.Real)
            or not float(cone_edges).is_integer() or cone_edges < 1):
        raise InvalidGraspError(Code.CONE_EDGES_INVALID)
    return int(cone_edges)


def validate_group(points: ArrayLike, normals: ArrayLike,
                   normal_direction: str) -> Tuple[np.ndarray, np.ndarray]:
    """
    Check the arrays of a group of grasps of one shape, as the planner measures take them.

    Parameters
    ----------
    points, normals : (G, n, d) array_like
        Contact points and normals, d = 2 or 3.
    normal_direction : str
        ``'outward'`` or ``'inward'``.

    Returns
    -------
    points, normals : (G, n, d) float64 ndarray
        C-contiguous copies (or the inputs themselves when they already are).

    Raises
    ------
    InvalidGraspError
        For another normal direction, or arrays of different or wrong shapes.

    """
    if normal_direction not in NORMAL_DIRECTIONS:
        raise InvalidGraspError(Code.NORMAL_DIRECTION_INVALID)
    points = np.ascontiguousarray(points, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64)
    if points.ndim != 3 or normals.shape != points.shape or points.shape[2] not in (2, 3):
        raise InvalidGraspError(f'points and normals must have one shape (G, n, 2 or 3), got '
                                f'{points.shape} and {normals.shape}')
    return points, normals


def validate_shared_arguments(cone_edges: int, torque_origin: Optional[ArrayLike],
                              object_radius: Optional[float], dimension: int) -> tuple:
    """
    Check the arguments a grasp shares with every other grasp of a call.

    Parameters
    ----------
    cone_edges : int
        Edges of each spatial friction cone.
    torque_origin : (d,) array_like or None
        Torque reference point; None for the object-frame origin.
    object_radius : float or None
        Torque scale; None or 0 for automatic.
    dimension : int
        d, the dimension of the grasps.

    Returns
    -------
    cone_edges : int
    origin : (d,) ndarray
    radius : float
        The given scale, or 0.0 for automatic.

    Raises
    ------
    InvalidGraspError
        For a non-integer or non-positive ``cone_edges``, a torque origin that is not d
        finite numbers of at most MAGNITUDE_LIMIT, or a negative or non-finite radius.

    """
    cone_edges = validate_cone_edges(cone_edges)
    if torque_origin is None:
        origin = np.zeros(dimension)
    else:
        try:
            origin = np.array(torque_origin, dtype=np.float64)
        except (TypeError, ValueError):
            origin = np.full(0, np.nan)
        if (origin.shape != (dimension,) or not np.isfinite(origin).all()
                or (np.abs(origin) > MAGNITUDE_LIMIT).any()):
            raise InvalidGraspError(Code.TORQUE_ORIGIN_INVALID, dimension)
    radius = 0.0
    if object_radius is not None and object_radius != 0:
        try:
            radius = float(object_radius)
        except (TypeError, ValueError):
            radius = math.nan
        if not 0 <= radius < math.inf:
            raise InvalidGraspError(Code.OBJECT_RADIUS_INVALID)
    return cone_edges, origin, radius


def make_grasp(points: ArrayLike, normals: ArrayLike, friction: ArrayLike = DEFAULT_FRICTION,
               cone_edges: int = DEFAULT_CONE_EDGES,
               normal_direction: str = DEFAULT_NORMAL_DIRECTION,
               torque_origin: Optional[ArrayLike] = None,
               object_radius: Optional[float] = None) -> Grasp:
    """
    Validate and normalise one grasp.

    Parameters
    ----------
    points : (n, d) array_like
        Contact points, d = 2 or 3.
    normals : (n, d) array_like
        Surface normals; any non-zero length, normalised here.
    friction : float or (n,) array_like
        Friction coefficient, one for all contacts or one per contact, >= 0.
    cone_edges : int
        Edges of each linearised spatial friction cone; >= 3 when any friction > 0.
    normal_direction : {'outward', 'inward'}
        Whether ``normals`` point out of the object (default) or into it.
    torque_origin : (d,) array_like, optional
        Torque reference point; the object-frame origin by default.
    object_radius : float, optional
        Torque scale r; None or 0 selects the largest contact distance from the origin.

    Returns
    -------
    Grasp
        The validated grasp.

    Raises
    ------
    InvalidGraspError
        For NaN/inf, values beyond :data:`~.tolerances.MAGNITUDE_LIMIT` (their wrenches
        would overflow), zero normals, mismatched shapes, negative friction, too few cone
        edges or a dimension other than 2 or 3, with a message saying which.

    """
    if normal_direction not in NORMAL_DIRECTIONS:
        raise InvalidGraspError(Code.NORMAL_DIRECTION_INVALID)
    points = _finite_array(points, 'points')
    normals = _finite_array(normals, 'normals')
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise InvalidGraspError(Code.POINTS_SHAPE)
    if points.shape[0] == 0:
        raise InvalidGraspError(Code.NO_CONTACTS)
    if normals.shape != points.shape:
        raise InvalidGraspError(Code.SHAPES_DIFFER)
    n, dimension = points.shape
    _check_magnitude(points, 'points')
    _check_magnitude(normals, 'normals')

    lengths = np.sqrt((normals * normals).sum(axis=1))
    zero = np.flatnonzero(lengths < ZERO_NORMAL_TOL)
    if zero.size:
        raise InvalidGraspError(Code.NORMAL_ZERO, int(zero[0]))
    unit_normals = inward_sign(normal_direction) * normals / lengths[:, None]

    if isinstance(friction, (float, int)) and math.isfinite(friction):
        friction = np.full(n, float(friction))
    else:
        friction = _finite_array(friction, 'friction')
    if friction.ndim == 0:
        friction = np.full(n, float(friction))
    elif friction.shape != (n,):
        raise InvalidGraspError(Code.FRICTION_SHAPE, n)
    if (friction < 0).any():
        raise InvalidGraspError(Code.FRICTION_NEGATIVE, int(np.flatnonzero(friction < 0)[0]))
    _check_magnitude(friction, 'friction')

    cone_edges, origin, radius = validate_shared_arguments(cone_edges, torque_origin,
                                                           object_radius, dimension)
    if dimension == 3 and cone_edges < 3 and (friction > 0).any():
        raise InvalidGraspError(Code.CONE_EDGES_TOO_FEW, cone_edges)
    if radius == 0.0:
        offsets = points - origin
        radius = math.sqrt(float(np.einsum('ij,ij->i', offsets, offsets).max()))
        # All contacts at the origin: any scale gives the same verdicts; use 1.
        radius = radius if radius > 0 else 1.0

    for array in (points, unit_normals, friction, origin):
        array.setflags(write=False)
    return Grasp(points=points, normals=unit_normals, friction=friction,
                 cone_edges=cone_edges, torque_origin=origin, object_radius=radius)
