"""Newton-system solvers and a conic solver on the same rounds of the 'fast' minimiser.

Run from the project root::

    .venv/bin/python benchmarks/bench_solvers.py [--cases corridor,forest-10,fields-50] [--seed 1]
        [--no-rounds]

For each case the planner's path (the planner ``swarmpath run`` chooses for the team) is
shortcut (as ``swarmpath run`` does) and the first round's model is built
(:class:`~swarmpath.optimisation.model.LengthModel`). Cases are bundled scenarios or
``benchmarks/scenarios`` files (``fields-200``, ``fields-500``). Two tables:

1. One Newton system of that round (the primal-dual Hessian at the start, damped as the
   solve damps it), factorised and solved by: the banded Cholesky (compiled, Numba), the
   sparse LDL^T in a minimum-degree order (compiled, Numba; what the minimiser uses for
   wide bands of teams up to 31 MAVs), the block-tridiagonal Cholesky (compiled, LAPACK blocks; for
   32 MAVs or more), QDLDL (``qdldl``, AMD order), CHOLMOD (``scikit-sparse``, supernodal, its
   best order: AMD, METIS or nested dissection) and SuperLU (``scipy.sparse.linalg.splu``).
   CPU time per factorisation and solve (the best of 5 after one warm-up, one BLAS thread
   for all, as the minimiser runs; the symbolic analysis, done once per round, is not
   counted), and the largest difference to the banded solution. A package that is not
   installed shows as "-"; the banded and sparse solvers are skipped beyond 20,000
   variables (a 200-MAV system's band takes minutes).
2. The whole round (``--no-rounds`` leaves it out): the barrier solve (banded and sparse) against Clarabel on the
   round's convex model (segment lengths and range edges as second-order cones,
   separation and obstacle rows linearised at the certified path, the trust box), each
   candidate backed off until the exact checker passes it (``refine.back_off``): time
   and the certified length after the round (equal length is the condition for
   keeping the faster one).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.optimisation import kernels
from swarmpath.optimisation.barrier import newton_system, solve_barrier
from swarmpath.optimisation.fast import warm_up
from swarmpath.optimisation.features import convex_pieces
from swarmpath.optimisation.model import LengthModel, localization_edges
from swarmpath.optimisation.refine import back_off
from swarmpath.pipeline import choose_planner, plan_stage
from swarmpath.scenario.io import load_scenario
from swarmpath.smoothing import shortcut
from threadpoolctl import threadpool_limits

ROOT = Path(__file__).resolve().parents[1]


def scenario_file(name: str) -> Path:
    bundled = ROOT / "swarmpath" / "scenarios" / f"{name}.yaml"
    return bundled if bundled.exists() else ROOT / "benchmarks" / "scenarios" / f"{name}.yaml"


def first_round(name: str, seed: int):
    scenario = load_scenario(scenario_file(name))
    checker = FeasibilityChecker(scenario)
    raw = plan_stage(scenario, checker, seed=seed, planner=choose_planner("auto", None, scenario.n)[0]).W
    W = shortcut(raw, checker, rng=np.random.default_rng(seed + 1)).W
    model = LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=4.0, margin=1e-4)
    return scenario, checker, W, model


def newton_matrix(model: LengthModel, mu: float = 1e-3):
    """The round's first Newton matrix (band storage and sparse upper CSC), gradient, damping."""
    P = np.ascontiguousarray(model.W.reshape(-1, 2), dtype=float)
    nv, m, u = model.nv, model.n_constraints, model.band
    x = model.x0.copy()
    g, coef, curv = np.empty(m), np.zeros((m, 4, 2)), np.zeros((m, 4, 2))
    grad_f, blocks = np.zeros(nv), np.zeros((model._hess_cols.shape[0], 2, 2))
    kernels._evaluate(P, x, model._vmap, model._vpts, model.n, model.r, model.eps, model.scale, model._cons, model._guard, g, coef, curv, grad_f, blocks, True)
    z, zl, zu = mu / g, mu / (x - model.lower), mu / (model.upper - x)
    H, grad = np.zeros((nv, u + 1)), np.zeros(nv)
    none = (np.zeros(0, dtype=np.int64),) * 6 + (np.zeros((0, 8, 8), dtype=np.int64), np.zeros((0, 4, 4), dtype=np.int64))
    kappa = kernels._assemble(H, np.zeros(0), np.zeros((0, 1, 1)), none, grad, u, x, model.lower, model.upper, mu, z, zl, zu, g,
                              coef.reshape(m, 8), curv.reshape(m, 8), model._jac_cols, grad_f, blocks, model._hess_cols)
    j = np.repeat(np.arange(nv), u + 1)
    i = j + np.tile(np.arange(u + 1), nv) - u
    ok = (i >= 0) & (H.reshape(-1) != 0)
    tau = 1e-2 * kappa
    U = scipy.sparse.csc_matrix((H.reshape(-1)[ok], (i[ok], j[ok])), shape=(nv, nv)) + tau * scipy.sparse.eye(nv, format="csc")
    return H, U.tocsc(), -grad, tau


