"""
A small, deterministic Barrett-like hand that generates grasps as the paper's Sec. IV does.

The paper places a Barrett hand (GraspIt! 2.0) at 200 random starting postures around each
object, moves it along its approach axis until contact, closes the fingers until contact or
joint limits, keeps grasps with at least three contacts, then backs off by 5 mm and closes
again.  This module does the same with a kinematic model made of line segments.

The hand (palm frame: origin at the palm centre, z_h the approach axis, palm in z_h = 0)
-------------------------------------------------------------------------------------------
* Palm: a disc of radius 0.045 m.
* Three fingers, each a proximal link (0.07 m) and a distal link (0.058 m), line segments
  of zero thickness.  Fingers 1 and 2 turn about spread axes parallel to z_h at
  (0.025, +-0.025) m by the spread angle s (symmetrically, in opposite senses); their
  proximal joints sit 0.025 m from the spread axes, at (0.025 + 0.025 cos s,
  +-(0.025 + 0.025 sin s)), and point outwards along (cos s, +-sin s).  Finger 3 is fixed,
  its proximal joint at (-0.05, 0) pointing along -x_h.  At s = 0 fingers 1 and 2 oppose
  finger 3; at s = 60 deg the three are 120 deg apart; at s = 180 deg all three close the
  same way.
* Joint angles as in Fig. 4: the proximal angle q_i1 in [0, 144] deg is 0 with the finger
  flat in the palm plane pointing outwards and turns it towards z_h (90 deg: along z_h);
  the distal joint is coupled, q_i2 = 0.333 q_i1 + 40 deg, relative to the proximal link.
  Link directions: proximal ``cos(q1) o + sin(q1) z_h``, distal the same with
  ``q1 + q2``, o the finger's outward direction.
* Breakaway (the BH-8's clutch, ``breakaway=True``): when the proximal link is stopped by
  a contact, the distal joint alone keeps closing up to 0.333 * 144 + 40 = 87.95 deg.
  When the distal link is stopped the whole finger stops.

The starting posture (Fig. 4)
-----------------------------
``q1`` (azimuth, [0, 2 pi]) and ``q2`` (polar angle, [0, pi]) place the palm centre on a
sphere of radius r_h (the object's bounding radius + 0.2 m) around the object's origin, with
z_h pointing at the origin; ``q3`` in [0, pi] is the spread s (the BH-8's range is
0-180 deg); ``q4`` in [0, 2 pi] rolls the palm about z_h (from the tangent frame of
docs/conventions.md).  Each parameter is uniform in its interval, from a seeded generator.
(Fig. 4 only gives the intervals; this assignment of names to intervals is ours.)

The procedure
-------------
1. Approach: with the fingers open (q_i1 = 0) the hand translates along z_h until the palm
   or a link touches the object.  Translations are rays: the first hit of rays cast along
   z_h from sample points (palm: rings every ~3 mm; links: every 2 mm) gives the distance,
   and the hand stops 1 um short of it.  When the palm stops the hand, the palm contact is
   the sample's hit point; when several samples tie (a face flat against the palm) the one
   nearest their mean is used.
2. Closing: each finger sweeps q_i1 from 0 to 144 deg in 1 deg steps; a link collides when
   its segment meets the solid (a ray cast along the link, up to its length).  The first
   colliding step is refined by 32 bisections of the angle; the contact point is where the
   link's segment first enters the surface (a point on the surface, |f| < 1e-12) and its
   normal the object's outward normal there.  Then breakaway, the same way, for fingers
   stopped by the proximal link.  A finger that reaches its limit makes no contact.
3. The grasp (contacts of palm and links, at most one per link) is kept if it has at least
   three contacts.
4. Back-off (the paper's d_back = 5 mm): the hand moves back 5 mm along z_h, the fingers
   reopen and close again; each back-off with at least three contacts is one more grasp.
   The iteration ends at the first back-off that gives fewer than three contacts, or after
   ``backoffs`` of them (default 2, i.e. 10 mm; the paper gives no limit).

Simplified with respect to GraspIt!: links are segments without thickness and the palm a
flat disc (contacts are points, never patches; the real BH-8 links are ~2 cm wide);
collisions between fingers, and between fingers and palm, are ignored; a contact is a link
touching the object, which does not move (no dynamics, no table).  The paper's objects are
polyhedral meshes; ours are analytic (:mod:`.objects`).  Contacts come in the object frame
with outward unit normals.
"""

