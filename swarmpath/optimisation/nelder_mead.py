"""The thesis's length minimisation: Nelder-Mead with an infinite penalty (Hobza 2015, 4.3).

The seed system ran MATLAB's ``fminsearch`` over the interior configurations, the start
and end fixed, with the cost NaN on any violation. This is that method on
``scipy.optimize.minimize(method='Nelder-Mead')``, with fminsearch's defaults (tolerances
1e-4, at most 200 iterations and evaluations per variable; scipy's initial simplex, 5 %
of each non-zero coordinate, is fminsearch's too) and ``inf`` for an infeasible path as
the exact checker decides. It is kept as the baseline the 'fast' method is measured by.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import minimize

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.optimisation.result import OptimisationResult, Status


def minimise_nelder_mead(
    W: np.ndarray,
    checker: FeasibilityChecker,
    *,
    xatol: float = 1e-4,
    fatol: float = 1e-4,
    max_iter: int | None = None,
    max_fev: int | None = None,
) -> OptimisationResult:
    """Minimise the team's length by Nelder-Mead, infeasible paths costing ``inf``.

    Parameters
    ----------
    W : (r, n, 2) array
        feasible joint path, m; ``W[0]`` and ``W[-1]`` stay fixed. Not modified.
    checker : FeasibilityChecker
        decides feasibility of every trial path.
    xatol, fatol : float
        fminsearch's ``TolX`` and ``TolFun`` (m).
    max_iter, max_fev : int, optional
        iteration and evaluation budgets; default ``200 * (r - 2) * n * 2`` as fminsearch.

    Returns
    -------
    OptimisationResult
        ``W`` has the input's configurations; it is the input itself when Nelder-Mead
        certified nothing shorter.
    """
    t0 = time.perf_counter()
    W = np.array(W, dtype=float)
    checks0 = checker.n_motion_checks
    before = metrics.length(W)
    if W.shape[0] <= 2:
        return _result(W, W, before, 0, checker, checks0, t0, Status.NO_IMPROVEMENT, "no interior configuration to move")
    shape = W[1:-1].shape
    size = int(np.prod(shape))
    max_iter = max_iter or 200 * size
    max_fev = max_fev or 200 * size

    def cost(x: np.ndarray) -> float:
        trial = np.concatenate([W[:1], x.reshape(shape), W[-1:]])
        return metrics.length(trial) if checker.is_valid_path(trial) else np.inf

    res = minimize(
        cost,
        W[1:-1].ravel(),
        method="Nelder-Mead",
        options={"xatol": xatol, "fatol": fatol, "maxiter": max_iter, "maxfev": max_fev},
    )
    best = np.concatenate([W[:1], res.x.reshape(shape), W[-1:]])
    if not np.isfinite(res.fun) or metrics.length(best) >= before or not checker.is_valid_path(best):
        return _result(W, W, before, res.nit, checker, checks0, t0, Status.NO_IMPROVEMENT, "Nelder-Mead found nothing shorter")
    status = Status.CONVERGED if res.success else Status.MAX_ITERATIONS
    return _result(W, best, before, res.nit, checker, checks0, t0, status, f"Nelder-Mead: {res.message}")


def _result(W, best, before, n_iter, checker, checks0, t0, status, message) -> OptimisationResult:
    return OptimisationResult(
        W=best,
        success=status is Status.CONVERGED,
        status=status,
        message=message,
        n_iter=int(n_iter),
        n_motion_checks=checker.n_motion_checks - checks0,
        time_s=time.perf_counter() - t0,
        length_before=before,
        length_after=metrics.length(best),
    )
