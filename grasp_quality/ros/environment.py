"""
Keep ROS 2 discovery on this machine, in a domain of its own.

The commands that start nodes of their own and talk only to them (``demo``, ``bag
record-examples``, the node benchmarks) call :func:`keep_discovery_local` first; values the
caller already set are kept.  ``node``, ``send`` and ``replay --publish`` follow the
environment, as any ROS 2 program does.
"""

import os


def keep_discovery_local() -> None:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (pid % 102) if unset."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 102))
