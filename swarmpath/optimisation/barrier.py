"""An interior-point Newton method for the smooth models of :mod:`.model`.

Minimises ``f(x)`` subject to ``g(x) > 0`` and ``lower < x < upper`` along the central
path of the log barrier ``f - mu (sum log g + sum log(x - lower) + sum log(upper - x))``
for decreasing ``mu`` (Fiacco and McCormick; Boyd and Vandenberghe 2004, section 11.3),
with primal-dual scaling (Nocedal and Wright 2006, section 19.3): the barrier's Hessian
uses dual estimates ``z`` in place of ``mu / g``. The Hessian is the objective's exact one,
``J^T diag(z / g) J``, the exact curvature of the concave constraints (range) and the
box terms; the other constraints' own curvature is left out. Steps are damped
(Levenberg-Marquardt: the length is flat where a configuration slides along straight
stretches of every MAV's path), kept 10 % inside every linearised constraint, capped so
that no MAV position moves more than ``step_cap``, and refused where the model's guard
objects (:meth:`~swarmpath.optimisation.model.LengthModel.trial`).

Variables are ordered configuration by configuration, so the Hessian is banded (a
configuration couples with its neighbours only): it is assembled in band storage and
factorised as a band, or as a sparse matrix for large teams.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from swarmpath.optimisation.model import Derivatives, LengthModel


#: Bands wider than this (half-bandwidth) are factorised as sparse matrices.
_WIDE_BAND = 16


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
    x = model.x0.copy()
    lo, hi = model.lower, model.upper
    nv = x.shape[0]
    mu = mu0
    f, g, _ = model.trial(x)
    phi = _phi(f, g, x, lo, hi, mu)
    z, zl, zu = mu / g, mu / (x - lo), mu / (hi - x)
    band = None
    lam = 1e-2  # Levenberg-Marquardt weight, in units of kappa (below)
    d = H = None
    steps = 0
    while steps < max_newton:
        if d is None:
            d = model.derivatives(x)
            band = band or _Band(d, nv)
            H = None
        if H is None:
            H, grad = band.system(d, x, lo, hi, mu, z, zl, zu)
            # The damping's scale: the mean curvature, with the huge ones of constraints
            # hugging their limits capped so that they do not stiffen every direction.
            diag = band.diagonal(H)
            kappa = float(np.mean(np.minimum(diag, 100.0 * np.median(diag)))) if nv else 1.0
        dx = band.solve(H, -grad, lam * kappa)
        steps += 1
        lin = float(grad @ dx)
        quad = -lin - lam * kappa * float(dx @ dx)  # dx^T H dx, from (H + lam I) dx = -grad
        alpha = first = min(_max_step(x, dx, lo, hi, step_cap), _to_boundary(d, dx))
        if not -alpha * lin - 0.5 * alpha**2 * quad > mu:
            # Centred to within mu (the objective is about 1): the next weight.
            # (mu0 times powers of mu_factor lands a rounding error above mu_final.)
            if mu <= mu_final * (1.0 + 1e-9):
                return BarrierResult(x, steps, mu, True, False, z)
            mu *= mu_factor
            phi = _phi(d.f, d.g, x, lo, hi, mu)
            z, zl, zu = np.minimum(z, 1e3 * mu / d.g), zl * mu_factor, zu * mu_factor
            # Same point: the derivatives stand, only the system changes with mu.
            H = None
            continue
        accepted = False
        refused = 0
        for _ in range(8):
            trial = x + alpha * dx
            ft, gt, guard_ok = model.trial(trial)
            if gt.size and gt.min() <= 0:
                alpha *= 0.5
                continue
            if not guard_ok:
                refused += 1
                alpha *= 0.5
                continue
            phit = _phi(ft, gt, trial, lo, hi, mu)
            pred = -alpha * lin - 0.5 * alpha**2 * quad
            accepted = phi - phit >= 0.1 * pred
            break
        if refused >= 2:
            return BarrierResult(trial if accepted else x, steps, mu, False, True, z)
        if not accepted:
            lam *= 4.0
            continue
        if first < 0.5:
            # A constraint cut the step short: the Newton direction runs into it, a
            # more damped one turns along it.
            lam *= 2.0
        elif alpha == first and phi - phit > 0.75 * pred:
            lam = max(lam / 4.0, 1e-6)
        # Dual steps towards mu / slack along the linearised change of the slacks.
        step = alpha * dx
        change = _jacobian_times(d, step)
        z = _dual_step(z, mu / d.g - z - z / d.g * change)
        zl = _dual_step(zl, mu / (x - lo) - zl - zl / (x - lo) * step)
        zu = _dual_step(zu, mu / (hi - x) - zu + zu / (hi - x) * step)
        x, phi, d = trial, phit, None
    return BarrierResult(x, steps, mu, False, False, z)


class _Band:
    """Assembly and factorisation of the Newton system, the Hessian in band storage.

    The sparsity of the model's derivatives is fixed for a model, so the positions of
    all Hessian contributions (and, for wide bands, the sparse matrix's pattern) are
    computed once.
    """

    def __init__(self, d: Derivatives, nv: int):
        self.nv = nv
        groups = [d.hess_cols, d.cols, d.curv_cols]
        self.u = u = max([0] + [_width(c) for c in groups])
        flat, keep = [], []
        for cols in groups:
            a, b = cols[:, :, None], cols[:, None, :]
            k = ((a >= 0) & (b >= 0) & (a <= b)).ravel()
            flat.append(((u + a - b) * nv + b).ravel())
            keep.append(k)
        self.keep = np.concatenate(keep)
        # Only the kept products are formed: the flat positions of the kept entries of
        # each group's (rows, w, w) blocks, and for the Jacobian products the two
        # factors' positions in the (m, w) values and the row of each.
        self.kept = [np.flatnonzero(k) for k in keep]
        w = d.cols.shape[1]
        k1 = self.kept[1]
        self.jac_row = k1 // (w * w)
        self.jac_a = self.jac_row * w + (k1 // w) % w
        self.jac_b = self.jac_row * w + k1 % w
        self.curv_row = self.kept[2] // (d.curv_cols.shape[1] ** 2) if d.curv_cols.size else np.zeros(0, dtype=int)
        # Every diagonal entry is a slot (the box terms touch them all).
        used = np.concatenate([np.concatenate(flat)[self.keep], u * nv + np.arange(nv)])
        self.slots, inverse = np.unique(used, return_inverse=True)
        self.slot_of = inverse[: int(self.keep.sum())]
        self.diag_slot = inverse[int(self.keep.sum()):]
        self.jt_cols = np.where(d.cols < 0, nv, d.cols).ravel()
        self.wide = u > _WIDE_BAND
        if self.wide:
            # The symmetric sparse pattern: each slot (i <= j) at (i, j) and (j, i).
            j = self.slots % nv
            i = j - (u - self.slots // nv)
            off = i != j
            rows = np.concatenate([i, j[off]])
            cols = np.concatenate([j, i[off]])
            src = np.concatenate([np.arange(len(i)), np.flatnonzero(off)])
            pattern = scipy.sparse.coo_matrix((np.arange(1, len(src) + 1, dtype=float), (rows, cols)), shape=(nv, nv)).tocsc()
            self.csc_src = src[pattern.data.astype(int) - 1]
            self.csc_shape = (pattern.indices, pattern.indptr)
            self.csc_diag = np.flatnonzero(rows[pattern.data.astype(int) - 1] == cols[pattern.data.astype(int) - 1])

    def system(self, d: Derivatives, x, lo, hi, mu, z, zl, zu):
        """Slot values of the primal-dual Hessian and the barrier gradient at x."""
        nv = self.nv
        s_lo, s_hi = x - lo, hi - x
        inv_g = 1.0 / d.g
        jt = np.bincount(self.jt_cols, (d.vals * (mu * inv_g)[:, None]).ravel(), minlength=nv + 1)[:nv]
        grad = d.grad - jt - mu / s_lo + mu / s_hi
        jv = d.vals.ravel()
        vals = np.concatenate([
            d.hess_mats.ravel()[self.kept[0]],
            jv[self.jac_a] * jv[self.jac_b] * (z * inv_g)[self.jac_row],
            -d.curv_mats.ravel()[self.kept[2]] * z[d.curv_rows][self.curv_row],
        ])
        H = np.bincount(self.slot_of, vals, minlength=len(self.slots))
        H[self.diag_slot] += zl / s_lo + zu / s_hi
        return H, grad

    def diagonal(self, H: np.ndarray) -> np.ndarray:
        return H[self.diag_slot]

    def solve(self, H: np.ndarray, rhs: np.ndarray, damping: float) -> np.ndarray:
        """Solve ``(H + damping I) dx = rhs`` for the positive semi-definite H.

        Narrow bands go to LAPACK's banded Cholesky. Wide ones (large teams) go to a
        sparse factorisation: the band is mostly empty there, and threaded BLAS in a
        wide banded factorisation can be very slow on a busy machine.
        """
        diag = H[self.diag_slot]
        tau = max(damping, 1e-12 * max(float(diag.max()), 1e-12))
        for _ in range(8):
            try:
                if self.wide:
                    data = H[self.csc_src]
                    data[self.csc_diag] += tau
                    A = scipy.sparse.csc_matrix((data, *self.csc_shape), shape=(self.nv, self.nv))
                    lu = scipy.sparse.linalg.splu(
                        A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
                    )
                    return lu.solve(rhs)
                ab = np.zeros((self.u + 1) * self.nv)
                ab[self.slots] = H
                ab = ab.reshape(self.u + 1, self.nv)
                ab[-1] += tau
                return scipy.linalg.solveh_banded(ab, rhs, check_finite=False)
            except (np.linalg.LinAlgError, RuntimeError):
                tau *= 100.0
        return rhs / max(float(diag.max()), 1e-12)


def _width(cols: np.ndarray) -> int:
    c = np.where(cols < 0, np.iinfo(np.int64).min, cols)
    hi = c.max(axis=1) if cols.size else np.zeros(0)
    lo = np.where(cols < 0, np.iinfo(np.int64).max, cols).min(axis=1) if cols.size else np.zeros(0)
    ok = hi >= 0
    return int((hi[ok] - lo[ok]).max()) if ok.any() else 0


def _phi(f, g, x, lo, hi, mu) -> float:
    return f - mu * (np.log(g).sum() + np.log(x - lo).sum() + np.log(hi - x).sum())


def _jacobian_times(d: Derivatives, dx: np.ndarray) -> np.ndarray:
    return np.where(d.cols >= 0, d.vals * dx[np.maximum(d.cols, 0)], 0.0).sum(axis=1)


def _to_boundary(d: Derivatives, dx: np.ndarray) -> float:
    """Largest step in (0, 1] keeping every linearised constraint at 10 % of its value."""
    if d.g.size == 0:
        return 1.0
    change = _jacobian_times(d, dx)
    falling = change < 0
    if not falling.any():
        return 1.0
    return min(1.0, 0.9 * float(np.min(d.g[falling] / -change[falling])))


def _max_step(x, dx, lo, hi, step_cap) -> float:
    """Largest step in (0, 1] staying 1 % inside the box, with the displacement cap."""
    alpha = 1.0
    neg, pos = dx < 0, dx > 0
    if neg.any():
        alpha = min(alpha, 0.99 * float(np.min((lo[neg] - x[neg]) / dx[neg])))
    if pos.any():
        alpha = min(alpha, 0.99 * float(np.min((hi[pos] - x[pos]) / dx[pos])))
    move = float(np.sqrt((dx.reshape(-1, 2) ** 2).sum(axis=1)).max()) if dx.size else 0.0
    if move * alpha > step_cap:
        alpha = step_cap / move
    return alpha


def _dual_step(z: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """``z + a dz`` with the largest a in (0, 1] keeping 1 % of every z."""
    neg = dz < 0
    a = min(1.0, 0.99 * float(np.min(-z[neg] / dz[neg]))) if neg.any() else 1.0
    return z + a * dz
