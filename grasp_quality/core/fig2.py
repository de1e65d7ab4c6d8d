"""
The paper's Fig. 2 grasp (from Liu [13]): four contacts on a box, force closure for mu >= 0.4.

The worked example of the benchmarks, and the grasp the node evaluates once at start-up so
that its compiled kernels are ready before the first query.
"""

import numpy as np

__all__ = ['FIG2_POINTS', 'FIG2_INWARD', 'FIG2_OUTWARD']

#: (4, 3) contact points, object frame.
FIG2_POINTS = np.array([(2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 2.0), (1.2, -2.0, 0.0)])
#: (4, 3) unit normals pointing into the object.
FIG2_INWARD = np.array([(-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)])
#: (4, 3) unit normals pointing out of the object (the node's default convention).
FIG2_OUTWARD = -FIG2_INWARD
for _array in (FIG2_POINTS, FIG2_INWARD, FIG2_OUTWARD):
    _array.setflags(write=False)
