"""Test the markers of an answer: structure, scale, cones, and the colour of each grasp."""

import math

from cloud_helpers import cloud_to_contacts, contacts_to_cloud, grasps_to_cloud
from grasp_quality import Uncertainty
from grasp_quality.core import BatchEvaluator
from grasp_quality.core.codes import Code
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.core.results import GraspResult
from grasp_quality.ros.contact_cloud import cdr_to_contacts, grasps_to_cdr
from grasp_quality.ros.header import stamp_to_header
from grasp_quality.ros.markers import results_to_marker_array
from grasp_quality.ros.statuses import GRASP_PREFIX
from grasp_quality.service.grouping import group_contacts
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from visualization_msgs.msg import Marker, MarkerArray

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


def _marker_query():
    points = [np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]),
              np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0], [0.0, 0.2, 0.0]]),
              np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])]
    normals = [p / np.linalg.norm(p, axis=1, keepdims=True) for p in points]
    normals[2] = normals[2].copy()
    normals[2][1] = 0.0  # a zero normal: drawn as a point only
    msg = grasps_to_cloud(points, normals, grasp_ids=[3, 5, 8], frame_id='box',
                          stamp=(5, 6), dtype=np.float64)
    grouped = group_contacts(cloud_to_contacts(msg))
    results = [
        GraspResult(method='p3', force_closure=True, quality=0.5, friction=0.5,
                    cone_edges=6, n_contacts=4),
        GraspResult(method='p3', force_closure=False, quality=math.inf,
                    friction=(0.5, 0.0, 0.5), cone_edges=4, n_contacts=3),
        GraspResult.invalid('p3', Code.NORMAL_ZERO, 1, n_contacts=4),
    ]
    return points, normals, grouped, results


def test_marker_array_structure_and_colours():
    points, normals, grouped, results = _marker_query()
    msg = results_to_marker_array(grouped, results, friction=0.3, cone_edges=5)
    assert isinstance(msg, MarkerArray)
    first = msg.markers[0]
    assert first.action == Marker.DELETEALL
    assert all(m.header.frame_id == 'box' and m.header.stamp.sec == 5 for m in msg.markers)
    rest = msg.markers[1:]
    assert all(m.action == Marker.ADD for m in rest)
    by_ns = {}
    for m in rest:
        by_ns.setdefault(m.ns, []).append(m)
    assert list(by_ns) == ['grasp_quality/grasp/3', 'grasp_quality/grasp/5',
                           'grasp_quality/grasp/8']
    colours = {'grasp_quality/grasp/3': (0.1, 0.8, 0.1), 'grasp_quality/grasp/5': (0.9, 0.15, 0.1),
               'grasp_quality/grasp/8': (0.55, 0.55, 0.55)}
    for ns, markers in by_ns.items():
        assert len({(m.ns, m.id) for m in markers}) == len(markers)
        for m in markers:
            assert (m.color.r, m.color.g, m.color.b) == pytest.approx(colours[ns], abs=1e-6)
            assert m.color.a > 0
            assert m.pose.orientation.w == 1.0
    green, red, grey = by_ns.values()
    # grasp 3: spheres, cones (4 contacts x 6 edges, edges + rims), 4 arrows
    assert [m.type for m in green] == [Marker.SPHERE_LIST, Marker.LINE_LIST] + [Marker.ARROW] * 4
    assert len(green[0].points) == 4
    assert len(green[1].points) == 2 * (4 * 6 + 4 * 6)
    assert [m.id for m in green] == [0, 1, 2, 3, 4, 5]
    # grasp 5: contact 1 frictionless -> one edge, no rim; m = 4
    assert len(red[1].points) == 2 * (2 * 4 + 1 + 2 * 4)
    # grasp 8: invalid, contact 1 has a zero normal: no arrow, no cone; default friction and m
    assert [m.id for m in grey] == [0, 1, 2, 4, 5]
    assert len(grey[0].points) == 4
    assert len(grey[1].points) == 2 * (3 * 5 + 3 * 5)
    for m in rest:
        if m.type == Marker.LINE_LIST:
            assert len(m.points) % 2 == 0
        if m.type == Marker.ARROW:
            assert len(m.points) == 2


