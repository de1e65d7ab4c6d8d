"""
The contact uncertainty model: :class:`Uncertainty` and its seeded perturbed samples.

A planner executes a grasp with contacts a few millimetres off, normals a few degrees off
and friction known only roughly.  :func:`perturb` draws ``samples`` perturbed copies of a
grasp, contact by contact, and :mod:`.robustness` evaluates them.

Perturbation of contact i (point c_i, given normal n_i, inward unit normal z_i = s n_i / |n_i|
with s = +1 for inward and -1 for outward normals, friction mu_i), one independent draw
``g = (g_0, ..., g_5)`` of standard normal numbers per contact and sample:

* the point moves in its tangent plane by isotropic Gaussian noise of ``position_sigma``::

      c_i' = c_i + position_sigma (g_0 x_i + g_1 y_i)

  with (x_i, y_i) the fixed tangent frame of z_i (``a = e_x if |z_x| < 0.9 else e_y``,
  ``x = normalize(a x z)``, ``y = z x x``);
* the normal tilts by the Gaussian angle ``theta = normal_sigma_deg (pi / 180) g_2`` about the
  uniformly random tangent axis ``z_i x u``, ``u = (g_3 x_i + g_4 y_i) / |(g_3, g_4)|``::

      z_i' = cos(theta) z_i + sin(theta) u      (n_i' = cos(theta) n_i + sin(theta) s |n_i| u)

* friction is scaled by a log-normal factor, so it stays >= 0 (and 0 stays 0)::

      mu_i' = mu_i exp(friction_sigma g_5).

Planar contacts use the tangent ``t_i = (-z_y, z_x)``: ``c_i' = c_i + position_sigma g_0 t_i``
and ``z_i' = cos(theta) z_i + sin(theta) t_i`` (the sign of theta picks the direction); g_1,
g_3 and g_4 are drawn and unused, so that the draws have one layout.  With every sigma 0 a
sample is the grasp itself, bit for bit (``c + 0 = c``, ``cos 0 = 1``, ``exp 0 = 1``).

Seeding: the draws are counter-based, so that any one of them is computed from its
coordinates alone.  Draw k (0..5) of contact i in sample s of a grasp is a standard normal from
the Box-Muller transform of two uniforms, ``u = ((x >> 11) + 1) 2^-53`` in (0, 1], each ``x``
the SplitMix64 output number ``c`` of the stream ``state = mix(mix(seed) ^ grasp_key)``, i.e.
``x = mix(state + (c + 1) 0x9E3779B97F4A7C15)`` with ``c = 2 (3 (n s + i) + k // 2)`` and
``c + 1`` (``mix``: SplitMix64's finaliser); ``g_2j = sqrt(-2 ln u_1) cos(2 pi u_2)`` and
``g_2j+1 = sqrt(-2 ln u_1) sin(2 pi u_2)``.  ``grasp_key`` is a 64-bit digest (BLAKE2b) of
the grasp's own numbers: its points, its normals turned inward (not normalised) and its
per-contact friction, as float64.  So a grasp's samples depend on the seed and the grasp
alone, never on its position in a batch or on the other grasps: :func:`grasp_quality.evaluate`
of a grasp and :func:`grasp_quality.evaluate_batch` of any batch containing it draw the same
samples (a grasp repeated in a batch draws the same samples twice), on either engine, on every
run and with any numpy version.  They are computed inside the compiled loops, which buys
about 30 % of ``robust_p3_grasps_per_s`` over a numpy Generator per grasp (0.8 us a sample).
"""

from dataclasses import dataclass
import hashlib
import math
import numbers
from typing import Tuple

import numba
import numpy as np

from .results import InvalidGraspError

#: Draws per contact and sample: g_0 .. g_5 of the module docstring.
DRAWS_PER_CONTACT = 6


