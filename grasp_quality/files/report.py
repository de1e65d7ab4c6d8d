"""
Turn grasp results into the ``--json`` document and into readable tables.

Used by ``grasp-quality evaluate`` and by the ROS node's service; no ROS import.

The JSON document is::

    {"parameters": {"friction": ..., "cone_edges": ..., "normals": ..., "methods": [...]},
     "results": [{"id": ..., "status": "ok" | "invalid", "code": <int>, "detail": <int>,
                  "error": null | "<message>",
                  "force_closure": true | false | null, "quality": <float> | null,
                  "verdicts": {"p3": true, ...}, "q_p3": ..., "q_p4": ..., "margin": ...,
                  "z_star": ..., "epsilon": ..., "marginal": true | false}]}

``code`` and ``detail`` say what decided the primary verdict, or why the grasp is invalid
(:mod:`grasp_quality.core.codes`); ``error`` is the text of an invalid grasp's code.

It is strict JSON (:func:`to_json` refuses NaN and infinities), so every value that is not
a finite number becomes ``null``:

* values of methods that were not computed, and every value of an invalid grasp;
* ``q_p3`` / ``q_p4`` when that method says not force closure (the core's ``math.inf``);
* ``margin`` (t*) ``-inf``, i.e. the exact test's LP is infeasible, and ``z_star``
  ``+inf``, i.e. the ray-shooting LP is unbounded: both mean *not force closure*, which
  ``verdicts`` states; ``null`` there does not mean "not computed" (``verdicts`` tells);
* ``quality`` whenever the primary method says not force closure (or the grasp is invalid),
  even for ``exact`` / ``ray_shooting`` whose finite value is still reported in
  ``margin`` / ``z_star``.

``epsilon`` is ``0.0`` when not force closure, as the core reports it.  ``force_closure``
is ``null`` for an invalid grasp, and ``verdicts`` is then ``{}``.

The planner measures, when the evaluation computed them, follow ``marginal``:
``p_force_closure``, ``p_force_closure_low``, ``p_force_closure_high``, ``expected_margin``,
``min_friction`` (``null`` when not force closure at friction 10, i.e. infinite) and
``task_force`` (``null`` when no contact forces balance the task wrench, i.e. infinite).
"""

import json
import math
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

from ..core.codes import summary_text
from ..core.results import GraspResult, MEASURE_FIELDS, METHODS, VALUE_FIELDS

__all__ = ['json_number', 'result_to_dict', 'results_document', 'to_json',
           'format_table', 'format_summary']

GraspId = Union[int, str]

#: Value fields that are null (not merely infinite) when their method says not FC.
_NULL_WHEN_NOT_FC = ('p3', 'p4')


def json_number(value: Optional[float]) -> Optional[float]:
    """
    Return ``value`` as a float if it is finite, else None (JSON ``null``).

    Parameters
    ----------
    value : float or None
        Any real number, including NaN and infinities.

    Returns
    -------
    float or None
        ``float(value)`` when finite.

    """
    if value is None:
        return None
    value = float(value) + 0.0  # + 0.0 turns -0.0 into 0.0
    return value if math.isfinite(value) else None


def _json_id(grasp_id: Any) -> GraspId:
    if isinstance(grasp_id, str):
        return grasp_id
    if hasattr(grasp_id, 'item'):  # numpy integer
        grasp_id = grasp_id.item()
    if isinstance(grasp_id, int) and not isinstance(grasp_id, bool):
        return grasp_id
    return str(grasp_id)


def result_to_dict(grasp_id: GraspId, result: GraspResult) -> Dict[str, Any]:
    """
    Convert one grasp's result into an entry of the document's ``results`` list.

    Parameters
    ----------
    grasp_id : int or str
        The grasp's id (as given in the query, or its position).
    result : GraspResult
        What :func:`grasp_quality.evaluate` returned, or ``GraspResult.invalid(...)``.

    Returns
    -------
    dict
        Keys ``id, status, code, detail, error, force_closure, quality, verdicts, q_p3,
        q_p4, margin, z_star, epsilon, marginal``, in that order, then the planner measures
        computed (:data:`~grasp_quality.core.results.MEASURE_FIELDS`); JSON-serialisable with
        ``allow_nan=False`` (non-finite values are None, see the module docstring).

    """
    entry: Dict[str, Any] = {'id': _json_id(grasp_id)}
    if not result.valid:
        entry.update(status='invalid', code=int(result.code), detail=int(result.detail),
                     error=str(result.error), force_closure=None,
                     quality=None, verdicts={})
        entry.update((VALUE_FIELDS[m], None) for m in METHODS)
        entry['marginal'] = False
        return entry
    verdicts = {str(m): bool(v) for m, v in result.verdicts.items()}
    force_closure = bool(result.force_closure)
    entry.update(status='ok', code=int(result.code), detail=int(result.detail), error=None,
                 force_closure=force_closure,
                 quality=json_number(result.quality) if force_closure else None,
                 verdicts=verdicts)
    for method in METHODS:
        value = json_number(result.value(method))
        if method in _NULL_WHEN_NOT_FC and not verdicts.get(method, False):
            value = None
        entry[VALUE_FIELDS[method]] = value
    entry['marginal'] = bool(result.marginal)
    for name in MEASURE_FIELDS:
        value = getattr(result, name)
        if value is not None:
            entry[name] = json_number(value)
    return entry


