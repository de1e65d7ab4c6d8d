"""Contact clouds as rclpy messages, for the tests of the cloud reader, grouping and markers."""

from grasp_quality.ros.contact_cloud import cdr_to_contacts, contacts_to_cdr, grasps_to_cdr
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2


def contacts_to_cloud(*args, **kwargs):
    """Return contacts_to_cdr's bytes as a PointCloud2 message."""
    return deserialize_message(contacts_to_cdr(*args, **kwargs), PointCloud2)


def grasps_to_cloud(*args, **kwargs):
    """Return grasps_to_cdr's bytes as a PointCloud2 message."""
    return deserialize_message(grasps_to_cdr(*args, **kwargs), PointCloud2)


def cloud_to_contacts(msg, **kwargs):
    """Read a PointCloud2 message as the node reads the bytes it receives."""
    return cdr_to_contacts(serialize_message(msg), **kwargs)


def random_contacts(n, seed=0):
    """Return (n, 3) random points and normals."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
