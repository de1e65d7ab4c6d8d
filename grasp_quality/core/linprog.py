"""
The reference LP solver: ``scipy.optimize.linprog`` with HiGHS.

The tests compare every other solver path against this one, so it is deliberately the
straightforward call, wrapped only to turn scipy's status codes into names.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.optimize import linprog

_STATUS = {0: 'optimal', 1: 'iteration_limit', 2: 'infeasible', 3: 'unbounded', 4: 'error'}
#: scipy's status number of each status name (the detail of an LP's failure code).
STATUS_NUMBERS = {name: number for number, name in _STATUS.items()}


@dataclass(frozen=True)
class LPSolution:
    """
    Outcome of one LP.

    Attributes
    ----------
    status : str
        'optimal', 'infeasible', 'unbounded', 'iteration_limit' or 'error'.
    x : (k,) ndarray or None
        Optimal point when ``status == 'optimal'``.
    objective : float
        Optimal objective value (NaN unless optimal).
    message : str
        The solver's own message.

    """

    status: str
    x: Optional[np.ndarray]
    objective: float
    message: str


def solve_lp(cost: np.ndarray, a_eq: Optional[np.ndarray] = None,
             b_eq: Optional[np.ndarray] = None, a_ub: Optional[np.ndarray] = None,
             b_ub: Optional[np.ndarray] = None, bounds=(0, None)) -> LPSolution:
    """
    Minimise ``cost @ x`` subject to ``a_eq x = b_eq``, ``a_ub x <= b_ub`` and bounds.

    Parameters
    ----------
    cost : (k,) ndarray
        Objective coefficients.
    a_eq : (p, k) ndarray, optional
        Equality constraint matrix.
    b_eq : (p,) ndarray, optional
        Equality right-hand side.
    a_ub : (q, k) ndarray, optional
        Inequality constraint matrix.
    b_ub : (q,) ndarray, optional
        Inequality right-hand side.
    bounds : sequence
        As for ``scipy.optimize.linprog``; non-negative variables by default.

    Returns
    -------
    LPSolution
        Status, optimum and message; never raises for infeasible or unbounded problems.

    """
    result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds,
                     method='highs')
    status = _STATUS.get(result.status, 'error')
    if status != 'optimal':
        return LPSolution(status, None, float('nan'), result.message)
    return LPSolution(status, np.asarray(result.x), float(result.fun), result.message)
