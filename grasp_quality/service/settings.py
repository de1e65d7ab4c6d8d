"""
The settings a query is evaluated with: the node's parameters that change its answers.

What :mod:`grasp_quality.service.evaluation` evaluates with, the node publishes on
``~/parameters`` (and records) and :mod:`grasp_quality.replay` evaluates again with.
"""

from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any, Dict, Mapping, Tuple

from .limits import LIMIT_NAMES, limits_from_record, MeasureWork, QueryLimits
from ..core import BatchEvaluator, Uncertainty

__all__ = ['EvaluationSettings', 'MEASURE_SETTINGS']


def _floats(values: Any) -> Tuple[float, ...]:
    return tuple(float(v) for v in values)


#: The planner measure fields of :class:`EvaluationSettings` (the node's parameter names)
#: and how a record's value is read.
MEASURE_SETTINGS = {'uncertainty_samples': int, 'position_sigma': float,
                    'normal_sigma_deg': float, 'friction_sigma': float,
                    'uncertainty_seed': int, 'compute_min_friction': bool,
                    'task_wrench': _floats}


@dataclass(frozen=True)
class EvaluationSettings:
    """
    The parameters a query is evaluated with; equal settings give equal results.

    Attributes
    ----------
    friction, cone_edges, methods, normal_direction, torque_origin, object_radius
        The evaluation's parameters: friction for contacts whose cloud carries none, edges
        per cone, methods (primary first), 'outward' or 'inward', the torque reference
        point (3 floats) and scale (0: automatic).
    limits : QueryLimits
        What one query may cost.
    uncertainty_samples, position_sigma, normal_sigma_deg, friction_sigma, uncertainty_seed
        The robustness measure (:class:`grasp_quality.Uncertainty`; 0 samples: off).
    compute_min_friction : bool
        Whether ``min_friction`` is computed.
    task_wrench : tuple of float
        The task wrench of ``task_force`` (6 values); empty = off.

    """

    friction: float
    cone_edges: int
    methods: Tuple[str, ...]
    normal_direction: str
    torque_origin: Tuple[float, float, float]
    object_radius: float
    limits: QueryLimits = QueryLimits()
    uncertainty_samples: int = 0
    position_sigma: float = 0.0
    normal_sigma_deg: float = 0.0
    friction_sigma: float = 0.0
    uncertainty_seed: int = 0
    compute_min_friction: bool = False
    task_wrench: Tuple[float, ...] = ()

    @cached_property
    def evaluator(self) -> BatchEvaluator:
        """Return the core evaluator of these settings (built once, then reused)."""
        uncertainty = None
        if self.uncertainty_samples > 0:
            uncertainty = Uncertainty(
                samples=self.uncertainty_samples, position_sigma=self.position_sigma,
                normal_sigma_deg=self.normal_sigma_deg, friction_sigma=self.friction_sigma,
                seed=self.uncertainty_seed)
        return BatchEvaluator(cone_edges=self.cone_edges, method=self.methods,
                              normal_direction=self.normal_direction,
                              torque_origin=self.torque_origin,
                              object_radius=self.object_radius or None,
                              uncertainty=uncertainty, min_friction=self.compute_min_friction,
                              task_wrench=self.task_wrench or None)

    @cached_property
    def measure_work(self) -> MeasureWork:
        """Return the planner measures as the limits' work estimate counts them."""
        return MeasureWork(self.uncertainty_samples, self.compute_min_friction,
                           bool(self.task_wrench))

    def as_dict(self) -> dict:
        """Return the settings as the service answers them (``evaluate --json``'s names)."""
        record = self.to_record()
        return {'friction': record['friction'], 'cone_edges': record['cone_edges'],
                'methods': record['methods'], 'normals': record['normal_direction'],
                'torque_origin': record['torque_origin'],
                'object_radius': record['object_radius']}

    def to_record(self) -> Dict[str, Any]:
        """
        Return every field as JSON-ready data, as recorded on ``~/parameters``.

        The limits and the planner measures under the node's parameter names; the inverse
        of :meth:`from_record`.
        """
        return {'friction': self.friction, 'cone_edges': self.cone_edges,
                'methods': list(self.methods), 'normal_direction': self.normal_direction,
                'torque_origin': list(self.torque_origin),
                'object_radius': self.object_radius,
                **{LIMIT_NAMES[f.name]: getattr(self.limits, f.name)
                   for f in fields(QueryLimits)},
                **{name: list(getattr(self, name)) if name == 'task_wrench'
                   else getattr(self, name) for name in MEASURE_SETTINGS}}

    @classmethod
    def from_record(cls, data: Mapping[str, Any]) -> 'EvaluationSettings':
        """
        Rebuild settings from :meth:`to_record` data (e.g. read back from a bag).

        A missing limit (a bag recorded before it existed) takes its default, a missing
        planner measure is off; KeyError, TypeError or ValueError when a key is missing or a
        value has the wrong form.
        """
        origin = tuple(float(v) for v in data['torque_origin'])
        if len(origin) != 3:
            raise ValueError(f'torque_origin needs 3 numbers, got {len(origin)}')
        measures = {name: kind(data[name]) for name, kind in MEASURE_SETTINGS.items()
                    if name in data}
        if 'task_wrench' in measures and len(measures['task_wrench']) not in (0, 6):
            raise ValueError(f"task_wrench needs 0 or 6 numbers, got {data['task_wrench']!r}")
        return cls(friction=float(data['friction']), cone_edges=int(data['cone_edges']),
                   methods=tuple(str(m) for m in data['methods']),
                   normal_direction=str(data['normal_direction']), torque_origin=origin,
                   object_radius=float(data['object_radius']), limits=limits_from_record(data),
                   **measures)
