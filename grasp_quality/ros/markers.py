"""A query's grasps and results drawn as ``visualization_msgs/msg/MarkerArray``."""

import math
from typing import List, Optional, Sequence, Tuple, Union

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from .header import stamp_to_header
from .statuses import GRASP_PREFIX
from ..core import wrenches
from ..core.contacts import inward_sign, NORMAL_DIRECTIONS
from ..core.defaults import DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_NORMAL_DIRECTION
from ..core.results import BatchResult, GraspResult
from ..service.answer import row_result
from ..service.grouping import GroupedContacts
from ..service.outcome import QueryOutcome

__all__ = ['grasp_colour', 'outcome_to_markers', 'results_to_marker_array']

_GREEN = (0.1, 0.8, 0.1)
_RED = (0.9, 0.15, 0.1)
_GREY = (0.55, 0.55, 0.55)

# Marker sizes as fractions of the grasp size (the largest contact distance from the
# contacts' centroid); the fallback size is used when that is zero or undefined.
_MARKER_FALLBACK_SIZE = 0.05
_MARKER_LENGTH = 0.3
_MARKER_SPHERE = 0.08
_MARKER_LINE = 0.01
_MARKER_SHAFT = 0.02
_MARKER_HEAD = 0.05

ResultsLike = Union[BatchResult, Sequence[GraspResult]]


def _points(array: np.ndarray) -> List[Point]:
    return [Point(x=a, y=b, z=c) for a, b, c in array.tolist()]


def _marker(header: Header, ns: str, marker_id: int, kind: int,
            rgb: Tuple[float, float, float], alpha: float = 1.0) -> Marker:
    mk = Marker(header=header, ns=ns, id=marker_id, type=kind, action=Marker.ADD,
                color=ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=alpha),
                lifetime=Duration(), frame_locked=False)
    mk.pose.orientation.w = 1.0
    return mk


def grasp_colour(result: GraspResult) -> Tuple[float, float, float]:
    """
    Return a grasp's RGB colour.

    Grey for invalid input, else red to green by a computed ``p_force_closure``, else green
    for force closure and red for not.
    """
    if result.error is not None:
        return _GREY
    probability = result.p_force_closure
    if probability is not None and math.isfinite(probability):
        weight = min(max(float(probability), 0.0), 1.0)
        return tuple(r + weight * (g - r) for r, g in zip(_RED, _GREEN))
    return _GREEN if result.force_closure else _RED


def _contact_friction(result: GraspResult, cloud_friction: Optional[np.ndarray], n: int,
                      default: float) -> np.ndarray:
    fr = result.friction
    if isinstance(fr, tuple) and len(fr) == n:
        return np.asarray(fr, dtype=np.float64)
    if not isinstance(fr, tuple) and fr is not None and math.isfinite(fr):
        return np.full(n, float(fr))
    if cloud_friction is not None:
        return np.asarray(cloud_friction, dtype=np.float64)
    return np.full(n, float(default))


def _grasp_markers(header: Header, ns: str, rgb: Tuple[float, float, float],
                   points: np.ndarray, normals: np.ndarray, mu: np.ndarray, m: int,
                   sign: float) -> List[Marker]:
    """
    Draw one grasp in namespace ``ns``: contact spheres, friction cones, normal arrows.

    ``points`` and ``normals`` (n, 3) as the cloud carries them (``sign`` -1 when outward),
    ``mu`` (n,) friction coefficients, ``m`` edges per cone.
    """
    finite = np.all(np.isfinite(points), axis=1)
    size = 0.0
    if finite.any():
        centre = points[finite].mean(axis=0)
        size = float(np.max(np.linalg.norm(points[finite] - centre, axis=1)))
    if not (math.isfinite(size) and size > 0.0):
        size = _MARKER_FALLBACK_SIZE
    h = _MARKER_LENGTH * size

    spheres = _marker(header, ns, 0, Marker.SPHERE_LIST, rgb)
    spheres.scale.x = spheres.scale.y = spheres.scale.z = _MARKER_SPHERE * size
    spheres.points = _points(points[finite])

    length = np.linalg.norm(normals, axis=1)
    usable = finite & np.isfinite(length) & (length > 0.0)
    with np.errstate(invalid='ignore', divide='ignore'):
        z = sign * normals / length[:, None]
    cones = _marker(header, ns, 1, Marker.LINE_LIST, rgb, 0.6)
    cones.scale.x = _MARKER_LINE * size
    coned = usable & np.isfinite(mu) & (mu >= 0.0)
    segments = np.empty((0, 2, 3))
    if coned.any() and m > 0:
        cc, mm = points[coned], mu[coned]
        edges, index = wrenches.cone_edges(z[coned], mm, m)  # (N, 3), (N,)
        tails = cc[index] - h * edges
        segments = np.stack([tails, cc[index]], axis=1)  # (N, 2, 3)
        rough = mm[index] > 0.0
        if rough.any():
            rim = tails[rough].reshape(-1, m, 3)  # one block of m edges per contact
            rims = np.stack([rim, np.roll(rim, -1, axis=1)], axis=2).reshape(-1, 2, 3)
            segments = np.concatenate([segments, rims])
    cones.points = _points(segments.reshape(-1, 3))

    markers = [spheres, cones]
    for i in np.flatnonzero(usable).tolist():
        arrow = _marker(header, ns, 2 + i, Marker.ARROW, rgb)
        arrow.scale.x = _MARKER_SHAFT * size
        arrow.scale.y = arrow.scale.z = _MARKER_HEAD * size
        arrow.points = _points(np.stack([points[i] - 1.2 * h * z[i], points[i]]))
        markers.append(arrow)
    return markers


