"""Smooth models of the length minimisation around a certified path, with exact gradients.

These are optimisation models, not feasibility decisions: the checker certifies every
path the optimiser keeps. The model of one round is built from the last certified path
``W`` and a trust radius (no coordinate moves further than that in the round):

- objective: the team's length, each segment's length smoothed as ``sqrt(|d|^2 + eps^2)``
  and scaled by the certified length; gradient and Hessian exact;
- bounds: a box on every coordinate, the shrunk world box intersected with the trust
  box; positions are linear along a segment, so the ends decide, exactly;
- separation: per segment and pair, the closed-form minimum distance along the segment
  (the distance from the origin to the segment of the pair's offsets), gradient by the
  envelope theorem;
- localization: per configuration, the lengths of the edges of a graph chosen on ``W``
  (:func:`localization_edges`), kept at both ends of each segment: a squared distance is
  convex in ``s``, so an edge within range at both ends is within range throughout;
- obstacles: per MAV segment and nearby convex obstacle piece, the distance of each
  piece vertex to the segment and of each segment end to each piece edge (the closest
  pair of a segment and a convex polygon apart always involves one of these).

The signed distance of a segment to a piece is the minimum of those features, with kinks
where they tie; each feature alone is smooth, so the features are the constraints. But
an unsigned feature cannot tell a segment that has swept across a corner from one that
has not, so the signed distance is kept as a guard (:meth:`LengthModel.trial`), and so
is the separation of pairs left out of the model.

Each limit carries a ``margin``. A constraint the certified path does not meet with its
margin (a path touching an obstacle, say) is relaxed to what the path meets, less
``_INSIDE`` (far inside the checker's 1e-6 m slack), so that the certified path is
strictly inside the model and an interior-point method may start from it. Only
constraints that can become active within the trust radius are kept (a MAV position
moves by at most ``sqrt(2) trust``; a pair's offset by twice that, for separation capped
at ``sep_reach``).

Every constraint is ``g(x) >= 0``. Jacobians come row-wise: each row touches at most four
MAV positions, so ``cols`` (m, 8) holds its variable indices (-1 for a fixed position
or none) and ``vals`` (m, 8) the partial derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import min_sq_distance, pair_indices
from swarmpath.geometry.tolerances import SLACK
from swarmpath.optimisation.features import ConvexPieces, segment_polygon_distance, separating_gap

#: Screening slack on top of the trust-radius reach, m.
_SCREEN = 1e-3
#: How far inside its relaxed limit the certified path starts, m (far below SLACK).
_INSIDE = 1e-8
#: Pair-segments up to which every pair within the trust radius's reach is modelled.
_MANY_PAIRS = 4000
_EAST = np.array([1.0, 0.0])
_ZERO = np.array([0.0, 0.0])


@dataclass(frozen=True)
class Derivatives:
    """Everything a Newton step needs at one point.

    f, grad: objective and gradient; hess_cols (T, 4), hess_mats (T, 4, 4): the
    objective Hessian in per-segment blocks; g (m,), cols (m, 8), vals (m, 8): the
    constraints and their Jacobian rows; curv_rows (C,), curv_cols (C, 4),
    curv_mats (C, 4, 4): Hessians of the concave constraints (range), by row.
    """

    f: float
    grad: np.ndarray
    hess_cols: np.ndarray
    hess_mats: np.ndarray
    g: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    curv_rows: np.ndarray
    curv_cols: np.ndarray
    curv_mats: np.ndarray


class LengthModel:
    """The smooth constrained problem of one round of the 'fast' method.

    Parameters
    ----------
    W : (r, n, 2) array
        the last certified path, m; ``W[0]`` and ``W[-1]`` are fixed.
    checker : FeasibilityChecker
        source of the scenario's limits (the model decides nothing).
    pieces : ConvexPieces
        convex decomposition of the obstacle union.
    graph : list of (E_k, 2) int arrays, one per segment
        localization edges kept along each segment (:func:`localization_edges`).
    trust : float
        trust radius, m.
    margin : float
        added to every distance limit, m.
    sep_reach : float, optional
        separation is modelled for pairs within this of the limit, the others are
        guarded, m; default: every pair the trust radius lets come close
        (``2 sqrt(2) trust``) for up to ``_MANY_PAIRS`` pair-segments, else 1 m.
    eps : float
        smoothing of zero-length segments in the objective, m.
    """

    def __init__(
        self,
        W: np.ndarray,
        checker: FeasibilityChecker,
        pieces: ConvexPieces,
        graph: list[np.ndarray],
        *,
        trust: float,
        margin: float,
        sep_reach: float | None = None,
        eps: float = 1e-6,
    ):
        self.W = np.array(W, dtype=float)
        r, n, _ = self.W.shape
        self.r, self.n = r, n
        self.nv = (r - 2) * n * 2
        self.eps = eps
        self.scale = 1.0 / max(float(np.linalg.norm(np.diff(self.W, axis=0), axis=-1).sum()), 1e-9)
        self.x0 = self.W[1:-1].ravel().copy()
        lo = np.broadcast_to(checker.lower, self.W[1:-1].shape).ravel()
        hi = np.broadcast_to(checker.upper, self.W[1:-1].shape).ravel()
        # An interior method needs room: the certified path may sit on (or within the
        # slack outside) the box, which then never cuts it off.
        self.lower = np.maximum(np.minimum(lo, self.x0 - _INSIDE), self.x0 - trust)
        self.upper = np.minimum(np.maximum(hi, self.x0 + _INSIDE), self.x0 + trust)
        self.pieces = pieces
        reach = np.sqrt(2.0) * trust + _SCREEN
        if sep_reach is None:
            sep_reach = 2.0 * reach if (r - 1) * n * (n - 1) // 2 <= _MANY_PAIRS else 1.0
        self._screen_separation(checker.min_separation, margin, min(2.0 * reach, sep_reach))
        self._set_range_edges(graph, checker.max_range - margin)
        self._screen_obstacles(checker.scenario.team.mav_radius, margin, reach)
        self._index()
        # Relax what the certified path does not meet (see the module docstring); the
        # evaluation adds the shift, so it starts at zero.
        self.shift = np.zeros(self.n_constraints)
        self.shift = np.maximum(0.0, _INSIDE - self._evaluate(self.W.reshape(-1, 2), jacobian=False)[0])

    # ------------------------------------------------------------------ set-up

    def _screen_separation(self, min_separation: float, margin: float, reach: float) -> None:
        W = self.W
        I, J = pair_indices(self.n)
        D0 = W[:-1, I] - W[:-1, J]
        d = np.sqrt(min_sq_distance(D0, (W[1:, I] - W[1:, J]) - D0)[0])
        self.sep_limit = min_separation + margin
        model = d < self.sep_limit + reach
        k, p = np.nonzero(model)
        self.sep = (k, I[p], J[p])
        # Pairs left out are guarded: never closer than the checker allows.
        k, p = np.nonzero(~model)
        self.sep_guard = (k, I[p], J[p])
        self.sep_guard_limit = min_separation - 1e-7

    def _set_range_edges(self, graph: list[np.ndarray], limit: float) -> None:
        # An edge kept along segment k is constrained at configurations k and k + 1.
        rows = [np.column_stack([np.full(len(e), k + d), e]) for k, e in enumerate(graph) for d in (0, 1) if len(e)]
        kij = np.unique(np.concatenate(rows), axis=0) if rows else np.zeros((0, 3), dtype=int)
        kij = kij[(kij[:, 0] > 0) & (kij[:, 0] < self.r - 1)]
        self.rng = (kij[:, 0], kij[:, 1], kij[:, 2])
        self.range_limit = limit

    def _screen_obstacles(self, mav_radius: float, margin: float, reach: float) -> None:
        """Guard pairs (segment, piece) and the features kept for them."""
        self.clear_limit = mav_radius + margin
        pc, n, P = self.pieces, self.n, len(self.pieces)
        empty = np.zeros(0, dtype=int)
        self.guard = self.vtx = self.edg = (empty, empty, empty)
        self.guard_limit = np.zeros(0)
        if P == 0:
            return
        S = (self.r - 1) * n
        A = np.repeat(self.W[:-1].reshape(-1, 2), P, axis=0)
        B = np.repeat(self.W[1:].reshape(-1, 2), P, axis=0)
        piece = np.tile(np.arange(P), S)
        sd = self._segment_piece(A, B, piece)
        keep = np.flatnonzero(sd < self.clear_limit + reach)
        seg, piece = keep // P, piece[keep]
        k, i = seg // n, seg % n
        self.guard = (k, i, piece)
        # Inside the checker's slack, and never above what the certified path has.
        self.guard_limit = np.minimum(mav_radius - 1e-7, sd[keep] - 1e-9)
        K = pc.vertices.shape[1]
        limit = self.clear_limit + reach
        # Piece vertices against MAV segments.
        kk, ii, pp, jj = np.repeat(k, K), np.repeat(i, K), np.repeat(piece, K), np.tile(np.arange(K), len(k))
        ok = pc.valid[pp, jj]
        kk, ii, pp, jj = kk[ok], ii[ok], pp[ok], jj[ok]
        v = pc.vertices[pp, jj]
        p, _ = _closest_on_segments(v, self.W[kk, ii], self.W[kk + 1, ii])
        near = np.linalg.norm(p - v, axis=1) < limit
        self.vtx = (kk[near], ii[near], pp[near] * K + jj[near])
        # Interior configurations' positions against piece edges.
        ends = np.concatenate([np.stack([k, i, piece], 1), np.stack([k + 1, i, piece], 1)])
        ends = np.unique(ends[(ends[:, 0] > 0) & (ends[:, 0] < self.r - 1)], axis=0)
        kk, ii, pp = (np.repeat(ends[:, c], K) for c in range(3))
        jj = np.tile(np.arange(K), len(ends))
        ok = pc.valid[pp, jj]
        kk, ii, pp, jj = kk[ok], ii[ok], pp[ok], jj[ok]
        q = self.W[kk, ii]
        c, _ = _closest_on_segments(q, pc.vertices[pp, jj], pc.ends[pp, jj])
        near = np.linalg.norm(q - c, axis=1) < limit
        self.edg = (kk[near], ii[near], pp[near] * K + jj[near])

    def _segment_piece(self, A, B, piece):
        pc = self.pieces
        return segment_polygon_distance(A, B, pc.vertices[piece], pc.ends[piece], pc.normals[piece], pc.valid[piece])

    # ------------------------------------------------------------------ evaluation

    @property
    def n_constraints(self) -> int:
        return sum(len(fam[0]) for fam in (self.sep, self.rng, self.vtx, self.edg))

    def path(self, x: np.ndarray) -> np.ndarray:
        """The joint path (r, n, 2) of variables x."""
        X = self.W.copy()
        X[1:-1] = x.reshape(X[1:-1].shape)
        return X

    def _index(self) -> None:
        """Point indices (``k n + i`` into the flattened path) of every row, computed once."""
        n, pc = self.n, self.pieces
        k, I, J = self.sep
        self._sep_pts = np.stack([k * n + I, k * n + J, (k + 1) * n + I, (k + 1) * n + J], axis=1)
        k, I, J = self.rng
        self._rng_pts = np.stack([k * n + I, k * n + J], axis=1)
        k, i, v = self.vtx
        self._vtx_pts = np.stack([k * n + i, (k + 1) * n + i], axis=1)
        self._vtx_at = pc.vertices.reshape(-1, 2)[v]
        self._vtx_out = pc.vertex_normals.reshape(-1, 2)[v]
        k, i, e = self.edg
        self._edg_pts = k * n + i
        self._edg_ends = pc.vertices.reshape(-1, 2)[e], pc.ends.reshape(-1, 2)[e]
        self._edg_out = pc.normals.reshape(-1, 2)[e]
        none = lambda m: np.full((m, 1), -1)  # noqa: E731
        pts = np.concatenate([
            self._sep_pts,
            np.hstack([self._rng_pts, none(len(self._rng_pts)), none(len(self._rng_pts))]),
            np.hstack([self._vtx_pts, none(len(self._vtx_pts)), none(len(self._vtx_pts))]),
            np.hstack([self._edg_pts[:, None], none(len(self._edg_pts)), none(len(self._edg_pts)), none(len(self._edg_pts))]),
        ]).astype(int)
        self._jac_cols = self._cols(pts)
        seg = np.arange((self.r - 1) * n)
        self._hess_cols = self._cols(np.stack([seg, seg + n], axis=1))
        self._curv_rows = len(self.sep[0]) + np.arange(len(self._rng_pts))
        self._curv_cols = self._cols(self._rng_pts)
        k, i, p = self.guard
        self._guard_pts = (k * n + i, (k + 1) * n + i, p)
        k, I, J = self.sep_guard
        self._sep_guard_pts = (k * n + I, k * n + J, (k + 1) * n + I, (k + 1) * n + J)

    def _cols(self, pts: np.ndarray) -> np.ndarray:
        """Variable columns (2 per point) of point indices ``k n + i``; -1 where fixed."""
        var = pts - self.n
        free = (pts >= 0) & (var >= 0) & (var < (self.r - 2) * self.n)
        cols = 2 * var[..., None] + np.arange(2)
        return np.where(free[..., None], cols, -1).reshape(pts.shape[:-1] + (2 * pts.shape[-1],))

    def trial(self, x: np.ndarray) -> tuple[float, np.ndarray, bool]:
        """Objective, constraint values and the guard at x (for line searches)."""
        X = self.path(x)
        D = np.diff(X, axis=0)
        f = float(np.sqrt(np.einsum("kij,kij->ki", D, D) + self.eps**2).sum()) * self.scale
        P = X.reshape(-1, 2)
        return f, self._evaluate(P, jacobian=False)[0], self._guard_ok(P)

    def _guard_ok(self, P: np.ndarray) -> bool:
        a, b, p = self._guard_pts
        if len(a):
            pc = self.pieces
            A, B = P[a], P[b]
            # The separating-axis gap is at most the distance: where it clears the
            # limit, no distance is needed.
            near = separating_gap(A, B, pc.vertices[p], pc.ends[p], pc.normals[p], pc.valid[p]) <= self.guard_limit
            if near.any() and not (self._segment_piece(A[near], B[near], p[near]) > self.guard_limit[near]).all():
                return False
        i0, j0, i1, j1 = self._sep_guard_pts
        if len(i0):
            D0 = P[i0] - P[j0]
            d2, _ = min_sq_distance(D0, (P[i1] - P[j1]) - D0)
            return bool((d2 > self.sep_guard_limit**2).all())
        return True

    def derivatives(self, x: np.ndarray) -> Derivatives:
        """Objective, constraints and their derivatives at x."""
        X = self.path(x)
        D = np.diff(X, axis=0)  # (r-1, n, 2)
        ell = np.sqrt(np.einsum("kij,kij->ki", D, D) + self.eps**2)
        U = D / ell[..., None]
        # d^2 sqrt(|d|^2 + eps^2) = (I - u u^T) / ell, on the difference of the two ends.
        B = ((np.eye(2) - U[..., :, None] * U[..., None, :]) / ell[..., None, None]).reshape(-1, 2, 2) * self.scale
        P = X.reshape(-1, 2)
        g, coef = self._evaluate(P, jacobian=True)
        # g = limit - |e| for a range edge e = q_i - q_j: Hessian -(I - u u^T) / |e| on
        # (q_i, q_j) with signs.
        e = P[self._rng_pts[:, 0]] - P[self._rng_pts[:, 1]]
        en = np.linalg.norm(e, axis=1)
        u = e / np.where(en > 1e-12, en, 1.0)[:, None]
        C = -(np.eye(2) - u[:, :, None] * u[:, None, :]) / np.maximum(en, 1e-9)[:, None, None]
        return Derivatives(
            f=float(ell.sum()) * self.scale,
            grad=(U[:-1] - U[1:]).ravel() * self.scale,
            hess_cols=self._hess_cols,
            hess_mats=_pair_block(B),
            g=g,
            cols=self._jac_cols,
            vals=coef.reshape(-1, 8),
            curv_rows=self._curv_rows,
            curv_cols=self._curv_cols,
            curv_mats=_pair_block(C),
        )

    def _evaluate(self, P: np.ndarray, *, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Constraint values (shifted) and, if asked, the (m, 4, 2) partial derivatives.

        ``P`` is the path flattened to (r n, 2). Rows: separation, range, vertices, edges.
        """
        # Separation: distance from the origin to the segment of the pair's offsets.
        sp = self._sep_pts
        D0 = P[sp[:, 0]] - P[sp[:, 1]]
        V = (P[sp[:, 2]] - P[sp[:, 3]]) - D0
        vv = np.einsum("ij,ij->i", V, V)
        moving = vv > 1e-18
        # A pair in rigid motion has its minimum everywhere: the middle is a valid
        # subgradient that speaks for both ends.
        s = np.where(moving, np.clip(-np.einsum("ij,ij->i", D0, V) / np.where(moving, vv, 1.0), 0.0, 1.0), 0.5)
        u_s, d_s = _unit(D0 + s[:, None] * V, _EAST)
        # Range: edge lengths.
        u_r, d_r = _unit(P[self._rng_pts[:, 0]] - P[self._rng_pts[:, 1]], _ZERO)
        # Obstacle vertices against MAV segments.
        vp = self._vtx_pts
        c_v, t_v = _closest_on_segments(self._vtx_at, P[vp[:, 0]], P[vp[:, 1]])
        u_v, d_v = _unit(c_v - self._vtx_at, self._vtx_out)
        # Configuration positions against obstacle edges.
        q = P[self._edg_pts]
        c_e, _ = _closest_on_segments(q, *self._edg_ends)
        u_e, d_e = _unit(q - c_e, self._edg_out)
        g = np.concatenate([
            d_s - self.sep_limit, self.range_limit - d_r, d_v - self.clear_limit, d_e - self.clear_limit
        ]) + self.shift
        if not jacobian:
            return g, None
        coef = np.zeros((g.shape[0], 4, 2))
        m0 = len(d_s)
        a, b = (1 - s)[:, None] * u_s, s[:, None] * u_s
        coef[:m0] = np.stack([a, -a, b, -b], axis=1)
        m1 = m0 + len(d_r)
        coef[m0:m1, 0], coef[m0:m1, 1] = -u_r, u_r
        m2 = m1 + len(d_v)
        coef[m1:m2, 0], coef[m1:m2, 1] = (1 - t_v)[:, None] * u_v, t_v[:, None] * u_v
        coef[m2:, 0] = u_e
        return g, coef

    # ------------------------------------------------------------------ contacts

    def contacts(self, x: np.ndarray, *, within: float, z: np.ndarray | None = None, min_force: float = 0.0):
        """Where the path presses mid-segment: (slack, segment, progress s) triples.

        A separation or obstacle-vertex constraint within ``within`` of its limit (m)
        whose closest point is strictly inside a segment marks a place where the path
        wants to bend. With the constraints' dual estimates ``z``, only those pressing
        with at least ``min_force`` (metres of length per metre of the constraint) count.
        """
        X = self.path(x)
        P = X.reshape(-1, 2)
        g = self._evaluate(P, jacobian=False)[0] - self.shift
        force = np.full(g.shape, np.inf) if z is None else z / self.scale
        out = []
        sp = self._sep_pts
        D0 = P[sp[:, 0]] - P[sp[:, 1]]
        _, s = min_sq_distance(D0, (P[sp[:, 2]] - P[sp[:, 3]]) - D0)
        rows = np.arange(len(s))
        out += [(g[q], int(self.sep[0][q]), s[q]) for q in rows[(g[rows] < within) & (force[rows] >= min_force) & (s > 0.05) & (s < 0.95)]]
        m0 = len(s) + len(self._rng_pts)
        vp = self._vtx_pts
        _, t = _closest_on_segments(self._vtx_at, P[vp[:, 0]], P[vp[:, 1]])
        rows = m0 + np.arange(len(t))
        pick = (g[rows] < within) & (force[rows] >= min_force) & (t > 0.05) & (t < 0.95)
        out += [(g[q], int(self.vtx[0][q - m0]), t[q - m0]) for q in rows[pick]]
        return [(float(a), k, float(b)) for a, k, b in out]


