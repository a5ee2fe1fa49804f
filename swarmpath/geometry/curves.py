"""Conservative certificates of polynomial motion (docs/formats.md, rules 1 to 4 at every instant).

A timed plan is a list of pieces, each ``p(tau) = sum_m C[m] tau^m`` for tau in [0, T]
with ``C`` of shape (d + 1, n, 2). Most pieces fly a straight synchronized segment: all
MAVs are affine images of one shared scalar progress. Those are recognised from their
Bernstein control points (a curve lies on a line exactly when its control points do) and
handed to the checker's exact ``is_valid_motions`` for the segment the progress spans.

Genuinely curved pieces (``blend``'s corner windows) are judged from the Bernstein form on
[0, 1]: the curve lies in the convex hull of its control points, and de Casteljau halving
makes the hulls converge quadratically to the curve (Farin, *Curves and Surfaces for
CAGD*, ch. 4-6). On every sub-interval, each rule is decided from hulls:

1. bounds: every control point inside the shrunk box (``checker.lower``/``upper``, slack);
2. obstacles: each MAV's hull passes ``checker.regions_clear``;
3. separation: a pair's ``|offset|^2`` is a polynomial of degree 2d whose least Bernstein
   coefficient bounds it from below;
4. localization: an edge is certain where the largest Bernstein coefficient of
   ``|offset|^2`` is within range (and, with line of sight, the hull of both MAVs' control
   points passes ``checker.sight_clear``); the rule holds where the certain edges satisfy it.

Undecided sub-intervals are halved; every new midpoint (and the piece's ends) is checked
by the checker's exact configuration test, so a real violation is found and named. A piece
still undecided after ``MAX_DEPTH`` halvings, or with more than ``MAX_LIVE`` sub-intervals
open at once, is refused: the test may refuse a feasible piece, never accept an infeasible
one (up to floating-point rounding of the coefficients, far below the 1e-6 m slack).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from math import comb

import numpy as np
import shapely

from swarmpath.geometry.feasibility import Violation
from swarmpath.geometry.primitives import adjacency, graph_ok, pair_indices
from swarmpath.geometry.tolerances import SLACK

#: Halvings of a piece before an undecided rule refuses it.
MAX_DEPTH = 20
#: Sub-intervals of one piece open at once before it is refused.
MAX_LIVE = 512
#: A piece whose control points are this close (m) to one line is straight: rounding only.
STRAIGHT_TOL = 1e-12


def piece_violations(durations, coefs, checker) -> list[Violation]:
    """Every piece that is not certified, as records (kind 'piece', s = tau / T); empty = certified.

    Parameters
    ----------
    durations : (J,) piece durations T, s, all > 0
    coefs : (J, d + 1, n, 2) or a list of (d_j + 1, n, 2), ascending powers of tau, m
    checker : FeasibilityChecker

    A piece with a real violation gets the checker's records at its first instant found
    (the detail gives the time, pieces taken as consecutive from t = 0); a piece refused at
    the subdivision limit gets one record saying it could not be certified.
    """
    return _certify(durations, coefs, checker, explain=True)[1]


def pieces_certified(durations, coefs, checker) -> np.ndarray:
    """(J,) bool: the fast variant of :func:`piece_violations` for timing loops."""
    return _certify(durations, coefs, checker, explain=False)[0]


def bernstein(durations, coefs) -> np.ndarray:
    """Bernstein control points (J, d + 1, n, 2) of each piece on u = tau / T in [0, 1]."""
    T, C = _stack(durations, coefs)
    d = C.shape[1] - 1
    A = C * (T[:, None] ** np.arange(d + 1))[:, :, None, None]  # powers of u
    return np.einsum("km,jm...->jk...", _to_bernstein(d), A)


# ---------------------------------------------------------------------------------------


def _stack(durations, coefs) -> tuple[np.ndarray, np.ndarray]:
    T = np.asarray(durations, dtype=float).reshape(-1)
    if isinstance(coefs, np.ndarray):
        return T, coefs.astype(float, copy=False)
    coefs = [np.asarray(c, dtype=float) for c in coefs]
    if not coefs:
        return T, np.zeros((0, 1, 0, 2))
    rows = max(c.shape[0] for c in coefs)  # a lower degree is a higher one with zero terms
    C = np.zeros((len(coefs), rows) + coefs[0].shape[1:])
    for j, c in enumerate(coefs):
        C[j, : c.shape[0]] = c
    return T, C


@lru_cache(maxsize=16)
def _to_bernstein(d: int) -> np.ndarray:
    """b_k = sum_{m <= k} C(k, m) / C(d, m) a_m for power coefficients a in u."""
    return np.array([[comb(k, m) / comb(d, m) if m <= k else 0.0 for m in range(d + 1)] for k in range(d + 1)])


@lru_cache(maxsize=16)
def _halves(d: int) -> tuple[np.ndarray, np.ndarray]:
    """De Casteljau at u = 1/2 as matrices: left and right control points from the parent's."""
    L = np.array([[comb(k, j) / 2.0**k if j <= k else 0.0 for j in range(d + 1)] for k in range(d + 1)])
    return L, L[::-1, ::-1]


