"""Smooth models of the length minimisation around a certified path, with exact gradients.

These are optimisation models, not feasibility decisions: the checker certifies every
path the optimiser keeps. The model of one round is built from the last certified path
``W`` and a trust radius (no coordinate moves further than that in the round):

- objective: the team's length, each segment's length smoothed as ``sqrt(|d|^2 + eps^2)``
  and scaled by the certified length; gradient and Hessian exact. The smoothing is a
  centimetre: a MAV at rest along a segment sits on the kink of ``|d|`` at 0, and a
  tiny eps's curvature there (1 / eps) makes Newton steps crawl (on plaza-20 three
  times as many steps, on fields-50 twice, both ending longer), while a 1 m segment's
  length changes by 0.05 mm;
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
  pair of a segment and a convex polygon apart always involves one of these);
- line of sight: per kept edge and interior configuration, the distance of each nearby
  piece vertex to the edge's sight segment (the same vertex feature, on the segment
  between two MAVs): with its ends off the obstacles, a sight segment can only start
  crossing a convex piece where a vertex crosses it. Between configurations the
  sweep is left to the checker's certificate.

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
from swarmpath.optimisation import kernels
from swarmpath.optimisation.features import ConvexPieces

#: Screening slack on top of the trust-radius reach, m.
_SCREEN = 1e-3
#: How far inside its relaxed limit the certified path starts, m (far below SLACK).
_INSIDE = 1e-8
#: Pair-segments up to which every pair within the trust radius's reach is modelled.
_MANY_PAIRS = 4000
#: ... beyond them, pairs within this of the limit, m.
_SEP_REACH = 1.0


@dataclass(frozen=True)
class Derivatives:
    """Objective and constraints at one point, with first derivatives.

    f, grad: objective and gradient; g (m,), cols (m, 8), vals (m, 8): the constraints
    and their Jacobian rows.
    """

    f: float
    grad: np.ndarray
    g: np.ndarray
    cols: np.ndarray
    vals: np.ndarray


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
        smoothing of zero-length segments in the objective, m (see the module docstring).
    free : int array, optional
        the MAVs whose positions are the variables (sorted); the others stay where ``W``
        has them, and only the rows and guards that involve a free MAV are kept. Default:
        every MAV.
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
        eps: float = 1e-2,
        free: np.ndarray | None = None,
    ):
        self.W = np.array(W, dtype=float)
        r, n, _ = self.W.shape
        self.r, self.n = r, n
        self.free = np.arange(n) if free is None else np.asarray(free, dtype=int)
        self.is_free = np.zeros(n, dtype=bool)
        self.is_free[self.free] = True
        self.m = m = len(self.free)
        self.nv = (r - 2) * m * 2
        # Variables configuration by configuration: point k n + free[a] of configuration
        # k (0 < k < r - 1) has variables 2 ((k - 1) m + a) and the next.
        self._vmap = np.full(r * n, -1, dtype=np.int64)
        self._vpts = (np.arange(1, r - 1)[:, None] * n + self.free[None, :]).ravel().astype(np.int64)
        self._vmap[self._vpts] = 2 * np.arange(len(self._vpts))
        self.eps = eps
        self.scale = 1.0 / max(float(np.linalg.norm(np.diff(self.W, axis=0), axis=-1).sum()), 1e-9)
        self.x0 = self.W[1:-1, self.free].ravel().copy()
        lo = np.broadcast_to(checker.lower, self.W[1:-1, self.free].shape).ravel()
        hi = np.broadcast_to(checker.upper, self.W[1:-1, self.free].shape).ravel()
        # An interior method needs room: the certified path may sit on (or within the
        # slack outside) the box, which then never cuts it off.
        self.lower = np.maximum(np.minimum(lo, self.x0 - _INSIDE), self.x0 - trust)
        self.upper = np.minimum(np.maximum(hi, self.x0 + _INSIDE), self.x0 + trust)
        self.pieces = pieces
        self.trust = trust
        reach = np.sqrt(2.0) * trust + _SCREEN
        if sep_reach is None:
            sep_reach = 2.0 * reach if (r - 1) * n * (n - 1) // 2 <= _MANY_PAIRS else _SEP_REACH
        self.reach = reach
        self._screen_separation(checker.min_separation, margin, min(2.0 * reach, sep_reach))
        self._set_range_edges(graph, checker.max_range - margin)
        self._screen_obstacles(checker.scenario.team.mav_radius, margin, reach)
        self._screen_sight(checker.line_of_sight, margin, 2.0 * reach)
        self._index()
        # Sight rows share the vertex rows' kernel and its clearance limit: an offset
        # brings theirs down to the margin.
        offset = np.zeros(self.n_constraints)
        offset[len(offset) - len(self._edg_pts) - len(self.sight[0]):len(offset) - len(self._edg_pts)] = self.clear_limit - margin
        self.shift[:] = offset
        # Relax what the certified path does not meet (see the module docstring); the
        # evaluation adds the shift, so it starts at the offset.
        self.shift[:] = offset + np.maximum(0.0, _INSIDE - self._evaluate(self.W.reshape(-1, 2)))

    # ------------------------------------------------------------------ set-up

    def _screen_separation(self, min_separation: float, margin: float, reach: float) -> None:
        W = self.W
        I, J = pair_indices(self.n)
        mine = self.is_free[I] | self.is_free[J]  # pairs of fixed MAVs do not change
        I, J = I[mine], J[mine]
        D0 = W[:-1, I] - W[:-1, J]
        d = np.sqrt(min_sq_distance(D0, (W[1:, I] - W[1:, J]) - D0)[0])
        self.sep_limit = min_separation + margin
        model = d < self.sep_limit + reach
        k, p = np.nonzero(model)
        self.sep = (k, I[p], J[p])
        # Pairs left out are guarded: never closer than the checker allows. Within the
        # trust box a pair's offset moves by at most 2 sqrt(2) trust at each end of a
        # segment, and so does its least distance along it: pairs farther than that
        # from the limit cannot reach it in this round, and need no guard.
        k, p = np.nonzero(~model & (d < min_separation + 2.0 * self.reach))
        self.sep_guard = (k, I[p], J[p])
        self.sep_guard_limit = min_separation - 1e-7

    def _set_range_edges(self, graph: list[np.ndarray], limit: float) -> None:
        # An edge kept along segment k is constrained at configurations k and k + 1.
        rows = [np.column_stack([np.full(len(e), k + d), e]) for k, e in enumerate(graph) for d in (0, 1) if len(e)]
        kij = _unique_rows(np.concatenate(rows)) if rows else np.zeros((0, 3), dtype=int)
        kij = kij[(kij[:, 0] > 0) & (kij[:, 0] < self.r - 1)]
        kij = kij[self.is_free[kij[:, 1]] | self.is_free[kij[:, 2]]]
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
        m = self.m
        S = (self.r - 1) * m  # the free MAVs' segments
        A = np.repeat(self.W[:-1, self.free].reshape(-1, 2), P, axis=0)
        B = np.repeat(self.W[1:, self.free].reshape(-1, 2), P, axis=0)
        piece = np.tile(np.arange(P), S)
        sd = self._segment_piece(A, B, piece)
        keep = np.flatnonzero(sd < self.clear_limit + reach)
        seg, piece = keep // P, piece[keep]
        k, i = seg // m, self.free[seg % m]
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
        ends = _unique_rows(ends[(ends[:, 0] > 0) & (ends[:, 0] < self.r - 1)])
        kk, ii, pp = (np.repeat(ends[:, c], K) for c in range(3))
        jj = np.tile(np.arange(K), len(ends))
        ok = pc.valid[pp, jj]
        kk, ii, pp, jj = kk[ok], ii[ok], pp[ok], jj[ok]
        q = self.W[kk, ii]
        c, _ = _closest_on_segments(q, pc.vertices[pp, jj], pc.ends[pp, jj])
        near = np.linalg.norm(q - c, axis=1) < limit
        self.edg = (kk[near], ii[near], pp[near] * K + jj[near])

    def _screen_sight(self, line_of_sight: bool, margin: float, reach: float) -> None:
        """Obstacle vertices near the sight segments of the kept edges, at the interior
        configurations: with the MAVs kept off the obstacles, a sight segment can only
        start crossing a convex piece where one of its vertices crosses the segment."""
        empty = np.zeros(0, dtype=int)
        self.sight = (empty, empty, empty, empty)
        pc = self.pieces
        if not line_of_sight or len(pc) == 0 or not len(self.rng[0]):
            return
        k, I, J = self.rng
        flat_ok = np.flatnonzero(pc.valid.reshape(-1))
        kk, ii, jj = (np.repeat(a, flat_ok.size) for a in (k, I, J))
        vv = np.tile(flat_ok, len(k))
        v = pc.vertices.reshape(-1, 2)[vv]
        p, _ = _closest_on_segments(v, self.W[kk, ii], self.W[kk, jj])
        near = np.linalg.norm(p - v, axis=1) < margin + reach
        self.sight = (kk[near], ii[near], jj[near], vv[near])

    def _segment_piece(self, A, B, piece):
        pc = self.pieces
        return kernels.rows_distance(A, B, piece.astype(np.int64), pc.vertices, pc.ends, pc.normals, pc.valid)

    # ------------------------------------------------------------------ evaluation

    @property
    def n_constraints(self) -> int:
        return sum(len(fam[0]) for fam in (self.sep, self.rng, self.vtx, self.sight, self.edg))

    def at_trust_edge(self, x: np.ndarray) -> bool:
        """Whether x presses on the trust box (within 0.1 % of the radius)."""
        return bool(np.any(np.abs(x - self.x0) >= 0.999 * self.trust))

    def path(self, x: np.ndarray) -> np.ndarray:
        """The joint path (r, n, 2) of variables x."""
        X = self.W.copy()
        X[1:-1, self.free] = x.reshape(self.r - 2, self.m, 2)
        return X

    def _index(self) -> None:
        """Point indices (``k n + i`` into the flattened path) of every row, computed once."""
        n, pc = self.n, self.pieces
        k, I, J = self.sep
        self._sep_pts = np.stack([k * n + I, k * n + J, (k + 1) * n + I, (k + 1) * n + J], axis=1)
        k, I, J = self.rng
        self._rng_pts = np.stack([k * n + I, k * n + J], axis=1)
        k, i, v = self.vtx
        ks, si, sj, sv = self.sight  # sight rows: vertices against (MAV i, MAV j) at one configuration
        self._vtx_pts = np.concatenate([np.stack([k * n + i, (k + 1) * n + i], axis=1),
                                        np.stack([ks * n + si, ks * n + sj], axis=1)])
        self._vtx_at = pc.vertices.reshape(-1, 2)[np.concatenate([v, sv])]
        self._vtx_out = pc.vertex_normals.reshape(-1, 2)[np.concatenate([v, sv])]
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
        self.band = max(_width(self._hess_cols), _width(self._jac_cols))
        # The arrays the compiled kernels take, C-contiguous and of one dtype each (a
        # new layout or dtype would compile them again).
        ints = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
        reals = lambda a: np.ascontiguousarray(a, dtype=float).reshape(-1, 2)  # noqa: E731
        self.shift = np.zeros(self.n_constraints)
        self._cons = (
            ints(self._sep_pts).reshape(-1, 4), ints(self._rng_pts).reshape(-1, 2), ints(self._vtx_pts).reshape(-1, 2),
            reals(self._vtx_at), reals(self._vtx_out), ints(self._edg_pts).reshape(-1),
            reals(self._edg_ends[0]), reals(self._edg_ends[1]), reals(self._edg_out),
            np.array([self.sep_limit, self.range_limit, self.clear_limit]), self.shift,
        )
        k, i, p = self.guard
        k2, I, J = self.sep_guard
        self._guard = (
            ints(k * n + i), ints((k + 1) * n + i), ints(p), np.ascontiguousarray(self.guard_limit, dtype=float),
            np.ascontiguousarray(pc.vertices, dtype=float),
            np.ascontiguousarray(pc.ends, dtype=float),
            np.ascontiguousarray(pc.normals, dtype=float),
            np.ascontiguousarray(pc.valid, dtype=bool),
            ints(np.stack([k2 * n + I, k2 * n + J, (k2 + 1) * n + I, (k2 + 1) * n + J], axis=1)).reshape(-1, 4),
            float(self.sep_guard_limit) ** 2,
        )
        self._jac_cols = ints(self._jac_cols)
        self._hess_cols = ints(self._hess_cols)

    def _cols(self, pts: np.ndarray) -> np.ndarray:
        """Variable columns (2 per point) of point indices ``k n + i``; -1 where fixed."""
        first = np.where(pts >= 0, self._vmap[np.maximum(pts, 0)], -1)
        cols = first[..., None] + np.arange(2)
        return np.where(first[..., None] >= 0, cols, -1).reshape(pts.shape[:-1] + (2 * pts.shape[-1],))

    def trial(self, x: np.ndarray) -> tuple[float, np.ndarray, bool]:
        """Objective, constraint values and the guard at x (for line searches)."""
        P = self.path(x).reshape(-1, 2)
        f = kernels.objective(P, self.r, self.n, self.eps, self.scale, np.zeros(0), np.zeros((0, 2, 2)), False, self._vmap)
        return f, self._evaluate(P), kernels.guard_ok(P, self._guard)

    def derivatives(self, x: np.ndarray) -> Derivatives:
        """Objective, constraints and their first derivatives at x."""
        P = self.path(x).reshape(-1, 2)
        grad, blocks = np.zeros(self.nv), np.zeros((self._hess_cols.shape[0], 2, 2))
        f = kernels.objective(P, self.r, self.n, self.eps, self.scale, grad, blocks, True, self._vmap)
        m = self.n_constraints
        g, coef, curv = np.empty(m), np.empty((m, 4, 2)), np.empty((m, 4, 2))
        kernels.constraints(P, self._cons, g, coef, curv, True)
        return Derivatives(f=f, grad=grad, g=g, cols=self._jac_cols, vals=coef.reshape(-1, 8))

    def _evaluate(self, P: np.ndarray) -> np.ndarray:
        """Constraint values (shifted) of the flattened path ``P`` (r n, 2).

        Rows: separation, range, vertices, edges (:func:`~.kernels.constraints`).
        """
        g = np.empty(self.n_constraints)
        kernels.constraints(np.ascontiguousarray(P, dtype=float), self._cons, g, np.empty((0, 4, 2)), np.empty((0, 4, 2)), False)
        return g

    # ------------------------------------------------------------------ contacts

    def contacts(self, x: np.ndarray, *, within: float, z: np.ndarray | None = None, min_force: float = 0.0,
                 room: float = 0.0):
        """Where the path presses mid-segment: (slack, segment, progress s) triples.

        A separation or obstacle-vertex constraint within ``within`` of its limit (m)
        whose closest point is strictly inside a segment marks a place where the path
        wants to bend. With the constraints' dual estimates ``z``, only those pressing
        with at least ``min_force`` (metres of length per metre of the constraint) count.
        With ``room`` (m), only those farther than that along the pressing MAV's own
        segment from both of its ends (for a pair, along either MAV's): nearer, the
        MAV can bend at the configuration already there.
        """
        X = self.path(x)
        P = X.reshape(-1, 2)
        g = self._evaluate(P) - self.shift
        force = np.full(g.shape, np.inf) if z is None else z / self.scale
        out = []
        sp = self._sep_pts
        D0 = P[sp[:, 0]] - P[sp[:, 1]]
        _, s = min_sq_distance(D0, (P[sp[:, 2]] - P[sp[:, 3]]) - D0)
        rows = np.arange(len(s))
        ell = np.maximum(np.linalg.norm(P[sp[:, 2]] - P[sp[:, 0]], axis=1), np.linalg.norm(P[sp[:, 3]] - P[sp[:, 1]], axis=1))
        pick = (g[rows] < within) & (force[rows] >= min_force) & (s > 0.05) & (s < 0.95) & (np.minimum(s, 1 - s) * ell > room)
        out += [(g[q], int(self.sep[0][q]), s[q]) for q in rows[pick]]
        m0 = len(s) + len(self._rng_pts)
        vp = self._vtx_pts[:len(self.vtx[0])]  # MAV segments' rows (the sight rows follow)
        _, t = _closest_on_segments(self._vtx_at[:len(vp)], P[vp[:, 0]], P[vp[:, 1]])
        rows = m0 + np.arange(len(t))
        ell = np.linalg.norm(P[vp[:, 1]] - P[vp[:, 0]], axis=1)
        pick = (g[rows] < within) & (force[rows] >= min_force) & (t > 0.05) & (t < 0.95) & (np.minimum(t, 1 - t) * ell > room)
        out += [(g[q], int(self.vtx[0][q - m0]), t[q - m0]) for q in rows[pick]]
        return [(float(a), k, float(b)) for a, k, b in out]


def localization_edges(W: np.ndarray, checker: FeasibilityChecker) -> list[np.ndarray] | None:
    """Per segment, the localization edges to keep in range at both of its ends.

    An edge qualifies on a segment when it is within ``max_range`` at both ends (then
    it is within range throughout) and, with line of sight, in sight throughout. ``connected`` keeps a minimum spanning tree of the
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
    if checker.line_of_sight:  # and in sight all along the segment, decided by the checker
        ok &= checker.edges_throughout(W[:-1], W[1:])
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


def _unique_rows(a: np.ndarray) -> np.ndarray:
    """The distinct rows of a non-negative integer array, sorted (``np.unique(axis=0)``,
    by one integer key per row: several times faster on short arrays)."""
    if not len(a):
        return a
    base = int(a.max()) + 1
    key = np.unique(a @ base ** np.arange(a.shape[1] - 1, -1, -1))
    return np.stack([key // base**c % base for c in range(a.shape[1] - 1, -1, -1)], axis=1)


def _width(cols: np.ndarray) -> int:
    """Half-bandwidth of the rows' couplings: the widest span of columns in a row."""
    c = np.where(cols < 0, np.iinfo(np.int64).min, cols)
    hi = c.max(axis=1) if cols.size else np.zeros(0)
    lo = np.where(cols < 0, np.iinfo(np.int64).max, cols).min(axis=1) if cols.size else np.zeros(0)
    ok = hi >= 0
    return int((hi[ok] - lo[ok]).max()) if ok.any() else 0


def _closest_on_segments(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest points to P on the segments A -> B (broadcast, (..., 2)) and their parameter."""
    AB = B - A
    ll = np.einsum("...k,...k->...", AB, AB)
    t = np.einsum("...k,...k->...", P - A, AB) / np.maximum(ll, 1e-300)
    np.clip(t, 0.0, 1.0, out=t)
    return A + t[..., None] * AB, t