def localization_edges(W: np.ndarray, checker: FeasibilityChecker) -> list[np.ndarray] | None:
    """Per segment, the localization edges to keep in range at both of its ends.

    An edge qualifies on a segment when it is within ``max_range`` at both ends (then
    it is within range throughout). ``connected`` keeps a minimum spanning tree of the
    qualifying edges (shortest edges: most room), ``nearest`` each MAV's
    ``min_neighbors`` shortest, ``all`` every pair. Returns None when some segment has
    no such graph (its rule 4 relies on edges that change along it; see
    :func:`swarmpath.optimisation.refine.split_for_localization`).
    """
    n = checker.n
    I, J = pair_indices(n)
    d = np.linalg.norm(W[:, I] - W[:, J], axis=-1)  # (r, P)
    worst = np.maximum(d[:-1], d[1:])  # (r - 1, P)
    ok = worst <= checker.max_range + SLACK
    if checker.mode == "all":
        return [np.stack([I, J], axis=1)] * len(ok) if ok.all() else None
    if checker.mode == "nearest":
        out = []
        for k in range(len(ok)):
            edges = _nearest_edges(worst[k], ok[k], I, J, n, checker.min_neighbors)
            if edges is None:
                return None
            out.append(edges)
        return out
    return _spanning_trees(np.where(ok, worst, np.inf), I, J, n)