@lru_cache(maxsize=16)
def _product(d: int) -> np.ndarray:
    """(2d + 1, d + 1, d + 1): Bernstein coefficients of f g from those of f and g."""
    M = np.zeros((2 * d + 1, d + 1, d + 1))
    for i in range(d + 1):
        for j in range(d + 1):
            M[i + j, i, j] = comb(d, i) * comb(d, j) / comb(2 * d, i + j)
    return M


def _straight(B: np.ndarray):
    """Pieces on one synchronized segment: mask (J,), and the segment's ends (J, n, 2) each.

    The progress f has Bernstein coefficients ``<b_k - b_0, D> / |D|^2`` (D = b_d - b_0,
    joint over the team); its range lies within theirs, so the segment from their least
    to their greatest value holds the whole piece.
    """
    rel = B - B[:, :1]
    D = rel[:, -1]
    DD = np.einsum("jnc,jnc->j", D, D)
    beta = np.einsum("jknc,jnc->jk", rel, D) / np.where(DD > 0, DD, 1.0)[:, None]
    off = rel - beta[:, :, None, None] * D[:, None]
    straight = np.linalg.norm(off, axis=-1).max(axis=(1, 2)) <= STRAIGHT_TOL * (1.0 + np.abs(B).max(axis=(1, 2, 3)))
    Q0 = B[:, 0] + beta.min(axis=1)[:, None, None] * D
    Q1 = B[:, 0] + beta.max(axis=1)[:, None, None] * D
    return straight, Q0, Q1


def _certify(durations, coefs, checker, *, explain: bool) -> tuple[np.ndarray, list[Violation]]:
    T, C = _stack(durations, coefs)
    ok = np.ones(T.shape[0], dtype=bool)
    if T.size == 0:
        return ok, []
    B = bernstein(T, C)
    straight, Q0, Q1 = _straight(B)
    idx = np.flatnonzero(straight)
    if idx.size:
        ok[idx] = checker.is_valid_motions(Q0[idx], Q1[idx])
    # Curved pieces, and straight ones the segment test refuses (to find and name the
    # instant, or to accept a piece whose progress overshoots the segment harmlessly).
    curved = np.flatnonzero(~ok | ~straight)
    found: list[Violation] = []
    if curved.size:
        sub_ok, bad = _subdivide(B[curved], checker, explain=explain)
        ok[curved] = sub_ok
        starts = np.concatenate([[0.0], np.cumsum(T)[:-1]])
        for j, u, records in bad:
            k = int(curved[j])
            at = f" (t={starts[k] + u * T[k]:.3f} s)"
            found += [dataclasses.replace(v, kind="piece", index=k, s=u, detail=v.detail + at) for v in records]
    return ok, sorted(found, key=lambda v: (v.index, v.s))