from dataclasses import dataclass, field
import math
from typing import Callable, List, Sequence, Tuple

import numpy as np

from .objects import Surface

DEG = math.pi / 180.0
#: Distance by which the approach stops short of the first contact, metres.
APPROACH_GAP = 1e-6
#: Bisection steps of a finger's angle at first contact.
ANGLE_BISECTIONS = 32
#: Link names, in the order of :attr:`HandGrasp.links`.
LINK_NAMES = ('F1 proximal', 'F1 distal', 'F2 proximal', 'F2 distal', 'F3 proximal',
              'F3 distal')


@dataclass(frozen=True)
class BarrettHand:
    """
    Dimensions and joint rules of the Barrett-like hand (metres, radians).

    Attributes
    ----------
    palm_radius : float
        Radius of the palm disc.
    spread_pivot : float
        Fingers 1 and 2 spread about axes through (d, +-d, 0) in the palm frame.
    knuckle_offset : float
        Distance from a spread axis to the proximal joint of fingers 1 and 2.
    thumb_knuckle : float
        Finger 3's proximal joint is at (-thumb_knuckle, 0, 0).
    proximal_length, distal_length : float
        Link lengths (BH-8: 0.07 m and 0.058 m).
    coupling, distal_offset : float
        q_i2 = coupling * q_i1 + distal_offset (Fig. 4: 0.333 and 40 deg).
    proximal_limit : float
        Largest q_i1 (144 deg).
    breakaway : bool
        A proximal link stopped by contact lets the distal joint close on alone.
    angle_step : float
        Step of the closing sweeps before bisection.

    """

    palm_radius: float = 0.045
    spread_pivot: float = 0.025
    knuckle_offset: float = 0.025
    thumb_knuckle: float = 0.05
    proximal_length: float = 0.07
    distal_length: float = 0.058
    coupling: float = 0.333
    distal_offset: float = 40.0 * DEG
    proximal_limit: float = 144.0 * DEG
    breakaway: bool = True
    angle_step: float = 1.0 * DEG

    @property
    def distal_limit(self) -> float:
        """Return the largest q_i2: the coupled value at the proximal limit."""
        return self.coupling * self.proximal_limit + self.distal_offset

    def fingers_in_palm(self, spread: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """
        Return the proximal joints and outward directions of the fingers, palm frame.

        Parameters
        ----------
        spread : (P,) array_like
            Spread angles s.

        Returns
        -------
        knuckles : (P, 3, 2) ndarray
            (x_h, y_h) of each finger's proximal joint (the palm plane is z_h = 0).
        outward : (P, 3, 2) ndarray
            Unit direction of each open (q_i1 = 0) finger.

        """
        s = np.asarray(spread, dtype=np.float64)
        d, a = self.spread_pivot, self.knuckle_offset
        c, n = np.cos(s), np.sin(s)
        knuckles = np.stack([np.stack([d + a * c, d + a * n], -1),
                             np.stack([d + a * c, -d - a * n], -1),
                             np.stack([np.full_like(s, -self.thumb_knuckle),
                                       np.zeros_like(s)], -1)], axis=-2)
        outward = np.stack([np.stack([c, n], -1), np.stack([c, -n], -1),
                            np.stack([-np.ones_like(s), np.zeros_like(s)], -1)], axis=-2)
        return knuckles, outward


@dataclass(frozen=True)
class HandGrasp:
    """
    One grasp made by the hand: contacts and the hand's configuration.

    Attributes
    ----------
    object_name : str
        The grasped object.
    posture : int
        Index of the starting posture.
    iteration : int
        0 at the approach stop, k after k back-offs of d_back.
    q : (4,) tuple of float
        Starting posture q1..q4 (azimuth, polar angle, spread, roll), radians.
    points : (n, 3) ndarray
        Contact points, object frame.
    normals : (n, 3) ndarray
        Outward unit surface normals at the contacts.
    links : tuple of str
        What touched at each contact: 'palm' or one of :data:`LINK_NAMES`.
    palm_centre : (3,) ndarray
        Palm centre, object frame.
    palm_frame : (3, 3) ndarray
        Rows x_h, y_h, z_h.
    joints : (3, 2) ndarray
        Final proximal angle q_i1 and distal angle q_i2 of each finger.

    """

    object_name: str
    posture: int
    iteration: int
    q: Tuple[float, float, float, float]
    points: np.ndarray
    normals: np.ndarray
    links: Tuple[str, ...]
    palm_centre: np.ndarray
    palm_frame: np.ndarray
    joints: np.ndarray = field(repr=False)

    @property
    def n_contacts(self) -> int:
        """Return the number of contacts n."""
        return int(self.points.shape[0])

    def finger_polylines(self, hand: 'BarrettHand') -> np.ndarray:
        """
        Return each finger as a polyline proximal joint -> distal joint -> tip.

        Returns
        -------
        (3, 3, 3) ndarray
            Finger, point, xyz (object frame).

        """
        knuckles, outward = hand.fingers_in_palm(np.array([self.q[2]]))
        frame = self.palm_frame
        k = self.palm_centre + knuckles[0] @ frame[:2]
        o = outward[0] @ frame[:2]
        z = frame[2]
        q1, q2 = self.joints[:, 0:1], self.joints[:, 1:2]
        joint = k + hand.proximal_length * (np.cos(q1) * o + np.sin(q1) * z)
        tip = joint + hand.distal_length * (np.cos(q1 + q2) * o + np.sin(q1 + q2) * z)
        return np.stack([k, joint, tip], axis=1)


def sample_postures(rng: np.random.Generator, count: int) -> np.ndarray:
    """
    Draw starting postures uniformly in Fig. 4's intervals.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    count : int
        Number of postures P.

    Returns
    -------
    (P, 4) ndarray
        q1 (azimuth) and q4 (roll) in [0, 2 pi], q2 (polar angle) and q3 (spread) in
        [0, pi].

    """
    q = rng.uniform(0.0, 1.0, size=(count, 4))
    return q * np.array([2.0 * math.pi, math.pi, math.pi, 2.0 * math.pi])


def palm_frames(q: np.ndarray, distance: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return the starting palm centres and frames of postures.

    Parameters
    ----------
    q : (P, 4) ndarray
        Postures from :func:`sample_postures`.
    distance : float
        r_h, distance of the palm centre from the object's origin.

    Returns
    -------
    centres : (P, 3) ndarray
    frames : (P, 3, 3) ndarray
        Rows x_h, y_h, z_h; z_h points at the object's origin.

    """
    azimuth, polar, roll = q[:, 0], q[:, 1], q[:, 3]
    away = np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth),
                     np.cos(polar)], axis=1)
    z = -away
    helper = np.where((np.abs(z[:, 0]) < 0.9)[:, None], np.array([1.0, 0.0, 0.0]),
                      np.array([0.0, 1.0, 0.0]))
    x0 = np.cross(helper, z)
    x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
    y0 = np.cross(z, x0)
    x = np.cos(roll)[:, None] * x0 + np.sin(roll)[:, None] * y0
    y = np.cross(z, x)
    return distance * away, np.stack([x, y, z], axis=1)


def _palm_samples(radius: float, spacing: float = 0.003) -> np.ndarray:
    """Return (S, 2) points covering the palm disc in rings."""
    points = [np.zeros((1, 2))]
    for ring in np.linspace(0.0, radius, max(2, int(round(radius / spacing)) + 1))[1:]:
        count = max(6, int(math.ceil(2.0 * math.pi * ring / spacing)))
        angle = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
        points.append(ring * np.stack([np.cos(angle), np.sin(angle)], axis=1))
    return np.concatenate(points)


class _Fingers:
    """Geometry of F fingers: proximal joints, outward directions, approach axes."""

    def __init__(self, hand: BarrettHand, knuckles: np.ndarray, outward: np.ndarray,
                 z: np.ndarray) -> None:
        self.hand = hand
        self.k = knuckles
        self.o = outward
        self.z = z

    def direction(self, angle: np.ndarray) -> np.ndarray:
        """Return unit link directions (F, S, 3) for angles (F, S) in the finger planes."""
        return (np.cos(angle)[..., None] * self.o[:, None]
                + np.sin(angle)[..., None] * self.z[:, None])

    def joint(self, q1: np.ndarray) -> np.ndarray:
        return self.k[:, None] + self.hand.proximal_length * self.direction(q1)

    def closing(self, q1: np.ndarray):
        """Return both links' segments for coupled closing at proximal angles (F, S)."""
        hand = self.hand
        q2 = hand.coupling * q1 + hand.distal_offset
        starts = np.stack([np.broadcast_to(self.k[:, None], q1.shape + (3,)),
                           self.joint(q1)], axis=2)
        directions = np.stack([self.direction(q1), self.direction(q1 + q2)], axis=2)
        return starts, directions, np.array([hand.proximal_length, hand.distal_length])

    def breakaway(self, q1: np.ndarray) -> Callable:
        """Return the distal link's segments as a function of q2, the proximal held at q1."""
        joint = self.joint(q1[:, None])[:, 0]

        def segments(q2: np.ndarray):
            starts = np.broadcast_to(joint[:, None, None], q2.shape + (1, 3))
            directions = self.direction(q1[:, None] + q2)[:, :, None]
            return starts, directions, np.array([self.hand.distal_length])

        return segments


def _collisions(surface: Surface, segments: Callable, angles: np.ndarray):
    """Cast every link of every finger at angles (F, S); return hits (F, S, L) and the rays."""
    starts, directions, lengths = segments(angles)
    shape = starts.shape[:-1]
    hits = surface.intersect(starts, directions, np.broadcast_to(lengths, shape))
    return (hits.hit.reshape(shape), hits.points.reshape(shape + (3,)),
            hits.normals.reshape(shape + (3,)))


def _first_contact(surface: Surface, segments: Callable, low: np.ndarray, high: np.ndarray,
                   step: float):
    """
    Sweep angles from ``low`` to ``high`` per finger and find the first collision.

    Returns
    -------
    angle : (F,) ndarray
        Angle at first contact (``high`` when none).
    touched : (F, L) ndarray of bool
        Links in contact there.
    points, normals : (F, L, 3) ndarray
        Where each touching link first enters the surface, and the outward normal.

    """
    count = low.shape[0]
    steps = max(2, int(math.ceil(float(np.max(high - low, initial=0.0)) / step)) + 1)
    fraction = np.linspace(0.0, 1.0, steps)
    grid = low[:, None] + (high - low)[:, None] * fraction
    hit, points, normals = _collisions(surface, segments, grid)
    any_hit = hit.any(axis=2)
    contact = any_hit.any(axis=1)
    first = np.where(contact, any_hit.argmax(axis=1), steps - 1)
    rows = np.arange(count)
    angle = grid[rows, first]
    touched = hit[rows, first] & contact[:, None]
    out_points = points[rows, first]
    out_normals = normals[rows, first]
    refine = np.flatnonzero(contact & (first > 0))
    if refine.size:
        lo = grid[refine, first[refine] - 1]
        hi = grid[refine, first[refine]]

        def sub(angles):
            return _subset(segments, refine, angles)

        for _ in range(ANGLE_BISECTIONS):
            middle = 0.5 * (lo + hi)
            collides = _collisions(surface, sub, middle[:, None])[0][:, 0].any(axis=1)
            hi = np.where(collides, middle, hi)
            lo = np.where(collides, lo, middle)
        final_hit, final_points, final_normals = _collisions(surface, sub, hi[:, None])
        angle[refine] = hi
        touched[refine] = final_hit[:, 0]
        out_points[refine] = final_points[:, 0]
        out_normals[refine] = final_normals[:, 0]
    return angle, touched, out_points, out_normals


def _subset(segments: Callable, rows: np.ndarray, angles: np.ndarray):
    """Evaluate ``segments`` for a subset of fingers (angles given for the subset only)."""
    full_shape = (segments.count,) + angles.shape[1:]
    padded = np.zeros(full_shape)
    padded[rows] = angles
    starts, directions, lengths = segments(padded)
    return starts[rows], directions[rows], lengths


class _Segments:
    """A segments function together with the number of fingers it covers."""

    def __init__(self, function: Callable, count: int) -> None:
        self.function = function
        self.count = count

    def __call__(self, angles: np.ndarray):
        return self.function(angles)


def close_fingers(surface: Surface, hand: BarrettHand, centres: np.ndarray,
                  frames: np.ndarray, spread: np.ndarray):
    """
    Close the three fingers of P hands placed at fixed palm poses.

    Parameters
    ----------
    surface : Surface
        The object.
    hand : BarrettHand
        Hand dimensions.
    centres : (P, 3) ndarray
        Palm centres, object frame.
    frames : (P, 3, 3) ndarray
        Palm frames (rows x_h, y_h, z_h).
    spread : (P,) ndarray
        Spread angles.

    Returns
    -------
    joints : (P, 3, 2) ndarray
        Final q_i1 and q_i2 of each finger.
    touched : (P, 6) ndarray of bool
        Links in contact, ordered as :data:`LINK_NAMES`.
    points, normals : (P, 6, 3) ndarray
        Contact points and outward normals of the touching links (NaN elsewhere).

    """
    count = centres.shape[0]
    knuckles2, outward2 = hand.fingers_in_palm(spread)
    knuckles = centres[:, None] + np.einsum('pfa,pax->pfx', knuckles2, frames[:, :2])
    outward = np.einsum('pfa,pax->pfx', outward2, frames[:, :2])
    z = np.broadcast_to(frames[:, None, 2], outward.shape)
    fingers = _Fingers(hand, knuckles.reshape(-1, 3), outward.reshape(-1, 3),
                       np.ascontiguousarray(z).reshape(-1, 3))
    total = 3 * count
    q1, touched, points, normals = _first_contact(
        surface, _Segments(fingers.closing, total), np.zeros(total),
        np.full(total, hand.proximal_limit), hand.angle_step)
    q2 = hand.coupling * q1 + hand.distal_offset
    if hand.breakaway:
        rows = np.flatnonzero(touched[:, 0] & ~touched[:, 1])
        if rows.size:
            sub = _Fingers(hand, fingers.k[rows], fingers.o[rows], fingers.z[rows])
            low = q2[rows]
            high = np.maximum(np.full(rows.size, hand.distal_limit), low)
            q2_rows, hit2, points2, normals2 = _first_contact(
                surface, _Segments(sub.breakaway(q1[rows]), rows.size), low, high,
                hand.angle_step)
            q2[rows] = q2_rows
            touched[rows, 1] = hit2[:, 0]
            points[rows, 1] = points2[:, 0]
            normals[rows, 1] = normals2[:, 0]
    joints = np.stack([q1, q2], axis=1).reshape(count, 3, 2)
    return (joints, touched.reshape(count, 6), points.reshape(count, 6, 3),
            normals.reshape(count, 6, 3))


def approach(surface: Surface, hand: BarrettHand, centres: np.ndarray, frames: np.ndarray,
             spread: np.ndarray):
    """
    Translate P open hands along z_h until the palm or a link touches the object.

    Parameters
    ----------
    surface : Surface
        The object.
    hand : BarrettHand
        Hand dimensions.
    centres : (P, 3) ndarray
        Starting palm centres.
    frames : (P, 3, 3) ndarray
        Palm frames.
    spread : (P,) ndarray
        Spread angles.

    Returns
    -------
    distance : (P,) ndarray
        Travel to the first contact (inf when the hand would pass the object).
    palm_touch : (P,) ndarray of bool
        The palm made the first contact.
    palm_points, palm_normals : (P, 3) ndarray
        The palm's contact point and outward normal (NaN when a finger touched first).

    """
    count = centres.shape[0]
    disc = _palm_samples(hand.palm_radius)
    palm_origins = centres[:, None] + np.einsum('sa,pax->psx', disc, frames[:, :2])
    knuckles2, outward2 = hand.fingers_in_palm(spread)
    knuckles = centres[:, None] + np.einsum('pfa,pax->pfx', knuckles2, frames[:, :2])
    outward = np.einsum('pfa,pax->pfx', outward2, frames[:, :2])
    z = frames[:, 2]
    joint = knuckles + hand.proximal_length * outward
    distal = (math.cos(hand.distal_offset) * outward
              + math.sin(hand.distal_offset) * z[:, None])
    along_p = np.linspace(0.0, 1.0, int(math.ceil(hand.proximal_length / 0.002)) + 1)
    along_d = np.linspace(0.0, 1.0, int(math.ceil(hand.distal_length / 0.002)) + 1)
    finger_origins = np.concatenate([
        (knuckles[:, :, None] + hand.proximal_length * along_p[:, None]
         * outward[:, :, None]).reshape(count, -1, 3),
        (joint[:, :, None] + hand.distal_length * along_d[:, None]
         * distal[:, :, None]).reshape(count, -1, 3)], axis=1)
    origins = np.concatenate([palm_origins, finger_origins], axis=1)
    palm_count = disc.shape[0]
    hits = surface.intersect(origins, np.broadcast_to(z[:, None], origins.shape))
    t = hits.t.reshape(count, -1)
    points = hits.points.reshape(count, -1, 3)
    normals = hits.normals.reshape(count, -1, 3)
    distance = t.min(axis=1)
    palm_touch = np.isfinite(distance) & (t[:, :palm_count].min(axis=1) <= distance)
    palm_points = np.full((count, 3), np.nan)
    palm_normals = np.full((count, 3), np.nan)
    for p in np.flatnonzero(palm_touch):
        ties = np.flatnonzero(t[p, :palm_count] <= distance[p] + 1e-9)
        tied = points[p, ties]
        best = ties[np.argmin(np.linalg.norm(tied - tied.mean(axis=0), axis=1))]
        palm_points[p] = points[p, best]
        palm_normals[p] = normals[p, best]
    return distance, palm_touch, palm_points, palm_normals


def generate_grasps(surface: Surface, postures: int = 200, seed: int = 0,
                    hand: BarrettHand = BarrettHand(), backoffs: int = 2,
                    d_back: float = 0.005, min_contacts: int = 3) -> List[HandGrasp]:
    """
    Generate grasps on an object by the paper's procedure (see the module docstring).

    Parameters
    ----------
    surface : Surface
        The object (from :mod:`.objects`).
    postures : int
        Number of random starting postures (the paper: 200).
    seed : int
        Seed of the postures.
    hand : BarrettHand
        Hand dimensions and joint rules.
    backoffs : int
        Largest number of back-off iterations per posture.
    d_back : float
        Back-off distance along z_h, metres (the paper: 5 mm).
    min_contacts : int
        Grasps with fewer contacts are dropped (the paper: 3).

    Returns
    -------
    list of HandGrasp
        In order of posture, then iteration; deterministic for a given seed.

    """
    q = sample_postures(np.random.default_rng(seed), postures)
    start, frames = palm_frames(q, surface.bounding_radius + 0.2)
    spread = q[:, 2]
    distance, palm_touch, palm_points, palm_normals = approach(
        surface, hand, start, frames, spread)
    alive = np.isfinite(distance)
    found: List[List[HandGrasp]] = [[] for _ in range(postures)]
    for iteration in range(backoffs + 1):
        rows = np.flatnonzero(alive)
        if not rows.size:
            break
        travel = distance[rows] - APPROACH_GAP - iteration * d_back
        centres = start[rows] + travel[:, None] * frames[rows, 2]
        joints, touched, points, normals = close_fingers(
            surface, hand, centres, frames[rows], spread[rows])
        for row, posture in enumerate(rows.tolist()):
            contact_points: List[np.ndarray] = []
            contact_normals: List[np.ndarray] = []
            links: List[str] = []
            if iteration == 0 and palm_touch[posture]:
                contact_points.append(palm_points[posture])
                contact_normals.append(palm_normals[posture])
                links.append('palm')
            for link in np.flatnonzero(touched[row]).tolist():
                contact_points.append(points[row, link])
                contact_normals.append(normals[row, link])
                links.append(LINK_NAMES[link])
            if len(links) < min_contacts:
                if iteration > 0:
                    alive[posture] = False
                continue
            found[posture].append(HandGrasp(
                object_name=surface.name, posture=posture, iteration=iteration,
                q=tuple(float(v) for v in q[posture]), points=np.array(contact_points),
                normals=np.array(contact_normals), links=tuple(links),
                palm_centre=centres[row].copy(), palm_frame=frames[posture].copy(),
                joints=joints[row].copy()))
    return [grasp for per_posture in found for grasp in per_posture]


def grasp_arrays(grasps: Sequence[HandGrasp]) -> Tuple[List[np.ndarray], List[np.ndarray]]:
    """Return the (n_b, 3) points and outward normals of grasps, for ``evaluate_batch``."""
    return [g.points for g in grasps], [g.normals for g in grasps]
