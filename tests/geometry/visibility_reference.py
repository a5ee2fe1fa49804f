"""The visibility graph as it was before tangent screening (commit b6242d5), kept as the
reference the faster one must agree with (tests/geometry/test_visibility_tangent.py,
benchmarks/bench_bounds.py). Every pair of nodes is tested with ``covers``. Unchanged below.

Shortest paths that obey rules 1 and 2 alone, on a visibility graph.

Free space is the box of ``world.bounds`` shrunk by ``mav_radius`` minus the obstacles
inflated by it. Inflated corners are arcs; GEOS buffers them with vertices *on* the arc,
so the polygon we search is inside the true inflation and every path length found is a
lower bound of the true one (the error is below ``r (1 - cos(pi / 64))`` per corner).
Shortest paths bend only at reflex vertices of free space, so only those become nodes.
For ``mav_radius = 0`` an obstacle touching the bounds shares an edge with the box, and the
difference leaves no zero-width slit along it (FORMATS.md rule 2): GEOS results are regular.
"""

from __future__ import annotations

import numpy as np
import shapely
import shapely.ops
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from swarmpath.geometry.tolerances import SLACK
from swarmpath.scenario.model import Scenario

#: Segments per quarter circle for inflated corners.
QUAD_SEGS = 16


#: Terminal legs to a region are tested against free space grown by this much (m), so a
#: nearest point computed a rounding error outside it still counts: lengths stay lower bounds.
LEG_TOLERANCE = 1e-9


def obstacle_union(scenario: Scenario) -> shapely.Geometry | None:
    """The union of the obstacles (None without obstacles)."""
    if not scenario.world.obstacles:
        return None
    return shapely.union_all([shapely.Polygon(p) for p in scenario.world.obstacles])


def free_space(scenario: Scenario) -> shapely.Geometry:
    """The closed set where a MAV centre may be under rules 1 and 2 (a polygon)."""
    r = scenario.team.mav_radius
    xmin, ymin, xmax, ymax = scenario.world.bounds
    box = shapely.box(xmin + r, ymin + r, xmax - r, ymax - r)
    union = obstacle_union(scenario)
    if union is None:
        return box
    if r > 0:
        union = union.buffer(r, quad_segs=QUAD_SEGS)
    return shapely.normalize(box.difference(union))


def _reflex_vertices(space: shapely.Geometry) -> np.ndarray:
    """Vertices of free space whose interior angle exceeds pi (convex obstacle corners)."""
    out = []
    for poly in getattr(space, "geoms", [space]):
        poly = shapely.geometry.polygon.orient(poly, sign=1.0)  # exterior CCW, holes CW
        for ring in [poly.exterior, *poly.interiors]:
            v = np.asarray(ring.coords)[:-1]
            if len(v) < 3:
                continue
            prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
            e1, e2 = v - prev, nxt - v
            turn = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
            out.append(v[turn < 0])  # a right turn with free space on the left
    return np.concatenate(out) if out else np.zeros((0, 2))


