"""Contact files in, result documents (tables and JSON) out, atomic writes, the kernels' cache."""
