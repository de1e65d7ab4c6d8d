"""
The outcome of one query: its header, the settings it was evaluated with, and its answer rows.

What :mod:`grasp_quality.service.evaluation` computes, the node publishes (the rows as the
result cloud), :mod:`grasp_quality.replay` compares, and every view of an answer reads:
the ``~/evaluate`` service's JSON (:meth:`QueryOutcome.to_json`), ``~/statuses`` and the
markers.
"""

from typing import Optional, Tuple

import numpy as np

from .answer import (FORCE_CLOSURE, INVALID, is_refused_query, refusal_rows, result_row,
                     row_result, rows_batch)
from .contact_cloud import ContactCloud
from .grouping import group_contacts, GroupedContacts
from .settings import EvaluationSettings
from ..core.codes import describe
from ..core.results import BatchResult, GraspResult
from ..files.report import result_to_dict, to_json

__all__ = ['QueryOutcome']


class QueryOutcome:
    """
    The answer to one query.

    Parameters
    ----------
    stamp : (int, int)
        The query's header stamp ``(sec, nanosec)``: it identifies the query.
    frame_id : str
        The query's header frame id, the object frame.
    settings : EvaluationSettings
        What it was evaluated with.
    rows : (G,) ndarray of :func:`~.answer.answer_dtype`
        One row per grasp, in increasing grasp id order; one row with ``n_contacts`` 0 when
        the query was refused as a whole.
    grasps : GroupedContacts, optional
        The query's contacts by grasp (None for a refused query).

    Attributes
    ----------
    stamp, frame_id, settings, rows
        As given.
    result : GraspResult or None
        The core's result of a query of one grasp (:meth:`one_grasp`), None otherwise.

    """

    __slots__ = ('stamp', 'frame_id', 'settings', 'rows', 'result', '_grasps', '_cloud',
                 '_results')

    def __init__(self, stamp: Tuple[int, int], frame_id: str, settings: EvaluationSettings,
                 rows: np.ndarray, grasps: Optional[GroupedContacts] = None) -> None:
        self.stamp = stamp
        self.frame_id = frame_id
        self.settings = settings
        self.rows = rows
        self.result: Optional[GraspResult] = None
        self._grasps = grasps
        self._cloud: Optional[ContactCloud] = None
        self._results: Optional[BatchResult] = None

    @classmethod
    def refused(cls, stamp: Tuple[int, int], frame_id: str, settings: EvaluationSettings,
                code: int, detail: int = 0, signed_ids: bool = False) -> 'QueryOutcome':
        """Build the outcome of a query refused as a whole: why (``code``) and its detail."""
        return cls(stamp, frame_id, settings,
                   refusal_rows(code, detail, settings.methods[0], settings.cone_edges,
                                signed_ids))

    @classmethod
    def one_grasp(cls, cloud: ContactCloud, settings: EvaluationSettings,
                  result: GraspResult) -> 'QueryOutcome':
        """Build the outcome of a cloud without grasp ids (one grasp, id 0) from its result."""
        points = cloud.points
        count = len(points)
        centroid = tuple((points.sum(axis=0) / count).tolist()) if count else (np.nan,) * 3
        outcome = cls(cloud.stamp, cloud.frame_id, settings,
                      result_row(result, 0, centroid, cloud.signed_ids))
        outcome.result = result
        outcome._cloud = cloud
        return outcome

    @property
    def refusal(self) -> Optional[Tuple[int, int]]:
        """Return ``(code, detail)`` of a query refused as a whole; None when evaluated."""
        if is_refused_query(self.rows):
            return int(self.rows['code'][0]), int(self.rows['detail'][0])
        return None

    @property
    def error(self) -> Optional[str]:
        """Return why the query was refused as a whole, as text; None when evaluated."""
        refusal = self.refusal
        return None if refusal is None else describe(*refusal)

    @property
    def grasps(self) -> Optional[GroupedContacts]:
        """Return the contacts, grouped by grasp id (None when the query was refused)."""
        if self._grasps is None and self._cloud is not None:
            self._grasps = group_contacts(self._cloud)
        return self._grasps

    @property
    def results(self) -> Optional[BatchResult]:
        """Return the results the rows carry (:func:`~.answer.rows_batch`); None if refused."""
        if self.refusal is not None:
            return None
        if self._results is None:
            self._results = rows_batch(self.rows, self.settings.methods[0])
        return self._results

    @property
    def all_force_closure(self) -> bool:
        """Tell whether the query was evaluated and every grasp in it is force closure."""
        status = self.rows['status']
        return self.refusal is None and len(status) > 0 and bool(
            (status == FORCE_CLOSURE).all())

    @property
    def invalid_count(self) -> int:
        """Return how many of the rows are invalid or refused grasps (1 for a refused query)."""
        return int(np.count_nonzero(self.rows['status'] == INVALID))

    def to_json(self, sequence: int) -> str:
        """
        Write the ``~/evaluate`` service's answer, ``sequence`` the queries received so far.

        ``{"stamp": {"sec", "nanosec"}, "frame_id", "sequence", "code", "detail", "error",
        "parameters", "results": [...]}``: a refused query's code, detail and text (0, 0 and
        null when evaluated), and the results as ``grasp-quality evaluate --json`` writes them.
        """
        refusal = self.refusal
        results = []
        if refusal is None:
            results = [result_to_dict(int(row['grasp_id']), row_result(row))
                       for row in self.rows]
        sec, nanosec = self.stamp
        code, detail = refusal or (0, 0)
        return to_json({
            'stamp': {'sec': int(sec), 'nanosec': int(nanosec)},
            'frame_id': self.frame_id, 'sequence': sequence, 'code': code, 'detail': detail,
            'error': self.error, 'parameters': self.settings.as_dict(), 'results': results})

    def __repr__(self) -> str:
        return (f'QueryOutcome(stamp={self.stamp}, frame_id={self.frame_id!r}, '
                f'grasps={len(self.rows)}, refusal={self.refusal})')
