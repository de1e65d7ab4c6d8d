"""Benchmarks of grasp_quality: the core, the node and its clients."""
