"""Write a benchmark report as strict JSON: numpy scalars as Python ones, non-finite as null."""

import json
from typing import Any, Optional

import numpy as np

from ..files.report import json_number

__all__ = ['jsonable', 'to_strict_json']


def jsonable(value: Any) -> Any:
    """
    Return ``value`` with numpy scalars as Python ones and non-finite numbers as None.

    Dictionaries get string keys; tuples become lists.  Other values are returned as they are.
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return json_number(value)
    return value


def to_strict_json(value: Any, indent: Optional[int] = None) -> str:
    """Return ``value`` as strict JSON text (no NaN or Infinity token), ending in a newline."""
    return json.dumps(jsonable(value), indent=indent, allow_nan=False) + '\n'
