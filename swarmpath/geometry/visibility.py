"""Shortest paths that obey rules 1 and 2 alone, on a visibility graph.

Free space is the box of ``world.bounds`` shrunk by ``mav_radius`` minus the obstacles
inflated by it. Inflated corners are arcs; GEOS buffers them with vertices *on* the arc,
so the polygon we search is inside the true inflation and every path length found is a
lower bound of the true one (the error is below ``r (1 - cos(pi / 64))`` per corner).
Shortest paths bend only at reflex vertices of free space, so only those become nodes.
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


def free_space(scenario: Scenario) -> shapely.Geometry:
    """The closed set where a MAV centre may be under rules 1 and 2 (a polygon)."""
    r = scenario.team.mav_radius
    xmin, ymin, xmax, ymax = scenario.world.bounds
    box = shapely.box(xmin + r, ymin + r, xmax - r, ymax - r)
    if not scenario.world.obstacles:
        return box
    union = shapely.union_all([shapely.Polygon(p) for p in scenario.world.obstacles])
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

    def __init__(self, scenario: Scenario):
        self.space = free_space(scenario)
        shapely.prepare(self.space)
        self.nodes = _reflex_vertices(self.space)
        self._node_graph = self._visibility(self.nodes, self.nodes)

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
        k, s, t = len(self.nodes), len(src), len(dst)
        # Node order: graph nodes, sources, targets; edges only where a path may use them.
        size = k + s + t
        dense = np.full((size, size), np.inf)
        dense[:k, :k] = self._node_graph
        dense[k:k + s, :k] = self._visibility(src, self.nodes)
        dense[:k, k + s:] = self._visibility(self.nodes, dst)
        dense[k:k + s, k + s:] = self._visibility(src, dst)
        rows, cols = np.nonzero(np.isfinite(dense))
        # Zero-length edges would vanish in a sparse matrix: keep them as tiny weights.
        weights = np.maximum(dense[rows, cols], 1e-300)
        graph = coo_matrix((weights, (rows, cols)), shape=(size, size)).tocsr()
        dist = dijkstra(graph, directed=True, indices=np.arange(k, k + s))[:, k + s:]
        dist[~src_free, :] = np.inf
        dist[:, ~dst_free] = np.inf
        return dist
