"""Separating planes: certificates of not force closure shared by a grasp's samples (issue 21)."""

from grasp_quality.core import make_grasp, primitive_wrenches
from grasp_quality.core.exact import exact
from grasp_quality.core.kernels import cone_edges_into, cone_table, moments_about, workspace
from grasp_quality.core.random_grasps import ellipsoid_contacts, spheroid_grasps
from grasp_quality.core.robustness import robustness
from grasp_quality.core.separating_plane import plane_separates, widest_plane
from grasp_quality.core.simplex import INFEASIBLE, solve_standard_lp, tableau_workspace
from grasp_quality.core.uncertainty import perturb, Uncertainty
from grasp_strategies import grasps
from hypothesis import given, settings
import numpy as np

#: The speed figure's noise (2 % of the spheroid's size, 5 degrees, 20 % friction).
NOISE = Uncertainty(samples=40, position_sigma=0.02, normal_sigma_deg=5.0, friction_sigma=0.2,
                    seed=3)


def _lp11(grasp):
    """Return LP (11)'s columns of a grasp: its wrenches about contact 0, torque rows over r."""
    count, dimension = grasp.points.shape
    frictional = bool(grasp.friction[0] > 0)
    per_contact = (grasp.cone_edges if dimension == 3 else 2) if frictional else 1
    edges, _, lp, contact_of, *_ = workspace(6 if dimension == 3 else 3, count * per_contact,
                                             dimension)
    cosines, sines = cone_table(grasp.cone_edges)
    cone_edges_into(grasp.normals, grasp.friction, grasp.cone_edges, cosines, sines, edges,
                    contact_of)
    moments_about(grasp.points, edges, contact_of, grasp.points[0], grasp.object_radius, lp, 0)
    return lp


def _plane(grasp):
    plane = np.empty(6 if grasp.points.shape[1] == 3 else 3)
    found = widest_plane(_lp11(grasp), grasp.object_radius, grasp.points.shape[1], plane)
    return found, plane


def _separates(grasp, plane):
    return plane_separates(grasp.points, grasp.normals, grasp.friction, grasp.object_radius,
                           plane)


def _closure(grasp):
    return exact(primitive_wrenches(grasp)).force_closure


def _lp11_status(grasp):
    """Return the compiled simplex's status on Alg. 1's LP (11) of a grasp, as P3 solves it."""
    lp = _lp11(grasp)
    rows, columns = lp.shape
    target = np.zeros(rows)
    target[:grasp.points.shape[1]] = -grasp.normals[0]
    status, _ = solve_standard_lp(lp, target, tableau_workspace(rows, columns),
                                  np.empty(rows, dtype=np.int64), np.empty(columns))
    return status


@settings(max_examples=60, deadline=None)
@given(grasps())
def test_a_separated_grasp_or_sample_is_not_force_closure_by_the_exact_lp(drawn):
    grasp = make_grasp(drawn.points, drawn.normals, drawn.friction, drawn.cone_edges)
    found, plane = _plane(grasp)
    if _closure(grasp):
        assert not found                 # no plane has a positively spanning set on one side
        return
    if not found:
        return
    # Every normalised column of LP (11) lies strictly on the plane's positive side.
    lp = _lp11(grasp)
    scaled = plane.copy()
    scaled[grasp.points.shape[1]:] *= grasp.object_radius
    assert np.all(scaled @ (lp / np.linalg.norm(lp, axis=0)) > 0)
    count = len(drawn.points)
    points, normals, friction = perturb(drawn.points[None], drawn.normals[None],
                                        np.full((1, count), drawn.friction), -1.0, NOISE)
    for sample in range(NOISE.samples):
        sampled = make_grasp(points[0, sample], normals[0, sample], friction[0, sample],
                             drawn.cone_edges)
        if _separates(sampled, plane):
            assert not _closure(sampled)
            assert _lp11_status(sampled) == INFEASIBLE