def _nearest_edges(weight, ok, I, J, n, min_neighbors) -> np.ndarray | None:
    edges = set()
    for m in range(n):
        mine = np.flatnonzero(ok & ((I == m) | (J == m)))
        if len(mine) < min_neighbors:
            return None
        for p in mine[np.argsort(weight[mine], kind="stable")[:min_neighbors]]:
            edges.add((int(I[p]), int(J[p])))
    return np.array(sorted(edges), dtype=int).reshape(-1, 2)


def _spanning_trees(weight: np.ndarray, I: np.ndarray, J: np.ndarray, n: int) -> list[np.ndarray] | None:
    """Minimum spanning trees (Prim) of S graphs at once; None if one is disconnected.

    ``weight`` (S, P) holds the pairs' weights, inf where there is no edge.
    """
    S = weight.shape[0]
    A = np.full((S, n, n), np.inf)
    A[:, I, J] = weight
    A[:, J, I] = weight
    rows = np.arange(S)
    inside = np.zeros((S, n), dtype=bool)
    inside[:, 0] = True
    best = A[:, 0].copy()  # cheapest link of each node to the tree
    parent = np.zeros((S, n), dtype=int)
    edges = np.zeros((S, n - 1, 2), dtype=int)
    for step in range(n - 1):
        cand = np.where(inside, np.inf, best)
        v = np.argmin(cand, axis=1)
        if not np.isfinite(cand[rows, v]).all():
            return None
        p = parent[rows, v]
        edges[:, step, 0], edges[:, step, 1] = np.minimum(p, v), np.maximum(p, v)
        inside[rows, v] = True
        closer = A[rows, v] < best
        best = np.where(closer, A[rows, v], best)
        parent = np.where(closer, v[:, None], parent)
    return list(edges)


def _pair_block(B: np.ndarray) -> np.ndarray:
    """The (T, 4, 4) blocks ``[[B, -B], [-B, B]]`` of (T, 2, 2) blocks B."""
    out = np.empty((B.shape[0], 4, 4))
    out[:, :2, :2] = out[:, 2:, 2:] = B
    out[:, :2, 2:] = out[:, 2:, :2] = -B
    return out


def _closest_on_segments(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest points to P on the segments A -> B (broadcast, (..., 2)) and their parameter."""
    AB = B - A
    ll = np.einsum("...k,...k->...", AB, AB)
    t = np.einsum("...k,...k->...", P - A, AB) / np.maximum(ll, 1e-300)
    np.clip(t, 0.0, 1.0, out=t)
    return A + t[..., None] * AB, t


def _unit(d: np.ndarray, fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors along the rows of d (fallback where d is zero) and the norms."""
    dn = np.sqrt(np.einsum("...k,...k->...", d, d))
    tiny = dn < 1e-12
    if not tiny.any():
        return d / dn[..., None], dn
    u = d / np.where(tiny, 1.0, dn)[..., None]
    return np.where(tiny[..., None], fallback, u), dn
