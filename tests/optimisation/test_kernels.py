"""The compiled kernels of 'fast' against independent references (NumPy, GEOS)."""

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "smoothing"))

from detour_paths import FOREST10_ROUTE, ROUTES, bundled, detour_path  # noqa: E402
from swarmpath.geometry.primitives import min_sq_distance  # noqa: E402
from swarmpath.optimisation import kernels  # noqa: E402
from swarmpath.optimisation.barrier import solve_barrier  # noqa: E402
from swarmpath.optimisation.features import convex_pieces  # noqa: E402
from swarmpath.optimisation.model import LengthModel, localization_edges  # noqa: E402


def _dense(ab: np.ndarray, u: int) -> np.ndarray:
    nv = ab.shape[0]
    H = np.zeros((nv, nv))
    for j in range(nv):
        for i in range(max(0, j - u), j + 1):
            H[i, j] = H[j, i] = ab[j, u + i - j]
    return H


@settings(max_examples=60, deadline=None)
@given(nv=st.integers(1, 40), u=st.integers(0, 12), seed=st.integers(0, 2**31 - 1), damping=st.sampled_from([0.0, 1e-6, 1.0]))
def test_band_solve_matches_dense_solve(nv, u, seed, damping):
    rng = np.random.default_rng(seed)
    u = min(u, nv - 1)
    # A positive semi-definite band matrix: a sum of outer products of short vectors.
    H = np.zeros((nv, nv))
    for _ in range(2 * nv):
        j = rng.integers(0, nv)
        v = np.zeros(nv)
        v[j:j + u + 1] = rng.normal(size=len(v[j:j + u + 1]))
        H += np.outer(v, v)
    H += 1e-3 * np.eye(nv)
    ab = np.zeros((nv, u + 1))
    for j in range(nv):
        for i in range(max(0, j - u), j + 1):
            ab[j, u + i - j] = H[i, j]
    np.testing.assert_array_equal(_dense(ab, u), H)
    rhs = rng.normal(size=nv)
    x = kernels._damped_solve(ab, u, rhs, damping)
    np.testing.assert_allclose((H + max(damping, 1e-12 * H.diagonal().max()) * np.eye(nv)) @ x, rhs, atol=1e-8 * max(1.0, np.abs(rhs).max()) * np.linalg.cond(H))


def test_band_solve_survives_a_singular_matrix():
    ab = np.zeros((4, 2))  # H = 0: the damping is raised until it factorises
    x = kernels._damped_solve(ab, 1, np.ones(4), 0.0)
    assert np.isfinite(x).all()


@settings(max_examples=60, deadline=None)
@given(nv=st.integers(1, 40), density=st.floats(0.0, 0.5), seed=st.integers(0, 2**31 - 1))
def test_sparse_ldl_matches_dense_solve(nv, density, seed):
    """The sparse LDL^T of random positive definite matrices (any pattern, any order)
    against NumPy; an indefinite matrix is refused."""
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(nv, nv)) * (rng.random((nv, nv)) < density)
    H = M @ M.T + 1e-2 * np.eye(nv)
    U = scipy.sparse.csc_matrix(np.triu(H))
    U.sort_indices()
    Ap, Ai = U.indptr.astype(np.int64), U.indices.astype(np.int64)
    etree, Lp = kernels.ldl_symbolic(Ap, Ai)
    Li, Lx, D = np.empty(Lp[-1], dtype=np.int64), np.empty(Lp[-1]), np.empty(nv)
    assert kernels._ldl_factor(Ap, Ai, U.data.copy(), etree, Lp, Li, Lx, D)
    rhs = rng.normal(size=nv)
    np.testing.assert_allclose(H @ kernels._ldl_solve(Lp, Li, Lx, D, rhs), rhs, atol=1e-8 * np.linalg.cond(H))
    U2 = scipy.sparse.csc_matrix(np.triu(H - 2 * np.abs(np.linalg.eigvalsh(H)).max() * np.eye(nv)))
    U2.sort_indices()
    e2, L2 = kernels.ldl_symbolic(U2.indptr.astype(np.int64), U2.indices.astype(np.int64))
    assert not kernels._ldl_factor(U2.indptr.astype(np.int64), U2.indices.astype(np.int64), U2.data.copy(), e2, L2,
                                   np.empty(L2[-1], dtype=np.int64), np.empty(L2[-1]), np.empty(nv))


@settings(max_examples=60, deadline=None)
@given(R=st.integers(1, 6), b=st.integers(1, 12), seed=st.integers(0, 2**31 - 1), damping=st.sampled_from([0.0, 1e-6, 1.0]),
       panel=st.sampled_from([None, 1, 2, 5]))
