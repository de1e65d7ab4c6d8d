"""
The columns of a contact dataset and of its labels, and the error for a bad dataset.

A contact dataset has one row per contact: ``grasp_id`` (an integer), the point ``x y z`` and
the surface normal ``normal_x normal_y normal_z`` (floating point), and optionally ``friction``
(that contact's coefficient).  A label table has one row per grasp, the columns of
:func:`label_schema`.
"""

from typing import Mapping, Sequence, Tuple

import pyarrow as pa

from ..core.results import METHODS, VALUE_FIELDS

__all__ = ['DatasetError', 'GRASP_ID', 'POINT_COLUMNS', 'NORMAL_COLUMNS', 'FRICTION',
           'CONTACT_COLUMNS', 'MEASURE_COLUMNS', 'check_contact_schema', 'label_schema']


class DatasetError(ValueError):
    """A contact dataset, a label output directory or a label option that cannot be used."""


GRASP_ID = 'grasp_id'
POINT_COLUMNS: Tuple[str, ...] = ('x', 'y', 'z')
NORMAL_COLUMNS: Tuple[str, ...] = ('normal_x', 'normal_y', 'normal_z')
FRICTION = 'friction'
#: The columns every contact dataset has, in the order they are read.
CONTACT_COLUMNS: Tuple[str, ...] = (GRASP_ID,) + POINT_COLUMNS + NORMAL_COLUMNS

#: The result columns each planner measure adds, by the evaluator argument that asks for it.
MEASURE_COLUMNS: Mapping[str, Tuple[str, ...]] = {
    'uncertainty': ('p_force_closure', 'p_force_closure_low', 'p_force_closure_high',
                    'expected_margin'),
    'min_friction': ('min_friction',),
    'task_wrench': ('task_force',),
}


def check_contact_schema(schema: pa.Schema, source: str) -> bool:
    """
    Check that a table has the contact columns with usable types.

    Parameters
    ----------
    schema : pyarrow.Schema
        The table's (or Parquet file's) schema.
    source : str
        What to name in an error (a file's path, or 'table').

    Returns
    -------
    bool
        Whether the table has a ``friction`` column.

    Raises
    ------
    DatasetError
        A contact column is missing, ``grasp_id`` is not an integer or a coordinate column
        is not a number.

    """
    names = set(schema.names)
    missing = [name for name in CONTACT_COLUMNS if name not in names]
    if missing:
        raise DatasetError(f'{source}: missing column(s) {", ".join(missing)} (a contact '
                           f'dataset has the columns {", ".join(CONTACT_COLUMNS)} and '
                           f'optionally {FRICTION})')
    if not pa.types.is_integer(schema.field(GRASP_ID).type):
        raise DatasetError(f'{source}: column {GRASP_ID} must be an integer, not '
                           f'{schema.field(GRASP_ID).type}')
    has_friction = FRICTION in names
    for name in POINT_COLUMNS + NORMAL_COLUMNS + ((FRICTION,) if has_friction else ()):
        kind = schema.field(name).type
        if not (pa.types.is_floating(kind) or pa.types.is_integer(kind)):
            raise DatasetError(f'{source}: column {name} must be a number, not {kind}')
    return has_friction


def label_schema(methods: Sequence[str], measures: Sequence[str] = (),
                 metadata: Mapping[bytes, bytes] = None) -> pa.Schema:
    """
    Return the columns of a label table, the same for every partition of one run.

    Parameters
    ----------
    methods : sequence of str
        The methods computed (their value columns follow in :data:`METHODS` order).
    measures : sequence of str
        The planner measures asked for: keys of :data:`MEASURE_COLUMNS`.
    metadata : mapping of bytes to bytes, optional
        Schema metadata (the options of the run).

    Returns
    -------
    pyarrow.Schema
        ``grasp_id`` int64, ``valid`` bool, ``code`` int32 and ``detail`` int64 (what
        decided, or why the grasp is invalid: :mod:`grasp_quality.core.codes`), ``error``
        string (the text of an invalid grasp's code; null when valid), ``force_closure``
        bool, ``quality`` float64 (the primary method's value), ``marginal`` bool,
        ``n_contacts`` int32, each computed method's value (float64: ``q_p3``, ``q_p4``,
        ``margin``, ``z_star``, ``epsilon``), then the measures' columns.

    """
    fields = [pa.field(GRASP_ID, pa.int64(), nullable=False),
              pa.field('valid', pa.bool_(), nullable=False),
              pa.field('code', pa.int32(), nullable=False),
              pa.field('detail', pa.int64(), nullable=False),
              pa.field('error', pa.string()),
              pa.field('force_closure', pa.bool_(), nullable=False),
              pa.field('quality', pa.float64(), nullable=False),
              pa.field('marginal', pa.bool_(), nullable=False),
              pa.field('n_contacts', pa.int32(), nullable=False)]
    fields += [pa.field(VALUE_FIELDS[method], pa.float64(), nullable=False)
               for method in METHODS if method in methods]
    fields += [pa.field(column, pa.float64(), nullable=False)
               for measure in MEASURE_COLUMNS if measure in measures
               for column in MEASURE_COLUMNS[measure]]
    return pa.schema(fields, metadata=metadata)
