"""Contact files in, result documents (tables and JSON) out, the kernels' cache; no ROS."""
