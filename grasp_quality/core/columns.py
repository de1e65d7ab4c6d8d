"""The output columns of a batch, filled group by group and grasp by grasp."""

from typing import Any, Dict, List, Tuple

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
        self.codes = {m: np.zeros(count, dtype=np.int32) for m in methods}
        self.details = {m: np.zeros(count, dtype=np.int64) for m in methods}
        self.marginal = np.zeros(count, dtype=bool)
        self.valid = np.zeros(count, dtype=bool)
        self.object_radius = nan.copy()
        self.eval_time_us = np.zeros(count)
        self.n_contacts = np.zeros(count, dtype=np.int64)
        self.dimension = np.zeros(count, dtype=np.int64)
        # Each grasp's friction: its coefficient when all contacts share one (NaN if
        # invalid), else a tuple; kept as an array and a dict until the list is built.
        self.common_friction = np.full(count, np.nan)
        self.friction_tuples: Dict[int, tuple] = {}
        self.error_code = np.zeros(count, dtype=np.int32)
        self.error_detail = np.zeros(count, dtype=np.int64)

    def put_result(self, index: int, result: GraspResult) -> None:
        """Store a one-grasp result (valid or not) at ``index``."""
        self.n_contacts[index] = result.n_contacts
        self.dimension[index] = result.dimension
        self.eval_time_us[index] = result.eval_time_us
        if not result.valid:
            self.error_code[index] = result.error_code
            self.error_detail[index] = result.error_detail
            return
        self.valid[index] = True
        self.marginal[index] = result.marginal
        self.object_radius[index] = result.object_radius
        self.put_friction(index, result.friction)
        for method in self.methods:
            self.verdicts[method][index] = result.verdicts[method]
            self.values[VALUE_FIELDS[method]][index] = result.value(method)
            self.codes[method][index] = result.codes[method]
            self.details[method][index] = result.details[method]

    def put_friction(self, index: int, friction) -> None:
        """Store grasp ``index``'s friction: one coefficient, or a tuple per contact."""
        if isinstance(friction, tuple):
            self.friction_tuples[index] = friction
        else:
            self.common_friction[index] = friction

    def friction_list(self) -> List:
        """Return each grasp's friction, as BatchResult.friction holds it."""
        friction = self.common_friction.tolist()
        for index, value in self.friction_tuples.items():
            friction[index] = value
        return friction

    def put_outcome(self, index: int, method: str, outcome: MethodOutcome) -> None:
        """Store one method's reference outcome for grasp ``index``."""
        self.verdicts[method][index] = outcome.force_closure
        self.values[VALUE_FIELDS[method]][index] = outcome.value
        self.codes[method][index] = outcome.code
        self.details[method][index] = outcome.detail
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
            dimension=self.dimension, friction=self.friction_list(),
            verdicts=self.verdicts, codes=self.codes, details=self.details,
            error_code=self.error_code, error_detail=self.error_detail,
            **shared_fields, **self.values)
