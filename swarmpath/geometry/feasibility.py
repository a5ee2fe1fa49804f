"""The single source of truth for feasibility (docs/formats.md, section Feasibility).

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
   Line of sight is exact too: a pair's sight segment can start or stop meeting an
   obstacle's interior only at an instant where an obstacle vertex lies on it (a root
   of a quadratic in s) or where one of its ends crosses an obstacle's boundary, so
   those instants join the events. A blocked sight is an open condition in s, so the
   events themselves have at least the edges of the intervals beside them.

Polynomial pieces of a timed plan (:meth:`FeasibilityChecker.is_valid_pieces`,
:meth:`~FeasibilityChecker.piece_violations`) are judged by the same rules at every
instant, conservatively: a straight piece by the exact segment test, a curved one from
the hulls of its Bernstein control points (:mod:`~swarmpath.geometry.curves`), halved
until decided or refused.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import shapely

from swarmpath.geometry import curves
from swarmpath.geometry.primitives import (
    adjacency,
    graph_ok,
    min_sq_distance,
    pair_indices,
    pair_offsets,
    within_interval,
)
from swarmpath.geometry.tolerances import SLACK
from swarmpath.scenario.model import Scenario

RULES = ("bounds", "obstacles", "separation", "localization")
#: Configurations x pairs judged in one batch: the pair arrays of a 200-MAV plan's 11,500
#: samples at once took 6.5 GB; batches of this size keep each array near 30 MB.
CHUNK_PAIRS = 2_000_000
#: Teams from this size on judge rules 3 and 4 of configurations (MAVs at rest) on the
#: pairs a k-d tree finds within reach only (:meth:`FeasibilityChecker._valid_configs_near`):
#: a 200-MAV plan's 11,500 samples have 19,900 pairs each, a few hundred within range.
NEAR_PAIRS_FROM = 64
#: Halvings of a polynomial piece before an undecided rule refuses it (:meth:`FeasibilityChecker.is_valid_pieces`).
PIECE_MAX_DEPTH = 20
#: Sub-intervals of one piece open at once before it is refused.
PIECE_MAX_LIVE = 512


@dataclass(frozen=True)
class Violation:
    """One broken rule: which MAVs, where in the path, and by how much.

    kind is 'segment' (index = segment k, from configuration k to k + 1, s its progress),
    'piece' (index = polynomial piece of a timed plan, s = tau / duration),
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
        at = f" at s={self.s:.4f}" if self.kind in ("segment", "piece") else ""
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
        # it may touch a boundary but not enter the interior (deeper than the slack), and
        # the outside of the bounds joins the union, so that an obstacle touching the
        # bounds leaves no zero-width slit along them (docs/formats.md rule 2).
        self.clearance = r - SLACK
        self._blocking = None
        self._solid = None
        if self.union is not None:
            if self.clearance > 0:
                self._blocking = self.union
            else:
                frame = shapely.box(xmin - 1.0, ymin - 1.0, xmax + 1.0, ymax + 1.0).difference(shapely.box(xmin, ymin, xmax, ymax))
                self._solid = shapely.union(self.union, frame)
                eroded = self._solid.buffer(self.clearance, join_style="mitre")
                self._blocking = None if eroded.is_empty else eroded
            if self._blocking is not None:
                shapely.prepare(self._blocking)
        self._sight_block = None
        self._sight_vertices = np.zeros((0, 2))
        self._sight_boxes = np.zeros((0, 4))
        if self.line_of_sight and self.union is not None:
            # A sight segment may touch an obstacle, not enter it (deeper than the slack); with
            # a sight margin it keeps that far from it. The mitred buffer holds the round one,
            # so the exact events (vertices on sight segments) still decide, conservatively.
            sight = self.union.buffer(c.sight_margin - SLACK, join_style="mitre")
            if not sight.is_empty:
                shapely.prepare(sight)
                self._sight_block = sight
                self._sight_boundary = sight.boundary
                self._sight_vertices = np.unique(shapely.get_coordinates(sight), axis=0)
                self._sight_boxes = shapely.bounds(shapely.get_parts(sight))  # (M, 4): each part's box
        self.n_motion_checks = 0
        self.n_config_checks = 0

    # ------------------------------------------------------------------ fast yes/no

    def is_valid_config(self, q: np.ndarray) -> bool:
        """Whether one configuration (n, 2) obeys rules 1 to 4."""
        return bool(self.is_valid_configs(_as_configs(q, self.n)[None])[0])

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
        if self.n >= NEAR_PAIRS_FROM and self._sight_block is None:
            return self._valid_configs_near(P)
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

    def separation_breaks(self, A0: np.ndarray, A1: np.ndarray, B0: np.ndarray, B1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pairs ``(k, m)`` of K segments ``A0[k] -> A1[k]`` and M segments
        ``B0[m] -> B1[m]`` (synchronized, (K, 2) and (M, 2)) that break rule 3.

        The same pairs as ``np.nonzero(~pair_motions_valid(A0[:, None], A1[:, None], B0,
        B1))``, without judging every pair: two MAVs whose segments' bounding boxes lie
        ``min_separation`` apart along an axis stay that far apart at every s (each
        coordinate keeps to its box), more than the slack above what rule 3 asks, so
        only the pairs whose boxes come closer are judged, by :meth:`pair_motions_valid`.
        """
        A0, A1, B0, B1 = (np.asarray(x, dtype=float).reshape(-1, 2) for x in (A0, A1, B0, B1))
        if self.min_separation - SLACK <= 0:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        reach = self.min_separation
        a_lo, a_hi = np.minimum(A0, A1) - reach, np.maximum(A0, A1) + reach
        b_lo, b_hi = np.minimum(B0, B1), np.maximum(B0, B1)
        step = max(1, CHUNK_PAIRS // max(1, B0.shape[0]))
        ks, ms = [], []
        for start in range(0, A0.shape[0], step):
            rows = slice(start, start + step)
            near = ((a_lo[rows, None] < b_hi[None]) & (b_lo[None] < a_hi[rows, None])).all(axis=-1)
            k, m = np.nonzero(near)
            k += start
            bad = ~self.pair_motions_valid(A0[k], A1[k], B0[m], B1[m])
            ks.append(k[bad])
            ms.append(m[bad])
        if not ks:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        return np.concatenate(ks), np.concatenate(ms)

    def localization_valid(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        """Rule 4 alone for S segments (S, n, 2) -> (S,) bool."""
        Q0 = _as_configs(Q0, self.n)
        Q1 = _as_configs(Q1, self.n)
        return self._localization_ok(Q0, Q1)

    def edges_among(self, P: np.ndarray) -> np.ndarray:
        """Rule 4's edges among m candidate points, MAVs at rest there: (m, 2) -> (m, m) bool.

        Any number of points (cells a planner may fill, not a team of n): ``A[i, j]`` is
        the edge the checker finds between MAVs standing at ``P[i]`` and ``P[j]``, within
        ``max_range`` (the range interval of a pair at rest, with the slack) and, where
        the rules ask for it, in sight; symmetric, False on the diagonal. Only the pairs
        a k-d tree finds within reach are judged (at rest an offset does not change),
        by the closed forms and sight test every configuration is judged by.
        """
        from scipy.spatial import cKDTree

        P = np.asarray(P, dtype=float).reshape(-1, 2)
        A = np.zeros((len(P), len(P)), dtype=bool)
        if len(P) < 2:
            return A
        i, j = cKDTree(P).query_pairs(self.max_range + 2 * SLACK, output_type="ndarray").T
        D0 = P[i] - P[j]
        lo, hi = within_interval(D0, np.zeros_like(D0), self.max_range + SLACK)
        edge = (lo <= 0.0) & (hi >= 1.0)
        i, j = i[edge], j[edge]
        if self._sight_block is not None and i.size:
            seen = self.sight_clear(shapely.linestrings(np.stack([P[i], P[j]], axis=1)))
            i, j = i[seen], j[seen]
        A[i, j] = A[j, i] = True
        return A

    def regions_clear(self, geoms: np.ndarray) -> np.ndarray:
        """Rule 2 for regions a MAV centre sweeps (points, lines, polygons): (K,) bool.

        A region is clear when every point of it keeps rule 2 (distance >= mav_radius
        from the obstacles; for mav_radius = 0 outside the interior of the union of the
        obstacles and of the outside of the bounds). Conservative tests of curved motion
        ask this of hulls that contain the motion.
        """
        geoms = np.asarray(geoms, dtype=object).reshape(-1)
        if self._blocking is None or geoms.size == 0:
            return np.ones(geoms.size, dtype=bool)
        if self.clearance > 0:
            return shapely.distance(geoms, self._blocking) >= self.clearance
        bad = shapely.intersects(geoms, self._blocking)
        hit = np.flatnonzero(bad)
        if hit.size:
            bad[hit] = shapely.relate_pattern(geoms[hit], self._blocking, "T********")
        return ~bad

    def sight_clear(self, geoms: np.ndarray) -> np.ndarray:
        """Line of sight through regions: (K,) bool, True where no point of the region
        lies in an obstacle's interior (deeper than the slack). A sight segment inside a
        clear region is clear; without ``line_of_sight`` every region is clear."""
        geoms = np.asarray(geoms, dtype=object).reshape(-1)
        if not self.line_of_sight or self._sight_block is None or geoms.size == 0:
            return np.ones(geoms.size, dtype=bool)
        return ~shapely.intersects(geoms, self._sight_block)

    def hulls_sight_clear(self, points: np.ndarray) -> np.ndarray:
        """:meth:`sight_clear` of the convex hulls of K point sets (K, m, 2): (K,) bool.

        A set whose box misses every part's box of the sight obstacles is clear without its
        hull (the hull lies in the box); only the others build hulls. The verdict is the
        hulls' own: most sets (pairs far from every obstacle) need no geometry at all."""
        points = np.asarray(points, dtype=float)
        clear = np.ones(points.shape[0], dtype=bool)
        if not self.line_of_sight or self._sight_block is None or points.shape[0] == 0:
            return clear
        lo, hi = points.min(axis=1), points.max(axis=1)  # (K, 2)
        boxes = self._sight_boxes
        near = np.zeros(points.shape[0], dtype=bool)
        step = max(1, CHUNK_PAIRS // max(1, len(boxes)))
        for k in range(0, points.shape[0], step):
            a, b = lo[k:k + step, None], hi[k:k + step, None]  # (k, 1, 2) against boxes (M, 4)
            near[k:k + step] = ((a[..., 0] <= boxes[:, 2] + SLACK) & (b[..., 0] >= boxes[:, 0] - SLACK)
                                & (a[..., 1] <= boxes[:, 3] + SLACK) & (b[..., 1] >= boxes[:, 1] - SLACK)).any(axis=1)
        rest = np.flatnonzero(near)
        if rest.size:
            clear[rest] = self.sight_clear(curves.hulls(points[rest]))
        return clear

    # ------------------------------------------------------------------ timed pieces

    def is_valid_pieces(self, durations, coefs) -> np.ndarray:
        """Rules 1 to 4 at every instant of J polynomial pieces: (J,) bool, conservative.

        Parameters
        ----------
        durations : (J,) piece durations T, s, all > 0
        coefs : (J, d + 1, n, 2) or a list of (d_j + 1, n, 2), ascending powers of the
            local time tau in [0, T], m (a plan's ``pieces``, ``TimedPath.pieces()``)

        A piece may be refused though feasible, never accepted though not (FORMATS.md):
        see :meth:`_pieces`.
        """
        return self._pieces(durations, coefs, explain=False)[0]

    def piece_violations(self, durations, coefs) -> list[Violation]:
        """Every piece :meth:`is_valid_pieces` refuses, as records (kind 'piece', s = tau / T);
        empty when every piece is certified.

        A piece with a real violation gets the records of :meth:`config_violations` at its
        first instant found (the detail gives the time, pieces taken as consecutive from
        t = 0); a piece refused at the subdivision limit gets one record saying it could
        not be certified.
        """
        return self._pieces(durations, coefs, explain=True)[1]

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

    def _batch(self) -> int:
        """Configurations (or segments) judged at once, see :data:`CHUNK_PAIRS`."""
        return max(1, CHUNK_PAIRS // max(1, self.n * (self.n - 1) // 2))

    def _valid(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        """All four rules, cheapest first, each on the segments still standing."""
        S, n, _ = Q0.shape
        step = self._batch()
        if S > step:
            return np.concatenate([self._valid(Q0[k:k + step], Q1[k:k + step]) for k in range(0, S, step)])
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

    def _valid_configs_near(self, P: np.ndarray) -> np.ndarray:
        """``_valid(P, P)`` for m configurations (m, n, 2), rules 3 and 4 judged on near pairs.

        At rest a pair's offset does not change (``V = 0`` exactly), so a pair farther
        apart than ``min_separation`` keeps rule 3 and one farther than ``max_range`` plus
        the slack has an empty range interval, whatever the rounding of the formulas
        (a slack of reach is left for the tree's rounding). Only the pairs a k-d tree
        finds within reach are judged, by the same closed forms; the range intervals of a
        pair at rest are [0, 1] or empty, so the edges in range throughout are the graph
        at every instant (line of sight takes the general path). The same verdicts
        (tests/geometry/test_configs_near.py).
        """
        S, n, _ = P.shape
        ok = ~self._bounds_bad(P.reshape(-1, 2), P.reshape(-1, 2)).reshape(S, n).any(axis=1)
        idx = np.flatnonzero(ok)
        if idx.size:
            k, i, j = self._near_pairs(P[idx], self.min_separation)
            bad = ~self.pair_motions_valid(P[idx][k, i], P[idx][k, i], P[idx][k, j], P[idx][k, j])
            ok[idx[np.unique(k[bad])]] = False
        idx = np.flatnonzero(ok)
        if idx.size and self._blocking is not None:
            ok[idx] = ~self._obstacles_bad(P[idx].reshape(-1, 2), P[idx].reshape(-1, 2)).reshape(-1, n).any(axis=1)
        idx = np.flatnonzero(ok)
        step = self._batch()
        for start in range(0, idx.size, step):
            part = idx[start:start + step]
            Q = P[part]
            k, i, j = self._near_pairs(Q, self.max_range + 2 * SLACK)
            D0 = Q[k, i] - Q[k, j]
            lo, hi = within_interval(D0, (Q[k, i] - Q[k, j]) - D0, self.max_range + SLACK)
            edge = (lo <= 0.0) & (hi >= 1.0)
            A = np.zeros((part.size, n, n), dtype=bool)
            A[k[edge], i[edge], j[edge]] = A[k[edge], j[edge], i[edge]] = True
            ok[part] = graph_ok(A, self.mode, self.min_neighbors)
        return ok

    def _near_pairs(self, P: np.ndarray, reach: float, *, p: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(k, i, j)``, i < j: every pair of MAVs within ``reach`` of each other (in the
        p-norm) in configuration k of P (m, n, 2), and perhaps some a little farther (rounding).

        One k-d tree holds all m configurations, each moved beyond the reach of the others
        along x."""
        from scipy.spatial import cKDTree

        m, n, _ = P.shape
        apart = (np.ptp(P[..., 0]) if P.size else 0.0) + 2.0 * reach + 1.0
        shifted = P + (np.arange(m) * apart)[:, None, None] * np.array([1.0, 0.0])
        a, b = cKDTree(shifted.reshape(-1, 2)).query_pairs(reach + SLACK, p=p, output_type="ndarray").T
        return a // n, a % n, b % n

    def _bounds_bad(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        lo = self.lower - SLACK
        hi = self.upper + SLACK
        return ((A < lo) | (A > hi) | (B < lo) | (B > hi)).any(axis=-1)

    def _obstacles_bad(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        if self._blocking is None:
            return np.zeros(A.shape[0], dtype=bool)
        return ~self.regions_clear(shapely.linestrings(np.stack([A, B], axis=1)))

    def _separation_ok(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        d2, _ = min_sq_distance(*pair_offsets(Q0, Q1))
        return (d2 >= (self.min_separation - SLACK) ** 2).all(axis=-1)

    def _range_intervals(self, Q0: np.ndarray, Q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return within_interval(*pair_offsets(Q0, Q1), self.max_range + SLACK)

    def _localization_ok(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        lo, hi = self._range_intervals(Q0, Q1)
        always = (lo <= 0.0) & (hi >= 1.0)
        exposed = None
        if self._sight_block is not None:
            exposed = (lo <= hi) & ~self._sight_never_blocked(Q0, Q1, lo <= hi)
            always &= ~exposed
        ok = graph_ok(adjacency(always, self.n), self.mode, self.min_neighbors)
        # The pairs in range (and in sight) throughout do not suffice: look between the
        # events, all remaining segments at once.
        rest = np.flatnonzero(~ok)
        if rest.size:
            owner, _, _, _, member = self._timelines(Q0[rest], Q1[rest], lo[rest], hi[rest],
                                                     None if exposed is None else exposed[rest])
            good = graph_ok(adjacency(member, self.n), self.mode, self.min_neighbors)
            ok[rest] = np.bincount(owner[~good], minlength=rest.size) == 0
        return ok

    def edge_timeline(self, q0: np.ndarray, q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The localization edges along one segment, exactly: ``(events, member)``.

        ``events`` (E + 1,) from 0 to 1 bound the elementary intervals, inside each of
        which the edge set is constant; ``member`` (E, P) holds it (in range and, with
        line of sight, in sight). At an event the edges are a superset of those of the
        intervals beside it, so rule 4 holds on a closed piece of the segment exactly when
        it holds on the piece's intervals.
        """
        q0, q1 = _as_configs(q0, self.n)[None], _as_configs(q1, self.n)[None]
        lo, hi = self._range_intervals(q0, q1)
        _, left, right, _, member = self._timelines(q0, q1, lo, hi, self._exposed(q0, q1, lo, hi))
        return np.append(left, right[-1]), member

    def edges_throughout(self, Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
        """The localization edges present at every instant of each of S segments: (S, P) bool."""
        Q0, Q1 = _as_configs(Q0, self.n), _as_configs(Q1, self.n)
        lo, hi = self._range_intervals(Q0, Q1)
        exposed = self._exposed(Q0, Q1, lo, hi)
        out = (lo <= 0.0) & (hi >= 1.0)
        if exposed is None or not (out & exposed).any():
            return out & (True if exposed is None else ~exposed)
        owner, _, _, _, member = self._timelines(Q0, Q1, lo, hi, exposed)
        starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
        return np.logical_and.reduceat(member, starts, axis=0)

    def _exposed(self, Q0, Q1, lo, hi):
        if self._sight_block is None:
            return None
        return (lo <= hi) & ~self._sight_never_blocked(Q0, Q1, lo <= hi)

    def _timelines(self, Q0, Q1, lo, hi, exposed):
        """Elementary intervals of K segments and their edges.

        Returns ``owner`` (M,) the segment of each interval, ``left``, ``right``, ``mid``
        (M,) its ends and middle in s, ``member`` (M, P) its edges; intervals come
        sorted by segment, then s. ``exposed`` (K, P) marks the pairs whose sight may be
        blocked (None without line of sight)."""
        K = Q0.shape[0]
        owner = [np.repeat(np.arange(K), lo.shape[1] * 2), np.arange(K), np.arange(K)]
        at = [np.concatenate([lo, hi], axis=1).reshape(-1), np.zeros(K), np.ones(K)]
        if exposed is not None:
            k, s = self._sight_events(Q0, Q1, exposed)
            owner.append(k)
            at.append(s)
        owner, at = np.concatenate(owner), np.concatenate(at)
        keep = (at >= 0.0) & (at <= 1.0)
        owner, at = owner[keep], at[keep]
        order = np.lexsort((at, owner))
        owner, at = owner[order], at[order]
        fresh = np.ones(owner.size, dtype=bool)
        fresh[1:] = (owner[1:] != owner[:-1]) | (at[1:] != at[:-1])
        owner, at = owner[fresh], at[fresh]
        inner = np.flatnonzero(owner[1:] == owner[:-1])  # consecutive events of one segment
        left, right, owner = at[inner], at[inner + 1], owner[inner]
        mid = 0.5 * (left + right)
        member = (lo[owner] <= mid[:, None]) & (mid[:, None] <= hi[owner])
        if exposed is not None:
            test = member & exposed[owner]
            member[test] = ~self._sight_blocked_at(Q0, Q1, owner, mid, test)
        return owner, left, right, mid, member

    def _first_graph_failure(self, q0, q1, lo, hi):
        """(s, interval, adjacency) of the first instant where rule 4 fails, or None."""
        Q0, Q1, lo, hi = q0[None], q1[None], lo[None], hi[None]
        _, left, right, mid, member = self._timelines(Q0, Q1, lo, hi, self._exposed(Q0, Q1, lo, hi))
        A = adjacency(member, self.n)
        bad = np.flatnonzero(~graph_ok(A, self.mode, self.min_neighbors))
        if bad.size == 0:
            return None
        b = bad[0]
        return float(mid[b]), (float(left[b]), float(right[b])), A[b]

    def _sight_never_blocked(self, Q0, Q1, candidates) -> np.ndarray:
        """Pairs whose sight segment misses the obstacles for all s: (S, P) bool.

        The moving sight segment stays in the convex hull of its four end positions, so
        a hull clear of the obstacles clears the pair; pairs never in range are skipped."""
        I, J = pair_indices(self.n)
        clear = np.zeros(candidates.shape, dtype=bool)
        k, p = np.nonzero(candidates)
        if k.size:
            corners = np.stack([Q0[k, I[p]], Q1[k, I[p]], Q0[k, J[p]], Q1[k, J[p]]], axis=1)
            clear[k, p] = self.hulls_sight_clear(corners)
        return clear

    def _sight_events(self, Q0, Q1, exposed) -> tuple[np.ndarray, np.ndarray]:
        """``(segment, s)`` of every instant where an exposed pair's sight may start or stop
        meeting an obstacle.

        An obstacle vertex v lies on the line through p_i(s), p_j(s) where
        ``cross(p_j - p_i, v - p_i) = 0``, a quadratic in s (kept where v lies within the
        segment); an end starts or stops touching an obstacle where its MAV's segment
        crosses the obstacles' boundary. The extremum of each quadratic joins too, so a
        tangency lost to rounding still splits the interval.
        """
        I, J = pair_indices(self.n)
        kk, pp = np.nonzero(exposed)
        if kk.size == 0:
            return np.zeros(0, dtype=int), np.zeros(0)
        a_i, u_i = Q0[kk, I[pp]], (Q1 - Q0)[kk, I[pp]]
        a_j, u_j = Q0[kk, J[pp]], (Q1 - Q0)[kk, J[pp]]
        box_lo = np.minimum.reduce([a_i, a_i + u_i, a_j, a_j + u_j]) - SLACK
        box_hi = np.maximum.reduce([a_i, a_i + u_i, a_j, a_j + u_j]) + SLACK
        V = self._sight_vertices
        near = ((V[None] >= box_lo[:, None]) & (V[None] <= box_hi[:, None])).all(axis=-1)  # (pairs, V)
        p, v = np.nonzero(near)
        owners, out = [], []
        if p.size:
            D, E = (a_j - a_i)[p], (u_j - u_i)[p]  # sight vector d(s) = D + s E
            F, U = V[v] - a_i[p], u_i[p]  # vertex from the first end: F - s U
            roots = _quadratic_roots(-_cross(E, U), _cross(E, F) - _cross(D, U), _cross(D, F))  # (R, 3)
            s = roots.reshape(-1)
            rows = np.repeat(np.arange(p.size), 3)
            keep = np.isfinite(s) & (s > 0.0) & (s < 1.0)
            s, rows = s[keep], rows[keep]
            d = D[rows] + s[:, None] * E[rows]
            w = F[rows] - s[:, None] * U[rows]
            dd = np.einsum("ij,ij->i", d, d)
            t = np.einsum("ij,ij->i", w, d) / np.where(dd > 0, dd, 1.0)
            tol = SLACK / np.sqrt(np.where(dd > 0, dd, 1.0))
            on = (t >= -tol) & (t <= 1.0 + tol)
            owners.append(kk[p[rows[on]]])
            out.append(s[on])
        k, s = self._end_touch_events(Q0[np.unique(kk)], Q1[np.unique(kk)])
        owners.append(np.unique(kk)[k])
        out.append(s)
        return np.concatenate(owners), np.concatenate(out)

    def _end_touch_events(self, Q0, Q1) -> tuple[np.ndarray, np.ndarray]:
        """``(segment, s)`` where a MAV's straight segment crosses the sight obstacles' boundary."""
        A, B = Q0.reshape(-1, 2), Q1.reshape(-1, 2)
        lines = shapely.linestrings(np.stack([A, B], axis=1))
        hit = np.flatnonzero(shapely.intersects(lines, self._sight_block))
        if hit.size == 0:
            return np.zeros(0, dtype=int), np.zeros(0)
        points, which = shapely.get_coordinates(shapely.intersection(lines[hit], self._sight_boundary), return_index=True)
        line = hit[which]
        a, u = A[line], B[line] - A[line]
        uu = np.einsum("ij,ij->i", u, u)
        return line // self.n, np.einsum("ij,ij->i", points - a, u) / np.where(uu > 0, uu, 1.0)

    def _sight_blocked_at(self, Q0, Q1, owner, mid, test) -> np.ndarray:
        """Whether the sight of each marked (interval, pair) of ``test`` (M, P) enters an
        obstacle at the interval's middle: (count of marks,) bool, row-major order."""
        I, J = pair_indices(self.n)
        rows, cols = np.nonzero(test)
        if rows.size == 0:
            return np.zeros(0, dtype=bool)
        k, s = owner[rows], mid[rows][:, None]
        a = Q0[k, I[cols]] + s * (Q1[k, I[cols]] - Q0[k, I[cols]])
        b = Q0[k, J[cols]] + s * (Q1[k, J[cols]] - Q0[k, J[cols]])
        return shapely.intersects(shapely.linestrings(np.stack([a, b], axis=1)), self._sight_block)

    # ------------------------------------------------------------------ pieces, by hulls

    def _pieces(self, durations, coefs, *, explain: bool) -> tuple[np.ndarray, list[Violation]]:
        """Verdicts (J,) and, with ``explain``, the records of J polynomial pieces.

        Most pieces fly a straight synchronized segment: recognised from their Bernstein
        control points (:func:`curves.straight`), they go to the exact segment test for
        the segment their progress spans. Curved pieces (``blend``'s corner windows), and
        straight ones that test refuses (to find and name the instant, or to accept a
        piece whose progress overshoots the segment harmlessly), are judged from hulls of
        their control points on sub-intervals, each rule by :meth:`_hulls_decide`:

        1. bounds: every control point inside the shrunk box (slack);
        2. obstacles: each MAV's hull passes :meth:`regions_clear`;
        3. separation: the least Bernstein coefficient of a pair's ``|offset|^2`` bounds
           it from below;
        4. localization: an edge is certain where the largest coefficient is within range
           (and, with line of sight, the hull of both MAVs' control points passes
           :meth:`sight_clear`); the rule holds where the certain edges satisfy it.

        Undecided sub-intervals are halved; every new midpoint (and the piece's ends) is
        checked exactly, so a real violation is found and named. A piece still undecided
        after :data:`PIECE_MAX_DEPTH` halvings, or with more than :data:`PIECE_MAX_LIVE`
        sub-intervals open at once, is refused (up to floating-point rounding of the
        coefficients, far below the 1e-6 m slack).
        """
        T, C = curves.stack(durations, coefs)
        ok = np.ones(T.shape[0], dtype=bool)
        if T.size == 0:
            return ok, []
        B = curves.bernstein(T, C)
        straight, Q0, Q1 = curves.straight(B)
        idx = np.flatnonzero(straight)
        if idx.size:
            ok[idx] = self.is_valid_motions(Q0[idx], Q1[idx])
        curved = np.flatnonzero(~ok | ~straight)
        found: list[Violation] = []
        if curved.size:
            sub_ok, bad = self._subdivide(B[curved], explain=explain)
            ok[curved] = sub_ok
            starts = np.concatenate([[0.0], np.cumsum(T)[:-1]])
            for j, u, records in bad:
                k = int(curved[j])
                at = f" (t={starts[k] + u * T[k]:.3f} s)"
                found += [replace(v, kind="piece", index=k, s=u, detail=v.detail + at) for v in records]
        return ok, sorted(found, key=lambda v: (v.index, v.s))

    def _subdivide(self, B: np.ndarray, *, explain: bool):
        """Hull tests and halving, all pieces' sub-intervals B (J, d + 1, n, 2) at once,
        level by level. Returns ok (J,) and, when ``explain``, (piece, s, records) for
        each refused piece."""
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
            return self.config_violations(q) or [self._undecided(B[r], und, r, q, depth)]

        for depth in range(PIECE_MAX_DEPTH + 1):
            keep = ok[piece]
            B, piece, lo = B[keep], piece[keep], lo[keep]
            und = {k: v[keep] for k, v in und.items()}
            self._hulls_decide(B, und)
            live = np.any(np.concatenate(list(und.values()), axis=1), axis=1)
            B, piece, lo = B[live], piece[live], lo[live]
            und = {k: v[live] for k, v in und.items()}
            if piece.size == 0:
                break
            # Midpoints (and the piece's ends) are points of the curve: a wrong one is real.
            Lb, Rb, q = curves.split_mid(B)
            tests = [(q, lo + width / 2)] + ([(B[:, 0], lo), (B[:, -1], lo + 1.0)] if depth == 0 else [])
            for pts, s in tests:
                wrong = np.flatnonzero(ok[piece] & self._wrong_at(pts, und))
                refuse(wrong, s[wrong], lambda r, p=pts: p[r], exact)
            crowded = np.bincount(piece, minlength=J)[piece] > PIECE_MAX_LIVE
            if depth == PIECE_MAX_DEPTH or crowded.any():
                rows = np.flatnonzero(ok[piece] & (crowded | (depth == PIECE_MAX_DEPTH)))
                refuse(rows, lo[rows] + width / 2, lambda r: q[r],
                       lambda r, p: [self._undecided(B[r], und, r, p, depth)])
            width /= 2
            B = np.concatenate([Lb, Rb])
            piece = np.concatenate([piece, piece])
            lo = np.concatenate([lo, lo + width])
            und = {k: np.concatenate([v, v]) for k, v in und.items()}
        return ok, bad

    def _piece_pairs(self, lo: np.ndarray, hi: np.ndarray, reach2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(k, p)``: the pairs p (of :func:`pair_indices`) whose MAVs' boxes ``lo``..``hi``
        (K, n, 2; of a sub-interval's control points) in row k come within
        ``sqrt(reach2[k])`` of each other. Every other pair stays farther apart at every
        instant (each MAV keeps to its box, and the box of a pair's offsets lies within
        the difference of their boxes, so the bounds of :meth:`_piece_sq_bounds` would
        say so too).

        Teams of :data:`NEAR_PAIRS_FROM` MAVs or more find them with one k-d tree over the
        boxes' centres (:meth:`_near_pairs`), each row scaled so that boxes within reach
        have centres within 1 along each axis; smaller teams test every pair.
        """
        K, n, _ = lo.shape
        I, J = pair_indices(n)
        if n >= NEAR_PAIRS_FROM:
            half = 0.5 * (hi - lo)
            scale = 1.0 / (np.sqrt(reach2)[:, None, None] + 2.0 * half.max(axis=1, keepdims=True) + SLACK)
            k, i, j = self._near_pairs(0.5 * (lo + hi) * scale, 1.0, p=np.inf)
            p = i * n - i * (i + 1) // 2 + (j - i - 1)
        else:
            k, p = np.divmod(np.arange(K * I.size), I.size)
        gap = np.maximum(lo[k, J[p]] - hi[k, I[p]], lo[k, I[p]] - hi[k, J[p]])
        near = (np.maximum(gap, 0.0) ** 2).sum(axis=-1) <= reach2[k]
        return k[near], p[near]

    def _piece_sq_bounds(self, B: np.ndarray, k: np.ndarray, p: np.ndarray, refine) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds (m,) of the squared distance of pairs p on sub-intervals
        k of B (K, d + 1, n, 2): from the box around the offset's control points (cheap,
        decides most pairs), then, where ``refine(lower, upper)`` (m,) asks, from the
        Bernstein coefficients of ``|offset|^2``, the tighter bounds of the two."""
        I, J = pair_indices(B.shape[2])
        D = B[k, :, I[p]] - B[k, :, J[p]]  # (m, d + 1, 2)
        lower, upper = curves.box_sq_bounds(D)
        ask = np.flatnonzero(refine(lower, upper))
        if ask.size:
            low, high = curves.sq_bounds(D[ask])
            lower[ask] = np.maximum(lower[ask], low)
            upper[ask] = np.minimum(upper[ask], high)
        return lower, upper

    def _wrong_at(self, q: np.ndarray, und: dict) -> np.ndarray:
        """(K,) bool: points q (K, n, 2) of the curves that break a rule still open there (exact)."""
        bad = np.zeros(q.shape[0], dtype=bool)
        rows, mavs = np.nonzero(und["bounds"] | und["obstacles"])
        if rows.size:
            p = q[rows, mavs]
            bad[rows[~self.mav_motions_valid(p, p)]] = True
        rows, pairs = np.nonzero(und["separation"])
        if rows.size:
            I, J = pair_indices(q.shape[1])
            a, b = q[rows, I[pairs]], q[rows, J[pairs]]
            bad[rows[~self.pair_motions_valid(a, a, b, b)]] = True
        rows = np.flatnonzero(und["localization"][:, 0])
        if rows.size:
            bad[rows[~self.localization_valid(q[rows], q[rows])]] = True
        return bad

    def _certain_edges(self, B: np.ndarray, k: np.ndarray, p: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """(m,) bool: which pairs p of sub-intervals k of B (K, d + 1, n, 2) are in range (and
        in sight) at every instant, given upper bounds (m,) of their squared distances."""
        certain = upper <= (self.max_range + SLACK) ** 2
        if self.line_of_sight:
            # Sight hulls only where range alone already gives a good graph.
            hopeful = self._rule4_of_edges(B.shape[0], k[certain], p[certain])[k]
            test = np.flatnonzero(certain & hopeful)
            if test.size:
                I, J = pair_indices(self.n)
                both = np.concatenate([B[k[test], :, I[p[test]]], B[k[test], :, J[p[test]]]], axis=1)
                certain[test] = self.hulls_sight_clear(both)
            certain &= hopeful
        return certain

    def _rule4_of_edges(self, K: int, k: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Rule 4 on K graphs of the team given as edge lists (edge p of
        :func:`pair_indices` in graph k, each at most once): (K,) bool."""
        n = self.n
        I, J = pair_indices(n)
        a, b = k * n + I[p], k * n + J[p]
        if self.mode == "connected":
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import connected_components

            G = coo_matrix((np.ones(a.size, dtype=bool), (a, b)), shape=(K * n, K * n))
            labels = connected_components(G, directed=False)[1].reshape(K, n)
            return (labels == labels[:, :1]).all(axis=1)
        degree = (np.bincount(a, minlength=K * n) + np.bincount(b, minlength=K * n)).reshape(K, n)
        return degree.min(axis=1) >= (self.min_neighbors if self.mode == "nearest" else n - 1)

    def _hulls_decide(self, B: np.ndarray, und: dict) -> None:
        """Clear, in ``und``, the rules that the hulls of sub-intervals B (K, d + 1, n, 2) certify.

        Cheap sufficient tests go first, each leaving the verdict as the hulls alone would
        give it: a MAV's box of control points clear of the obstacles holds a clear hull;
        pairs whose boxes stay apart keep rule 3 and are no edges; edges whose boxes keep
        within range throughout often make rule 4 hold already, and more edges only help.
        """
        inside = ((B >= self.lower - SLACK) & (B <= self.upper + SLACK)).all(axis=(1, 3))
        und["bounds"] &= ~inside
        lo, hi = B.min(axis=1), B.max(axis=1)  # (K, n, 2): each MAV's box
        rows, mavs = np.nonzero(und["obstacles"])
        if rows.size:
            # Boxes widened by far less than the slack, so that none is degenerate.
            a, b = lo[rows, mavs] - 1e-9, hi[rows, mavs] + 1e-9
            clear = self.regions_clear(shapely.box(a[:, 0], a[:, 1], b[:, 0], b[:, 1]))
            rest = np.flatnonzero(~clear)
            if rest.size:
                clear[rest] = self.regions_clear(curves.hulls(B[rows[rest], :, mavs[rest]]))
            und["obstacles"][rows[clear], mavs[clear]] = False
        loc = und["localization"][:, 0]
        need = np.flatnonzero(und["separation"].any(axis=1) | loc)
        if need.size == 0:
            return
        near, far = (self.min_separation - SLACK) ** 2, (self.max_range + SLACK) ** 2
        B, lo, hi = B[need], lo[need], hi[need]
        sep, loc = und["separation"][need], loc[need].copy()
        k, p = self._piece_pairs(lo, hi, np.where(loc, far, near))
        I, J = pair_indices(self.n)

        def rule4(edge, upper):
            """Which localization rows (of ``need``) keep rule 4 on the candidates ``edge``
            (m,) bool with upper bounds (m,) of their squared distances."""
            rows = np.flatnonzero(loc)
            place = np.cumsum(loc) - 1  # row of need -> row among the localization rows
            kk, pp = place[k[edge]], p[edge]
            certain = self._certain_edges(B[rows], kk, pp, upper[edge])
            return rows[self._rule4_of_edges(rows.size, kk[certain], pp[certain])]

        if loc.any():
            widest = (np.maximum(hi[k, I[p]] - lo[k, J[p]], hi[k, J[p]] - lo[k, I[p]]) ** 2).sum(axis=-1)
            good = rule4(loc[k], widest)
            und["localization"][need[good], 0] = False
            loc[good] = False
        open_sep = sep[k, p]
        keep = open_sep | loc[k]
        k, p, open_sep = k[keep], p[keep], open_sep[keep]

        def refine(lower, upper):
            return (open_sep & (lower < near)) | (loc[k] & (lower <= far) & (upper > far))

        lower, upper = self._piece_sq_bounds(B, k, p, refine)
        und["separation"][need] = False
        und["separation"][need[k], p] = open_sep & (lower < near)
        if loc.any():
            und["localization"][need[rule4(loc[k], upper)], 0] = False

    def _undecided(self, Bk: np.ndarray, und: dict, r: int, q: np.ndarray, depth: int) -> Violation:
        """The record of a sub-interval Bk (d + 1, n, 2) whose hulls decide no verdict: its
        first open rule."""
        I, J = pair_indices(self.n)
        if und["bounds"][r].any():
            rule, mavs = "bounds", np.flatnonzero(und["bounds"][r])
        elif und["obstacles"][r].any():
            rule, mavs = "obstacles", np.flatnonzero(und["obstacles"][r])
        elif und["separation"][r].any():
            p = np.flatnonzero(und["separation"][r])
            rule, mavs = "separation", np.unique(np.concatenate([I[p], J[p]]))
        else:
            rule = "localization"
            p = np.arange(I.size)
            k = np.zeros(I.size, dtype=int)
            upper = self._piece_sq_bounds(Bk[None], k, p, lambda lower, upper: np.ones(lower.shape, dtype=bool))[1]
            mavs, _ = self._short_of_rule4(adjacency(self._certain_edges(Bk[None], k, p, upper), self.n)[0])
        mavs = tuple(int(i) for i in mavs)
        place = q[list(mavs)].mean(axis=0) if mavs else q.mean(axis=0)
        return Violation(rule, mavs, "piece", 0, 0.0, _pt(place),
                         f"could not be certified (Bernstein hulls undecided after {depth} halvings)")

    # ------------------------------------------------------------------ records

    def _violations(self, Q0: np.ndarray, Q1: np.ndarray, *, kind: str) -> list[Violation]:
        S, n, _ = Q0.shape
        step = self._batch()
        if S > step:
            return [replace(v, index=v.index + k) for k in range(0, S, step)
                    for v in self._violations(Q0[k:k + step], Q1[k:k + step], kind=kind)]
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
            depth = shapely.distance(self._solid.boundary, mids)
            p = np.asarray(mids[int(np.argmax(depth))].coords[0])
            detail = f"enters an obstacle ({depth.max():.4g} m deep)"
        s = float(np.hypot(*(p - a)) / length) if length > 0 else 0.0
        return Violation("obstacles", (i,), kind, k, min(max(s, 0.0), 1.0), _pt(p), detail)

    def _localization_record(self, kind, k, q0, q1) -> Violation:
        lo, hi = self._range_intervals(q0[None], q1[None])
        failure = self._first_graph_failure(q0, q1, lo[0], hi[0])
        s, (left, right), A = failure
        q = q0 + s * (q1 - q0)
        mavs, detail = self._short_of_rule4(A)
        mavs = tuple(int(i) for i in mavs)
        if kind == "segment" and right > left:
            detail += f" for s in ({left:.4f}, {right:.4f})"
        place = q[list(mavs)].mean(axis=0) if mavs else q.mean(axis=0)
        return Violation("localization", mavs, kind, k, s, _pt(place), detail)


    def _short_of_rule4(self, A: np.ndarray) -> tuple[np.ndarray, str]:
        """The MAVs a graph A (n, n) leaves short of rule 4 (those off its largest
        component, or short of neighbours), and what is wrong, in words."""
        degree = A.sum(axis=1)
        if self.mode == "connected":
            from scipy.sparse.csgraph import connected_components

            count, labels = connected_components(A, directed=False)
            return np.flatnonzero(labels != np.bincount(labels).argmax()), f"localization graph splits into {count} components"
        if self.mode == "nearest":
            return np.flatnonzero(degree < self.min_neighbors), f"fewer than min_neighbors={self.min_neighbors} neighbours in range"
        return np.flatnonzero(degree < self.n - 1), "localization graph is not complete"

def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _quadratic_roots(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Real roots of ``a s^2 + b s + c`` and the extremum ``-b / 2a``: (K, 3), nan where none.

    Numerically stable (no cancellation in ``-b +- sqrt(disc)``); a vanishing ``a``
    (relative to the other coefficients) leaves the linear root."""
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), np.abs(c))
    scale = np.where(scale > 0, scale, 1.0)
    a, b, c = a / scale, b / scale, c / scale
    out = np.full(a.shape + (3,), np.nan)
    quad = np.abs(a) > 1e-12
    disc = b * b - 4 * a * c
    real = quad & (disc >= 0)
    q = -0.5 * (b + np.copysign(np.sqrt(np.maximum(disc, 0.0)), b))
    with np.errstate(divide="ignore", invalid="ignore"):
        out[:, 0] = np.where(real, q / np.where(quad, a, 1.0), np.nan)
        out[:, 1] = np.where(real & (q != 0), c / np.where(q != 0, q, 1.0), np.nan)
        out[:, 2] = np.where(quad, -b / (2 * np.where(quad, a, 1.0)), np.nan)
        lin = ~quad & (b != 0)
        out[:, 0] = np.where(lin, -c / np.where(b != 0, b, 1.0), out[:, 0])
    return out


def _pt(p) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _as_configs(a: np.ndarray, n: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape[-2:] != (n, 2):
        raise ValueError(f"expected positions of shape (..., {n}, 2), got {a.shape}")
    return a
