"""
Label a table of contacts: one row per contact in, one row per grasp out.

:func:`contacts_to_labels` is the one evaluation path of the dataset package: a partition
on a Dask worker and :func:`label_table` in a notebook both go through it, and it calls the
core's :class:`~grasp_quality.core.BatchEvaluator` once per contact count, on (B, n, 3)
arrays, the layout the compiled engine evaluates without regrouping.
"""

import dataclasses
from dataclasses import dataclass
import functools
import json
import math
import numbers
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np
import pyarrow as pa

from .schema import (check_contact_schema, DatasetError, FRICTION, GRASP_ID, label_schema,
                     MEASURE_COLUMNS, NORMAL_COLUMNS, POINT_COLUMNS)
from ..core import BatchEvaluator, resolve_methods
from ..core.defaults import (DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD,
                             DEFAULT_NORMAL_DIRECTION)
from ..core.results import VALUE_FIELDS

__all__ = ['LabelOptions', 'contacts_to_labels', 'label_table', 'METADATA_KEY']

#: The Parquet schema-metadata key under which a label table records its options (JSON).
METADATA_KEY = b'grasp_quality.label'


def _json_value(value: Any) -> Any:
    """Turn a measure's argument (a dataclass, a named tuple, a sequence) into JSON data."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {key: _json_value(item) for key, item in dataclasses.asdict(value).items()}
    if hasattr(value, '_asdict'):
        return {key: _json_value(item) for key, item in value._asdict().items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_json_value(item) for item in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True)
class LabelOptions:
    """
    The evaluation options of a labelling run, checked once, shipped to every partition.

    Attributes
    ----------
    methods : tuple of str
        The methods to compute, primary first.
    friction : float
        The coefficient of contacts whose dataset has no ``friction`` column.
    cone_edges : int
        Edges of each linearised friction cone.
    normal_direction : {'outward', 'inward'}
        Direction of the dataset's normals.
    measures : tuple of (str, object)
        The planner measures asked for, as evaluator keyword arguments (keys of
        :data:`~grasp_quality.dataset.schema.MEASURE_COLUMNS`), sorted by name.

    """

    methods: Tuple[str, ...]
    friction: float
    cone_edges: int
    normal_direction: str
    measures: Tuple[Tuple[str, Any], ...] = ()

    @classmethod
    def build(cls, method: Union[str, Tuple[str, ...]] = DEFAULT_METHOD,
              friction: float = DEFAULT_FRICTION, cone_edges: int = DEFAULT_CONE_EDGES,
              normal_direction: str = DEFAULT_NORMAL_DIRECTION,
              **measures: Any) -> 'LabelOptions':
        """
        Check the options and build them; the evaluator is made once here to check them.

        Parameters
        ----------
        method, cone_edges, normal_direction
            As for :func:`grasp_quality.evaluate_batch`.
        friction : float
            Finite, >= 0: the coefficient of contacts without a ``friction`` column.
        **measures
            Planner measures for the core's evaluator (``uncertainty``, ``min_friction``,
            ``task_wrench``); None or False leaves a measure out.

        Returns
        -------
        LabelOptions

        Raises
        ------
        ValueError
            An unknown method or normal direction, a bad cone edge count or friction
            (:class:`~grasp_quality.InvalidGraspError` from the core), or a measure this core
            does not offer (:class:`DatasetError`).

        """
        methods = resolve_methods(method)
        if (isinstance(friction, bool) or not isinstance(friction, numbers.Real)
                or not math.isfinite(friction) or friction < 0):
            raise DatasetError(f'friction must be a finite number >= 0, got {friction!r}')
        kept = []
        for name, value in sorted(measures.items()):
            if name not in MEASURE_COLUMNS:
                raise DatasetError(f'unknown measure {name!r} (known: '
                                   f'{", ".join(MEASURE_COLUMNS)})')
            if value is None or value is False:
                continue
            kept.append((name, tuple(float(v) for v in value) if name == 'task_wrench'
                         else value))
        options = cls(methods, float(friction), cone_edges, normal_direction, tuple(kept))
        options.evaluator()
        return options

    def evaluator(self) -> BatchEvaluator:
        """Return this process's evaluator of these options (made once per process)."""
        return _evaluator(self)

    def to_json(self) -> Dict[str, Any]:
        """Return the options as JSON data (for the manifest and the files' metadata)."""
        return {'methods': list(self.methods), 'friction': self.friction,
                'cone_edges': self.cone_edges, 'normal_direction': self.normal_direction,
                'measures': {name: _json_value(value) for name, value in self.measures}}

    def schema(self) -> pa.Schema:
        """Return the label table's schema, with these options in its metadata."""
        text = json.dumps(self.to_json(), allow_nan=False, sort_keys=True)
        return label_schema(self.methods, [name for name, _ in self.measures],
                            {METADATA_KEY: text.encode()})


