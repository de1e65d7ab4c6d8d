"""The nearest facet of a hull from a growing inner hull: qhull's distance, certified."""

import itertools

from grasp_quality.core.inner_hull import (FOUND, hull_workspace, nearest_facet_distance,
                                           SEARCH_FAILED, WORKSPACE_FULL)
from grasp_quality.core.positive_span import ball_radius
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def _cloud(dimension, count, seed, kind):
    rng = np.random.default_rng(seed)
    points = rng.standard_normal((count, dimension))
    if kind == 'sphere':
        points /= np.linalg.norm(points, axis=1, keepdims=True)
    elif kind == 'lattice':
        points = rng.integers(-2, 3, size=(count, dimension)).astype(np.float64)
    elif kind == 'duplicates':
        points = np.concatenate([points, points[:count // 2]])
    elif kind == 'scaled':
        points *= 10.0 ** rng.uniform(-6, 6)
    return np.ascontiguousarray(points + rng.normal(0.0, 0.3, dimension) * (kind != 'lattice'))


def _search(points, capacity=None):
    count, dimension = points.shape
    capacity = 64 * count + 1024 if capacity is None else capacity
    return nearest_facet_distance(points, float(np.abs(points).max()),
                                  hull_workspace(count, dimension, capacity))


def _assert_certified(upper, lower, distance):
    # The bracket holds the true distance (up to rounding), and it is a tenth of the 1e-9
    # to which epsilon must equal qhull's.
    assert lower <= distance * (1.0 + 1e-13) and upper >= distance * (1.0 - 1e-13)
    assert upper - lower <= 1e-10 * upper


@settings(max_examples=400, deadline=None)
@given(st.sampled_from([3, 6]), st.integers(8, 70), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(['gauss', 'sphere', 'lattice', 'duplicates', 'scaled']))
def test_nearest_facet_distance_is_qhulls(dimension, count, seed, kind):
    points = _cloud(dimension, count, seed, kind)
    scale = float(np.abs(points).max())
    radius, flat = ball_radius(points)
    status, distance, lower, _ = _search(points)
    if flat is not None:
        return
    if kind in ('gauss', 'sphere', 'scaled') and radius > 1e-6 * scale:
        assert status == FOUND        # generic points: the search certifies its answer
    if status != FOUND:
        assert status == SEARCH_FAILED
        return
    if radius > 0.0:
        assert distance == pytest.approx(radius, rel=1e-9, abs=0.0)
        _assert_certified(distance, lower, radius)
    else:
        # The origin is not inside: the support of some direction is not positive.
        assert distance <= 1e-12 * scale


@pytest.mark.parametrize('points, expected', [
    (np.array(list(itertools.product([-1.0, 1.0], repeat=6))), 1.0),
    (np.vstack([np.eye(6), -np.eye(6)]), 1.0 / np.sqrt(6.0)),
    (np.vstack([np.eye(3), -np.eye(3)]) * 2.0, 2.0 / np.sqrt(3.0)),
    (np.vstack([np.array(list(itertools.product([-1.0, 1.0], repeat=3))),
                0.5 * np.array(list(itertools.product([-1.0, 1.0], repeat=3))),
                np.zeros((1, 3))]), 1.0),
])
def test_nearest_facet_of_regular_polytopes(points, expected):
    # Every facet holds more than D points (the cube's 2^(D-1)): the triangulation the
    # search keeps of each is degenerate, its distance still exact.
    status, distance, lower, _ = _search(np.ascontiguousarray(points))
    assert status == FOUND
    assert distance == pytest.approx(expected, rel=1e-12)
    _assert_certified(distance, lower, expected)


def test_flat_points_are_not_searched():
    points = np.random.default_rng(3).standard_normal((40, 6))
    points[:, 5] = 0.5 * points[:, 0] - points[:, 2]          # in a hyperplane
    assert _search(points)[0] == SEARCH_FAILED


def test_a_full_workspace_asks_for_more():
    points = _cloud(6, 60, 5, 'sphere')
    status, distance, _, _ = _search(points)
    assert status == FOUND
    assert _search(points, capacity=7)[0] == WORKSPACE_FULL
    assert _search(points, capacity=40)[0] == WORKSPACE_FULL
    assert _search(points, capacity=5000)[1] == distance
