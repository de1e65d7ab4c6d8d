"""
:class:`BatchEvaluator`: evaluate_batch's arguments checked once, for a loop of calls.

It holds the two engines' dispatch:

* ``engine='fast'`` (default): grasps are grouped by shape, validated and turned into
  wrenches by the compiled kernels (:mod:`.groups`, :mod:`.batched`), in slices of
  ``slice_size`` grasps so memory stays bounded; a single grasp takes :mod:`.one_grasp`.
  Grasps the kernels leave undecided (near a boundary, Prop. 5's m_ball case, mixed
  frictional and frictionless contacts, an epsilon the compiled search cannot certify) go
  through the reference functions.
* ``engine='reference'``: one :func:`~.contacts.make_grasp` and one
  ``scipy.optimize.linprog`` call per LP, per grasp (:mod:`.reference`): the
  straightforward implementation the tests compare the fast engine against.
"""

from typing import Callable, Optional, Sequence, Union

from numpy.typing import ArrayLike

from .codes import Code
from .columns import BatchColumns
from .contacts import InvalidGraspError, NORMAL_DIRECTIONS
from .defaults import (DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD,
                       DEFAULT_NORMAL_DIRECTION)
from .groups import batch_to_groups, evaluate_group, per_grasp
from .measures import PlannerMeasures, stack_measures
from .methods import MethodSpec, resolve_methods
from .one_grasp import evaluate_one_grasp
from .results import BatchResult, GraspResult
from .shared_arguments import SharedArguments
from .uncertainty import Uncertainty

ENGINES = ('fast', 'reference')
#: Grasps per kernel call at most (``slice_size``): bounds the engine's memory.
DEFAULT_SLICE = 2048
ProgressCallback = Callable[[int, int], None]