def test_three_fingers_pushing_up_from_below_are_separated():
    # Nothing resists lifting the object: every wrench pushes up, so a plane separates them,
    # for the grasp and for a nearby one.
    points = np.array([[0.5, 0.0, -0.5], [-0.25, 0.4, -0.5], [-0.25, -0.4, -0.5]])
    normals = np.tile([0.0, 0.0, -1.0], (3, 1))
    grasp = make_grasp(points, normals, 0.5, 8)
    found, plane = _plane(grasp)
    assert found and _separates(grasp, plane)
    assert plane[2] > 0.9 * np.linalg.norm(plane[:3])
    tilted = make_grasp(points + [0.0, 0.0, 0.02], normals + [0.05, -0.03, 0.0], 0.6, 8)
    assert _separates(tilted, plane)
    # However wide the cones, every edge pushes up: still separated.
    assert _separates(make_grasp(points, normals, 50.0, 8), plane)
    # A fourth finger pressing from above closes the grasp: the plane is refused.
    closed = make_grasp(np.vstack([points, [0.0, 0.0, 0.5]]),
                        np.vstack([normals, [0.0, 0.0, 1.0]]), 0.5, 8)
    assert _closure(closed) and not _separates(closed, plane)


def test_the_nominal_plane_certifies_most_samples_of_grasps_far_from_closure():
    points, normals = spheroid_grasps(np.random.default_rng(21), 24)
    separated = rejected = 0
    for index in range(24):
        grasp = make_grasp(points[index], normals[index], 0.4, 12)
        found, plane = _plane(grasp)
        samples = perturb(points[index:index + 1], normals[index:index + 1],
                          np.full((1, 4), 0.4), -1.0, NOISE)
        for sample in range(NOISE.samples):
            sampled = make_grasp(samples[0][0, sample], samples[1][0, sample],
                                 samples[2][0, sample], 12)
            if _closure(sampled):
                continue
            rejected += 1
            separated += bool(found and _separates(sampled, plane))
    assert rejected > 400
    assert separated > 0.5 * rejected


def test_shared_work_keeps_the_reference_answers_sample_by_sample():
    # Grasps of every kind: p_force_closure 0 (planes), 1 (the exact test first) and between.
    spatial = spheroid_grasps(np.random.default_rng(4), 8)
    planar = ellipsoid_contacts(np.random.default_rng(5), 3, (1.5, 1.0), 5)
    for (points, normals), friction in ((spatial, 0.4), (planar, 0.3)):
        fast = robustness(points, normals, friction, NOISE)
        reference = robustness(points, normals, friction, NOISE, engine='reference')
        assert np.array_equal(fast.verdicts, reference.verdicts)
        assert np.array_equal(fast.p_force_closure, reference.p_force_closure)
        assert np.array_equal(fast.p_force_closure_low, reference.p_force_closure_low)
        assert np.allclose(fast.margins, reference.margins, rtol=1e-9, atol=0)
        assert np.allclose(fast.expected_margin, reference.expected_margin, rtol=1e-9, atol=0)
        assert (fast.p_force_closure == 0).any() and 0 < fast.p_force_closure.mean() < 1
    spatial_p = robustness(*spatial, 0.4, NOISE).p_force_closure
    assert (spatial_p == 1).any()


def test_samples_whose_friction_underflows_to_zero_keep_the_reference_answers():
    # friction_sigma = 1000 turns some contacts' friction into exactly 0 and others' into
    # huge or invalid values: samples of another layout than their grasp, which the grasp's
    # plane must be found in the grasp's own layout for.
    points, normals = ellipsoid_contacts(np.random.default_rng(9), 3, (2.0, 1.0, 1.0), 6)
    wild = Uncertainty(samples=30, position_sigma=0.02, normal_sigma_deg=5.0,
                       friction_sigma=1000.0, seed=4)
    fast = robustness(points, normals, 0.5, wild)
    reference = robustness(points, normals, 0.5, wild, engine='reference')
    assert np.array_equal(fast.verdicts, reference.verdicts)
    assert np.allclose(fast.margins, reference.margins, rtol=1e-9, atol=0)
    _, _, friction = perturb(points, normals, np.full((6, 3), 0.5), -1.0, wild)
    assert (friction == 0).all(axis=2).any()      # some samples are wholly frictionless
