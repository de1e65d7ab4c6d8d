"""
Robustness under contact uncertainty: the probability of force closure and the expected margin.

For each grasp, :func:`robustness` evaluates the ``S = uncertainty.samples`` perturbed samples
of :func:`.uncertainty.perturb` and reports

* ``p_force_closure = k / S``, k the samples the primary method calls force closure;
* its Wilson score 95 % interval (:func:`wilson_interval`);
* ``expected_margin = (1 / S) sum_s m_s``, with ``m_s = N_s t*_s`` (the exact test's
  dimensionless margin, N_s the sample's primitive wrenches) where the exact test calls sample
  s force closure, else 0: a Dex-Net-style expected quality.

Two engines evaluate the same samples:

* ``engine='fast'``: every sample of a slice of grasps goes, as one batch, through the
  compiled kernels (:func:`.batched.run_group`); the exact LP runs only on the samples the
  primary method does not rule out (a sample the primary method calls not force closure,
  away from its boundary, is not force closure by the exact test either: the central-axis
  tests and ray shooting are exact tests too, and the tests check the agreement), so a
  sample costs one LP (p3) plus one more for each force-closure sample.  For p3 and exact,
  :mod:`.robust_kernel` draws and decides each grasp's samples in one compiled loop, where
  they share work: a separating plane of the grasp certifies most of its samples that are
  not force closure, and after a clearly force-closure sample the exact test runs first.
  What the kernels leave undecided goes to the reference functions, sample by sample.
* ``engine='reference'``: per sample, :func:`.contacts.make_grasp` and the scipy functions
  of the primary method and of the exact test, on every sample.
"""

import math
from typing import NamedTuple, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from . import batched
from .contacts import (InvalidGraspError, inward_sign, make_grasp, validate_group,
                       validate_shared_arguments)
from .defaults import DEFAULT_CONE_EDGES, DEFAULT_METHOD, DEFAULT_NORMAL_DIRECTION
from .exact import exact
from .groups import arrays_to_grasp
from .kernels import CLOSURE, NEEDS_REFERENCE
from .methods import METHOD_FUNCTIONS
from .results import METHODS
from .robust_kernel import robust_kernel
from .uncertainty import canonical_group, grasp_states, perturb, Uncertainty
from .wrenches import primitive_wrenches

#: Methods the compiled kernels decide (epsilon is qhull's).
_KERNEL_METHODS = ('p3', 'p4', 'exact', 'ray_shooting')
#: Samples evaluated at once: bounds the memory of a large batch (~100 MB of temporaries).
SLICE_SAMPLES = 32768
#: The standard normal quantile of a two-sided 95 % interval.
Z_95 = 1.959963984540054


class Robustness(NamedTuple):
    """
    Robustness of a group of grasps under one uncertainty model.

    Attributes
    ----------
    p_force_closure, p_force_closure_low, p_force_closure_high, expected_margin : (G,) ndarray
        Per grasp (see the module docstring).
    verdicts : (G, S) bool ndarray
        The primary method's verdict on each sample.
    margins : (G, S) float64 ndarray
        m_s of each sample.

    """

    p_force_closure: np.ndarray
    p_force_closure_low: np.ndarray
    p_force_closure_high: np.ndarray
    expected_margin: np.ndarray
    verdicts: np.ndarray
    margins: np.ndarray


