"""
The force-closure methods by name, and :func:`resolve_methods`, which reads a choice of them.

A call asks for one or more methods, the first being its primary one: the one whose verdict
and value are the result's ``force_closure`` and ``quality``.
"""

from typing import Callable, Dict, List, Sequence, Tuple, Union

from .central_axis import p3, p4
from .epsilon import epsilon
from .exact import exact
from .ray_shooting import ray_shooting
from .results import METHODS, VALUE_FIELDS

#: The reference function of each method: :class:`~.wrenches.WrenchSet` -> MethodOutcome.
METHOD_FUNCTIONS: Dict[str, Callable] = {
    'p3': p3,
    'p4': p4,
    'exact': exact,
    'ray_shooting': ray_shooting,
    'epsilon': epsilon,
}
#: The result field of each METHODS entry's value, in METHODS order.
VALUE_COLUMNS: Tuple[str, ...] = tuple(VALUE_FIELDS[method] for method in METHODS)

MethodSpec = Union[str, Sequence[str]]


def resolve_methods(method: MethodSpec) -> Tuple[str, ...]:
    """
    Turn a method specification into a tuple of method names, primary first.

    Parameters
    ----------
    method : str or sequence of str
        One name, a comma-separated list, ``'all'``, or a sequence of names.

    Returns
    -------
    tuple of str
        Distinct method names in the order given.

    Raises
    ------
    ValueError
        For an empty specification or an unknown name.

    """
    names = method.split(',') if isinstance(method, str) else list(method)
    resolved: List[str] = []
    for name in (n.strip() for n in names):
        expanded = METHODS if name == 'all' else (name,)
        for item in expanded:
            if item not in METHOD_FUNCTIONS:
                raise ValueError(f'unknown method {item!r}; choose from '
                                 f"{', '.join(METHODS)} or 'all'")
            if item not in resolved:
                resolved.append(item)
    if not resolved:
        raise ValueError('no method given')
    return tuple(resolved)