@functools.lru_cache(maxsize=8)
def _evaluator(options: LabelOptions) -> BatchEvaluator:
    try:
        return BatchEvaluator(options.cone_edges, options.methods, options.normal_direction,
                              **dict(options.measures))
    except TypeError as error:
        if not options.measures:
            raise
        raise DatasetError(f'this grasp_quality core does not offer the measure(s) '
                           f'{", ".join(name for name, _ in options.measures)}: {error}'
                           ) from None


def _float_column(contacts: pa.Table, name: str) -> np.ndarray:
    """Return a column as float64; nulls become NaN, which makes the grasp invalid."""
    column = contacts.column(name)
    if column.null_count:
        column = column.cast(pa.float64()).fill_null(math.nan)
    return np.asarray(column.to_numpy(), dtype=np.float64)


def _grasp_ids(contacts: pa.Table, source: str) -> np.ndarray:
    column = contacts.column(GRASP_ID)
    if column.null_count:
        raise DatasetError(f'{source}: column {GRASP_ID} has {column.null_count} null(s); '
                           f'every contact needs the id of its grasp')
    return np.asarray(column.to_numpy(), dtype=np.int64)


def _gather(columns, rows: np.ndarray) -> np.ndarray:
    """Gather coordinate columns (each (N,)) at (B, n) row indices into a (B, n, 3) array."""
    gathered = np.empty(rows.shape + (len(columns),))
    for axis, column in enumerate(columns):
        gathered[..., axis] = column[rows]
    return gathered


