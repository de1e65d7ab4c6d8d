"""
The reasons of the compiled decisions: a kernel's outcome code, in the reference's words.

The batched kernels return codes (:mod:`.kernels`); :func:`kernel_reason` writes each as
the text the reference function gives for the same decision.
"""

from . import kernels

_EQUILIBRIUM_REASON = ('equilibrium only: the wrenches balance within a '
                       '{detail}-dimensional subspace, and the others lie on one side of it')
#: Reasons of the compiled decisions, by method and outcome code.
KERNEL_REASONS = {
    'p3': {
        kernels.CLOSURE: 'LP (11) feasible, rank(M) = {detail}; torques positively span',
        kernels.ONE_SIDED: 'LP (11) feasible, rank(M) = {detail}; all moments about N_P '
                           'of one sign: torques do not positively span',
        kernels.IN_SUBSPACE: 'LP (11) feasible, rank(M) = {detail}; all wrenches lie in a '
                             'proper subspace: torques do not positively span',
        kernels.LP_INFEASIBLE: 'LP (11) infeasible: no pure force -z through contact 0',
    },
    'p4': {
        kernels.CLOSURE: 'all LPs feasible, rank(W) = {detail}',
        kernels.LP_INFEASIBLE: 'LP (11) infeasible at contact {detail}',
        kernels.RANK_DEFICIENT: 'all LPs feasible but rank(W) = {detail} < D (contacts '
                                'collinear or degenerate)',
    },
    'exact': {
        kernels.CLOSURE: 'strictly positive null vector, N t* = {gap:.6g}',
        kernels.NOT_CLOSURE: 'no strictly positive null vector, N t* = {gap:.3g}',
        kernels.RANK_DEFICIENT: 'rank(W) = {detail} < D',
        kernels.EQUILIBRIUM: _EQUILIBRIUM_REASON,
    },
    'ray_shooting': {
        kernels.CLOSURE: 'z* = {z:.6g} < 1',
        kernels.NOT_CLOSURE: 'z* = {z:.6g} >= 1',
        kernels.RANK_DEFICIENT: 'rank(W) = {detail} < D',
        kernels.EQUILIBRIUM: 'z* = 1: ' + _EQUILIBRIUM_REASON,
    },
}
TOO_FEW_REASON = 'too few primitive wrenches to positively span wrench space'
#: The methods whose reason quotes z* (and the gap 1 - z*) rather than a rank or contact.
MARGIN_METHODS = ('exact', 'ray_shooting')


def kernel_reason(method: str, code: int, detail: int, gap: float, z_star: float) -> str:
    """
    Explain a compiled decision.

    Parameters
    ----------
    method : str
        One of the kernels' methods.
    code : int
        The outcome code (not NEEDS_REFERENCE).
    detail : int
        The kernel's detail: a rank, or the contact of an infeasible LP.
    gap, z_star : float
        ``1 - z*`` and z*, for the exact test and ray shooting.

    Returns
    -------
    str

    """
    if code == kernels.TOO_FEW:
        return TOO_FEW_REASON
    template = KERNEL_REASONS[method][code]
    if code in (kernels.CLOSURE, kernels.NOT_CLOSURE) and method in MARGIN_METHODS:
        return template.format(gap=gap, z=z_star)
    return template.format(detail=detail)
