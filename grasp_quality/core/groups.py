"""
The batched engine's bookkeeping: groups of one shape, each evaluated slice by slice.

:func:`batch_to_groups` gathers the grasps of equal shape (B, n, d) into arrays;
:func:`evaluate_group` validates a group with :func:`.batched.prepare_group`, splits it by
cone layout and runs the kernels on slices of at most ``slice_size`` grasps, so memory stays
bounded; whatever the kernels leave undecided goes to the reference functions.
"""

import time
from typing import Any, Callable, Dict, List, Tuple

import numpy as np

from . import batched, kernels
from .columns import BatchColumns
from .contacts import Grasp
from .decisions import decision_codes
from .methods import METHOD_FUNCTIONS
from .results import VALUE_FIELDS
from .shared_arguments import SharedArguments
from .wrenches import primitive_wrenches


def per_grasp(value: Any, count: int, name: str) -> list:
    """Broadcast a batch argument (one value, or a sequence of ``count``) to one per grasp."""
    # Test for sequences first: np.ndim cannot look at a ragged list of arrays.
    if not isinstance(value, (list, tuple, np.ndarray)):
        return [value] * count
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return [value] * count
    if len(value) != count:
        raise ValueError(f'{name} has {len(value)} entries for {count} grasps')
    return list(value)


def batch_to_groups(points: Any, normals: Any, friction: Any,
                    count: int) -> Tuple[List[tuple], List[int]]:
    """
    Split the batch into groups of equal shape, and grasps that fit no array.

    Parameters
    ----------
    points, normals : (B, n, d) array-like, or a sequence of B (n_b, d) arrays
        The batch as the caller gave it.
    friction : float, (B,) or (B, n) array-like, or a sequence of B values or (n_b,) arrays
        Its friction, as :func:`per_grasp` broadcasts it.
    count : int
        B.

    Returns
    -------
    groups : list of (indices, points, normals, friction)
        ``(G,)`` indices into the batch and float64 arrays (G, n, d), (G, n, d), (G, n).
    irregular : list of int
        Grasps whose arrays could not be formed (the reference path explains why).

    """
    if isinstance(points, np.ndarray) and points.ndim == 3 and \
            isinstance(normals, np.ndarray) and normals.shape == points.shape and \
            points.shape[1] > 0 and points.shape[2] in (2, 3):
        shape = points.shape[:2]
        try:
            friction_array = np.asarray(friction, dtype=np.float64)
            if friction_array.ndim == 1 and friction_array.shape[0] == count:
                friction_array = friction_array[:, None]
            friction_array = np.broadcast_to(friction_array, shape)
        except (TypeError, ValueError):
            pass
        else:
            return [(np.arange(count), points.astype(np.float64, copy=False),
                     normals.astype(np.float64, copy=False), friction_array)], []
    friction_list = per_grasp(friction, count, 'friction')
    normal_list = per_grasp(normals, count, 'normals')
    by_shape: Dict[tuple, List[int]] = {}
    arrays = []
    irregular = []
    for index in range(count):
        try:
            p = np.asarray(points[index], dtype=np.float64)
            q = np.asarray(normal_list[index], dtype=np.float64)
            f = np.asarray(friction_list[index], dtype=np.float64)
        except (TypeError, ValueError):
            irregular.append(index)
            arrays.append(None)
            continue
        if (p.ndim != 2 or p.shape != q.shape or p.shape[0] == 0
                or p.shape[1] not in (2, 3) or f.shape not in ((), (p.shape[0],))):
            irregular.append(index)
            arrays.append(None)
            continue
        arrays.append((p, q, np.broadcast_to(f, p.shape[:1])))
        by_shape.setdefault(p.shape, []).append(index)
    groups = []
    for indices in by_shape.values():
        groups.append((np.array(indices), np.stack([arrays[i][0] for i in indices]),
                       np.stack([arrays[i][1] for i in indices]),
                       np.stack([arrays[i][2] for i in indices])))
    return groups, irregular


def arrays_to_grasp(points: np.ndarray, unit_normals: np.ndarray, friction: np.ndarray,
                    cone_edges: int, origin: np.ndarray, radius: float) -> Grasp:
    """
    Wrap one grasp's arrays, validated and normalised by :func:`.batched.prepare_group`.

    ``points`` and ``unit_normals`` are (n, d), ``friction`` (n,), ``origin`` (d,); the
    :class:`.contacts.Grasp` holds read-only float64 copies.
    """
    arrays = [np.array(a, dtype=np.float64)
              for a in (points, unit_normals, friction, origin)]
    for array in arrays:
        array.setflags(write=False)
    return Grasp(points=arrays[0], normals=arrays[1], friction=arrays[2],
                 cone_edges=int(cone_edges), torque_origin=arrays[3],
                 object_radius=float(radius))


