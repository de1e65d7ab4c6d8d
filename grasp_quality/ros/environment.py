"""
Keep ROS 2 discovery on this machine, in a domain of its own.

Every command that starts or talks to a node calls :func:`keep_discovery_local` first;
values the caller already set are kept.
"""

import os


def keep_discovery_local() -> None:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (pid % 102) if unset."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 102))
