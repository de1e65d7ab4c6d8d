"""
The one-grasp path: a single grasp decided by one compiled call per method.

The query of a planner's loop (and the node's query of one grasp) is a valid (n, d) grasp
with one cone layout.  :func:`.batched.one_grasp` validates and decides it in one compiled
call, with none of the group and column bookkeeping of :mod:`.groups`, which costs more than
the kernels for one grasp.  Anything else (invalid input, mixed cones, a grasp a kernel
leaves undecided) gets None here and takes the general batch path, which gives the same
result.

This is the only special path for one grasp, kept for ``single_p3_median_us`` (the median
of :func:`~.evaluate.evaluate` of one p3 grasp, reported by ``grasp-quality bench``): on the
Fig. 2 grasp, 21 us through here against 146 us through the general path as a batch of one
(2-core VM, one run of each).
"""

import math
import time
from typing import Dict, Optional

import numpy as np

from . import batched, kernels
from .decisions import decision_code
from .methods import VALUE_COLUMNS
from .results import construct, GraspResult, METHOD_INDEX, METHODS, NO_MEASURES, VALUE_FIELDS
from .shared_arguments import SharedArguments


def evaluate_one_grasp(points, normals, friction,
                       arguments: SharedArguments) -> Optional[GraspResult]:
    """
    Decide one grasp straight from the kernels, or return None for the general path.

    Parameters
    ----------
    points, normals : (n, d) array_like
        Contact points and normals as given.
    friction : float or (n,) array_like
        One coefficient, or one per contact.
    arguments : SharedArguments
        The evaluator's arguments.

    Returns
    -------
    GraspResult or None
        The result the general path would give (timing aside), or None when this path
        does not decide the grasp.

    """
    try:
        p = np.ascontiguousarray(points, dtype=np.float64)
        q = np.ascontiguousarray(normals, dtype=np.float64)
        if isinstance(friction, float):
            f = np.full(p.shape[0] if p.ndim else 0, friction)
        else:
            f = np.ascontiguousarray(friction, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if p.ndim != 2 or p.shape != q.shape or p.shape[0] == 0 or p.shape[1] not in (2, 3):
        return None
    count, dimension = p.shape
    if f.ndim == 0:
        f = np.full(count, float(f))
    elif f.shape != (count,):
        return None
    validated = arguments.validated(dimension)
    if validated is None:
        return None
    cone_edges, origin, given_radius = validated
    methods = arguments.methods
    start = time.perf_counter()
    values = [math.nan] * len(METHODS)
    verdicts: Dict[str, bool] = {}
    codes: Dict[str, int] = {}
    details: Dict[str, int] = {}
    radius, first, same = 0.0, math.nan, True
    for method in methods:
        outcome, value, detail, _, radius, first, same, wrenches = batched.one_grasp(
            batched.METHOD_CODES[method], p, q, f, cone_edges, arguments.sign, origin,
            given_radius)
        if outcome == batched.UNPREPARED or outcome == kernels.NEEDS_REFERENCE:
            return None
        verdicts[method] = outcome == kernels.CLOSURE
        values[METHOD_INDEX[method]] = value
        codes[method], details[method] = decision_code(method, outcome, detail, wrenches)
    elapsed_us = (time.perf_counter() - start) * 1e6
    fields: Dict[str, Optional[float]] = dict.fromkeys(VALUE_COLUMNS)
    for method in methods:
        fields[VALUE_FIELDS[method]] = values[METHOD_INDEX[method]]
    primary = methods[0]
    shared = arguments.result_fields
    # construct, not GraspResult(...): the frozen dataclass's __init__ costs 3.9 us against
    # 0.45 us, 17 % of single_p3_median_us (21 us).
    return construct(GraspResult, {
        'method': primary, 'force_closure': verdicts[primary],
        'quality': values[METHOD_INDEX[primary]], 'marginal': False, 'verdicts': verdicts,
        'codes': codes, 'details': details, 'n_contacts': count, 'dimension': dimension,
        'friction': first if same else tuple(f.tolist()), 'cone_edges': shared['cone_edges'],
        'torque_origin': shared['torque_origin'] or (0.0,) * dimension,
        'object_radius': radius, 'eval_time_us': elapsed_us, 'error_code': 0,
        'error_detail': 0, **fields,
        **NO_MEASURES})