def contacts_to_labels(contacts: pa.Table, options: LabelOptions,
                       source: str = 'table') -> pa.Table:
    """
    Evaluate every grasp of a table of contacts sorted by grasp id.

    Parameters
    ----------
    contacts : pyarrow.Table
        One row per contact (the columns of :mod:`grasp_quality.dataset.schema`), the rows
        of a grasp together and ``grasp_id`` non-decreasing.
    options : LabelOptions
        What to evaluate.
    source : str
        What to name in an error.

    Returns
    -------
    pyarrow.Table
        One row per grasp, in grasp-id order, with ``options.schema()``.  A grasp whose rows
        are bad (NaN, a zero normal, a negative friction) is a row with
        ``valid`` false and its ``error``, not an exception.

    Raises
    ------
    DatasetError
        A column is missing or of the wrong type, a ``grasp_id`` is null, or the ids
        decrease.

    """
    has_friction = check_contact_schema(contacts.schema, source)
    ids = _grasp_ids(contacts, source)
    if ids.size > 1:
        falls = np.flatnonzero(ids[1:] < ids[:-1])
        if falls.size:
            row = int(falls[0]) + 1
            raise DatasetError(f'{source}: grasp_id decreases at row {row} ({ids[row]} after '
                               f'{ids[row - 1]}); the contacts must be sorted by grasp_id')
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]]) if ids.size else ids
    counts = np.diff(np.r_[starts, ids.size])
    points = [_float_column(contacts, name) for name in POINT_COLUMNS]
    normals = [_float_column(contacts, name) for name in NORMAL_COLUMNS]
    friction = _float_column(contacts, FRICTION) if has_friction else None
    evaluator = options.evaluator()
    grasps = starts.size
    schema = options.schema()
    float_names = [name for name in schema.names if schema.field(name).type == pa.float64()]
    columns: Dict[str, np.ndarray] = {name: np.full(grasps, math.nan) for name in float_names}
    for name in ('valid', 'force_closure', 'marginal'):
        columns[name] = np.zeros(grasps, dtype=bool)
    columns['code'] = np.zeros(grasps, dtype=np.int32)
    columns['detail'] = np.zeros(grasps, dtype=np.int64)
    errors = np.full(grasps, None, dtype=object)
    for count in np.unique(counts):
        selected = np.flatnonzero(counts == count)
        rows = starts[selected, None] + np.arange(count)
        result = evaluator(_gather(points, rows), _gather(normals, rows),
                           options.friction if friction is None else friction[rows])
        for name in ('valid', 'force_closure', 'marginal', 'quality', 'code', 'detail'):
            columns[name][selected] = getattr(result, name)
        for method in options.methods:
            columns[VALUE_FIELDS[method]][selected] = getattr(result, VALUE_FIELDS[method])
        for measure, _ in options.measures:
            for name in MEASURE_COLUMNS[measure]:
                columns[name][selected] = getattr(result, name)
        # Only the invalid grasps' texts: assigning a list of B Nones costs 29 ms a
        # 250,000-grasp partition.
        invalid = np.flatnonzero(~result.valid)
        texts = result.errors
        errors[selected[invalid]] = [texts[k] for k in invalid.tolist()]
    columns[GRASP_ID] = ids[starts]
    columns['error'] = errors
    columns['n_contacts'] = counts.astype(np.int32)
    return pa.Table.from_arrays([pa.array(columns[name], type=schema.field(name).type)
                                 for name in schema.names], schema=schema)


def _as_arrow(table: Any) -> pa.Table:
    if isinstance(table, pa.Table):
        return table
    if isinstance(table, pa.RecordBatch):
        return pa.Table.from_batches([table])
    if type(table).__module__.split('.')[0] == 'pandas':
        return pa.Table.from_pandas(table, preserve_index=False)
    raise DatasetError(f'expected a pyarrow Table or RecordBatch or a pandas DataFrame, '
                       f'got {type(table).__name__}')


def label_table(table: Any, *, method: Union[str, Tuple[str, ...]] = DEFAULT_METHOD,
                friction: float = DEFAULT_FRICTION, cone_edges: int = DEFAULT_CONE_EDGES,
                normal_direction: str = DEFAULT_NORMAL_DIRECTION,
                uncertainty: Optional[Any] = None, min_friction: bool = False,
                task_wrench: Optional[Any] = None) -> pa.Table:
    """
    Label an in-memory table of contacts in this process (for notebooks and small sets).

    Parameters
    ----------
    table : pyarrow.Table, pyarrow.RecordBatch or pandas.DataFrame
        One row per contact: ``grasp_id``, ``x y z normal_x normal_y normal_z`` and
        optionally ``friction``; a grasp's rows need not be together (they are grouped by a
        stable sort on ``grasp_id``).
    method, friction, cone_edges, normal_direction, uncertainty, min_friction, task_wrench
        As for :func:`grasp_quality.dataset.label`.

    Returns
    -------
    pyarrow.Table
        One row per grasp, sorted by ``grasp_id``: the columns a labelled partition has.

    Raises
    ------
    ValueError
        Bad options, or a table without the contact columns (:class:`DatasetError`).

    """
    options = LabelOptions.build(method, friction, cone_edges, normal_direction,
                                 uncertainty=uncertainty, min_friction=min_friction,
                                 task_wrench=task_wrench)
    contacts = _as_arrow(table)
    check_contact_schema(contacts.schema, 'table')
    ids = _grasp_ids(contacts, 'table')
    if ids.size > 1 and (ids[1:] < ids[:-1]).any():
        contacts = contacts.take(pa.array(np.argsort(ids, kind='stable')))
    return contacts_to_labels(contacts, options)
