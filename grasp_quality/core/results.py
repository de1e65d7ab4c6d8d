"""
Result types of the force-closure tests.

A failed or undecidable test is an outcome, not an exception: every method returns a
:class:`MethodOutcome`, and :func:`grasp_quality.evaluate` assembles them into a
:class:`GraspResult`.  :class:`BatchResult` holds the same data column-wise for many
grasps.
"""

from dataclasses import dataclass, field
from functools import cached_property
import math
from typing import Any, Dict, Iterator, List, Mapping, Optional, Tuple, Type, TypeVar, Union

import numpy as np

from .codes import describe

#: Every method, in the order ``--method all`` computes them.
METHODS: Tuple[str, ...] = ('p3', 'p4', 'exact', 'ray_shooting', 'epsilon')
#: Position of each method in METHODS order (also its number in the answer's ``method``).
METHOD_INDEX: Mapping[str, int] = {method: k for k, method in enumerate(METHODS)}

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
    """
    Raised by :func:`grasp_quality.evaluate` for invalid contacts or parameters.

    Parameters
    ----------
    reason : Code or str
        A grasp's defect as a :class:`~.codes.Code` (the message is its text), or the text
        of an argument that is wrong for every grasp of a call (code 0).
    detail : int
        The code's detail.

    Attributes
    ----------
    code, detail : int
        As a result carries them (0 for an argument's error).

    """

    def __init__(self, reason: Union[int, str], detail: int = 0) -> None:
        if isinstance(reason, str):
            self.code, self.detail = 0, 0
            super().__init__(reason)
        else:
            self.code, self.detail = int(reason), int(detail)
            super().__init__(describe(self.code, self.detail))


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
    code : int
        What decided (a :class:`~.codes.Code` of 100-199).
    detail : int
        The code's detail (a rank, a contact, N, ...).
    reason : str
        The code's text (:func:`~.codes.describe`).

    """

    force_closure: bool
    value: float
    marginal: bool
    code: int
    detail: int = 0

    @property
    def reason(self) -> str:
        """Return the decision as text."""
        return describe(self.code, self.detail, self.value)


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
    codes, details : dict of str to int
        What decided each method's verdict (a :class:`~.codes.Code`) and its detail.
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
    error_code, error_detail : int
        Why the input is invalid (a :class:`~.codes.Code` of 200-499) and its detail; 0
        for valid input.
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

    The texts ``reasons`` and ``error``, and ``code`` and ``detail`` (the primary decision,
    or why the input is invalid), are derived from these fields.

    """

    method: str
    force_closure: bool
    quality: float
    marginal: bool = False
    verdicts: Mapping[str, bool] = field(default_factory=dict)
    codes: Mapping[str, int] = field(default_factory=dict)
    details: Mapping[str, int] = field(default_factory=dict)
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
    error_code: int = 0
    error_detail: int = 0
    p_force_closure: Optional[float] = None
    p_force_closure_low: Optional[float] = None
    p_force_closure_high: Optional[float] = None
    expected_margin: Optional[float] = None
    min_friction: Optional[float] = None
    task_force: Optional[float] = None

    @property
    def valid(self) -> bool:
        """Tell whether the input was valid, i.e. ``error_code`` is 0."""
        return self.error_code == 0

    @property
    def code(self) -> int:
        """Return what decided the primary verdict, or why the input is invalid."""
        return self.codes.get(self.method, 0) if self.valid else self.error_code

    @property
    def detail(self) -> int:
        """Return the detail of :attr:`code`."""
        return self.details.get(self.method, 0) if self.valid else self.error_detail

    @property
    def error(self) -> Optional[str]:
        """Return why the input is invalid, as text; None for valid input."""
        if self.valid:
            return None
        return describe(self.error_code, self.error_detail, n_contacts=self.n_contacts,
                        cone_edges=self.cone_edges)

    @property
    def reasons(self) -> Dict[str, str]:
        """Return why each method decided as it did, as text."""
        return {method: describe(code, self.details.get(method, 0), self.value(method))
                for method, code in self.codes.items()}

    def value(self, method: str) -> Optional[float]:
        """Return the value computed by ``method``, or None if it was not computed."""
        return getattr(self, VALUE_FIELDS[method])

    @classmethod
    def invalid(cls, method: str, code: int, detail: int = 0, n_contacts: int = 0,
                dimension: int = 0, cone_edges: int = 0) -> 'GraspResult':
        """Build the result of a grasp whose input was rejected (``code``: why)."""
        return cls(method=method, force_closure=False, quality=math.nan,
                   error_code=int(code), error_detail=int(detail), n_contacts=n_contacts,
                   dimension=dimension, cone_edges=cone_edges)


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
    codes, details : dict of str to (B,) ndarray of int
        Each method's decision (:class:`~.codes.Code`) and its detail; 0 for an invalid
        grasp.
    error_code, error_detail : (B,) ndarray of int
        Why each invalid grasp is invalid; 0 for a valid one.
    cone_edges : int
    torque_origin : tuple of float
    p_force_closure, p_force_closure_low, p_force_closure_high : (B,) ndarray or None
    expected_margin, min_friction, task_force : (B,) ndarray or None
        The planner measures of :class:`GraspResult`, None when not asked for (NaN for
        invalid grasps).

    Each grasp's ``code`` and ``detail`` (the primary decision, or why it is invalid), and
    the texts ``reasons`` and ``errors``, are derived from these columns when first read.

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
    codes: Mapping[str, np.ndarray]
    details: Mapping[str, np.ndarray]
    error_code: np.ndarray
    error_detail: np.ndarray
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

    @property
    def code(self) -> np.ndarray:
        """Return (B,) codes: the primary method's decision, or why the grasp is invalid."""
        return np.where(self.valid, self.codes[self.method], self.error_code)

    @property
    def detail(self) -> np.ndarray:
        """Return (B,) details of :attr:`code`."""
        return np.where(self.valid, self.details[self.method], self.error_detail)

    @cached_property
    def reasons(self) -> Dict[str, List[str]]:
        """Return each method's decision as text, grasp by grasp ('' for invalid grasps)."""
        texts: Dict[tuple, str] = {}
        reasons = {}
        for method in self.methods:
            values = getattr(self, VALUE_FIELDS[method]).tolist()
            column = []
            for code, detail, value in zip(self.codes[method].tolist(),
                                           self.details[method].tolist(), values):
                key = (code, detail, value)
                text = texts.get(key)
                if text is None:
                    text = texts[key] = describe(code, detail, value)
                column.append(text)
            reasons[method] = column
        return reasons

    @cached_property
    def errors(self) -> List[Optional[str]]:
        """Return why each grasp is invalid, as text (None for a valid grasp)."""
        errors: List[Optional[str]] = [None] * len(self)
        for index in np.flatnonzero(~self.valid).tolist():
            errors[index] = describe(self.error_code[index], self.error_detail[index],
                                     n_contacts=self.n_contacts[index],
                                     cone_edges=self.cone_edges)
        return errors

    def __getitem__(self, index: int) -> GraspResult:
        if not -len(self) <= index < len(self):
            raise IndexError(f'grasp {index} out of range for {len(self)} grasps')
        index = index % len(self)
        if not self.valid[index]:
            return GraspResult.invalid(self.method, int(self.error_code[index]),
                                       int(self.error_detail[index]),
                                       int(self.n_contacts[index]),
                                       int(self.dimension[index]), self.cone_edges)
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
            codes={m: int(self.codes[m][index]) for m in self.methods},
            details={m: int(self.details[m][index]) for m in self.methods},
            n_contacts=int(self.n_contacts[index]), dimension=int(self.dimension[index]),
            friction=self.friction[index], cone_edges=self.cone_edges,
            torque_origin=tuple(origin), object_radius=float(self.object_radius[index]),
            eval_time_us=float(self.eval_time_us[index]), **values,
            **{name: None if getattr(self, name) is None else float(getattr(self, name)[index])
               for name in MEASURE_FIELDS})

    def __iter__(self) -> Iterator[GraspResult]:
        return (self[i] for i in range(len(self)))