def wilson_interval(successes: ArrayLike, trials: int,
                    z: float = Z_95) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return the Wilson score interval of a binomial proportion.

    With ``p = k / n``::

        centre = (p + z^2 / (2 n)) / (1 + z^2 / n)
        half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))

    and the interval is ``[centre - half, centre + half]``, exactly 0 below for k = 0 and
    exactly 1 above for k = n.

    Parameters
    ----------
    successes : (G,) array_like of int
        k, per grasp.
    trials : int
        n >= 1.
    z : float
        Normal quantile (1.96 for 95 %).

    Returns
    -------
    low, high : (G,) float64 ndarray

    """
    k = np.asarray(successes, dtype=np.float64)
    n = float(trials)
    p = k / n
    z2 = z * z
    denominator = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denominator
    half = z / denominator * np.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    low = np.where(k <= 0, 0.0, np.clip(centre - half, 0.0, 1.0))
    high = np.where(k >= n, 1.0, np.clip(centre + half, 0.0, 1.0))
    return low, high


def _reference_sample(points, normals, friction, method: str, cone_edges, normal_direction,
                      torque_origin, object_radius) -> Tuple[bool, float]:
    """Return (primary verdict, m_s) of one sample by the scipy functions."""
    try:
        grasp = make_grasp(points, normals, friction, cone_edges, normal_direction,
                           torque_origin, object_radius or None)
    except InvalidGraspError:        # e.g. friction scaled to infinity: not a grasp
        return False, 0.0
    wrenches = primitive_wrenches(grasp)
    truth = exact(wrenches)
    verdict = truth if method == 'exact' else METHOD_FUNCTIONS[method](wrenches)
    margin = wrenches.count * truth.value if truth.force_closure else 0.0
    return bool(verdict.force_closure), float(margin)


def _prepared_outcome(method: str, points, unit, friction, cone_edges, origin, radius):
    """Run one reference function on a sample the batched engine has already prepared."""
    wrenches = primitive_wrenches(arrays_to_grasp(points, unit, friction, cone_edges, origin,
                                                  radius))
    return METHOD_FUNCTIONS[method](wrenches), wrenches.count


def _decide(method: str, rows: np.ndarray, points, unit, friction, cone_edges, origin,
            radius) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Decide ``method`` on prepared samples ``rows`` of one cone layout.

    Returns
    -------
    verdict : (len(rows),) bool ndarray
    value : (len(rows),) float64 ndarray
        The method's value (t* for exact).
    columns : (len(rows),) float64 ndarray
        N, primitive wrenches of each sample.

    """
    p, u, f, r = points[rows], unit[rows], friction[rows], radius[rows]
    count, n, dimension = p.shape
    if method in _KERNEL_METHODS and count:
        code, value, _, _ = batched.run_group(method, p, u, f, cone_edges, origin, r)
        frictional = bool(f[0, 0] > 0)
        columns = np.full(count, float(batched.edge_count(n, dimension, frictional,
                                                          cone_edges)))
        verdict = code == CLOSURE
        undecided = np.flatnonzero(code == NEEDS_REFERENCE)
    else:
        verdict = np.zeros(count, dtype=bool)
        value = np.zeros(count)
        columns = np.zeros(count)
        undecided = np.arange(count)
    for row in undecided.tolist():
        outcome, columns[row] = _prepared_outcome(method, p[row], u[row], f[row], cone_edges,
                                                  origin, r[row])
        verdict[row] = outcome.force_closure
        value[row] = outcome.value
    return verdict, value, columns


def _fast_samples(points, normals, friction, method, cone_edges, sign, origin,
                  object_radius, normal_direction, torque_origin):
    """Primary verdicts and m_s of flat samples (K, n, d) on the compiled engine."""
    total = points.shape[0]
    verdict = np.zeros(total, dtype=bool)
    margin = np.zeros(total)
    good, unit, radius = batched.prepare_group(points, normals, friction, cone_edges, sign,
                                               origin, object_radius)
    frictional = good & (friction > 0).all(axis=1)
    frictionless = good & (friction == 0).all(axis=1)
    for rows in (np.flatnonzero(frictional), np.flatnonzero(frictionless)):
        if not rows.size:
            continue
        verdict[rows], value, columns = _decide(method, rows, points, unit, friction,
                                                cone_edges, origin, radius)
        if method == 'exact':
            closure, t_star = verdict[rows], value
            margin[rows] = np.where(closure, columns * t_star, 0.0)
            continue
        candidates = rows[verdict[rows]]
        closure, t_star, columns = _decide('exact', candidates, points, unit, friction,
                                           cone_edges, origin, radius)
        margin[candidates] = np.where(closure, columns * t_star, 0.0)
    # Mixed frictional and frictionless contacts, or a sample make_grasp would reject.
    for row in np.flatnonzero(~(frictional | frictionless)).tolist():
        verdict[row], margin[row] = _reference_sample(
            points[row], normals[row], friction[row], method, cone_edges, normal_direction,
            torque_origin, object_radius)
    return verdict, margin


def _fused_samples(points, normals, friction, uncertainty, method, cone_edges, sign, origin,
                   object_radius, normal_direction):
    """Primary verdicts and m_s of a slice of grasps by :func:`.robust_kernel.robust_kernel`."""
    points, normals, friction = canonical_group(points, normals, friction)
    states = grasp_states(points, normals, friction, sign, uncertainty)
    verdict, margin, undecided = robust_kernel(
        points, normals, friction, sign, states, uncertainty.samples, uncertainty.position_sigma,
        math.radians(uncertainty.normal_sigma_deg), uncertainty.friction_sigma, cone_edges,
        origin, object_radius, method == 'exact')
    for b in np.flatnonzero(undecided.any(axis=1)).tolist():
        sample_points, sample_normals, sample_friction = perturb(
            points[b:b + 1], normals[b:b + 1], friction[b:b + 1], sign, uncertainty)
        for s in np.flatnonzero(undecided[b]).tolist():
            verdict[b, s], margin[b, s] = _reference_sample(
                sample_points[0, s], sample_normals[0, s], sample_friction[0, s], method,
                cone_edges, normal_direction, origin, object_radius)
    return verdict, margin


