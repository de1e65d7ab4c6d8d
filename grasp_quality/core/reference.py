"""
The reference path: one validated grasp, its wrenches, and each method's reference function.

The straightforward implementation (``scipy.optimize.linprog`` per LP) that
``engine='reference'`` runs grasp by grasp, that the batched engine falls back to for what
its kernels leave undecided, and that the tests compare the compiled kernels against.
"""

import time
from typing import Dict, Tuple

from .contacts import Grasp
from .methods import METHOD_FUNCTIONS
from .results import GraspResult, MethodOutcome, VALUE_FIELDS
from .wrenches import primitive_wrenches


def outcomes_to_result(grasp: Grasp, methods: Tuple[str, ...],
                       outcomes: Dict[str, MethodOutcome], elapsed_s: float) -> GraspResult:
    """
    Gather the methods' outcomes on one grasp into its GraspResult.

    Parameters
    ----------
    grasp : Grasp
        The grasp evaluated.
    methods : tuple of str
        Method names, primary first.
    outcomes : dict of str to MethodOutcome
        Each method's outcome.
    elapsed_s : float
        Time the evaluation took, in seconds.

    Returns
    -------
    GraspResult

    """
    primary = outcomes[methods[0]]
    friction = grasp.friction.tolist()
    uniform = friction.count(friction[0]) == len(friction)
    values = {VALUE_FIELDS[m]: float(o.value) for m, o in outcomes.items()}
    return GraspResult(
        method=methods[0], force_closure=primary.force_closure,
        quality=float(primary.value),
        marginal=any(o.marginal for o in outcomes.values()),
        verdicts={m: o.force_closure for m, o in outcomes.items()},
        codes={m: int(o.code) for m, o in outcomes.items()},
        details={m: int(o.detail) for m, o in outcomes.items()},
        n_contacts=grasp.n_contacts, dimension=grasp.dimension,
        friction=friction[0] if uniform else tuple(friction),
        cone_edges=grasp.cone_edges, torque_origin=tuple(grasp.torque_origin.tolist()),
        object_radius=grasp.object_radius, eval_time_us=elapsed_s * 1e6, **values)


def evaluate_grasp(grasp: Grasp, methods: Tuple[str, ...]) -> GraspResult:
    """
    Run the given methods on a validated grasp.

    Parameters
    ----------
    grasp : Grasp
        Output of :func:`~.contacts.make_grasp`.
    methods : tuple of str
        Method names, primary first (see :func:`~.methods.resolve_methods`).

    Returns
    -------
    GraspResult
        Verdicts and values of every method.

    """
    start = time.perf_counter()
    wrenches = primitive_wrenches(grasp)
    outcomes = {m: METHOD_FUNCTIONS[m](wrenches) for m in methods}
    return outcomes_to_result(grasp, methods, outcomes, time.perf_counter() - start)