def results_document(results: Iterable[Tuple[GraspId, GraspResult]], friction: float,
                     cone_edges: int, normals: str,
                     methods: Sequence[str]) -> Dict[str, Any]:
    """
    Build the whole ``--json`` document.

    Parameters
    ----------
    results : iterable of (id, GraspResult)
        The grasps, in order.
    friction : float
        The friction coefficient applied to grasps without their own (file level or
        command line); None if not finite.
    cone_edges : int
        Cone edges used.
    normals : {'outward', 'inward'}
        The normal convention of the query.
    methods : sequence of str
        The methods computed, primary first.

    Returns
    -------
    dict
        ``{'parameters': {...}, 'results': [...]}``, see the module docstring.

    """
    return {
        'parameters': {'friction': json_number(friction), 'cone_edges': int(cone_edges),
                       'normals': str(normals), 'methods': [str(m) for m in methods]},
        'results': [result_to_dict(grasp_id, result) for grasp_id, result in results],
    }


def to_json(document: Mapping[str, Any], indent: Optional[int] = None) -> str:
    """
    Serialise a document as strict JSON (no NaN / Infinity tokens).

    Parameters
    ----------
    document : mapping
        Typically from :func:`results_document`.
    indent : int or None
        None (default) gives a single line.

    Returns
    -------
    str
        The JSON text, pure ASCII (other characters escaped), without a trailing newline.

    """
    return json.dumps(document, allow_nan=False, indent=indent)


# --------------------------------------------------------------------------- text tables

_HEADERS = ('id', 'status', 'FC', 'quality', 'q_p3', 'q_p4', 'margin', 'z*', 'ε',
            'marginal', 'reason')
_ASCII = {'ε': 'eps', '—': '-', '…': '...'}
_NUMERIC = frozenset(('quality', 'q_p3', 'q_p4', 'margin', 'z*', 'ε'))


def _number_text(value: Optional[float]) -> str:
    if value is None:
        return '—'
    value = float(value) + 0.0  # no '-0'
    if math.isnan(value):
        return 'nan'
    if math.isinf(value):
        return 'inf' if value > 0 else '-inf'
    return f'{value:.4g}'


def _truncate(text: str, width: int) -> str:
    text = ' '.join(text.split())
    return text if len(text) <= width else text[:width - 1] + '…'


def _row(grasp_id: GraspId, result: GraspResult, reason_width: int) -> List[str]:
    if not result.valid:
        return [str(grasp_id), 'invalid', '—', '—', '—', '—', '—', '—', '—', '—',
                _truncate(str(result.error), reason_width)]
    reason = result.reasons.get(result.method, '') if result.reasons else ''
    return [str(grasp_id), 'ok', 'yes' if result.force_closure else 'no',
            _number_text(result.quality) if result.force_closure else '—',
            *(_number_text(result.value(m)) for m in METHODS),
            'yes' if result.marginal else 'no', _truncate(reason, reason_width)]


def format_table(results: Iterable[Tuple[GraspId, GraspResult]], reason_width: int = 60,
                 ascii_only: bool = False) -> str:
    """
    Format results as a fixed-width text table, one grasp per line.

    Columns: id, status (ok / invalid), FC (yes / no, ``—`` for invalid input), quality
    (the primary method's value, ``—`` when not force closure), the values q_p3, q_p4,
    margin (t*), z* and ε (``—`` = not computed, ``inf`` = not force closure for Q_P3 /
    Q_P4, ``-inf`` = infeasible LP), marginal, and the primary method's reason or the
    input error, cut to ``reason_width`` characters.

    Parameters
    ----------
    results : iterable of (id, GraspResult)
        The grasps, in order.
    reason_width : int
        Longest reason / error shown.
    ascii_only : bool
        Use ``-``, ``eps`` and ``...`` instead of ``—``, ``ε`` and ``…``.

    Returns
    -------
    str
        The table, header line first, without a trailing newline.

    """
    rows = [list(_HEADERS)] + [_row(i, r, reason_width) for i, r in results]
    if ascii_only:
        rows = [[''.join(_ASCII.get(c, c) for c in cell) for cell in row] for row in rows]
    widths = [max(len(row[k]) for row in rows) for k in range(len(_HEADERS))]
    lines = []
    for row in rows:
        cells = []
        for k, (cell, width) in enumerate(zip(row, widths)):
            if k == len(row) - 1:
                cells.append(cell)
            elif _HEADERS[k] in _NUMERIC:
                cells.append(cell.rjust(width))
            else:
                cells.append(cell.ljust(width))
        lines.append('  '.join(cells).rstrip())
    return '\n'.join(lines)


def format_summary(results: Iterable[Tuple[GraspId, GraspResult]]) -> str:
    """
    Summarise results in one line: how many grasps, force closure, not, invalid.

    Parameters
    ----------
    results : iterable of (id, GraspResult)
        The grasps.

    Returns
    -------
    str
        E.g. ``'3 grasps: 1 force closure, 1 not force closure, 1 invalid (1 marginal)'``.

    """
    total = closure = invalid = marginal = 0
    for _, result in results:
        total += 1
        if not result.valid:
            invalid += 1
            continue
        closure += bool(result.force_closure)
        marginal += bool(result.marginal)
    return summary_text(total, closure, invalid, marginal)