def test_block_tridiagonal_solve_matches_dense_solve(R, b, seed, damping, panel):
    """Random positive semi-definite block-tridiagonal matrices, entered as the assembly
    enters them (upper entries, ``_block_put``), against NumPy; the couplings' factors in
    panels of ``panel`` columns (default: ``block_work``'s)."""
    rng = np.random.default_rng(seed)
    nv = R * b
    H = np.zeros((nv, nv))
    for _ in range(2 * nv):  # outer products of vectors spanning two neighbouring blocks
        c = rng.integers(0, R)
        v = np.zeros(nv)
        v[c * b:min(nv, (c + 2) * b)] = rng.normal(size=min(nv, (c + 2) * b) - c * b) * (rng.random(min(nv, (c + 2) * b) - c * b) < 0.5)
        H += np.outer(v, v)
    Hb = np.zeros((2 * R - 1, b, b))
    for i in range(nv):
        for j in range(i, nv):
            if H[i, j] != 0.0:
                kernels._block_put(Hb, i, j, H[i, j])
    rhs = rng.normal(size=nv)
    work = kernels.block_work(R, b)
    if panel is not None:
        w = min(panel, b)
        work = (work[0], np.empty((R - 1, -(-b // w), b, w)), np.zeros((R - 1, -(-b // w)), dtype=np.int64))
    x = kernels._damped_blocks(Hb, rhs, damping, *work)
    tau = max(damping, 1e-12 * max(H.diagonal().max(), 1e-12))
    A = H + tau * np.eye(nv)
    if np.linalg.cond(A) < 1e10:
        np.testing.assert_allclose(A @ x, rhs, atol=1e-7 * max(1.0, np.abs(rhs).max()) * np.linalg.cond(A))
    assert np.isfinite(x).all()


@pytest.mark.parametrize("name", ["forest-10", "corridor"])
def test_the_newton_system_solvers_take_the_same_steps(name):
    """One round's barrier solve with the banded, the block-tridiagonal and the sparse
    factorisation."""
    scenario, checker = bundled(name)
    W = detour_path(checker, FOREST10_ROUTE if name == "forest-10" else ROUTES[name], rng=np.random.default_rng(4), step=3.0)
    model = LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=2.0, margin=1e-4)
    banded = solve_barrier(model, mu0=1e-3, max_newton=30, solver="banded")
    for solver in ("blocks", "sparse"):
        other = solve_barrier(model, mu0=1e-3, max_newton=30, solver=solver)
        assert other.n_newton == banded.n_newton
        np.testing.assert_allclose(other.x, banded.x, atol=1e-6)


@pytest.mark.parametrize("name", ["corridor", "rooms"])
def test_constraint_values_match_independent_distances(name):
    scenario, checker = bundled(name)
    W = detour_path(checker, ROUTES[name], rng=np.random.default_rng(4), step=3.0)
    model = LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=2.0, margin=1e-4)
    x = model.x0 + np.random.default_rng(5).normal(scale=0.05, size=model.x0.shape)
    P = model.path(x).reshape(-1, 2)
    g = model._evaluate(P) - model.shift
    sep, rng_, vtx, vtx_at, _, edg, edg_a, edg_b, _, limits, _ = model._cons
    m0, m1, m2 = len(sep), len(sep) + len(rng_), len(sep) + len(rng_) + len(vtx)
    D0 = P[sep[:, 0]] - P[sep[:, 1]]
    d2, _ = min_sq_distance(D0, P[sep[:, 2]] - P[sep[:, 3]] - D0)
    np.testing.assert_allclose(g[:m0], np.sqrt(d2) - limits[0], atol=1e-12)
    np.testing.assert_allclose(g[m0:m1], limits[1] - np.linalg.norm(P[rng_[:, 0]] - P[rng_[:, 1]], axis=1), atol=1e-12)
    segs = shapely.linestrings(np.stack([P[vtx[:, 0]], P[vtx[:, 1]]], axis=1))
    np.testing.assert_allclose(g[m1:m2], shapely.distance(segs, shapely.points(vtx_at)) - limits[2], atol=1e-9)
    edges = shapely.linestrings(np.stack([edg_a, edg_b], axis=1))
    np.testing.assert_allclose(g[m2:], shapely.distance(edges, shapely.points(P[edg])) - limits[2], atol=1e-9)
    assert m0 and m1 > m0 and m2 > m1 and len(g) > m2


def test_guard_refuses_a_segment_swept_across_an_obstacle():
    scenario, checker = bundled("corridor")
    W = detour_path(checker, ROUTES["corridor"], rng=np.random.default_rng(1), step=3.0)
    model = LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=50.0, margin=1e-4)
    assert model.trial(model.x0)[2]
    # Every interior configuration jumps to the goal's side: some segment crosses a wall.
    far = np.broadcast_to(W[-1], W[1:-1].shape).ravel()
    assert not model.trial(far)[2]


def _segment_distance(x):
    """Distance from the origin to the segment x[:2] -> x[2:], and the closest progress."""
    D0, D1 = x[:2][None], x[2:][None]
    d2, s = min_sq_distance(D0, D1 - D0)
    return float(np.sqrt(d2[0])), float(s[0])


@settings(max_examples=80, deadline=None)
@given(x=st.lists(st.floats(-5, 5), min_size=4, max_size=4))
def test_bend_is_the_concave_part_of_the_distance_hessian(x):
    x = np.array(x)
    d, s = _segment_distance(x)
    V = x[2:] - x[:2]
    if not (0.05 < s < 0.95) or d < 0.05 or np.linalg.norm(V) < 0.05:
        return
    u = (x[:2] + s * V) / d
    out = np.zeros(4)
    kernels._bend(u[0], u[1], d, V[0], V[1], s, out)
    h = 1e-4 * max(1.0, d)
    E = np.eye(4) * h
    H = np.array([[(_segment_distance(x + E[i] + E[j])[0] - _segment_distance(x + E[i] - E[j])[0]
                    - _segment_distance(x - E[i] + E[j])[0] + _segment_distance(x - E[i] - E[j])[0]) / (4 * h * h)
                   for j in range(4)] for i in range(4)])
    lam, vec = np.linalg.eigh(H)
    assert lam[1] > -1e-5 * max(1.0, np.abs(lam).max())  # one negative eigenvalue at most
    concave = np.outer(vec[:, 0], vec[:, 0]) * -min(lam[0], 0.0)
    np.testing.assert_allclose(np.outer(out, out), concave, atol=2e-4 * max(1.0, np.abs(H).max()))
