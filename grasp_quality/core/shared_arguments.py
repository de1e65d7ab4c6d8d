"""
The arguments every grasp of a call shares, checked once: :class:`SharedArguments`.

Cone edges, normal direction, torque origin, torque scale and methods are checked when the
evaluator is made (or, per dimension, on first use) instead of once per grasp.
"""

from typing import Any, Dict, Optional, Tuple

import numpy as np

from .contacts import (Grasp, InvalidGraspError, inward_sign, make_grasp,
                       validate_cone_edges, validate_shared_arguments)
from .reference import evaluate_grasp
from .results import GraspResult


def arguments_to_fields(cone_edges, torque_origin) -> Dict[str, Any]:
    """
    Return the ``cone_edges`` and ``torque_origin`` fields of a BatchResult, as given.

    Values that are no number of edges or no point read as 0 and (): every grasp is then
    invalid, and its error says what is wrong with them.
    """
    try:
        edges = validate_cone_edges(cone_edges)
    except InvalidGraspError:
        edges = 0
    try:
        origin = () if torque_origin is None else tuple(
            float(c) for c in np.asarray(torque_origin, dtype=np.float64).reshape(-1))
    except (TypeError, ValueError):
        origin = ()
    return {'cone_edges': edges, 'torque_origin': origin}


class SharedArguments:
    """
    The batch-wide arguments, and the reference evaluation of one grasp with them.

    Parameters
    ----------
    cone_edges, normal_direction, torque_origin, object_radius
        As for :func:`~.evaluate.evaluate_batch` (the normal direction already checked).
    methods : tuple of str
        Resolved method names, primary first.

    """

    def __init__(self, cone_edges, normal_direction: str, torque_origin, object_radius,
                 methods: Tuple[str, ...]) -> None:
        self.cone_edges = cone_edges
        self.normal_direction = normal_direction
        self.torque_origin = torque_origin
        self.object_radius = object_radius
        self.methods = methods
        self.sign = inward_sign(normal_direction)
        self.result_fields = arguments_to_fields(cone_edges, torque_origin)
        self._validated: Dict[int, Optional[tuple]] = {}

    def grasp(self, points, normals, friction) -> Grasp:
        """Validate one grasp with these arguments (:func:`~.contacts.make_grasp`)."""
        return make_grasp(points, normals, friction, self.cone_edges,
                          self.normal_direction, self.torque_origin, self.object_radius)

    def reference(self, points, normals, friction) -> GraspResult:
        """Evaluate one grasp on the reference path; invalid input gives an invalid result."""
        try:
            grasp = self.grasp(points, normals, friction)
        except InvalidGraspError as error:
            shape = np.shape(points)
            return GraspResult.invalid(
                self.methods[0], error.code, error.detail,
                n_contacts=shape[0] if len(shape) else 0,
                dimension=shape[1] if len(shape) == 2 else 0,
                cone_edges=self.result_fields['cone_edges'])
        return evaluate_grasp(grasp, self.methods)

    def validated(self, dimension: int) -> Optional[tuple]:
        """
        Return the validated shared arguments for this dimension, None if they are invalid.

        ``(cone_edges, origin, radius)`` as :func:`~.contacts.validate_shared_arguments`
        returns them, memoised; when None, make_grasp explains each grasp's rejection.
        """
        if dimension not in self._validated:
            try:
                self._validated[dimension] = validate_shared_arguments(
                    self.cone_edges, self.torque_origin, self.object_radius, dimension)
            except (TypeError, ValueError):
                self._validated[dimension] = None
        return self._validated[dimension]
