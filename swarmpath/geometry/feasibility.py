"""The single source of truth for feasibility (FORMATS.md, section Feasibility).

:class:`FeasibilityChecker` plays OMPL's ``SpaceInformation``: the planner, the
shortcutter, the optimiser, timing, the simulation check, ``swarmpath verify`` and the
tests all ask it, and nothing else decides whether a motion is valid.

Rules and how each is decided, at every instant of a synchronized segment:

1. bounds: positions are linear in s, the shrunk box is convex, so the two ends decide.
2. obstacles: exact GEOS predicates on the segment of each MAV (Shapely 2, vectorised,
   obstacles unioned and prepared once). With ``mav_radius`` r > slack the segment must
   keep distance >= r - slack from the union; with r = 0 it must not meet the union
   eroded by the slack (touching a boundary is allowed: free space is closed).
3. separation: the minimum over s of each pair's squared distance, a quadratic.
4. localization: each pair's within-range set of s is an interval (closed form); the
   graph is constant between consecutive interval ends, so it is tested once inside each
   elementary interval (its ends only add edges, and every rule is monotone in edges).
   Line of sight, where enabled, is the one sampled test: at s steps such that no MAV
   moves more than ``LOS_STEP`` (0.05 m), plus one point inside every elementary interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from swarmpath.geometry.primitives import (
    adjacency,
    graph_ok,
    min_sq_distance,
    pair_indices,
    pair_offsets,
    within_interval,
)
from swarmpath.geometry.tolerances import LOS_STEP, SLACK
from swarmpath.scenario.model import Scenario

RULES = ("bounds", "obstacles", "separation", "localization")


@dataclass(frozen=True)
class Violation:
    """One broken rule: which MAVs, where in the path, and by how much.

    kind is 'segment' (index = segment k, from configuration k to k + 1, s its progress),
    'configuration' (index = configuration, s = 0) or 'sample' (index = sample, s = 0).
    """

    rule: str
    mavs: tuple[int, ...]
    kind: str
    index: int
    s: float
    place: tuple[float, float]
    detail: str

    def describe(self, *, with_index: bool = True) -> str:
        who = f"MAV {self.mavs[0]}" if len(self.mavs) == 1 else "MAVs " + ", ".join(map(str, self.mavs))
        where = f" on {self.kind} {self.index}" if with_index else ""
        at = f" at s={self.s:.4f}" if self.kind == "segment" else ""
        x, y = self.place
        return f"{self.rule}: {who}{where}{at} near ({x:.3f}, {y:.3f}): {self.detail}"

    def __str__(self) -> str:
        return self.describe()


class FeasibilityChecker:
    """Exact feasibility of configurations, synchronized segments, paths and samples.

    Parameters
    ----------
    scenario : Scenario
        the map, team and constraints; obstacles are unioned and prepared once.

    Notes
    -----
    Immutable but for its counters ``n_motion_checks`` (segments checked) and
    ``n_config_checks`` (configurations or samples checked). Arrays in are (n, 2) for a
    configuration, (S, n, 2) for S segments' ends, (r, n, 2) for a path, (m, n, 2) for
    samples, all in metres.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        c = scenario.constraints
        self.n = scenario.n
        self.min_separation = c.min_separation
        self.max_range = c.max_range
        self.mode = c.localization
        self.min_neighbors = c.min_neighbors
        self.line_of_sight = c.line_of_sight
        r = scenario.team.mav_radius
        xmin, ymin, xmax, ymax = scenario.world.bounds
        self.lower = np.array([xmin + r, ymin + r])
        self.upper = np.array([xmax - r, ymax - r])
        self.union = shapely.union_all([shapely.Polygon(p) for p in scenario.world.obstacles]) if scenario.world.obstacles else None
        # Free space is closed: with a radius the segment keeps its distance; without one
        # it may touch a boundary but not enter the interior (deeper than the slack).
        self.clearance = r - SLACK
        self._blocking = None
        if self.union is not None:
            if self.clearance > 0:
                self._blocking = self.union
            else:
                eroded = self.union.buffer(self.clearance, join_style="mitre")
                self._blocking = None if eroded.is_empty else eroded
            if self._blocking is not None:
                shapely.prepare(self._blocking)
        self._sight_block = None
        if self.line_of_sight and self.union is not None:
            sight = self.union.buffer(-SLACK, join_style="mitre")
            if not sight.is_empty:
                shapely.prepare(sight)
                self._sight_block = sight
        self.n_motion_checks = 0
        self.n_config_checks = 0

    # ------------------------------------------------------------------ fast yes/no

    def is_valid_config(self, q: np.ndarray) -> bool:
        """Whether one configuration (n, 2) obeys rules 1 to 4."""
        q = _as_configs(q, self.n)[None]
        self.n_config_checks += 1
        return bool(self._valid(q, q)[0])

    def is_valid_motion(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """Whether the synchronized segment ``q0 -> q1`` is feasible at every s (exact)."""
        return bool(self.is_valid_motions(np.asarray(q0)[None], np.asarray(q1)[None])[0])

    def is_valid_motions(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        """Feasibility of S synchronized segments at once: (S, n, 2) ends -> (S,) bool."""
        Q0 = _as_configs(Q0, self.n)
        Q1 = _as_configs(Q1, self.n)
        self.n_motion_checks += Q0.shape[0]
        return self._valid(Q0, Q1)

    def is_valid_path(self, W: np.ndarray) -> bool:
        """Whether a joint path (r, n, 2) is feasible at every instant."""
        W = _as_configs(W, self.n)
        if W.shape[0] == 1:
            return self.is_valid_config(W[0])
        return bool(self.is_valid_motions(W[:-1], W[1:]).all())

    def is_valid_samples(self, P: np.ndarray) -> bool:
        """Whether every sampled configuration of P (m, n, 2) obeys rules 1 to 4."""
        return bool(self.is_valid_configs(P).all())

    def is_valid_configs(self, P: np.ndarray) -> np.ndarray:
        """Rules 1 to 4 for each of m configurations (m, n, 2) -> (m,) bool."""
        P = _as_configs(P, self.n)
        self.n_config_checks += P.shape[0]
        return self._valid(P, P)

    # ------------------------------------------------ building blocks for planners

    def mav_motions_valid(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Rules 1 and 2 (bounds, obstacles) for K single-MAV segments (K, 2) -> (K,) bool."""
        A = np.asarray(A, dtype=float).reshape(-1, 2)
        B = np.asarray(B, dtype=float).reshape(-1, 2)
        ok = ~self._bounds_bad(A, B)
        idx = np.flatnonzero(ok)
        if idx.size:
            ok[idx] = ~self._obstacles_bad(A[idx], B[idx])
        return ok

    def pair_motions_valid(self, A0: np.ndarray, A1: np.ndarray, B0: np.ndarray, B1: np.ndarray) -> np.ndarray:
        """Rule 3 (separation) between MAV segments ``A0 -> A1`` and ``B0 -> B1``, synchronized.

        All four broadcast to a common (..., 2) shape; returns (...) bool.
        """
        A0, A1, B0, B1 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (A0, A1, B0, B1)))
        d2, _ = min_sq_distance(A0 - B0, (A1 - B1) - (A0 - B0))
        return d2 >= (self.min_separation - SLACK) ** 2

    def localization_valid(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        """Rule 4 alone for S segments (S, n, 2) -> (S,) bool."""
        Q0 = _as_configs(Q0, self.n)
        Q1 = _as_configs(Q1, self.n)
        return self._localization_ok(Q0, Q1)

    # ------------------------------------------------------------------ detailed

    def violations(self, W: np.ndarray) -> list[Violation]:
        """Every broken rule of a joint path (r, n, 2), as records; empty when feasible."""
        W = _as_configs(W, self.n)
        if W.shape[0] == 1:
            return self.config_violations(W[0])
        self.n_motion_checks += W.shape[0] - 1
        return self._violations(W[:-1], W[1:], kind="segment")

    def config_violations(self, q: np.ndarray) -> list[Violation]:
        """Every broken rule of one configuration (n, 2)."""
        q = _as_configs(q, self.n)[None]
        self.n_config_checks += 1
        return self._violations(q, q, kind="configuration")

    def sample_violations(self, P: np.ndarray) -> list[Violation]:
        """Every broken rule at the samples P (m, n, 2) of a timed trajectory."""
        P = _as_configs(P, self.n)
        self.n_config_checks += P.shape[0]
        return self._violations(P, P, kind="sample")

    # ------------------------------------------------------------------ the rules

    def _valid(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        """All four rules, cheapest first, each on the segments still standing."""
        S, n, _ = Q0.shape
        ok = ~self._bounds_bad(Q0.reshape(-1, 2), Q1.reshape(-1, 2)).reshape(S, n).any(axis=1)
        idx = np.flatnonzero(ok)
        if idx.size:
            ok[idx] = self._separation_ok(Q0[idx], Q1[idx])
        idx = np.flatnonzero(ok)
        if idx.size and self._blocking is not None:
            bad = self._obstacles_bad(Q0[idx].reshape(-1, 2), Q1[idx].reshape(-1, 2)).reshape(-1, n)
            ok[idx] = ~bad.any(axis=1)
        idx = np.flatnonzero(ok)
        if idx.size:
            ok[idx] = self._localization_ok(Q0[idx], Q1[idx])
        return ok

    def _bounds_bad(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        lo = self.lower - SLACK
        hi = self.upper + SLACK
        return ((A < lo) | (A > hi) | (B < lo) | (B > hi)).any(axis=-1)

    def _obstacles_bad(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        if self._blocking is None:
            return np.zeros(A.shape[0], dtype=bool)
        lines = shapely.linestrings(np.stack([A, B], axis=1))
        if self.clearance > 0:
            return shapely.distance(lines, self._blocking) < self.clearance
        # Touching the eroded union (depth exactly the slack) is allowed: the interiors
        # must meet. The prepared `intersects` is cheaper and filters first.
        bad = shapely.intersects(lines, self._blocking)
        hit = np.flatnonzero(bad)
        if hit.size:
            bad[hit] = shapely.relate_pattern(lines[hit], self._blocking, "T********")
        return bad

    def _separation_ok(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        d2, _ = min_sq_distance(*pair_offsets(Q0, Q1))
        return (d2 >= (self.min_separation - SLACK) ** 2).all(axis=-1)

    def _range_intervals(self, Q0: np.ndarray, Q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return within_interval(*pair_offsets(Q0, Q1), self.max_range + SLACK)

    def _localization_ok(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        lo, hi = self._range_intervals(Q0, Q1)
        if self.line_of_sight and self._sight_block is not None:
            return np.array([self._first_graph_failure(Q0[k], Q1[k], lo[k], hi[k]) is None for k in range(Q0.shape[0])])
        always = (lo <= 0.0) & (hi >= 1.0)
        ok = graph_ok(adjacency(always, self.n), self.mode, self.min_neighbors)
        # The pairs in range throughout do not suffice: look between the events.
        for k in np.flatnonzero(~ok):
            ok[k] = self._first_graph_failure(Q0[k], Q1[k], lo[k], hi[k]) is None
        return ok

    def _first_graph_failure(self, q0, q1, lo, hi):
        """(s, interval, adjacency) of the first instant where rule 4 fails, or None."""
        events = np.concatenate([lo, hi])
        events = np.unique(np.concatenate([[0.0, 1.0], events[(events > 0.0) & (events < 1.0)]]))
        mids = 0.5 * (events[:-1] + events[1:])
        left, right = events[:-1], events[1:]
        if self.line_of_sight and self._sight_block is not None:
            # Sampled: no MAV moves more than LOS_STEP between two instants tested.
            m = int(np.ceil(np.hypot(*(q1 - q0).T).max() / LOS_STEP))
            grid = np.linspace(0.0, 1.0, m + 1)
            mids = np.concatenate([mids, grid])
            left = np.concatenate([left, grid])
            right = np.concatenate([right, grid])
            order = np.argsort(mids, kind="stable")
            mids, left, right = mids[order], left[order], right[order]
        member = (lo[None, :] <= mids[:, None]) & (mids[:, None] <= hi[None, :])
        if self.line_of_sight and self._sight_block is not None:
            member &= ~self._sight_blocked(q0, q1, mids, member)
        A = adjacency(member, self.n)
        good = graph_ok(A, self.mode, self.min_neighbors)
        bad = np.flatnonzero(~good)
        if bad.size == 0:
            return None
        b = bad[0]
        return float(mids[b]), (float(left[b]), float(right[b])), A[b]

    def _sight_blocked(self, q0, q1, s, member):
        """Pairs whose connecting segment enters an obstacle, at each s: (len(s), P) bool."""
        I, J = pair_indices(self.n)
        blocked = np.zeros(member.shape, dtype=bool)
        rows, cols = np.nonzero(member)
        if rows.size:
            Q = q0[None] + s[rows][:, None, None] * (q1 - q0)[None]  # (K, n, 2)
            k = np.arange(rows.size)
            lines = shapely.linestrings(np.stack([Q[k, I[cols]], Q[k, J[cols]]], axis=1))
            blocked[rows, cols] = shapely.intersects(lines, self._sight_block)
        return blocked

    # ------------------------------------------------------------------ records

    def _violations(self, Q0: np.ndarray, Q1: np.ndarray, *, kind: str) -> list[Violation]:
        S, n, _ = Q0.shape
        out: list[Violation] = []
        A, B = Q0.reshape(-1, 2), Q1.reshape(-1, 2)
        bounds_bad = self._bounds_bad(A, B).reshape(S, n)
        obst_bad = self._obstacles_bad(A, B).reshape(S, n)
        I, J = pair_indices(n)
        d2, s_min = min_sq_distance(*pair_offsets(Q0, Q1))
        sep_bad = d2 < (self.min_separation - SLACK) ** 2
        loc_ok = self._localization_ok(Q0, Q1)
        for k in range(S):
            for i in np.flatnonzero(bounds_bad[k]):
                out.append(self._bounds_record(kind, k, int(i), Q0[k, i], Q1[k, i]))
            for i in np.flatnonzero(obst_bad[k]):
                out.append(self._obstacle_record(kind, k, int(i), Q0[k, i], Q1[k, i]))
            for p in np.flatnonzero(sep_bad[k]):
                i, j, s = int(I[p]), int(J[p]), float(s_min[k, p])
                pi = Q0[k, i] + s * (Q1[k, i] - Q0[k, i])
                pj = Q0[k, j] + s * (Q1[k, j] - Q0[k, j])
                out.append(
                    Violation(
                        "separation", (i, j), kind, k, s, _pt(0.5 * (pi + pj)),
                        f"distance {np.sqrt(d2[k, p]):.4f} m < min_separation {self.min_separation:g} m",
                    )
                )
            if not loc_ok[k]:
                out.append(self._localization_record(kind, k, Q0[k], Q1[k]))
        return out

    def _bounds_record(self, kind, k, i, a, b) -> Violation:
        # Margins to the four sides are linear in s: the worse end is the worst instant.
        g0 = np.concatenate([a - self.lower, self.upper - a]).min()
        g1 = np.concatenate([b - self.lower, self.upper - b]).min()
        s = 0.0 if g0 <= g1 else 1.0
        return Violation("bounds", (i,), kind, k, s, _pt(a + s * (b - a)),
                         f"{-min(g0, g1):.4g} m outside world.bounds shrunk by mav_radius")

    def _obstacle_record(self, kind, k, i, a, b) -> Violation:
        line = shapely.LineString([a, b]) if np.any(a != b) else shapely.Point(a)
        length = float(np.hypot(*(b - a)))
        if self.clearance > 0:
            p = np.asarray(shapely.shortest_line(line, self._blocking).coords[0])
            detail = f"clearance {shapely.distance(line, self.union):.4f} m < mav_radius {self.scenario.team.mav_radius:g} m"
        else:
            # Name the deepest of the pieces' midpoints: a point that is truly inside.
            pieces = shapely.get_parts(shapely.intersection(line, self._blocking))
            mids = shapely.line_interpolate_point(pieces, 0.5, normalized=True) if length > 0 else pieces
            depth = shapely.distance(self.union.boundary, mids)
            p = np.asarray(mids[int(np.argmax(depth))].coords[0])
            detail = f"enters an obstacle ({depth.max():.4g} m deep)"
        s = float(np.hypot(*(p - a)) / length) if length > 0 else 0.0
        return Violation("obstacles", (i,), kind, k, min(max(s, 0.0), 1.0), _pt(p), detail)

    def _localization_record(self, kind, k, q0, q1) -> Violation:
        lo, hi = self._range_intervals(q0[None], q1[None])
        failure = self._first_graph_failure(q0, q1, lo[0], hi[0])
        s, (left, right), A = failure
        q = q0 + s * (q1 - q0)
        degree = A.sum(axis=1)
        if self.mode == "connected":
            from scipy.sparse.csgraph import connected_components

            count, labels = connected_components(A, directed=False)
            main = np.bincount(labels).argmax()
            mavs = tuple(int(i) for i in np.flatnonzero(labels != main))
            detail = f"localization graph splits into {count} components"
        elif self.mode == "nearest":
            mavs = tuple(int(i) for i in np.flatnonzero(degree < self.min_neighbors))
            detail = f"fewer than min_neighbors={self.min_neighbors} neighbours in range"
        else:
            mavs = tuple(int(i) for i in np.flatnonzero(degree < self.n - 1))
            detail = "localization graph is not complete"
        if kind == "segment" and right > left:
            detail += f" for s in ({left:.4f}, {right:.4f})"
        place = q[list(mavs)].mean(axis=0) if mavs else q.mean(axis=0)
        return Violation("localization", mavs, kind, k, s, _pt(place), detail)


def _pt(p) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _as_configs(a: np.ndarray, n: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape[-2:] != (n, 2):
        raise ValueError(f"expected positions of shape (..., {n}, 2), got {a.shape}")
    return a
