"""
A query's :class:`~grasp_quality.core.BatchResult` put together from its parts.

A query is evaluated in slices (:class:`grasp_quality.ros.query.QueryEvaluation`), and the
grasps over a grasp limit are not evaluated at all: :func:`concatenate_results` joins the
slices' results, :func:`with_refused` spreads them over every grasp of the query, the
refused ones marked invalid with their reason.
"""

from dataclasses import fields, replace
import math
from typing import Any, Dict, List, Sequence

import numpy as np

from ..core import BatchResult


def concatenate_results(parts: Sequence[BatchResult]) -> BatchResult:
    """
    Join the results of consecutive slices of one batch, evaluated with the same evaluator.

    Parameters
    ----------
    parts : sequence of BatchResult
        At least one; each slice's results, in order.

    Returns
    -------
    BatchResult
        Equal, timing aside, to evaluating the slices' grasps in one call.

    """
    if len(parts) == 1:
        return parts[0]
    first = parts[0]

    def joined(values: List[Any]) -> Any:
        if isinstance(values[0], np.ndarray):
            return np.concatenate(values)
        return [item for value in values for item in value]

    changes: Dict[str, Any] = {}
    for item in fields(BatchResult):
        value = getattr(first, item.name)
        if isinstance(value, dict):
            changes[item.name] = {key: joined([getattr(part, item.name)[key] for part in parts])
                                  for key in value}
        elif isinstance(value, (np.ndarray, list)):
            changes[item.name] = joined([getattr(part, item.name) for part in parts])
    return replace(first, **changes)


def with_refused(results: BatchResult, admitted: np.ndarray, count: int,
                 refused: Dict[int, str], counts: np.ndarray) -> BatchResult:
    """
    Spread the results of the admitted grasps over all ``count``; the refused are invalid.

    Parameters
    ----------
    results : BatchResult
        One result per admitted grasp.
    admitted : (A,) ndarray of int
        The admitted grasps' positions among the ``count``.
    count : int
        Grasps in the query.
    refused : dict of int to str
        Each refused grasp's position and the ERROR text naming the limit it is over.
    counts : (count,) ndarray of int
        Contacts of every grasp.

    Returns
    -------
    BatchResult
        ``count`` results.

    """
    def spread(values: Any, fill: Any) -> Any:
        if isinstance(values, np.ndarray):
            out = np.full(count, fill, dtype=values.dtype)
            out[admitted] = values
            return out
        out_list = [fill] * count
        for index, value in zip(admitted.tolist(), values):
            out_list[index] = value
        return out_list

    fills = {'errors': None, 'friction': math.nan, 'eval_time_us': 0.0}
    changes = {}
    for item in fields(BatchResult):
        value = getattr(results, item.name)
        if isinstance(value, dict):
            changes[item.name] = {key: spread(column, '' if isinstance(column, list) else 0)
                                  for key, column in value.items()}
        elif isinstance(value, (np.ndarray, list)):
            fill = fills.get(item.name, 0)
            if item.name not in fills and isinstance(value, np.ndarray) and (
                    value.dtype.kind == 'f'):
                fill = math.nan
            changes[item.name] = spread(value, fill)
    merged = replace(results, **changes)
    for index, error in refused.items():
        merged.errors[index] = error
        merged.n_contacts[index] = counts[index]
        merged.dimension[index] = 3
    return merged