def _store_decisions(columns: BatchColumns, indices, method: str, code, value, detail,
                     wrenches: int) -> np.ndarray:
    """Store the compiled decisions of one method; return the slice's rows left undecided."""
    decided = code != kernels.NEEDS_REFERENCE
    rows = indices[decided]
    columns.verdicts[method][rows] = code[decided] == kernels.CLOSURE
    columns.values[VALUE_FIELDS[method]][rows] = value[decided]
    codes, details = decision_codes(method, code[decided], detail[decided], wrenches)
    columns.codes[method][rows] = codes
    columns.details[method][rows] = details
    return np.flatnonzero(~decided)


def _evaluate_slice(columns: BatchColumns, indices, points, unit_normals, friction, same,
                    radius, origin, arguments: SharedArguments) -> None:
    """
    Evaluate a slice of valid, prepared grasps sharing shape and cone layout.

    ``same`` (B,) bool: whether each grasp's contacts share one coefficient
    (:func:`.batched.friction_layout`); the others keep a tuple per contact.
    """
    start = time.perf_counter()
    count, n_contacts, dimension = points.shape
    wrenches = batched.edge_count(n_contacts, dimension, bool(friction[0, 0] > 0),
                                  int(arguments.cone_edges))
    pending: Dict[int, List[str]] = {}
    for method in arguments.methods:
        code, value, detail, _ = batched.run_group(
            method, points, unit_normals, friction, int(arguments.cone_edges), origin, radius)
        undecided = _store_decisions(columns, indices, method, code, value, detail, wrenches)
        for row in undecided.tolist():
            pending.setdefault(row, []).append(method)
    elapsed = time.perf_counter() - start
    columns.eval_time_us[indices] = elapsed / count * 1e6
    columns.valid[indices] = True
    columns.object_radius[indices] = radius
    columns.common_friction[indices] = friction[:, 0]
    for row in np.flatnonzero(~same).tolist():
        columns.put_friction(int(indices[row]), tuple(friction[row].tolist()))
    for row, methods in pending.items():
        started = time.perf_counter()
        wrenches = primitive_wrenches(arrays_to_grasp(
            points[row], unit_normals[row], friction[row], arguments.cone_edges, origin,
            radius[row]))
        for method in methods:
            columns.put_outcome(int(indices[row]), method, METHOD_FUNCTIONS[method](wrenches))
        columns.eval_time_us[indices[row]] += (time.perf_counter() - started) * 1e6


def evaluate_group(columns: BatchColumns, indices: np.ndarray, points: np.ndarray,
                   normals: np.ndarray, friction: np.ndarray,
                   arguments: SharedArguments, slice_size: int,
                   report: Callable[[int], None]) -> None:
    """
    Evaluate a group of grasps of one shape into ``columns``.

    Parameters
    ----------
    columns : BatchColumns
        The batch's output columns.
    indices : (G,) int ndarray
        The group's grasps' positions in the batch.
    points, normals : (G, n, d) float64 ndarray
        Contact points and normals as given.
    friction : (G, n) float64 ndarray
        Friction coefficients.
    arguments : SharedArguments
        The batch-wide arguments.
    slice_size : int
        Grasps per kernel call at most.
    report : callable(int)
        Called with the number of grasps done after each slice.

    """
    count, n, dimension = points.shape
    columns.n_contacts[indices] = n
    columns.dimension[indices] = dimension
    validated = arguments.validated(dimension)
    if validated is None:
        for row in range(count):
            columns.put_result(int(indices[row]), arguments.reference(
                points[row], normals[row], friction[row]))
        report(count)
        return
    cone_edges, origin, given_radius = validated
    friction = np.ascontiguousarray(friction)
    good, unit, radius = batched.prepare_group(points, normals, friction, cone_edges,
                                               arguments.sign, origin, given_radius)
    frictional, frictionless, same = batched.friction_layout(friction)
    if good.all() and frictional.all():            # the common case: one layout
        layouts = [np.arange(count)]
    else:
        for row in np.flatnonzero(~good):
            columns.put_result(int(indices[row]),
                               arguments.reference(points[row], normals[row], friction[row]))
        report(int((~good).sum()))
        for row in np.flatnonzero(good & ~frictional & ~frictionless):
            columns.put_result(int(indices[row]),
                               arguments.reference(points[row], normals[row], friction[row]))
        report(int((good & ~frictional & ~frictionless).sum()))
        layouts = [np.flatnonzero(good & frictional), np.flatnonzero(good & frictionless)]
    for rows in layouts:
        for start in range(0, rows.size, slice_size):
            part = rows[start:start + slice_size]
            _evaluate_slice(columns, indices[part], points[part], unit[part], friction[part],
                            same[part], radius[part], origin, arguments)
            report(part.size)
