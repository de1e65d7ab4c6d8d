"""
Result types of the force-closure tests.

A failed or undecidable test is an outcome, not an exception: every method returns a
:class:`MethodOutcome`, and :func:`grasp_quality.evaluate` assembles them into a
:class:`GraspResult`.  :class:`BatchResult` holds the same data column-wise for many
grasps.
"""

from dataclasses import dataclass, field
import math
from typing import Any, Dict, Iterator, List, Mapping, Optional, Tuple, Type, TypeVar, Union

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


#: The planner measures: None unless the call asked for them.
MEASURE_FIELDS: Tuple[str, ...] = ('p_force_closure', 'p_force_closure_low',
                                   'p_force_closure_high', 'expected_margin', 'min_friction',
                                   'task_force')
#: Every measure field at None, for results built without the dataclass's __init__.
NO_MEASURES: Mapping[str, None] = dict.fromkeys(MEASURE_FIELDS)


class InvalidGraspError(ValueError):
    """Raised by :func:`grasp_quality.evaluate` for invalid contacts or parameters."""


Frozen = TypeVar('Frozen')


def construct(cls: Type[Frozen], values: Mapping[str, Any]) -> Frozen:
    """
    Build a frozen dataclass from a value for every field, without its generated __init__.

    That __init__ sets each field through ``object.__setattr__``, about 0.1 us a field: 3 us
    for a BatchResult, on the path of every one-grasp query.  Here the instance's __dict__ is
    filled in one call; the result equals ``cls(**values)`` (the tests compare the two).

    Parameters
    ----------
    cls : type
        A frozen dataclass without ``__post_init__``.
    values : mapping of str to object
        Every field's value.

    Returns
    -------
    cls

    Raises
    ------
    TypeError
        ``values`` does not name every field exactly once.

    """
    if len(values) != len(cls.__dataclass_fields__):
        raise TypeError(f'{cls.__name__} needs a value for each of its fields '
                        f'{sorted(cls.__dataclass_fields__)}, got {sorted(values)}')
    instance = object.__new__(cls)
    instance.__dict__.update(values)
    return instance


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
    p_force_closure, p_force_closure_low, p_force_closure_high : float or None
        Under an ``uncertainty``: the fraction of perturbed samples the primary method calls
        force closure, and its Wilson 95 % interval (see :mod:`.robustness`).
    expected_margin : float or None
        Under an ``uncertainty``: the mean of the exact test's N t* over the samples (0 for a
        sample that is not force closure).
    min_friction : float or None
        With ``min_friction=True``: the least common friction coefficient at which the grasp
        is force closure (0: without friction; inf: not at 10), see :mod:`.min_friction`.
    task_force : float or None
        With a ``task_wrench``: the least total normal force balancing it (inf: none does),
        see :mod:`.task_force`.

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
    p_force_closure: Optional[float] = None
    p_force_closure_low: Optional[float] = None
    p_force_closure_high: Optional[float] = None
    expected_margin: Optional[float] = None
    min_friction: Optional[float] = None
    task_force: Optional[float] = None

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


@dataclass(frozen=True)
class BatchResult:
    """
    Results of many grasps, column-wise; ``batch[i]`` is grasp i's :class:`GraspResult`.

    Float columns hold NaN where a value was not computed or the grasp was invalid.

    Attributes
    ----------
    method : str
        The primary method.
    methods : tuple of str
        Every method computed.
    force_closure, marginal, valid : (B,) ndarray of bool
    quality, q_p3, q_p4, margin, z_star, epsilon : (B,) ndarray of float
    object_radius, eval_time_us : (B,) ndarray of float
        Torque scale used, and evaluation time (per grasp; amortised over a slice on the
        batched engine).
    n_contacts, dimension : (B,) ndarray of int
    friction : list of (float or tuple of float), length B
    verdicts : dict of str to (B,) ndarray of bool
    reasons : dict of str to list of str
    errors : list of (str or None), length B
    cone_edges : int
    torque_origin : tuple of float
    p_force_closure, p_force_closure_low, p_force_closure_high : (B,) ndarray or None
    expected_margin, min_friction, task_force : (B,) ndarray or None
        The planner measures of :class:`GraspResult`, None when not asked for (NaN for
        invalid grasps).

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
    n_contacts: np.ndarray
    dimension: np.ndarray
    friction: List[Union[float, Tuple[float, ...]]]
    verdicts: Mapping[str, np.ndarray]
    reasons: Mapping[str, List[str]]
    errors: List[Optional[str]]
    cone_edges: int = 0
    torque_origin: Tuple[float, ...] = ()
    p_force_closure: Optional[np.ndarray] = None
    p_force_closure_low: Optional[np.ndarray] = None
    p_force_closure_high: Optional[np.ndarray] = None
    expected_margin: Optional[np.ndarray] = None
    min_friction: Optional[np.ndarray] = None
    task_force: Optional[np.ndarray] = None

    def __len__(self) -> int:
        return int(self.force_closure.shape[0])

    def __getitem__(self, index: int) -> GraspResult:
        if not -len(self) <= index < len(self):
            raise IndexError(f'grasp {index} out of range for {len(self)} grasps')
        index = index % len(self)
        if not self.valid[index]:
            return GraspResult.invalid(self.method, self.errors[index],
                                       int(self.n_contacts[index]),
                                       int(self.dimension[index]))
        values: Dict[str, Optional[float]] = {}
        for method in METHODS:
            column = VALUE_FIELDS[method]
            values[column] = (float(getattr(self, column)[index]) if method in self.methods
                              else None)
        origin = self.torque_origin or (0.0,) * int(self.dimension[index])
        return GraspResult(
            method=self.method, force_closure=bool(self.force_closure[index]),
            quality=float(self.quality[index]), marginal=bool(self.marginal[index]),
            verdicts={m: bool(self.verdicts[m][index]) for m in self.methods},
            reasons={m: self.reasons[m][index] for m in self.methods},
            n_contacts=int(self.n_contacts[index]), dimension=int(self.dimension[index]),
            friction=self.friction[index], cone_edges=self.cone_edges,
            torque_origin=tuple(origin), object_radius=float(self.object_radius[index]),
            eval_time_us=float(self.eval_time_us[index]), **values,
            **{name: None if getattr(self, name) is None else float(getattr(self, name)[index])
               for name in MEASURE_FIELDS})

    def __iter__(self) -> Iterator[GraspResult]:
        return (self[i] for i in range(len(self)))
