"""
The ROS 2 endpoints: messages and their bytes, the node and the client.

``from grasp_quality.ros import GraspQualityClient`` imports the client (and rclpy) when
first asked for, so that importing a module of this package alone, such as
:mod:`grasp_quality.ros.cdr`, loads only what that module needs.
"""

from typing import Any

__all__ = ['GraspQualityClient']


def __getattr__(name: str) -> Any:
    if name == 'GraspQualityClient':
        from .client import GraspQualityClient
        return GraspQualityClient
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