def test_marker_scale_follows_grasp_size():
    points, normals, grouped, results = _marker_query()
    msg = results_to_marker_array(grouped, results)
    spheres = [m for m in msg.markers if m.type == Marker.SPHERE_LIST]
    small, large = spheres[0].scale.x, spheres[1].scale.x
    assert small > 0 and large > 0
    # grasp 5's contacts lie about twice as far from their centroid as grasp 3's
    size_3 = np.max(np.linalg.norm(points[0] - points[0].mean(0), axis=1))
    size_5 = np.max(np.linalg.norm(points[1] - points[1].mean(0), axis=1))
    assert large / small == pytest.approx(size_5 / size_3)


@pytest.mark.parametrize('direction', ['outward', 'inward'])
def test_cone_edges_follow_conventions(direction):
    c = np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.0], [0.0, -0.1, 0.0]])
    outward = c / np.linalg.norm(c, axis=1, keepdims=True)
    given_normals = outward if direction == 'outward' else -outward
    grouped = group_contacts(cloud_to_contacts(
        contacts_to_cloud(c, given_normals, dtype=np.float64)))
    mu, m = 0.4, 6
    result = GraspResult(method='p3', force_closure=True, quality=1.0, friction=mu,
                         cone_edges=m)
    msg = results_to_marker_array(grouped, [result], normal_direction=direction)
    cones = [mk for mk in msg.markers if mk.type == Marker.LINE_LIST][0]
    segs = np.array([[p.x, p.y, p.z] for p in cones.points]).reshape(-1, 2, 3)
    edges = segs[:3 * m]  # the edges come first, contact by contact, then the rims
    for i in range(3):
        z = -outward[i]  # inward normal
        a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(a, z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        for j in range(m):
            tail, head = edges[i * m + j]
            np.testing.assert_allclose(head, c[i], atol=1e-12)
            v = head - tail
            v /= v @ z  # edges are scaled so that v . z = 1
            angle = 2 * np.pi * j / m
            expected = mu * np.cos(angle) * x + mu * np.sin(angle) * y + z
            np.testing.assert_allclose(v, expected, atol=1e-12)
            assert (tail - c[i]) @ outward[i] > 0  # drawn outside the object
    arrows = [mk for mk in msg.markers[1:] if mk.type == Marker.ARROW]
    for i, arrow in enumerate(arrows):
        tail, head = (np.array([p.x, p.y, p.z]) for p in arrow.points)
        np.testing.assert_allclose(head, c[i], atol=1e-12)
        direction_vector = (head - tail) / np.linalg.norm(head - tail)
        np.testing.assert_allclose(direction_vector, -outward[i], atol=1e-12)


def test_marker_cap_and_errors():
    _, _, grouped, results = _marker_query()
    capped = results_to_marker_array(grouped, results, max_grasps=1)
    assert {m.ns for m in capped.markers[1:]} == {GRASP_PREFIX + '3'}
    only_delete = results_to_marker_array(grouped, results, max_grasps=0)
    assert [m.action for m in only_delete.markers] == [Marker.DELETEALL]
    header = stamp_to_header('other', (9, 9))
    assert results_to_marker_array(grouped, results, header=header).markers[1].header \
        .frame_id == 'other'
    with pytest.raises(ValueError, match='2 results but 3 grasps'):
        results_to_marker_array(grouped, results[:2])
    with pytest.raises(ValueError, match='normal_direction'):
        results_to_marker_array(grouped, results, normal_direction='sideways')
    serialize_message(results_to_marker_array(grouped, results))


def test_marker_non_finite_points_are_skipped():
    points = np.array([[np.nan, 0, 0], [0.1, 0, 0], [0, 0.1, 0]])
    normals = np.array([[1.0, 0, 0], [1.0, 0, 0], [np.nan, 1, 0]])
    grouped = group_contacts(cloud_to_contacts(contacts_to_cloud(points, normals)))
    msg = results_to_marker_array(grouped, [GraspResult.invalid('p3', Code.POINTS_NAN, 0)])
    spheres, cones, *arrows = msg.markers[1:]
    assert len(spheres.points) == 2
    assert [a.id for a in arrows] == [3]
    assert len(cones.points) == 2 * (12 + 12)
    assert all(math.isfinite(v) for p in cones.points for v in (p.x, p.y, p.z))