def _subdivide(B: np.ndarray, checker, *, explain: bool):
    """Hull tests and halving, all pieces' sub-intervals at once, level by level.

    Returns ok (J,) and, when ``explain``, (piece, s, records) for each refused piece.
    """
    J, _, n, _ = B.shape
    P = pair_indices(n)[0].size
    ok = np.ones(J, dtype=bool)
    bad: list = []
    piece = np.arange(J)
    lo = np.zeros(J)
    width = 1.0
    und = {"bounds": np.ones((J, n), bool), "obstacles": np.ones((J, n), bool),
           "separation": np.ones((J, P), bool), "localization": np.ones((J, 1), bool)}

    def refuse(rows, s, q_of, why):
        """Mark the pieces of ``rows`` refused; s (len(rows),) their instants."""
        first = {}
        for r, u in zip(rows, s):
            if ok[piece[r]] and (piece[r] not in first or u < first[piece[r]][1]):
                first[piece[r]] = (r, u)
        for j, (r, u) in first.items():
            ok[j] = False
            if explain:
                bad.append((int(j), float(u), why(r, q_of(r))))

    def exact(r, q):
        return checker.config_violations(q) or [_undecided(B[r], und, r, checker, q, depth)]

    for depth in range(MAX_DEPTH + 1):
        keep = ok[piece]
        B, piece, lo = B[keep], piece[keep], lo[keep]
        und = {k: v[keep] for k, v in und.items()}
        _decide(B, und, checker)
        live = np.any(np.concatenate(list(und.values()), axis=1), axis=1)
        B, piece, lo = B[live], piece[live], lo[live]
        und = {k: v[live] for k, v in und.items()}
        if piece.size == 0:
            break
        # Midpoints (and the piece's ends) are points of the curve: a wrong one is real.
        Lb, Rb, q = _split_mid(B)
        tests = [(q, lo + width / 2)] + ([(B[:, 0], lo), (B[:, -1], lo + 1.0)] if depth == 0 else [])
        for pts, s in tests:
            wrong = np.flatnonzero(ok[piece] & _wrong(pts, und, checker))
            refuse(wrong, s[wrong], lambda r, p=pts: p[r], exact)
        crowded = np.bincount(piece, minlength=J)[piece] > MAX_LIVE
        if depth == MAX_DEPTH or crowded.any():
            rows = np.flatnonzero(ok[piece] & (crowded | (depth == MAX_DEPTH)))
            refuse(rows, lo[rows] + width / 2, lambda r: q[r],
                   lambda r, p: [_undecided(B[r], und, r, checker, p, depth)])
        width /= 2
        B = np.concatenate([Lb, Rb])
        piece = np.concatenate([piece, piece])
        lo = np.concatenate([lo, lo + width])
        und = {k: np.concatenate([v, v]) for k, v in und.items()}
    return ok, bad


def _split_mid(B: np.ndarray):
    """Left and right halves (K, d + 1, n, 2) and the curve at the middle (K, n, 2)."""
    L, R = _halves(B.shape[1] - 1)
    Lb = np.einsum("ij,kj...->ki...", L, B)
    Rb = np.einsum("ij,kj...->ki...", R, B)
    return Lb, Rb, Lb[:, -1]


