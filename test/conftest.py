"""Session-wide set-up: ROS 2 discovery on this machine, Hypothesis profiles, fresh kernels."""

import os

# Before any test module imports rclpy: discovery stays on localhost, and a run started outside
# make or .ci/run still gets a domain of its own (ROS_DOMAIN_ID 0-101), so that parallel runs
# never see each other.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 102))

from grasp_quality.files.kernel_cache import drop_stale_caches  # noqa: E402
from hypothesis import settings  # noqa: E402

# 'ci' (the default) is deterministic: the same examples on every run, no example database,
# and a failure prints the blob that reproduces it. 'dev' explores more and differently each
# run: HYPOTHESIS_PROFILE=dev make test
settings.register_profile('ci', deadline=None, derandomize=True, database=None, print_blob=True)
settings.register_profile('dev', deadline=None, derandomize=False, max_examples=500,
                          print_blob=True)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'ci'))


# numba keys a cached kernel on its own file only; the suite tests the sources as they are.
drop_stale_caches()