class ShortestPaths:
    """Visibility-graph shortest paths in the free space of a scenario.

    >>> from swarmpath.scenario.io import scenario_from_mapping
    >>> scn = scenario_from_mapping({"world": {"bounds": [0, 0, 10, 10], "goal_areas": [[[8, 8], [9, 8], [9, 9]]]},
    ...     "team": {"start": [[1, 1], [2, 1]]}, "constraints": {"min_separation": 0.5, "max_range": 4}})
    >>> round(float(ShortestPaths(scn).distances(np.array([[1.0, 1.0]]), np.array([[4.0, 5.0]]))[0, 0]), 6)
    5.0
    """

    def __init__(self, scenario: Scenario, *, space: shapely.Geometry | None = None):
        # ``space`` replaces free space (a planner's routes may keep a clearance from it).
        self.space = free_space(scenario) if space is None else space
        shapely.prepare(self.space)
        self.nodes = _reflex_vertices(self.space)
        self._node_graph = self._visibility(self.nodes, self.nodes)
        self._grown = None

    def snap(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points moved onto free space where they lie outside it by at most the slack.

        Returns the points and a mask of those in free space (after snapping); the
        others have no free-space path to or from them.
        """
        points = np.array(points, dtype=float).reshape(-1, 2)
        geoms = shapely.points(points)
        free = shapely.covers(self.space, geoms)
        near = ~free & shapely.dwithin(self.space, geoms, SLACK)
        for k in np.flatnonzero(near):
            points[k] = np.asarray(shapely.ops.nearest_points(self.space, geoms[k])[0].coords[0])
        return points, free | near

    def _visibility(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Length of the straight segment a_i -> b_j where it stays in free space, else inf."""
        if a.size == 0 or b.size == 0:
            return np.full((len(a), len(b)), np.inf)
        A = np.repeat(a, len(b), axis=0)
        B = np.tile(b, (len(a), 1))
        lines = shapely.linestrings(np.stack([A, B], axis=1))
        seen = shapely.covers(self.space, lines) | np.all(np.abs(A - B) < SLACK, axis=1)
        d = np.where(seen, np.hypot(*(A - B).T), np.inf)
        return d.reshape(len(a), len(b))

    def distances(self, sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Shortest free-space path lengths, (len(sources), len(targets)), m (inf if none)."""
        src, src_free = self.snap(sources)
        dst, dst_free = self.snap(targets)
        legs = np.vstack([self._visibility(self.nodes, dst), self._visibility(src, dst)])
        dist = self._search(src, legs)
        dist[~src_free, :] = np.inf
        dist[:, ~dst_free] = np.inf
        return dist

    def region_distances(self, sources: np.ndarray, region: shapely.Geometry) -> np.ndarray:
        """Shortest free-space path from each source to the nearest point of ``region``, m.

        ``region`` is a closed set inside free space (any geometry). A shortest path to a
        set bends at reflex vertices of free space and ends at a point of the region's
        outline that is a vertex or the nearest point of an outline edge to the last bend
        (elsewhere sliding the end along the edge shortens the path), so legs from every
        node and source to those candidates, where the straight leg is free, make the
        search exact; legs are tested against free space grown by ``LEG_TOLERANCE``, so a
        rounding error can only shorten the result. Returns (len(sources),), inf where the
        region is empty or out of reach.
        """
        src, src_free = self.snap(sources)
        legs = self._region_legs(np.vstack([self.nodes, src]), region)
        dist = self._search(src, legs[:, None])[:, 0]
        dist[~src_free] = np.inf
        return dist

    def _region_legs(self, points: np.ndarray, region: shapely.Geometry) -> np.ndarray:
        """Shortest free straight leg from each point to the region, (len(points),), inf if none."""
        legs = np.full(len(points), np.inf)
        if region.is_empty or len(points) == 0:
            return legs
        parts = shapely.get_parts(region)
        outline = shapely.get_parts(np.where(shapely.get_dimensions(parts) == 2, shapely.boundary(parts), parts))
        coords, owner = shapely.get_coordinates(outline, return_index=True)
        edge = np.flatnonzero(owner[1:] == owner[:-1])
        a, b = coords[edge], coords[edge + 1]  # outline edges; vertices join as candidates too
        ab = b - a
        ll = np.einsum("ij,ij->i", ab, ab)
        t = np.einsum("pij,ij->pi", points[:, None] - a[None], ab) / np.where(ll > 0, ll, 1.0)
        feet = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]  # (points, edges, 2)
        cand = np.concatenate([feet, np.broadcast_to(coords, (len(points),) + coords.shape)], axis=1)
        P = np.broadcast_to(points[:, None], cand.shape)
        length = np.hypot(*(cand - P).transpose(2, 0, 1))
        lines = shapely.linestrings(np.stack([P, cand], axis=2).reshape(-1, 2, 2))
        free = shapely.covers(self._leg_space, lines).reshape(length.shape) | (length < SLACK)
        legs = np.where(free, length, np.inf).min(axis=1)
        legs[shapely.covers(region, shapely.points(points))] = 0.0
        return legs

    @property
    def _leg_space(self) -> shapely.Geometry:
        if self._grown is None:
            self._grown = self.space.buffer(LEG_TOLERANCE, join_style="mitre")
            shapely.prepare(self._grown)
        return self._grown

    def routes(self, sources: np.ndarray, targets: np.ndarray) -> list[np.ndarray | None]:
        """The shortest free-space path from ``sources[i]`` to ``targets[i]``, for each i.

        Returns polylines (m_i, 2), both ends included (as given, not snapped), bending
        only at reflex vertices of free space; None where there is no such path.
        """
        sources = np.asarray(sources, dtype=float).reshape(-1, 2)
        targets = np.asarray(targets, dtype=float).reshape(-1, 2)
        src, src_free = self.snap(sources)
        dst, dst_free = self.snap(targets)
        k, s = len(self.nodes), len(src)
        direct = np.full((s, s), np.inf)  # each source's own target only
        lines = shapely.linestrings(np.stack([src, dst], axis=1))
        seen = shapely.covers(self.space, lines) | np.all(np.abs(src - dst) < SLACK, axis=1)
        direct[np.arange(s), np.arange(s)] = np.where(seen, np.hypot(*(src - dst).T), np.inf)
        legs = np.vstack([self._visibility(self.nodes, dst), direct])
        dist, pred = dijkstra(self._graph(src, legs), directed=True, indices=np.arange(k, k + s),
                              return_predecessors=True)
        out: list[np.ndarray | None] = []
        for i in range(s):
            end = k + s + i
            if not (src_free[i] and dst_free[i] and np.isfinite(dist[i, end])):
                out.append(None)
                continue
            chain = []
            v = pred[i, end]
            while v != k + i:  # back to the source, through graph nodes only
                chain.append(self.nodes[v])
                v = pred[i, v]
            out.append(np.vstack([sources[i], *chain[::-1], targets[i]]))
        return out

    def _graph(self, src: np.ndarray, legs: np.ndarray):
        """The search graph: nodes, then sources, then targets (reached by ``legs``), CSR."""
        k, s, t = len(self.nodes), len(src), legs.shape[1]
        # Node order: graph nodes, sources, targets; edges only where a path may use them.
        size = k + s + t
        dense = np.full((size, size), np.inf)
        dense[:k, :k] = self._node_graph
        dense[k:k + s, :k] = self._visibility(src, self.nodes)
        dense[:k + s, k + s:] = legs
        rows, cols = np.nonzero(np.isfinite(dense))
        # Zero-length edges would vanish in a sparse matrix: keep them as tiny weights.
        weights = np.maximum(dense[rows, cols], 1e-300)
        return coo_matrix((weights, (rows, cols)), shape=(size, size)).tocsr()

    def _search(self, src: np.ndarray, legs: np.ndarray) -> np.ndarray:
        """Dijkstra from ``src`` over the node graph to targets reached by ``legs``.

        ``legs`` (nodes + sources, t) are the final straight legs' lengths (inf if none),
        rows in the order nodes, then sources. Returns (len(src), t) path lengths.
        """
        k, s = len(self.nodes), len(src)
        dist = dijkstra(self._graph(src, legs), directed=True, indices=np.arange(k, k + s))[:, k + s:]
        return np.where(dist < 1e-200, 0.0, dist)  # sums of the stand-ins are 0