def _sq_bounds(B: np.ndarray, refine) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (K, P) of every pair's squared distance on each sub-interval.

    First from the box around the offset's control points (cheap, decides most pairs);
    then, where ``refine(lower, upper)`` (K, P) asks, from the Bernstein coefficients of
    ``|offset|^2`` (degree 2d), the tighter bounds of the two kept.
    """
    I, J = pair_indices(B.shape[2])
    Dp = B[:, :, I] - B[:, :, J]  # (K, d + 1, P, 2)
    mn, mx = Dp.min(axis=1), Dp.max(axis=1)
    lower = ((np.maximum(mn, 0.0) + np.maximum(-mx, 0.0)) ** 2).sum(axis=-1)
    upper = (np.maximum(-mn, mx) ** 2).sum(axis=-1)
    rows, pairs = np.nonzero(refine(lower, upper))
    if rows.size:
        D = Dp[rows, :, pairs]  # (m, d + 1, 2)
        G = D @ np.swapaxes(D, 1, 2)  # inner products of control points
        M = _product(B.shape[1] - 1)
        sq = G.reshape(rows.size, -1) @ M.reshape(M.shape[0], -1).T
        lower[rows, pairs] = np.maximum(lower[rows, pairs], sq.min(axis=-1))
        upper[rows, pairs] = np.minimum(upper[rows, pairs], sq.max(axis=-1))
    return lower, upper


def _wrong(q: np.ndarray, und: dict, checker) -> np.ndarray:
    """(K,) bool: points q (K, n, 2) of the curve that break a rule still open there (exact)."""
    bad = np.zeros(q.shape[0], dtype=bool)
    rows, mavs = np.nonzero(und["bounds"] | und["obstacles"])
    if rows.size:
        p = q[rows, mavs]
        bad[rows[~checker.mav_motions_valid(p, p)]] = True
    rows, pairs = np.nonzero(und["separation"])
    if rows.size:
        I, J = pair_indices(q.shape[1])
        a, b = q[rows, I[pairs]], q[rows, J[pairs]]
        bad[rows[~checker.pair_motions_valid(a, a, b, b)]] = True
    rows = np.flatnonzero(und["localization"][:, 0])
    if rows.size:
        bad[rows[~checker.localization_valid(q[rows], q[rows])]] = True
    return bad


def _hulls(points: np.ndarray) -> np.ndarray:
    """Convex hulls (points, lines or polygons) of point sets (K, m, 2)."""
    return shapely.convex_hull(shapely.multipoints(points))


def _certain_edges(B: np.ndarray, upper: np.ndarray, checker) -> np.ndarray:
    """(K, P) bool: pairs in range (and in sight) at every instant of each sub-interval,
    given upper bounds (K, P) of their squared distances."""
    certain = upper <= (checker.max_range + SLACK) ** 2
    if checker.line_of_sight:
        # Sight hulls only where range alone already gives a good graph.
        hopeful = graph_ok(adjacency(certain, checker.n), checker.mode, checker.min_neighbors)
        rows, pairs = np.nonzero(certain & hopeful[:, None])
        if rows.size:
            I, J = pair_indices(checker.n)
            both = np.concatenate([B[rows, :, I[pairs]], B[rows, :, J[pairs]]], axis=1)
            certain[rows, pairs] = checker.sight_clear(_hulls(both))
        certain &= hopeful[:, None]
    return certain


def _decide(B: np.ndarray, und: dict, checker) -> None:
    """Clear, in ``und``, the rules that the hulls of sub-intervals B (K, d + 1, n, 2) certify."""
    inside = ((B >= checker.lower - SLACK) & (B <= checker.upper + SLACK)).all(axis=(1, 3))
    und["bounds"] &= ~inside
    rows, mavs = np.nonzero(und["obstacles"])
    if rows.size:
        clear = checker.regions_clear(_hulls(B[rows, :, mavs]))
        und["obstacles"][rows[clear], mavs[clear]] = False
    loc = und["localization"][:, 0]
    need = np.flatnonzero(und["separation"].any(axis=1) | loc)
    if need.size == 0:
        return
    near, far = (checker.min_separation - SLACK) ** 2, (checker.max_range + SLACK) ** 2
    sep, loc = und["separation"][need], loc[need]

    def refine(lower, upper):
        return (sep & (lower < near)) | (loc[:, None] & (lower <= far) & (upper > far))

    lower, upper = _sq_bounds(B[need], refine)
    und["separation"][need] = sep & (lower < near)
    if loc.any():
        certain = _certain_edges(B[need[loc]], upper[loc], checker)
        good = graph_ok(adjacency(certain, checker.n), checker.mode, checker.min_neighbors)
        und["localization"][need[loc][good], 0] = False


def _undecided(Bk: np.ndarray, und: dict, r: int, checker, q: np.ndarray, depth: int) -> Violation:
    """The record of a sub-interval whose hulls decide no verdict: its first open rule."""
    I, J = pair_indices(checker.n)
    if und["bounds"][r].any():
        rule, mavs = "bounds", np.flatnonzero(und["bounds"][r])
    elif und["obstacles"][r].any():
        rule, mavs = "obstacles", np.flatnonzero(und["obstacles"][r])
    elif und["separation"][r].any():
        p = np.flatnonzero(und["separation"][r])
        rule, mavs = "separation", np.unique(np.concatenate([I[p], J[p]]))
    else:
        rule = "localization"
        upper = _sq_bounds(Bk[None], lambda lower, upper: np.ones(lower.shape, dtype=bool))[1]
        A = adjacency(_certain_edges(Bk[None], upper, checker), checker.n)[0]
        mavs = _loose_mavs(A, checker)
    mavs = tuple(int(i) for i in mavs)
    place = q[list(mavs)].mean(axis=0) if mavs else q.mean(axis=0)
    return Violation(rule, mavs, "piece", 0, 0.0, (float(place[0]), float(place[1])),
                     f"could not be certified (Bernstein hulls undecided after {depth} halvings)")


def _loose_mavs(A: np.ndarray, checker) -> np.ndarray:
    """MAVs the certain-edge graph A (n, n) leaves short of rule 4."""
    degree = A.sum(axis=1)
    if checker.mode == "connected":
        from scipy.sparse.csgraph import connected_components

        _, labels = connected_components(A, directed=False)
        return np.flatnonzero(labels != np.bincount(labels).argmax())
    need = checker.min_neighbors if checker.mode == "nearest" else checker.n - 1
    return np.flatnonzero(degree < need)
