"""
The planner measures an evaluator adds to its nominal results.

:class:`PlannerMeasures` holds what a call asked for - an :class:`~.uncertainty.Uncertainty`
(``p_force_closure``, its Wilson interval, ``expected_margin``), ``min_friction`` and a
``task_wrench`` (``task_force``) - and fills the matching fields of a
:class:`~.results.GraspResult` or :class:`~.results.BatchResult` for the valid grasps, by
:mod:`.robustness`, :mod:`.min_friction` and :mod:`.task_force`, on the evaluator's engine.
Fields not asked for stay None, so nominal results are unchanged.
"""

import dataclasses
from typing import Any, Dict, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .contacts import InvalidGraspError
from .groups import batch_to_groups
from .min_friction import min_friction
from .results import BatchResult, GraspResult, MEASURE_FIELDS, NO_MEASURES
from .robustness import robustness
from .task_force import task_force
from .uncertainty import Uncertainty


_NOTHING_MEASURED = NO_MEASURES.items()


class PlannerMeasures:
    """
    The measures requested of an evaluator, checked once.

    Parameters
    ----------
    uncertainty : Uncertainty or None
        Perturbed samples per grasp: p_force_closure, its interval and expected_margin.
    min_friction : bool
        Whether to compute min_friction.
    task_wrench : (6,) or (3,) array_like or None
        The wrench whose task_force to compute.
    method : str
        The primary method (its verdicts are counted).
    cone_edges, normal_direction, torque_origin, object_radius, engine
        The evaluator's.

    Raises
    ------
    InvalidGraspError
        For an ``uncertainty`` that is no Uncertainty, a ``min_friction`` that is no bool,
        or a task wrench that is not 6 (spatial) or 3 (planar) finite numbers.

    """

    def __init__(self, uncertainty: Optional[Uncertainty], min_friction: bool,
                 task_wrench: Optional[ArrayLike], method: str, cone_edges,
                 normal_direction: str, torque_origin, object_radius, engine: str) -> None:
        if uncertainty is not None and not isinstance(uncertainty, Uncertainty):
            raise InvalidGraspError(
                f'uncertainty must be an Uncertainty or None, got {uncertainty!r}')
        if not isinstance(min_friction, (bool, np.bool_)):
            raise InvalidGraspError(f'min_friction must be True or False, got {min_friction!r}')
        wrench = None
        if task_wrench is not None:
            try:
                wrench = np.array(task_wrench, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError) as error:
                raise InvalidGraspError(f'task_wrench must be numbers: {error}') from None
            if wrench.size not in (3, 6) or not np.isfinite(wrench).all():
                raise InvalidGraspError(
                    'task_wrench must be 6 finite numbers [fx, fy, fz, tx, ty, tz] (spatial) '
                    f'or 3 [fx, fy, tz] (planar), got {np.asarray(task_wrench).tolist()}')
        self.uncertainty = uncertainty
        self.min_friction = bool(min_friction)
        self.task_wrench = wrench
        self._common = {'cone_edges': cone_edges, 'normal_direction': normal_direction,
                        'torque_origin': torque_origin}
        self._method = method
        self._object_radius = object_radius
        self._engine = engine

    @property
    def requested(self) -> bool:
        """Tell whether any measure was asked for."""
        return (self.uncertainty is not None or self.min_friction
                or self.task_wrench is not None)

    def _group(self, points, normals, friction) -> Dict[str, np.ndarray]:
        """Return the requested measures of a group of valid grasps of one shape."""
        fields: Dict[str, np.ndarray] = {}
        if self.uncertainty is not None:
            robust = robustness(points, normals, friction, self.uncertainty, self._method,
                                object_radius=self._object_radius, engine=self._engine,
                                **self._common)
            for name in ('p_force_closure', 'p_force_closure_low', 'p_force_closure_high',
                         'expected_margin'):
                fields[name] = getattr(robust, name)
        if self.min_friction:
            fields['min_friction'] = min_friction(points, normals,
                                                  object_radius=self._object_radius,
                                                  engine=self._engine, **self._common)
        if self.task_wrench is not None:
            fields['task_force'] = task_force(points, normals, friction, self.task_wrench,
                                              engine=self._engine, **self._common)
        return fields

    def _names(self):
        names = []
        if self.uncertainty is not None:
            names += ['p_force_closure', 'p_force_closure_low', 'p_force_closure_high',
                      'expected_margin']
        if self.min_friction:
            names.append('min_friction')
        if self.task_wrench is not None:
            names.append('task_force')
        return names

    def add_to_batch(self, result: BatchResult, points, normals, friction) -> BatchResult:
        """
        Return ``result`` with the requested measure columns (NaN for invalid grasps).

        Parameters
        ----------
        result : BatchResult
            The nominal result of the batch.
        points, normals, friction
            The batch as the evaluator was given it.

        Returns
        -------
        BatchResult

        """
        if not self.requested:
            return result
        count = len(result)
        columns = {name: np.full(count, np.nan) for name in self._names()}
        groups, irregular = batch_to_groups(points, normals, friction, count)
        for index in irregular:       # grasps of their own shape: a group of one each
            if result.valid[index]:
                groups.append((np.array([index]), np.asarray(points[index], float)[None],
                               np.asarray(normals[index], float)[None],
                               np.broadcast_to(np.asarray(friction[index], float),
                                               np.shape(points[index])[:1])[None]))
        for indices, group_points, group_normals, group_friction in groups:
            keep = result.valid[indices]
            if not keep.any():
                continue
            fields = self._group(group_points[keep], group_normals[keep],
                                 np.ascontiguousarray(group_friction[keep]))
            for name, values in fields.items():
                columns[name][indices[keep]] = values
        return dataclasses.replace(result, **columns)

    def add_to_one(self, result: GraspResult, points, normals, friction) -> GraspResult:
        """
        Return ``result`` with the requested measures, for a valid grasp.

        Parameters
        ----------
        result : GraspResult
            The nominal result of the grasp.
        points, normals, friction
            The grasp as the evaluator was given it.

        Returns
        -------
        GraspResult

        """
        if not self.requested or not result.valid:
            return result
        points = np.asarray(points, dtype=np.float64)
        friction = np.broadcast_to(np.asarray(friction, dtype=np.float64), points.shape[:1])
        fields = self._group(points[None], np.asarray(normals, dtype=np.float64)[None],
                             np.ascontiguousarray(friction[None]))
        values: Dict[str, Any] = {name: float(value[0]) for name, value in fields.items()}
        return dataclasses.replace(result, **values)


def stack_measures(batch: BatchResult, results: Sequence[GraspResult]) -> BatchResult:
    """
    Return ``batch`` with the measure columns of the results it was stacked from.

    Parameters
    ----------
    batch : BatchResult
        The nominal columns of ``results``.
    results : sequence of GraspResult
        The results, some of which may carry planner measures.

    Returns
    -------
    BatchResult
        A column for each measure some result carries (NaN where one does not).

    """
    # One C-level comparison per result when nothing was measured: stack() is on the path of
    # a batch of one, where this takes 1.0 us instead of 3.6 (17 % of single_p3_median_us).
    if all(_NOTHING_MEASURED <= result.__dict__.items() for result in results):
        return batch
    columns = {}
    for name in MEASURE_FIELDS:
        values = [getattr(result, name) for result in results]
        if any(value is not None for value in values):
            columns[name] = np.array([np.nan if v is None else v for v in values], dtype=float)
    return dataclasses.replace(batch, **columns) if columns else batch
