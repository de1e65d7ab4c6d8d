"""
The warm-up: queries evaluated as the node evaluates them, so that numba compiles first.

numba compiles a kernel on its first call (min_friction's about 20 s) into its cache, from
which later processes load it in milliseconds.  The node warms up what its start-up
parameters reach (:func:`warm_up`); ``grasp-quality compile`` (run by ``make install``)
what any parameter can reach (:func:`every_kernel_settings`).
"""

from typing import List

import numpy as np

from .contact_cloud import contacts_to_cdr, grasps_to_cdr
from .parameters import settings_from_parameters
from .query_message import read_query
from .result_cloud import outcome_to_cdr
from ..core import METHODS
from ..core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from ..service.evaluation import evaluate_query
from ..service.settings import EvaluationSettings

__all__ = ['warm_up_queries', 'warm_up', 'every_kernel_settings']

#: The planner measures, all on (a few samples: the kernels, not the statistics, matter).
_EVERY_MEASURE = {'compute_epsilon': True, 'uncertainty_samples': 2, 'position_sigma': 0.01,
                  'normal_sigma_deg': 2.0, 'friction_sigma': 0.1, 'compute_min_friction': True,
                  'task_wrench': [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]}


def warm_up_queries() -> List[bytes]:
    """Return queries that reach every compiled kernel: one grasp, a batch, an invalid grasp."""
    invalid = FIG2_OUTWARD.copy()
    invalid[1] = 0.0
    batch = grasps_to_cdr(np.stack([FIG2_POINTS] * 2), np.stack([FIG2_OUTWARD, invalid]),
                          friction=0.5)
    return [contacts_to_cdr(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, dtype=np.float64),
            contacts_to_cdr(FIG2_POINTS, invalid, dtype=np.float64),
            batch]


def warm_up(settings: EvaluationSettings) -> None:
    """Evaluate :func:`warm_up_queries` with ``settings``, from their bytes to the answers'."""
    for query in warm_up_queries():
        outcome_to_cdr(evaluate_query(read_query(query, settings), settings))


def every_kernel_settings() -> List[EvaluationSettings]:
    """Return settings reaching every kernel: each method with every measure, frictionless."""
    chosen = [{'method': method} for method in METHODS] + [{'friction_coefficient': 0.0}]
    return [settings_from_parameters({**values, **_EVERY_MEASURE}) for values in chosen]
