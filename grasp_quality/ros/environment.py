"""The environment of the package's ROS 2 processes: local discovery, Fast DDS's segment."""

import os
from pathlib import Path

#: One shared-memory transport with a 4 MiB segment (Fast DDS's own: 512 KiB).
FASTDDS_PROFILE = Path(__file__).with_name('fastdds_localhost.xml')


def keep_discovery_local() -> None:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (pid % 102) if unset."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 102))


def configure_fastdds() -> bool:
    """
    Set ``FASTRTPS_DEFAULT_PROFILES_FILE`` to :data:`FASTDDS_PROFILE`; True if this call did.

    Called before the process's first ``rclpy.init`` (Fast DDS reads its profiles once, with
    its first participant) by every process of the package that starts a context (README,
    "Large queries"); child processes inherit it.  Only under LOCALHOST discovery (where
    rmw_fastrtps adds its localhost UDP transport beside the profile's), with Fast DDS, and
    when no profiles file is given: neither variable set (``FASTDDS_DEFAULT_PROFILES_FILE`` is
    Fast DDS 3's name) and no ``DEFAULT_FASTRTPS_PROFILES.xml`` in the working directory,
    which Fast DDS reads as well.
    """
    environ = os.environ
    if (environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST'
            or not environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps').startswith('rmw_fastrtps')
            or environ.get('FASTRTPS_DEFAULT_PROFILES_FILE')
            or environ.get('FASTDDS_DEFAULT_PROFILES_FILE')
            or Path('DEFAULT_FASTRTPS_PROFILES.xml').exists()):
        return False
    environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(FASTDDS_PROFILE)
    return True
