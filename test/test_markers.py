"""Test the markers' colours: the verdict, or p_force_closure when it was computed."""

from grasp_quality import Uncertainty
from grasp_quality.core import BatchEvaluator
from grasp_quality.core.codes import Code
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.core.results import GraspResult
from grasp_quality.ros.contact_cloud import cdr_to_contacts, grasps_to_cdr
from grasp_quality.ros.markers import results_to_marker_array
from grasp_quality.ros.statuses import GRASP_PREFIX
from grasp_quality.service.grouping import group_contacts
import numpy as np
import pytest

RED = np.array([0.9, 0.15, 0.1])
GREEN = np.array([0.1, 0.8, 0.1])


def _colours(msg):
    """Map each grasp id to the one colour of all its markers."""
    colours = {}
    for marker in msg.markers[1:]:
        colour = (marker.color.r, marker.color.g, marker.color.b)
        grasp_id = int(marker.ns[len(GRASP_PREFIX):])
        assert colours.setdefault(grasp_id, colour) == colour
    return {grasp_id: np.array(colour) for grasp_id, colour in colours.items()}


def test_markers_colour_by_p_force_closure_when_computed():
    points, normals = spheroid_grasps(np.random.default_rng(7), 24)
    uncertainty = Uncertainty(samples=40, position_sigma=0.15, normal_sigma_deg=10.0, seed=3)
    robust = BatchEvaluator(uncertainty=uncertainty)(points, normals, 0.5)
    nominal = BatchEvaluator()(points, normals, 0.5)
    probabilities = np.array([r.p_force_closure for r in robust])
    assert ((probabilities > 0) & (probabilities < 1)).any()  # some grasps in between
    grouped = group_contacts(cdr_to_contacts(grasps_to_cdr(points, normals)))

    drawn = _colours(results_to_marker_array(grouped, robust, max_grasps=len(robust)))
    for grasp_id, p in zip(grouped.ids.tolist(), probabilities.tolist()):
        np.testing.assert_allclose(drawn[grasp_id], RED + p * (GREEN - RED), atol=1e-6)

    verdicts = _colours(results_to_marker_array(grouped, nominal, max_grasps=len(nominal)))
    for grasp_id, result in zip(grouped.ids.tolist(), nominal):
        expected = GREEN if result.force_closure else RED
        np.testing.assert_allclose(verdicts[grasp_id], expected, atol=1e-6)


@pytest.mark.parametrize('p, expected', [(0.0, RED), (1.0, GREEN),
                                         (0.5, (RED + GREEN) / 2)])
def test_a_force_closure_grasp_is_coloured_by_its_probability(p, expected):
    points = np.array([[[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]])
    grouped = group_contacts(cdr_to_contacts(grasps_to_cdr(points, points * 10)))
    result = GraspResult(method='p3', force_closure=True, quality=0.5, friction=0.5,
                         cone_edges=6, n_contacts=3, p_force_closure=p)
    colours = _colours(results_to_marker_array(grouped, [result]))
    np.testing.assert_allclose(colours[0], expected, atol=1e-6)
    invalid = GraspResult.invalid('p3', Code.NORMAL_ZERO, 0, n_contacts=3)
    grey = _colours(results_to_marker_array(grouped, [invalid]))[0]
    np.testing.assert_allclose(grey, [0.55, 0.55, 0.55], atol=1e-6)
