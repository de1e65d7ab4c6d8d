"""Contact files in, result documents (tables and JSON) out; needs no ROS."""