def results_to_marker_array(grasps: GroupedContacts, results: ResultsLike,
                            header: Optional[Header] = None, max_grasps: int = 50,
                            normal_direction: str = DEFAULT_NORMAL_DIRECTION,
                            friction: float = DEFAULT_FRICTION,
                            cone_edges: int = DEFAULT_CONE_EDGES) -> MarkerArray:
    """
    Draw a query's grasps for RViz or Foxglove.

    The first marker is a DELETEALL, so markers of earlier queries vanish.  Then, for each
    of the first ``max_grasps`` grasps, in namespace ``grasp_quality/grasp/<id>``:
    id 0, a SPHERE_LIST of the contact points; id 1, a LINE_LIST of the friction-cone edges
    and their rims; id 2 + i, an ARROW along the inward normal of contact i, ending at the
    contact.  Cones and arrows are drawn outside the object, as the forces a finger
    applies: each edge ``v_ij`` (from :func:`grasp_quality.core.wrenches.cone_edges`, the
    tangent frame of docs/conventions.md about the inward normal) is the segment from
    ``c_i - h v_ij`` to ``c_i``; a frictionless contact has the single edge ``z_i``.  Green
    is force closure, red not force closure, grey invalid input.  Sizes scale with the
    grasp (h is 0.3 times the largest distance of a contact from the contacts' centroid).
    Contacts with non-finite points are not drawn; the cones and arrows of contacts with
    zero or non-finite normals or friction neither.

    Parameters
    ----------
    grasps : GroupedContacts
        G grasps.
    results : BatchResult or sequence of GraspResult
        G results, in the order of ``grasps.ids``.
    header : std_msgs.msg.Header, optional
        Frame and stamp of the markers; the query's when omitted.
    max_grasps : int
        Draw at most this many grasps (the first ones).
    normal_direction : {'outward', 'inward'}
        Direction of the normals carried by the cloud.
    friction : float
        Friction used for cones when neither the result nor the cloud gives one.
    cone_edges : int
        Edges per cone when the result does not say.

    Returns
    -------
    visualization_msgs.msg.MarkerArray

    Raises
    ------
    ValueError
        ``results`` and ``grasps`` differ in length, or a bad ``normal_direction``.

    """
    results = list(results)
    if len(results) != len(grasps):
        raise ValueError(f'{len(results)} results but {len(grasps)} grasps')
    if normal_direction not in NORMAL_DIRECTIONS:
        raise ValueError(
            f"normal_direction must be 'outward' or 'inward', not {normal_direction!r}")
    if header is None:
        header = stamp_to_header(grasps.frame_id, grasps.stamp)
    sign = inward_sign(normal_direction)
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    for g in range(min(max(int(max_grasps), 0), len(grasps))):
        result = results[g]
        rgb = grasp_colour(result)
        points = np.asarray(grasps.points[g], dtype=np.float64)
        cloud_mu = None if grasps.friction is None else grasps.friction[g]
        mu = _contact_friction(result, cloud_mu, points.shape[0], friction)
        m = int(result.cone_edges) if result.cone_edges > 0 else int(cone_edges)
        markers.extend(_grasp_markers(
            header, f'{GRASP_PREFIX}{int(grasps.ids[g])}', rgb, points,
            np.asarray(grasps.normals[g], dtype=np.float64), mu, m, sign))
    return MarkerArray(markers=markers)


def outcome_to_markers(outcome: QueryOutcome, max_grasps: int) -> MarkerArray:
    """
    Draw a query's outcome: its first ``max_grasps`` grasps, or clear the markers.

    A query that could not be used gets one DELETEALL marker.
    """
    header = stamp_to_header(outcome.frame_id, outcome.stamp)
    if outcome.refusal is not None:
        return MarkerArray(markers=[Marker(header=header, action=Marker.DELETEALL)])
    settings = outcome.settings
    # Only the drawn grasps are read from the rows: a 250,000-grasp query's results taken
    # one by one would take seconds.
    grasps = outcome.grasps
    drawn = min(max(max_grasps, 0), len(grasps))
    return results_to_marker_array(
        grasps.first(drawn), [row_result(row) for row in outcome.rows[:drawn]], header,
        max_grasps=drawn, normal_direction=settings.normal_direction,
        friction=settings.friction, cone_edges=settings.cone_edges)
