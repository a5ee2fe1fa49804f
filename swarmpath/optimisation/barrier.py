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

Variables are ordered configuration by configuration, so the Hessian is banded, and
block tridiagonal in blocks of one configuration's ``2 n`` variables (a configuration
couples with its neighbours only). For small teams it is assembled in band storage and
factorised by a banded Cholesky; for large teams block by block, each block operation
a LAPACK/BLAS call. A sparse LDL^T in a minimum-degree order (:func:`newton_system`)
is kept for comparison; see docs/architecture.md for the solvers compared. The loop
runs compiled (:func:`.kernels.solve`).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import scipy.sparse
import scipy.sparse.linalg
from threadpoolctl import threadpool_limits

from swarmpath.optimisation import kernels
from swarmpath.optimisation.model import LengthModel

#: Banded Cholesky work (variables times half-bandwidth squared) beyond which a sparse
#: or block factorisation is used: about where they take equal time on the bundled teams.
SPARSE_FROM = 2e6
#: Teams from this size on factorise block by block: their 2 n x 2 n blocks make dense
#: products worth it (2.6x faster than the sparse LDL^T per Newton system at 50 MAVs,
#: equal at 20).
BLOCKS_FROM_TEAM = 32
#: The Newton-system solvers (:func:`solve_barrier`'s ``solver``).
SOLVERS = ("banded", "blocks", "sparse")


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
    solver: str | None = None,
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
    solver : {'banded', 'blocks', 'sparse'}, optional
        how the Newton systems are factorised: banded Cholesky, block-tridiagonal
        Cholesky or sparse LDL^T; default: banded while the band's work ``nv u^2`` is at
        most :data:`SPARSE_FROM`, else blocks for teams of :data:`BLOCKS_FROM_TEAM` MAVs
        or more, sparse for smaller ones (counting the free MAVs). All give the same steps up to rounding.
    """
    P = np.ascontiguousarray(model.W.reshape(-1, 2), dtype=float)
    if solver is None:
        solver = "banded" if model.nv * model.band**2 <= SPARSE_FROM else "blocks" if model.m >= BLOCKS_FROM_TEAM else "sparse"
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; known: {', '.join(SOLVERS)}")
    system = newton_system(model) if solver == "sparse" else _BANDED
    # The blocks' LAPACK calls run on one thread: thousands of calls on 200 x 200 blocks
    # per solve spend OpenBLAS's threads on synchronising (one Newton system at 100 MAVs
    # on the shared 2-core machine: 3.95 s with its default threads, 1.18 s with one).
    one_thread = threadpool_limits(limits=1, user_api="blas") if solver == "blocks" else contextlib.nullcontext()
    with one_thread:
        x, steps, mu, converged, guarded, z = kernels.solve(
            P, model.x0, model.lower, model.upper, model._vmap, model._vpts, model.n, model.r, model.eps, model.scale,
            model._cons, model._guard, model._jac_cols, model._hess_cols, model.band, system,
            solver == "blocks", float(mu0), float(mu_final), float(mu_factor), int(max_newton), float(step_cap),
        )
    return BarrierResult(x, int(steps), float(mu), bool(converged), bool(guarded), z)


_NONE = np.zeros(0, dtype=np.int64)
#: The ``system`` of a banded solve: empty arrays of the sparse one's types.
_BANDED = (_NONE, _NONE, _NONE, _NONE, _NONE, _NONE, np.zeros((0, 8, 8), dtype=np.int64), np.zeros((0, 4, 4), dtype=np.int64))


def newton_system(model: LengthModel) -> tuple:
    """The sparse pattern of the model's Newton systems, in a fill-reducing order.

    Returns ``(Ap, Ai, perm_inv, diag, etree, Lp, jac_slots, hess_slots)``: the upper
    triangle in CSC form of the reordered matrix (variable ``j`` is at ``perm_inv[j]``),
    the slot of each diagonal entry, the symbolic LDL^T (:func:`.kernels.ldl_symbolic`)
    and the slots of every coupling of the constraint rows and of the segments'
    objective blocks (:func:`.kernels.sparse_slots`).

    The order is a minimum-degree one (SuperLU's MMD on ``A^T + A``, computed on the
    pattern of the MAV positions, whose two coordinates stay together).
    """
    nv, npt = model.nv, model.nv // 2
    jac, hess = model._jac_cols, model._hess_cols
    # Point pairs that couple: every two points of a row, and a segment's two ends.
    pts = [jac[:, 0::2] // 2, hess[:, 0::2] // 2]
    pairs = []
    for P in pts:
        P = np.where(P >= 0, P, -1)
        for a in range(P.shape[1]):
            for b in range(a, P.shape[1]):
                ok = (P[:, a] >= 0) & (P[:, b] >= 0)
                pairs.append(np.stack([P[ok, a], P[ok, b]], axis=1))
    pairs.append(np.stack([np.arange(npt)] * 2, axis=1))
    pairs = np.concatenate(pairs)
    key = np.unique(np.minimum(pairs[:, 0], pairs[:, 1]) * npt + np.maximum(pairs[:, 0], pairs[:, 1]))
    i, j = key // npt, key % npt
    # A matrix with the pattern, diagonally dominant so that SuperLU keeps the diagonal.
    off = i != j
    deg = np.bincount(np.r_[i[off], j[off]], minlength=npt)
    A = scipy.sparse.csc_matrix((np.r_[np.ones(2 * off.sum()), deg + 1.0], (np.r_[i[off], j[off], np.arange(npt)],
                                np.r_[j[off], i[off], np.arange(npt)])), shape=(npt, npt))
    # perm_c[p] is the place of column p in SuperLU's order.
    inv_pt = scipy.sparse.linalg.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True}).perm_c.astype(np.int64)
    perm_inv = (2 * inv_pt[:, None] + np.arange(2)).reshape(-1)
    # The variables' upper pattern: each point pair is a 2 x 2 block.
    a, b = inv_pt[i], inv_pt[j]
    rows = (2 * a[:, None, None] + np.arange(2)[None, :, None] + 0 * np.arange(2)[None, None, :]).reshape(-1)
    cols = (2 * b[:, None, None] + 0 * np.arange(2)[None, :, None] + np.arange(2)[None, None, :]).reshape(-1)
    lo, hi = np.minimum(rows, cols), np.maximum(rows, cols)
    key = np.unique(hi * nv + lo)
    Ai = np.ascontiguousarray(key % nv, dtype=np.int64)
    Ap = np.zeros(nv + 1, dtype=np.int64)
    np.cumsum(np.bincount(key // nv, minlength=nv), out=Ap[1:])
    etree, Lp = kernels.ldl_symbolic(Ap, Ai)
    diag = kernels.sparse_slots(Ap, Ai, perm_inv, np.arange(nv, dtype=np.int64)[:, None])[:, 0, 0]
    jac_slots = kernels.sparse_slots(Ap, Ai, perm_inv, jac)
    hess_slots = kernels.sparse_slots(Ap, Ai, perm_inv, hess)
    return (Ap, Ai, perm_inv, np.ascontiguousarray(diag), etree, Lp, jac_slots, hess_slots)
