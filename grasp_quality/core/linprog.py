"""
The reference LP solver: ``scipy.optimize.linprog`` with HiGHS.

The tests compare every other solver path against this one, so it is deliberately the
straightforward call, wrapped only to turn scipy's status codes into names, and to give it a
:class:`ReferenceBudget` where a caller has one: the compiled engine sends the grasps it cannot
decide here, one by one, and a grasp crafted to be marginal at 64 contacts x 64 cone edges
costs seconds an LP, which no estimate made before the work can foresee.
"""

from contextvars import ContextVar
from dataclasses import dataclass
import time
from typing import Optional

import numpy as np
from scipy.optimize import linprog

_STATUS = {0: 'optimal', 1: 'iteration_limit', 2: 'infeasible', 3: 'unbounded', 4: 'error'}
#: scipy's status number of each status name (the detail of an LP's failure code).
STATUS_NUMBERS = {name: number for number, name in _STATUS.items()}


class ReferenceBudget:
    """
    Seconds the reference LPs may still take, shared by the calls made under :meth:`applied`.

    Each LP gets what is left as HiGHS's ``time_limit`` and spends what it took; once none is
    left, an LP ends at once with status ``iteration_limit`` (scipy's status 1, "iteration or
    time limit reached"), which the reference functions report as an LP that did not finish:
    the grasp's verdict is *not force closure*, marginal, with the method's failure code.
    """

    def __init__(self, seconds: float) -> None:
        self.seconds = float(seconds)

    def applied(self) -> '_Applied':
        """Bound every :func:`solve_lp` of this thread's calls within the ``with`` block."""
        return _Applied(self)


class _Applied:
    """The block of :meth:`ReferenceBudget.applied` (a class: a generator costs 3 us a query)."""

    __slots__ = ('budget', 'token')

    def __init__(self, budget: ReferenceBudget) -> None:
        self.budget = budget

    def __enter__(self) -> ReferenceBudget:
        self.token = _BUDGET.set(self.budget)
        return self.budget

    def __exit__(self, *exception: object) -> None:
        _BUDGET.reset(self.token)


_BUDGET: ContextVar[Optional[ReferenceBudget]] = ContextVar('reference_budget', default=None)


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
        Under a :class:`ReferenceBudget`, ``iteration_limit`` also when the budget ran out.

    """
    budget = _BUDGET.get()
    options = None
    if budget is not None:
        if not budget.seconds > 0.0:
            return LPSolution('iteration_limit', None, float('nan'),
                              'the reference time budget is spent')
        options = {'time_limit': budget.seconds}
        started = time.monotonic()
    result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds,
                     method='highs', options=options)
    if budget is not None:
        budget.seconds -= time.monotonic() - started
    status = _STATUS.get(result.status, 'error')
    if status != 'optimal':
        return LPSolution(status, None, float('nan'), result.message)
    return LPSolution(status, np.asarray(result.x), float(result.fun), result.message)