def _number(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidGraspError(f'{name} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise InvalidGraspError(f'{name} must be a finite number >= 0, got {value!r}')
    return value


@dataclass(frozen=True, kw_only=True)
class Uncertainty:
    """
    How uncertain a grasp's contacts are, and how many perturbed samples to evaluate.

    Keyword arguments only; every sigma defaults to 0 (no noise of that kind).  The
    perturbation formulas are in the docstring of :mod:`grasp_quality.core.uncertainty`.

    Attributes
    ----------
    samples : int
        Perturbed samples per grasp, >= 1.
    position_sigma : float
        Standard deviation of each tangential coordinate of a contact point, object-frame
        length units.
    normal_sigma_deg : float
        Standard deviation of the tilt of a contact normal, degrees.
    friction_sigma : float
        Standard deviation of the log of the friction scale factor.
    seed : int
        Seed of the draws, 0 <= seed < 2**64.

    Raises
    ------
    InvalidGraspError
        (a ValueError) for samples that are not a positive integer, a negative or non-finite
        sigma, or a seed that is not an integer in [0, 2**64).

    """

    samples: int = 100
    position_sigma: float = 0.0
    normal_sigma_deg: float = 0.0
    friction_sigma: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        """Check every field, saying which is wrong."""
        samples = self.samples
        if (isinstance(samples, bool) or not isinstance(samples, numbers.Integral)
                or samples < 1):
            raise InvalidGraspError(
                f'uncertainty samples must be a positive integer, got {samples!r}')
        seed = self.seed
        if (isinstance(seed, bool) or not isinstance(seed, numbers.Integral)
                or not 0 <= seed < 2 ** 64):
            raise InvalidGraspError(
                f'uncertainty seed must be an integer in [0, 2**64), got {seed!r}')
        object.__setattr__(self, 'samples', int(samples))
        object.__setattr__(self, 'seed', int(seed))
        for name in ('position_sigma', 'normal_sigma_deg', 'friction_sigma'):
            object.__setattr__(self, name, _number(getattr(self, name), f'uncertainty {name}'))


def _canonical(array: np.ndarray) -> np.ndarray:
    """Return a C-contiguous float64 copy in which -0.0 reads 0.0 (the same number)."""
    return np.ascontiguousarray(array, dtype=np.float64) + 0.0


def canonical_group(points: np.ndarray, normals: np.ndarray,
                    friction: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return a group's (G, n, d), (G, n, d), (G, n) arrays as the draws read them (-0.0 as 0)."""
    return _canonical(points), _canonical(normals), _canonical(friction)


def grasp_key(points: np.ndarray, normals: np.ndarray, friction: np.ndarray,
              sign: float) -> int:
    """
    Return the 64-bit digest that keys a grasp's draws (see the module docstring).

    Parameters
    ----------
    points, normals : (n, d) float64 ndarray
        The grasp's points and normals as given.
    friction : (n,) float64 ndarray
        Its friction coefficient per contact.
    sign : float
        +1 for inward normals, -1 for outward ones.

    Returns
    -------
    int
        The digest, in [0, 2**64).

    """
    digest = hashlib.blake2b(digest_size=8)
    digest.update(np.array(points.shape, dtype=np.int64).tobytes())
    for array in (points, sign * normals, friction):
        digest.update(_canonical(array).tobytes())
    return int.from_bytes(digest.digest(), 'little')


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX_1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX_2 = np.uint64(0x94D049BB133111EB)


@numba.njit(cache=True, nogil=True)
def _mix(value):
    """Return SplitMix64's finaliser of a uint64."""
    value = (value ^ (value >> np.uint64(30))) * _MIX_1
    value = (value ^ (value >> np.uint64(27))) * _MIX_2
    return value ^ (value >> np.uint64(31))


@numba.njit(cache=True, nogil=True)
def stream_state(seed, key):
    """Return the SplitMix64 state of a grasp's draws (see the module docstring)."""
    return _mix(_mix(np.uint64(seed)) ^ np.uint64(key))


@numba.njit(cache=True, nogil=True)
def _uniform(state, counter):
    """Return uniform number ``counter`` of a stream, in (0, 1]."""
    x = _mix(state + (np.uint64(counter) + np.uint64(1)) * _GOLDEN)
    return (float(x >> np.uint64(11)) + 1.0) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True, nogil=True)
def sample_draws(state, sample, g):
    """Fill ``g`` (n, 6) with the standard normal draws of one sample of a grasp's stream."""
    count = g.shape[0]
    for i in range(count):
        for pair in range(DRAWS_PER_CONTACT // 2):
            counter = 2 * (3 * (count * sample + i) + pair)
            radius = np.sqrt(-2.0 * np.log(_uniform(state, counter)))
            angle = 2.0 * np.pi * _uniform(state, counter + 1)
            g[i, 2 * pair] = radius * np.cos(angle)
            g[i, 2 * pair + 1] = radius * np.sin(angle)


def grasp_states(points: np.ndarray, normals: np.ndarray, friction: np.ndarray, sign: float,
                 uncertainty: Uncertainty) -> np.ndarray:
    """
    Return the stream state of each grasp of a group (canonical arrays, see :func:`perturb`).

    Returns
    -------
    (G,) uint64 ndarray

    """
    seed = np.uint64(uncertainty.seed)
    return np.array([stream_state(seed, np.uint64(grasp_key(points[b], normals[b], friction[b],
                                                            sign)))
                     for b in range(points.shape[0])], dtype=np.uint64)


@numba.njit(cache=True, nogil=True)
def contact_frames(normals, sign, frames, lengths):
    """
    Fill the tangent frame of each contact of one grasp, for :func:`perturb_sample`.

    Parameters
    ----------
    normals : (n, d) float64 ndarray
        Normals as given.
    sign : float
        +1 for inward normals, -1 for outward ones.
    frames : (n, 3, d) float64 ndarray
        Output: x, y (0 for planar contacts) and the unit inward normal z of each contact.
    lengths : (n,) float64 ndarray
        Output: the given normals' lengths.

    """
    count, dimension = normals.shape
    for i in range(count):
        length = 0.0
        for a in range(dimension):
            length += normals[i, a] * normals[i, a]
        length = np.sqrt(length)
        lengths[i] = length
        z = frames[i, 2]
        for a in range(dimension):
            z[a] = sign * normals[i, a] / length
        x_axis, y_axis = frames[i, 0], frames[i, 1]
        if dimension == 3:
            if abs(z[0]) < 0.9:
                hx, hy = 1.0, 0.0
            else:
                hx, hy = 0.0, 1.0
            # x = normalize(a x z), y = z x x, as the cone edges' frame
            x_axis[0] = hy * z[2]
            x_axis[1] = -hx * z[2]
            x_axis[2] = hx * z[1] - hy * z[0]
            size = np.sqrt(x_axis[0] ** 2 + x_axis[1] ** 2 + x_axis[2] ** 2)
            for a in range(3):
                x_axis[a] /= size
            y_axis[0] = z[1] * x_axis[2] - z[2] * x_axis[1]
            y_axis[1] = z[2] * x_axis[0] - z[0] * x_axis[2]
            y_axis[2] = z[0] * x_axis[1] - z[1] * x_axis[0]
        else:
            x_axis[0], x_axis[1] = -z[1], z[0]
            y_axis[0], y_axis[1] = 0.0, 0.0


@numba.njit(cache=True, nogil=True)
def perturb_sample(points, normals, friction, sign, frames, lengths, g, position_sigma,
                   normal_sigma_rad, friction_sigma, new_points, new_normals, new_friction):
    """
    Apply the formulas of the module docstring to one sample of one grasp.

    ``points``, ``normals`` (n, d) and ``friction`` (n,) are the grasp as given, ``frames``
    and ``lengths`` its :func:`contact_frames`, ``g`` (n, 6) the sample's draws; the sample
    goes to ``new_points``, ``new_normals`` (n, d) and ``new_friction`` (n,).
    """
    count, dimension = points.shape
    for i in range(count):
        d = g[i]
        x_axis, y_axis = frames[i, 0], frames[i, 1]
        if dimension == 3:
            u0, u1 = d[3], d[4]
            size = np.sqrt(u0 * u0 + u1 * u1)
            if size > 0.0:
                u0, u1 = u0 / size, u1 / size
            else:
                u0, u1 = 1.0, 0.0
        else:
            u0, u1 = 1.0, 0.0
        theta = normal_sigma_rad * d[2]
        cosine, sine = np.cos(theta), np.sin(theta)
        for a in range(dimension):
            if dimension == 3:
                shift = d[0] * x_axis[a] + d[1] * y_axis[a]
            else:
                shift = d[0] * x_axis[a]
            new_points[i, a] = points[i, a] + position_sigma * shift
            direction = u0 * x_axis[a] + u1 * y_axis[a]
            new_normals[i, a] = cosine * normals[i, a] + sine * (sign * lengths[i]) * direction
        new_friction[i] = friction[i] * np.exp(friction_sigma * d[5])


@numba.njit(cache=True, nogil=True)
def perturb_kernel(points, normals, friction, sign, states, samples, position_sigma,
                   normal_sigma_rad, friction_sigma, new_points, new_normals, new_friction):
    """
    Draw every sample of a group of grasps (see :func:`perturb`).

    ``states`` (G,) are the grasps' :func:`stream_state`; the outputs are (G, S, n, d),
    (G, S, n, d) and (G, S, n).
    """
    grasps, count, dimension = points.shape
    frames = np.zeros((count, 3, dimension))
    lengths = np.empty(count)
    g = np.empty((count, DRAWS_PER_CONTACT))
    for b in range(grasps):
        contact_frames(normals[b], sign, frames, lengths)
        for s in range(samples):
            sample_draws(states[b], s, g)
            perturb_sample(points[b], normals[b], friction[b], sign, frames, lengths, g,
                           position_sigma, normal_sigma_rad, friction_sigma, new_points[b, s],
                           new_normals[b, s], new_friction[b, s])


def perturb(points: np.ndarray, normals: np.ndarray, friction: np.ndarray, sign: float,
            uncertainty: Uncertainty) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Draw the perturbed samples of a group of grasps of one shape.

    Parameters
    ----------
    points, normals : (G, n, d) float64 ndarray
        Points and normals as given (finite, normals not zero).
    friction : (G, n) float64 ndarray
        Friction per contact, >= 0.
    sign : float
        +1 for inward normals, -1 for outward ones; the samples keep the convention.
    uncertainty : Uncertainty
        The model.

    Returns
    -------
    points, normals : (G, S, n, d) float64 ndarray
        The samples' points and normals (normals of the given length and convention).
    friction : (G, S, n) float64 ndarray
        The samples' friction.

    """
    points, normals, friction = canonical_group(points, normals, friction)
    grasps, count, dimension = points.shape
    samples = uncertainty.samples
    states = grasp_states(points, normals, friction, sign, uncertainty)
    new_points = np.empty((grasps, samples, count, dimension))
    new_normals = np.empty((grasps, samples, count, dimension))
    new_friction = np.empty((grasps, samples, count))
    perturb_kernel(points, normals, friction, float(sign), states, samples,
                   uncertainty.position_sigma, math.radians(uncertainty.normal_sigma_deg),
                   uncertainty.friction_sigma, new_points, new_normals, new_friction)
    return new_points, new_normals, new_friction
