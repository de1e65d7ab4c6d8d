"""
The compiled decisions as codes: a kernel's outcome, the reference path's :class:`~.codes.Code`.

The batched kernels (:mod:`.kernels`) return an outcome code of their own per grasp and
method, and a detail (a rank, a contact); :func:`decision_codes` turns them into the codes
and details the reference functions give for the same decisions, whose texts
:func:`~.codes.describe` writes.
"""

from typing import Tuple

import numpy as np

from . import kernels
from .codes import Code, uses_detail

# Each method's kernel outcome -> Code (0 where the kernel does not decide).
_KERNEL_OUTCOMES = {
    'p3': {kernels.CLOSURE: Code.P3_SPANS, kernels.ONE_SIDED: Code.P3_ONE_SIDED,
           kernels.IN_SUBSPACE: Code.P3_IN_SUBSPACE,
           kernels.LP_INFEASIBLE: Code.P3_LP_INFEASIBLE},
    'p4': {kernels.CLOSURE: Code.P4_CLOSURE, kernels.LP_INFEASIBLE: Code.P4_LP_INFEASIBLE,
           kernels.RANK_DEFICIENT: Code.P4_RANK_DEFICIENT},
    'exact': {kernels.CLOSURE: Code.EXACT_CLOSURE, kernels.NOT_CLOSURE: Code.EXACT_NOT_CLOSURE,
              kernels.RANK_DEFICIENT: Code.RANK_DEFICIENT,
              kernels.EQUILIBRIUM: Code.EQUILIBRIUM_BALANCE},
    'ray_shooting': {kernels.CLOSURE: Code.RAY_CLOSURE, kernels.NOT_CLOSURE: Code.RAY_NOT_CLOSURE,
                     kernels.RANK_DEFICIENT: Code.RANK_DEFICIENT,
                     kernels.EQUILIBRIUM: Code.EQUILIBRIUM_BALANCE},
    'epsilon': {kernels.CLOSURE: Code.EPSILON_CLOSURE,
                kernels.NOT_CLOSURE: Code.EPSILON_NOT_INSIDE,
                kernels.RANK_DEFICIENT: Code.EPSILON_RANK_FLAT,
                kernels.EQUILIBRIUM: Code.EQUILIBRIUM_BALANCE},
}
_OUTCOMES = 1 + max(kernels.NOT_CLOSURE, kernels.CLOSURE, kernels.NEEDS_REFERENCE,
                    kernels.LP_INFEASIBLE, kernels.RANK_DEFICIENT, kernels.ONE_SIDED,
                    kernels.IN_SUBSPACE, kernels.TOO_FEW, kernels.EQUILIBRIUM)


def _lookup(method: str) -> np.ndarray:
    table = np.zeros(_OUTCOMES, dtype=np.int32)
    table[kernels.TOO_FEW] = Code.TOO_FEW
    for outcome, code in _KERNEL_OUTCOMES[method].items():
        table[outcome] = code
    return table


#: Each method's kernel outcome -> Code, as an array indexed by the outcome.
CODE_TABLES = {method: _lookup(method) for method in _KERNEL_OUTCOMES}
# The codes whose detail is N, the primitive wrenches, rather than the kernel's detail.
_COUNT_CODES = (Code.TOO_FEW, Code.EXACT_CLOSURE, Code.EXACT_NOT_CLOSURE)
_COUNTED = np.zeros(max(Code) + 1, dtype=bool)
_COUNTED[list(_COUNT_CODES)] = True
# The codes whose text names their detail: any other detail is 0.
_DETAILED = np.array([uses_detail(code) for code in range(max(Code) + 1)])


def decision_codes(method: str, outcome: np.ndarray, detail: np.ndarray,
                   wrenches: int) -> Tuple[np.ndarray, np.ndarray]:
    """
    Write the kernels' decisions as the reference path's codes.

    Parameters
    ----------
    method : str
        One of the kernels' methods.
    outcome : (B,) ndarray of int
        The kernel's outcome codes (none NEEDS_REFERENCE).
    detail : (B,) ndarray of int
        The kernel's details: a rank, or the contact of an infeasible LP.
    wrenches : int
        N, the primitive wrenches of every grasp.

    Returns
    -------
    codes : (B,) ndarray of int32
    details : (B,) ndarray of int64
        The detail each code states (p3's infeasible LP is at contact 0; 0 for a code
        whose text names none).

    """
    codes = CODE_TABLES[method][outcome]
    details = np.where(_COUNTED[codes], wrenches, np.where(_DETAILED[codes], detail, 0))
    details = details.astype(np.int64)
    if method == 'p3':
        details[codes == Code.P3_LP_INFEASIBLE] = 0
    return codes, details


def decision_code(method: str, outcome: int, detail: int, wrenches: int) -> Tuple[int, int]:
    """Return :func:`decision_codes` of one grasp as ints, without arrays (the one-grasp path)."""
    code = int(CODE_TABLES[method][outcome])
    if code in _COUNT_CODES:
        return code, int(wrenches)
    if code == Code.P3_LP_INFEASIBLE or not _DETAILED[code]:
        return code, 0
    return code, int(detail)