def best_of(f, repeat: int = 5) -> tuple[float, np.ndarray]:
    """The least CPU time of ``repeat`` calls after one warm-up (on a shared machine, the
    figure others' load inflates least), and the last result."""
    out = f()
    best = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        out = f()
        best = min(best, time.process_time() - t0)
    return best, out


def linear_solvers(model: LengthModel) -> dict:
    with threadpool_limits(limits=1, user_api="blas"):
        return _linear_solvers(model)


def _linear_solvers(model: LengthModel) -> dict:
    H, U, rhs, tau = newton_matrix(model)
    full = (U + scipy.sparse.triu(U, 1).T).tocsc()
    row = {"nv": model.nv, "band": model.band, "nnz": full.nnz}
    small = model.nv <= 20_000
    C = U.tocoo()
    # The same matrix in the block-tridiagonal storage (2 n variables per configuration).
    Hb = np.zeros((2 * (model.nv // (2 * model.n)) - 1, 2 * model.n, 2 * model.n))
    for a, b, v in zip(C.row, C.col, C.data):
        kernels._block_put(Hb, min(a, b), max(a, b), v)
    R, b = (Hb.shape[0] + 1) // 2, Hb.shape[1]
    work = kernels.block_work(R, b)
    t, blocks = best_of(lambda: kernels._damped_blocks(Hb, rhs, 0.0, *work))
    ref = kernels._damped_solve(H, model.band, rhs, tau) if small else blocks
    row["blocks"] = (t, float(np.abs(blocks - ref).max()))
    row["banded"], row["sparse LDL"], row["nnz L"] = None, None, None
    if small:
        row["banded"] = (best_of(lambda: kernels._damped_solve(H, model.band, rhs, tau))[0], 0.0)
        system = newton_system(model)
        Hx = np.zeros(system[1].size)
        perm = system[2]
        # The same matrix in the sparse system's slots (its pattern holds the band's nonzeros).
        Hx[kernels.sparse_slots(system[0], system[1], perm, np.stack([C.row, C.col], 1).astype(np.int64))[:, 0, 1]] = C.data
        t, x = best_of(lambda: kernels._damped_sparse(system, Hx, rhs, 0.0))
        row["sparse LDL"] = (t, float(np.abs(x - ref).max()))
        row["nnz L"] = int(system[5][-1])
    try:
        import qdldl

        solver = qdldl.Solver(U, upper=True)
        t, x = best_of(lambda: (solver.update(U, upper=True), solver.solve(rhs))[1])
        row["QDLDL"] = (t, float(np.abs(x - ref).max()))
    except ImportError:
        row["QDLDL"] = None
    try:
        from sksparse.cholmod import analyze

        factor = analyze(full, mode="supernodal", ordering_method="best")
        t, x = best_of(lambda: (factor.cholesky_inplace(full), factor(rhs))[1])
        row["CHOLMOD"] = (t, float(np.abs(x - ref).max()))
    except ImportError:
        row["CHOLMOD"] = None
    t, x = best_of(lambda: scipy.sparse.linalg.splu(full, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                                    options={"SymmetricMode": True}).solve(rhs))
    row["SuperLU"] = (t, float(np.abs(x - ref).max()))
    return row


def clarabel_round(model: LengthModel, checker: FeasibilityChecker):
    """The round as a second-order cone program, solved by Clarabel: (x, seconds)."""
    import clarabel

    n, r, nv = model.n, model.r, model.nv
    d = model.derivatives(model.x0)
    n_sep, n_rng = len(model.sep[0]), len(model.rng[0])
    lin = np.r_[np.arange(n_sep), np.arange(n_sep + n_rng, len(d.g))]
    S = (r - 1) * n
    nz = nv + S  # variables: interior positions, then one epigraph t per segment
    blocks_A, blocks_b, cones = [], [], []
    # Linearised rows: g0 + J (x - x0) >= 0  ->  -J x + s = g0 - J x0, s >= 0.
    cols, vals = d.cols[lin], d.vals[lin]
    rr = np.repeat(np.arange(len(lin)), 8)
    keep = cols.reshape(-1) >= 0
    J = scipy.sparse.csc_matrix((vals.reshape(-1)[keep], (rr[keep], cols.reshape(-1)[keep])), shape=(len(lin), nz))
    blocks_A.append(-J)
    blocks_b.append(d.g[lin] - J[:, :nv] @ model.x0)
    # Trust box.
    eye = scipy.sparse.eye(nv, nz, format="csc")
    blocks_A += [eye, -eye]
    blocks_b += [model.upper, -model.lower]
    cones.append(clarabel.NonnegativeConeT(len(lin) + 2 * nv))

    def point(k, i):  # (coefficient rows for x, y) as (A rows, b) of the position of MAV i at k
        if 0 < k < r - 1:
            c = 2 * ((k - 1) * n + i)
            return c, None
        return None, model.W[k, i]

    def soc(rows_t, pairs, limit=None):
        """Cones ||p - q|| <= t (t variable rows_t) or <= limit, one per pair of points."""
        m = len(pairs)
        A = scipy.sparse.lil_matrix((3 * m, nz))
        b = np.zeros(3 * m)
        for q, ((k1, i1), (k0, i0)) in enumerate(pairs):
            if limit is None:
                A[3 * q, rows_t[q]] = -1.0
            else:
                b[3 * q] = limit
            for sign, (k, i) in ((1.0, (k1, i1)), (-1.0, (k0, i0))):
                c, fixed = point(k, i)
                for a in range(2):
                    if c is None:
                        b[3 * q + 1 + a] += sign * fixed[a]
                    else:
                        A[3 * q + 1 + a, c + a] = -sign
        blocks_A.append(A.tocsc())
        blocks_b.append(b)
        cones.extend([clarabel.SecondOrderConeT(3)] * m)

    soc(nv + np.arange(S), [((k + 1, i), (k, i)) for k in range(r - 1) for i in range(n)])
    kk, I, J2 = model.rng
    soc(None, [((int(k), int(i)), (int(k), int(j))) for k, i, j in zip(kk, I, J2)], limit=model.range_limit)
    A = scipy.sparse.vstack(blocks_A).tocsc()
    b = np.concatenate(blocks_b)
    q = np.r_[np.zeros(nv), np.ones(S)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    t0 = time.perf_counter()
    sol = clarabel.DefaultSolver(scipy.sparse.csc_matrix((nz, nz)), q, A, b, cones, settings).solve()
    return np.asarray(sol.x)[:nv], time.perf_counter() - t0, str(sol.status)


def round_row(name, checker, W, model) -> dict:
    row = {"case": name}
    for label, sparse in (("barrier, banded", False), ("barrier, sparse", True)):
        t0 = time.perf_counter()
        solved = solve_barrier(model, mu0=1e-3, max_newton=150, solver="sparse" if sparse else "banded")
        elapsed = time.perf_counter() - t0
        row[label] = (elapsed, metrics.length(back_off(W, model.path(solved.x), checker)))
    try:
        x, elapsed, status = clarabel_round(model, checker)
        row["Clarabel"] = (elapsed, metrics.length(back_off(W, model.path(np.clip(x, model.lower, model.upper)), checker)), status)
    except ImportError:
        row["Clarabel"] = None
    row["before"] = metrics.length(W)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="corridor,forest-10,fields-50", help="scenarios (bundled or benchmarks/scenarios)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-rounds", action="store_true", help="only the Newton systems, not the whole rounds")
    args = parser.parse_args()
    warm_up()
    lin, rounds = [], []
    for name in args.cases.split(","):
        scenario, checker, W, model = first_round(name, args.seed)
        lin.append({"case": f"{name} (n={scenario.n}, r={W.shape[0]})", **linear_solvers(model)})
        if not args.no_rounds:
            rounds.append(round_row(f"{name} (n={scenario.n}, r={W.shape[0]})", checker, W, model))
    names = ["banded", "sparse LDL", "blocks", "QDLDL", "CHOLMOD", "SuperLU"]
    print("| case | variables | half-band | nnz | nnz L | " + " | ".join(f"{s} ms" for s in names) + " | fastest other / blocks |")
    print("|---|" + "---:|" * (5 + len(names)))
    for row in lin:
        cells = [f"{row[s][0] * 1e3:.2f}" if row[s] else "-" for s in names]
        fastest = min((row[s][0], s) for s in names if row[s] and s != "blocks")
        print(f"| {row['case']} | {row['nv']} | {row['band']} | {row['nnz']} | {row['nnz L'] or '-'} | " + " | ".join(cells)
              + f" | {fastest[0] / row['blocks'][0]:.1f}x ({fastest[1]}) |")
    print("\nLargest difference to the banded solution (beyond 20,000 variables: to the blocks'): " + "; ".join(
        f"{row['case']}: " + ", ".join(f"{s} {row[s][1]:.1e}" for s in names if row[s] and s != "banded") for row in lin))
    if not rounds:
        return
    print("\n| case | length before m | " + " | ".join(f"{s} s | {s} length m" for s in ("barrier, banded", "barrier, sparse", "Clarabel")) + " |")
    print("|---|---:|" + "---:|---:|" * 3)
    for row in rounds:
        cells = []
        for s in ("barrier, banded", "barrier, sparse", "Clarabel"):
            cells += [f"{row[s][0]:.3f}", f"{row[s][1]:.3f}"] if row[s] else ["-", "-"]
        print(f"| {row['case']} | {row['before']:.3f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