class BatchEvaluator:
    """
    :func:`~.evaluate.evaluate_batch` with its batch-wide arguments checked once.

    A planner (or the node) that evaluates grasp after grasp with the same parameters keeps
    one evaluator: each call then pays only for its grasps.  ``BatchEvaluator(**kw)(points,
    normals, friction)`` equals ``evaluate_batch(points, normals, friction, **kw)``.

    Parameters
    ----------
    cone_edges, method, normal_direction, torque_origin, object_radius, engine, slice_size
        As for :func:`~.evaluate.evaluate_batch`.
    uncertainty, min_friction, task_wrench
        The planner measures, as for :func:`~.evaluate.evaluate_batch`.

    Raises
    ------
    ValueError
        For an unknown method, normal direction or engine (an :class:`InvalidGraspError`
        for the normal direction, as :func:`~.evaluate.evaluate_batch` raises it, and for
        invalid planner measure arguments).

    """

    def __init__(self, cone_edges: int = DEFAULT_CONE_EDGES, method: MethodSpec = DEFAULT_METHOD,
                 normal_direction: str = DEFAULT_NORMAL_DIRECTION,
                 torque_origin: Optional[ArrayLike] = None,
                 object_radius: Optional[float] = None, engine: str = 'fast',
                 slice_size: int = DEFAULT_SLICE, *, uncertainty: Optional[Uncertainty] = None,
                 min_friction: bool = False, task_wrench: Optional[ArrayLike] = None) -> None:
        methods = resolve_methods(method)
        if normal_direction not in NORMAL_DIRECTIONS:
            raise InvalidGraspError(Code.NORMAL_DIRECTION_INVALID)
        if engine not in ENGINES:
            raise ValueError(f"engine must be 'fast' or 'reference', got {engine!r}")
        self.methods = methods
        self.engine = engine
        self.slice_size = max(1, int(slice_size))
        self._arguments = SharedArguments(cone_edges, normal_direction, torque_origin,
                                          object_radius, methods)
        self._one_grasp = engine == 'fast'
        self._measures = PlannerMeasures(uncertainty, min_friction, task_wrench, methods[0],
                                         cone_edges, normal_direction, torque_origin,
                                         object_radius, engine)

    def evaluate_one(self, points: ArrayLike, normals: ArrayLike,
                     friction: ArrayLike = DEFAULT_FRICTION) -> GraspResult:
        """
        Evaluate one grasp: ``self([points], [normals], [friction])[0]``, built directly.

        Parameters
        ----------
        points : (n, d) array_like
            Contact points.
        normals : (n, d) array_like
            Surface normals.
        friction : float or (n,) array_like
            One coefficient, or one per contact.

        Returns
        -------
        GraspResult
            Invalid input gives a result with ``error`` set, as in a batch.

        """
        if self._one_grasp:
            result = evaluate_one_grasp(points, normals, friction, self._arguments)
            if result is not None:
                return self._measures.add_to_one(result, points, normals, friction)
        result = self._evaluate([points], [normals], [friction], None)[0]
        return self._measures.add_to_one(result, points, normals, friction)

    def stack(self, results: Sequence[GraspResult]) -> BatchResult:
        """
        Gather results of this evaluator's methods into the BatchResult a call would give.

        Parameters
        ----------
        results : sequence of GraspResult
            B results, e.g. of :meth:`evaluate_one`.

        Returns
        -------
        BatchResult
            Equal, timing aside, to calling the evaluator on the B grasps.

        """
        columns = BatchColumns(len(results), self.methods)
        for index, result in enumerate(results):
            columns.put_result(index, result)
        return stack_measures(columns.to_result(self._arguments.result_fields), results)

    def __call__(self, points: Union[ArrayLike, Sequence[ArrayLike]],
                 normals: Union[ArrayLike, Sequence[ArrayLike]],
                 friction: Union[ArrayLike, Sequence[ArrayLike]] = DEFAULT_FRICTION,
                 progress: Optional[ProgressCallback] = None) -> BatchResult:
        """
        Evaluate many grasps, as :func:`~.evaluate.evaluate_batch` (same arguments and result).

        Parameters
        ----------
        points : (B, n, d) array_like or sequence of (n_b, d) array_like
            Contact points of each grasp.
        normals : like ``points``
            Surface normals of each grasp.
        friction : float, (B,) array_like, (B, n) array_like or sequence
            One coefficient for all, one per grasp, or one per contact of each grasp.
        progress : callable(done, total), optional
            Called after each slice with the number of grasps evaluated so far.

        Returns
        -------
        BatchResult

        """
        count = len(points)
        if len(normals) != count:
            raise ValueError(f'normals has {len(normals)} entries for {count} grasps')
        if count == 1 and self._one_grasp:     # a batch of one is its grasp's result
            friction_0 = friction if isinstance(friction, float) else per_grasp(
                friction, 1, 'friction')[0]
            result = evaluate_one_grasp(points[0], normals[0], friction_0, self._arguments)
            if result is not None:
                if progress is not None:
                    progress(1, 1)
                return self._measures.add_to_batch(self.stack([result]), points, normals,
                                                   friction)
        return self._measures.add_to_batch(self._evaluate(points, normals, friction, progress),
                                           points, normals, friction)

    def _evaluate(self, points, normals, friction,
                  progress: Optional[ProgressCallback]) -> BatchResult:
        """Evaluate a batch on the general path of the evaluator's engine."""
        count = len(points)
        arguments = self._arguments
        columns = BatchColumns(count, self.methods)
        done = [0]

        def report(amount: int) -> None:
            done[0] += amount
            if progress is not None and amount:
                progress(done[0], count)

        if self.engine == 'reference':
            friction_list = per_grasp(friction, count, 'friction')
            for index in range(count):
                columns.put_result(index, arguments.reference(points[index], normals[index],
                                                              friction_list[index]))
                if (index + 1) % 256 == 0 or index + 1 == count:
                    report((index + 1) - done[0])
            return columns.to_result(arguments.result_fields)
        groups, irregular = batch_to_groups(points, normals, friction, count)
        friction_list = None
        for index in irregular:
            if friction_list is None:
                friction_list = per_grasp(friction, count, 'friction')
            columns.put_result(index, arguments.reference(points[index], normals[index],
                                                          friction_list[index]))
        report(len(irregular))
        for indices, group_points, group_normals, group_friction in groups:
            evaluate_group(columns, indices, group_points, group_normals, group_friction,
                           arguments, self.slice_size, report)
        return columns.to_result(arguments.result_fields)