def robustness(points: ArrayLike, normals: ArrayLike, friction: ArrayLike,
               uncertainty: Uncertainty, method: str = DEFAULT_METHOD,
               cone_edges: int = DEFAULT_CONE_EDGES,
               normal_direction: str = DEFAULT_NORMAL_DIRECTION,
               torque_origin: Optional[ArrayLike] = None,
               object_radius: Optional[float] = None, engine: str = 'fast') -> Robustness:
    """
    Evaluate the perturbed samples of a group of valid grasps of one shape.

    Parameters
    ----------
    points, normals : (G, n, d) array_like
        Contact points and normals (as :func:`grasp_quality.evaluate` takes them).
    friction : float, (G,) or (G, n) array_like
        Friction per grasp or contact.
    uncertainty : Uncertainty
        The perturbation model and the number of samples S.
    method : str
        The primary method, whose verdicts are counted.
    cone_edges, normal_direction, torque_origin, object_radius
        As for :func:`grasp_quality.evaluate`.
    engine : {'fast', 'reference'}
        Compiled kernels or per-sample scipy LPs, on the same samples.

    Returns
    -------
    Robustness
        Per grasp, and per sample.

    Raises
    ------
    InvalidGraspError
        For an unknown method or normal direction, invalid shared arguments, or arrays of the
        wrong shape.

    """
    if method not in METHODS:
        raise InvalidGraspError(f'unknown method {method!r}; choose from {", ".join(METHODS)}')
    if not isinstance(uncertainty, Uncertainty):
        raise InvalidGraspError(f'uncertainty must be an Uncertainty, got {uncertainty!r}')
    points, normals = validate_group(points, normals, normal_direction)
    grasps, count, dimension = points.shape
    friction = np.asarray(friction, dtype=np.float64)
    if friction.ndim == 1 and friction.shape[0] == grasps:
        friction = friction[:, None]
    friction = np.ascontiguousarray(np.broadcast_to(friction, (grasps, count)))
    cone_edges, origin, radius = validate_shared_arguments(cone_edges, torque_origin,
                                                           object_radius, dimension)
    sign = inward_sign(normal_direction)
    samples = uncertainty.samples
    verdicts = np.zeros((grasps, samples), dtype=bool)
    margins = np.zeros((grasps, samples))
    step = max(1, SLICE_SAMPLES // samples)
    for start in range(0, grasps, step):
        end = min(grasps, start + step)
        if engine == 'fast' and method in ('p3', 'exact'):
            verdicts[start:end], margins[start:end] = _fused_samples(
                points[start:end], normals[start:end], friction[start:end], uncertainty,
                method, cone_edges, sign, origin, radius, normal_direction)
            continue
        sample_points, sample_normals, sample_friction = perturb(
            points[start:end], normals[start:end], friction[start:end], sign, uncertainty)
        flat = ((end - start) * samples, count)
        sample_points = sample_points.reshape(flat + (dimension,))
        sample_normals = sample_normals.reshape(flat + (dimension,))
        sample_friction = sample_friction.reshape(flat)
        if engine == 'fast':
            verdict, margin = _fast_samples(sample_points, sample_normals, sample_friction,
                                            method, cone_edges, sign, origin, radius,
                                            normal_direction, origin)
        elif engine == 'reference':
            verdict = np.zeros(flat[0], dtype=bool)
            margin = np.zeros(flat[0])
            for row in range(flat[0]):
                verdict[row], margin[row] = _reference_sample(
                    sample_points[row], sample_normals[row], sample_friction[row], method,
                    cone_edges, normal_direction, origin, radius)
        else:
            raise ValueError(f"engine must be 'fast' or 'reference', got {engine!r}")
        verdicts[start:end] = verdict.reshape(end - start, samples)
        margins[start:end] = margin.reshape(end - start, samples)
    successes = verdicts.sum(axis=1)
    low, high = wilson_interval(successes, samples)
    return Robustness(successes / samples, low, high, margins.mean(axis=1), verdicts, margins)
