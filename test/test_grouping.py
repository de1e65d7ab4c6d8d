"""Tests of grouping a contact cloud into grasps by grasp id."""

from cloud_helpers import cloud_to_contacts, contacts_to_cloud, grasps_to_cloud, random_contacts
from grasp_quality.service.contact_cloud import ContactCloud
from grasp_quality.service.grouping import group_contacts
from hypothesis import given, settings, strategies as st
import numpy as np


def test_group_unsorted_ids_keeps_contact_order():
    points = np.arange(21, dtype=np.float64).reshape(7, 3)
    normals = -points
    ids = np.array([5, -2, 5, 0, -2, 5, 0])
    friction = np.arange(7) / 10
    cloud = cloud_to_contacts(contacts_to_cloud(points, normals, grasp_ids=ids,
                                                friction=friction, dtype=np.float64))
    grouped = group_contacts(cloud)
    np.testing.assert_array_equal(grouped.ids, [-2, 0, 5])
    np.testing.assert_array_equal(grouped.counts, [2, 2, 3])
    for g, gid in enumerate(grouped.ids):
        rows = np.flatnonzero(ids == gid)
        np.testing.assert_array_equal(grouped.points[g], points[rows])
        np.testing.assert_array_equal(grouped.normals[g], normals[rows])
        np.testing.assert_array_equal(grouped.friction[g], friction[rows])
    assert not grouped.uniform and grouped.stacked() is None
    assert grouped.frame_id == 'object' and len(grouped) == 3


@settings(max_examples=100, deadline=None)
@given(st.lists(st.sampled_from([-2 ** 61, -7, 0, 1, 2, 3, 2 ** 31, 2 ** 61]), min_size=1,
                max_size=30), st.booleans())
def test_group_matches_masks(ids, huge):
    ids = np.array(ids if huge else [i % 5 for i in ids], dtype=np.int64)
    points = np.arange(ids.size * 3, dtype=np.float64).reshape(-1, 3)
    cloud = ContactCloud(
        points=points, normals=points + 0.5, grasp_ids=ids, friction=points[:, 0] / 7,
        frame_id='o', stamp=(0, 0), has_grasp_ids=True)
    grouped = group_contacts(cloud)
    np.testing.assert_array_equal(grouped.ids, np.unique(ids))
    for g, gid in enumerate(grouped.ids):
        rows = np.flatnonzero(ids == gid)
        assert grouped.counts[g] == rows.size
        np.testing.assert_array_equal(grouped.points[g], points[rows])
        np.testing.assert_array_equal(grouped.normals[g], points[rows] + 0.5)
        np.testing.assert_array_equal(grouped.friction[g], points[rows, 0] / 7)


def test_group_without_ids_is_one_grasp():
    points, normals = random_contacts(4)
    grouped = group_contacts(cloud_to_contacts(contacts_to_cloud(points, normals)))
    np.testing.assert_array_equal(grouped.ids, [0])
    assert grouped.points[0].shape == (4, 3) and grouped.friction is None


def test_group_uniform_stacks():
    rng = np.random.default_rng(1)
    points, normals = rng.normal(size=(6, 4, 3)), rng.normal(size=(6, 4, 3))
    cloud = cloud_to_contacts(grasps_to_cloud(points, normals, friction=np.arange(6) / 10,
                                              dtype=np.float64))
    grouped = group_contacts(cloud)
    assert grouped.uniform
    stacked_points, stacked_normals, stacked_friction = grouped.stacked()
    np.testing.assert_array_equal(stacked_points, points)
    np.testing.assert_array_equal(stacked_normals, normals)
    np.testing.assert_array_equal(stacked_friction, np.repeat(np.arange(6) / 10, 4)
                                  .reshape(6, 4))


def test_group_empty_cloud():
    empty = ContactCloud(points=np.empty((0, 3)), normals=np.empty((0, 3)),
                         grasp_ids=np.empty(0, dtype=np.int64), friction=None,
                         frame_id='o', stamp=(0, 0))
    grouped = group_contacts(empty)
    assert len(grouped) == 0 and grouped.points == [] and not grouped.uniform
