"""An interior-point Newton method for the smooth models of :mod:`.model`.

Minimises ``f(x)`` subject to ``g(x) > 0`` and ``lower < x < upper`` along the central
path of the log barrier ``f - mu (sum log g + sum log(x - lower) + sum log(upper - x))``
for decreasing ``mu`` (Fiacco and McCormick; Boyd and Vandenberghe 2004, section 11.3),
with primal-dual scaling (Nocedal and Wright 2006, section 19.3): the barrier's Hessian
uses dual estimates ``z`` in place of ``mu / g``. The Hessian is the objective's exact one,
``J^T diag(z / g) J``, the box terms and the concave part of every constraint's own
curvature (range edges; separation and obstacle corners along a segment, where the
constraint bends away from its linearisation); the convex part is left out, which keeps
the Hessian positive semi-definite. Steps are damped
(Levenberg-Marquardt: the length is flat where a configuration slides along straight
stretches of every MAV's path), kept 10 % inside every linearised constraint, capped so
that no MAV position moves more than ``step_cap``, and refused where the model's guard
objects (:meth:`~swarmpath.optimisation.model.LengthModel.trial`).

Variables are ordered configuration by configuration, so the Hessian is banded (a
configuration couples with its neighbours only): it is assembled in band storage and
factorised by a banded Cholesky. The loop runs compiled (:func:`.kernels.solve`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath.optimisation import kernels
from swarmpath.optimisation.model import LengthModel


@dataclass(frozen=True)
class BarrierResult:
    """x, the last iterate; n_newton, Newton systems solved; mu, the last barrier weight;
    converged, whether ``mu`` reached ``mu_final`` with the last centring done;
    guarded, whether the guard stopped the solve (the model lacks a constraint there:
    a new round with a new model is due); z, the dual estimates of the constraints
    (in units of the scaled objective per metre)."""

    x: np.ndarray
    n_newton: int
    mu: float
    converged: bool
    guarded: bool
    z: np.ndarray


def solve_barrier(
    model: LengthModel,
    *,
    mu0: float,
    mu_final: float = 1e-8,
    mu_factor: float = 0.1,
    max_newton: int = 200,
    step_cap: float = 1.0,
) -> BarrierResult:
    """Follow the central path of the model from its strictly feasible start ``model.x0``.

    Parameters
    ----------
    model : LengthModel
        objective, constraints, guard and box; ``model.x0`` strictly inside.
    mu0, mu_final : float
        first and last barrier weight (the objective is scaled to about 1).
    mu_factor : float
        reduction of ``mu`` after each centring.
    max_newton : int
        most Newton systems solved.
    step_cap : float
        most any MAV position moves in one step, m.
    """
    P = np.ascontiguousarray(model.W.reshape(-1, 2), dtype=float)
    x, steps, mu, converged, guarded, z = kernels.solve(
        P, model.x0, model.lower, model.upper, model.n, model.r, model.eps, model.scale,
        model._cons, model._guard, model._jac_cols, model._hess_cols, model.band,
        float(mu0), float(mu_final), float(mu_factor), int(max_newton), float(step_cap),
    )
    return BarrierResult(x, int(steps), float(mu), bool(converged), bool(guarded), z)
