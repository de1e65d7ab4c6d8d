"""The output columns of a batch, filled group by group and grasp by grasp."""

from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from .results import BatchResult, GraspResult, MethodOutcome, METHODS, VALUE_FIELDS


class BatchColumns:
    """
    The columns of the BatchResult of ``count`` grasps, for the given methods.

    The batched engine writes its decisions straight into the arrays; the reference path
    stores whole results (:meth:`put_result`) or one method's outcome (:meth:`put_outcome`).
    """

    def __init__(self, count: int, methods: Tuple[str, ...]) -> None:
        self.methods = methods
        nan = np.full(count, np.nan)
        self.values = {VALUE_FIELDS[m]: nan.copy() for m in METHODS}
        self.verdicts = {m: np.zeros(count, dtype=bool) for m in methods}
        self.reasons: Dict[str, List[str]] = {m: [''] * count for m in methods}
        self.marginal = np.zeros(count, dtype=bool)
        self.valid = np.zeros(count, dtype=bool)
        self.object_radius = nan.copy()
        self.eval_time_us = np.zeros(count)
        self.n_contacts = np.zeros(count, dtype=np.int64)
        self.dimension = np.zeros(count, dtype=np.int64)
        self.friction: List = [np.nan] * count
        self.errors: List[Optional[str]] = [None] * count

    def put_result(self, index: int, result: GraspResult) -> None:
        """Store a one-grasp result (valid or not) at ``index``."""
        self.n_contacts[index] = result.n_contacts
        self.dimension[index] = result.dimension
        self.eval_time_us[index] = result.eval_time_us
        if not result.valid:
            self.errors[index] = result.error
            return
        self.valid[index] = True
        self.marginal[index] = result.marginal
        self.object_radius[index] = result.object_radius
        self.friction[index] = result.friction
        for method in self.methods:
            self.put_outcome(index, method, MethodOutcome(
                result.verdicts[method], result.value(method), False,
                result.reasons[method]))

    def put_outcome(self, index: int, method: str, outcome: MethodOutcome) -> None:
        """Store one method's reference outcome for grasp ``index``."""
        self.verdicts[method][index] = outcome.force_closure
        self.values[VALUE_FIELDS[method]][index] = outcome.value
        self.reasons[method][index] = outcome.reason
        self.marginal[index] |= outcome.marginal

    def to_result(self, shared_fields: Dict[str, Any]) -> BatchResult:
        """Build the BatchResult; ``shared_fields``: its cone_edges and torque_origin."""
        primary = self.methods[0]
        quality = self.values[VALUE_FIELDS[primary]].copy()
        quality[~self.valid] = np.nan
        return BatchResult(
            method=primary, methods=self.methods,
            force_closure=self.verdicts[primary] & self.valid, quality=quality,
            marginal=self.marginal, valid=self.valid, object_radius=self.object_radius,
            eval_time_us=self.eval_time_us, n_contacts=self.n_contacts,
            dimension=self.dimension, friction=self.friction,
            verdicts=self.verdicts, reasons=self.reasons, errors=self.errors,
            **shared_fields, **self.values)
