"""
Result types of the force-closure tests.

A failed or undecidable test is an outcome, not an exception: every method returns a
:class:`MethodOutcome`, and :func:`grasp_quality.evaluate` assembles them into a
:class:`GraspResult`.  :class:`BatchResult` holds the same data column-wise for many
grasps.
"""

from dataclasses import dataclass, field
import math
from typing import Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

#: Every method, in the order ``--method all`` computes them.
METHODS: Tuple[str, ...] = ('p3', 'p4', 'exact', 'ray_shooting', 'epsilon')

#: The result attribute that holds each method's own value.
VALUE_FIELDS: Mapping[str, str] = {
    'p3': 'q_p3',
    'p4': 'q_p4',
    'exact': 'margin',
    'ray_shooting': 'z_star',
    'epsilon': 'epsilon',
}


class InvalidGraspError(ValueError):
    """Raised by :func:`grasp_quality.evaluate` for invalid contacts or parameters."""


@dataclass(frozen=True)
class MethodOutcome:
    """
    What one force-closure test decided, and why.

    Attributes
    ----------
    force_closure : bool
        The verdict; marginal grasps are reported as not force closure.
    value : float
        The method's own value: Q_P3 / Q_P4 (``math.inf`` when not force closure),
        t* (exact; ``-math.inf`` when its LP is infeasible), z* (ray shooting;
        ``math.inf`` when unbounded), epsilon (0.0 when not force closure).
    marginal : bool
        The decisive quantity lay within :data:`~grasp_quality.core.tolerances.MARGIN_TOL`
        of the force-closure boundary.
    reason : str
        A short human explanation of the decision.

    """

    force_closure: bool
    value: float
    marginal: bool
    reason: str


@dataclass(frozen=True)
class GraspResult:
    """
    Force-closure verdict and qualities of one grasp.

    Attributes
    ----------
    method : str
        The primary method, whose verdict and value are ``force_closure`` and ``quality``.
    force_closure : bool
        The primary method's verdict (False for invalid input).
    quality : float
        The primary method's value (see :class:`MethodOutcome`); NaN for invalid input.
    marginal : bool
        True when any computed method decided within tolerance of the boundary.
    verdicts : dict of str to bool
        The verdict of every method computed.
    reasons : dict of str to str
        Why each method decided as it did.
    q_p3, q_p4, margin, z_star, epsilon : float or None
        Each method's value, None when that method was not computed.
    n_contacts : int
        Number of contacts.
    dimension : int
        2 (planar) or 3 (spatial).
    friction : float or tuple of float
        Friction coefficient, one value or one per contact.
    cone_edges : int
        Edges of each linearised friction cone (spatial; planar cones have 2).
    torque_origin : tuple of float
        Point about which torques are taken, object frame.
    object_radius : float
        Torque scale r actually used.
    eval_time_us : float
        Wall time of the evaluation, in microseconds.
    error : str or None
        For invalid input, what was wrong; None otherwise.

    """

    method: str
    force_closure: bool
    quality: float
    marginal: bool = False
    verdicts: Mapping[str, bool] = field(default_factory=dict)
    reasons: Mapping[str, str] = field(default_factory=dict)
    q_p3: Optional[float] = None
    q_p4: Optional[float] = None
    margin: Optional[float] = None
    z_star: Optional[float] = None
    epsilon: Optional[float] = None
    n_contacts: int = 0
    dimension: int = 0
    friction: Union[float, Tuple[float, ...]] = math.nan
    cone_edges: int = 0
    torque_origin: Tuple[float, ...] = ()
    object_radius: float = math.nan
    eval_time_us: float = 0.0
    error: Optional[str] = None

    @property
    def valid(self) -> bool:
        """Tell whether the input was valid, i.e. ``error`` is None."""
        return self.error is None

    def value(self, method: str) -> Optional[float]:
        """Return the value computed by ``method``, or None if it was not computed."""
        return getattr(self, VALUE_FIELDS[method])

    @classmethod
    def invalid(cls, method: str, error: str, n_contacts: int = 0,
                dimension: int = 0) -> 'GraspResult':
        """Build the result of a grasp whose input was rejected."""
        return cls(method=method, force_closure=False, quality=math.nan, error=error,
                   n_contacts=n_contacts, dimension=dimension)


_FLOAT_COLUMNS = ('quality', 'q_p3', 'q_p4', 'margin', 'z_star', 'epsilon', 'object_radius',
                  'eval_time_us')


@dataclass(frozen=True)
class BatchResult:
    """
    Results of many grasps, column-wise.

    Float columns hold NaN where a value was not computed or the grasp was invalid.

    Attributes
    ----------
    method : str
        The primary method.
    methods : tuple of str
        Every method computed.
    force_closure : (B,) ndarray of bool
    quality : (B,) ndarray of float
    marginal : (B,) ndarray of bool
    valid : (B,) ndarray of bool
    q_p3, q_p4, margin, z_star, epsilon : (B,) ndarray of float
    verdicts : dict of str to (B,) ndarray of bool
    errors : list of (str or None), length B

    """

    method: str
    methods: Tuple[str, ...]
    force_closure: np.ndarray
    quality: np.ndarray
    marginal: np.ndarray
    valid: np.ndarray
    q_p3: np.ndarray
    q_p4: np.ndarray
    margin: np.ndarray
    z_star: np.ndarray
    epsilon: np.ndarray
    object_radius: np.ndarray
    eval_time_us: np.ndarray
    verdicts: Mapping[str, np.ndarray]
    errors: List[Optional[str]]
    results: Sequence[GraspResult] = field(repr=False)

    @classmethod
    def from_results(cls, method: str, methods: Sequence[str],
                     results: Sequence[GraspResult]) -> 'BatchResult':
        """Assemble the columns from per-grasp results."""
        def column(name: str) -> np.ndarray:
            values = (getattr(r, name) for r in results)
            return np.fromiter((math.nan if v is None else v for v in values),
                               dtype=np.float64, count=len(results))

        columns: Dict[str, np.ndarray] = {name: column(name) for name in _FLOAT_COLUMNS}
        verdicts = {
            m: np.fromiter((bool(r.verdicts.get(m, False)) for r in results),
                           dtype=bool, count=len(results))
            for m in methods}
        return cls(
            method=method, methods=tuple(methods),
            force_closure=np.fromiter((r.force_closure for r in results), dtype=bool,
                                      count=len(results)),
            marginal=np.fromiter((r.marginal for r in results), dtype=bool,
                                 count=len(results)),
            valid=np.fromiter((r.valid for r in results), dtype=bool, count=len(results)),
            verdicts=verdicts, errors=[r.error for r in results], results=tuple(results),
            **columns)

    def __len__(self) -> int:
        return len(self.results)

    def __getitem__(self, index: int) -> GraspResult:
        return self.results[index]

    def __iter__(self) -> Iterator[GraspResult]:
        return iter(self.results)
