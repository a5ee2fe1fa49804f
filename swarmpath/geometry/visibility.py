"""Shortest paths that obey rules 1 and 2 alone, on a visibility graph.

Free space is the box of ``world.bounds`` shrunk by ``mav_radius`` minus the obstacles
inflated by it. Inflated corners are arcs; GEOS buffers them with vertices *on* the arc,
so the polygon we search is inside the true inflation and every path length found is a
lower bound of the true one (the error is below ``r (1 - cos(pi / 64))`` per corner).
Shortest paths bend only at reflex vertices of free space, so only those become nodes,
and the segments meeting at a bend are tangent to the corner there (the corner lies
inside the turn), so only tangent segments are tested for visibility (:func:`_candidates`),
and of those not the edges of free space itself: with arcs of short chords about as many
pairs as at radius 0. The search is exact on the polygon all the same; :func:`shortest_paths`
keeps the graph of a scenario's free space for every stage that asks (run's bounds,
verify, the experiments' workers).
For ``mav_radius = 0`` an obstacle touching the bounds shares an edge with the box, and the
difference leaves no zero-width slit along it (docs/formats.md rule 2): GEOS results are regular.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import shapely
import shapely.ops
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from swarmpath.geometry.tolerances import SLACK
from swarmpath.scenario.model import Scenario

#: Segments per quarter circle for inflated corners.
QUAD_SEGS = 16


#: Sine of the angle within which a segment counts as tangent to an obstacle's corner
#: (a larger value only tests more segments).
TANGENT_TOL = 1e-9

#: Pairs of points handled at once when screening segments (bounds the memory).
BLOCK = 1 << 16

#: Free spaces whose graphs :func:`shortest_paths` keeps.
CACHED = 4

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


def _reflex_vertices(space: shapely.Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices of free space whose interior angle exceeds pi (convex obstacle corners),
    (k, 2); their wedges (k, 3): the unit vector across the wedge from the arm to the
    previous vertex to the arm to the next, and the square of the sine of its
    half-angle less :data:`TANGENT_TOL` (for :func:`_tangent`); and the pairs of them
    that follow one another along a ring (s, 2) indices (edges of free space)."""
    out, wedges, sides = [], [], []
    count = 0
    for poly in getattr(space, "geoms", [space]):
        poly = shapely.geometry.polygon.orient(poly, sign=1.0)  # exterior CCW, holes CW
        for ring in [poly.exterior, *poly.interiors]:
            v = np.asarray(ring.coords)[:-1]
            if len(v) < 3:
                continue
            prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
            e1, e2 = v - prev, nxt - v
            turn = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
            reflex = turn < 0  # a right turn with free space on the left
            out.append(v[reflex])
            index = count + np.cumsum(reflex) - 1
            both = np.flatnonzero(reflex & np.roll(reflex, -1))
            sides.append(np.column_stack([index[both], index[(both + 1) % len(v)]]))
            count += int(reflex.sum())
            # Arms: unit vectors to both neighbours; their difference crosses the wedge,
            # half its length is the sine of the half-angle (well-conditioned near pi).
            across = (e2 / np.hypot(*e2.T)[:, None] + e1 / np.hypot(*e1.T)[:, None])[reflex]
            size = np.hypot(*across.T)
            wedges.append(np.column_stack([across / size[:, None], np.maximum(size / 2 - TANGENT_TOL, 0.0) ** 2]))
    if not out:
        return np.zeros((0, 2)), np.zeros((0, 3)), np.zeros((0, 2), dtype=int)
    return np.concatenate(out), np.concatenate(wedges), np.concatenate(sides)


def _tangent(wedges: np.ndarray, dx: np.ndarray, dy: np.ndarray, dd: np.ndarray) -> np.ndarray:
    """Whether the line through a node along (dx, dy), dd = dx^2 + dy^2, misses the inside
    of the node's wedge (3 last, broadcast against dx): the angle between the line and the
    wedge's bisector is at least the half-angle, |(across . d)| / |d| >= sine."""
    along = wedges[..., 0] * dx + wedges[..., 1] * dy
    return along * along >= wedges[..., 2] * dd


def _candidates(a: np.ndarray, b: np.ndarray, a_wedges: np.ndarray | None, b_wedges: np.ndarray | None,
                *, upper: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) whose segment a_i -> b_j a shortest path may use (only j > i with ``upper``).

    Where a_i (b_j) is a node (its wedge given) the segment must be tangent there: at a
    bend of a shortest path the obstacle's corner lies inside the turn (else cutting the
    corner would be shorter), and the corner's wedge is convex, so the line of each of
    the two segments meeting there misses the wedge's inside. Segments shorter than the
    slack stay (they have no direction and are seen anyway). Rows go in blocks, so
    memory stays near :data:`BLOCK` pairs whatever the sizes.
    """
    if a_wedges is None and b_wedges is not None:
        j, i = _candidates(b, a, b_wedges, None)
        return i, j
    if a_wedges is None:
        i, j = np.indices((len(a), len(b))).reshape(2, -1)
        return (i[j > i], j[j > i]) if upper else (i, j)
    rows = max(1, BLOCK // max(len(b), 1))
    found = []
    for lo in range(0, len(a), rows):
        first = lo + 1 if upper else 0  # columns a block's rows may pair with
        dx, dy = b[first:, 0] - a[lo:lo + rows, 0, None], b[first:, 1] - a[lo:lo + rows, 1, None]
        dd = dx * dx + dy * dy
        short = dd < 2 * SLACK**2
        i, j = np.nonzero(_tangent(a_wedges[lo:lo + rows, None], dx, dy, dd) | short)
        if upper:
            i, j = i[j >= i], j[j >= i]
        if b_wedges is not None:
            keep = _tangent(b_wedges[first + j], dx[i, j], dy[i, j], dd[i, j]) | short[i, j]
            i, j = i[keep], j[keep]
        found.append((i + lo, j + first))
    if not found:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    return tuple(np.concatenate(x) for x in zip(*found))


class ShortestPaths:
    """Visibility-graph shortest paths in the free space of a scenario.

    Only segments tangent to the obstacles at their nodes are tested for visibility
    (:func:`_candidates`): every shortest path is made of them, and on arcs of 16 chords a
    quarter circle they are a few pairs of nodes in a thousand.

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
        self.nodes, self._wedges, sides = _reflex_vertices(self.space)
        self.nodes.setflags(write=False)  # shared (shortest_paths)
        self._edges = self._node_edges(sides)
        self._grown = None

    def _node_edges(self, sides: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Visible node-to-node segments, both ways: (rows, cols, lengths). Edges of free
        space between two nodes (``sides``; most of an arc's chords) are in it, untested."""
        k = len(self.nodes)
        i, j = _candidates(self.nodes, self.nodes, self._wedges, self._wedges, upper=True)
        A, B = self.nodes[i], self.nodes[j]
        seen = np.isin(i * k + j, sides.min(axis=1) * k + sides.max(axis=1))
        seen[~seen] = self._seen(A[~seen], B[~seen])
        i, j, d = i[seen], j[seen], np.hypot(*(A[seen] - B[seen]).T)
        return np.concatenate([i, j]), np.concatenate([j, i]), np.concatenate([d, d])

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

    def _seen(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Whether each straight segment A_k -> B_k stays in free space (or is shorter than the slack)."""
        if len(A) == 0:
            return np.zeros(0, dtype=bool)
        return shapely.covers(self.space, shapely.linestrings(np.stack([A, B], axis=1))) | \
            np.all(np.abs(A - B) < SLACK, axis=1)

    def _visibility(self, a: np.ndarray, b: np.ndarray, a_wedges: np.ndarray | None = None,
                    b_wedges: np.ndarray | None = None) -> np.ndarray:
        """Length of the straight segment a_i -> b_j where a shortest path may use it
        (tangent at the ends with ``wedges``, the nodes') and it stays in free space, else inf."""
        out = np.full((len(a), len(b)), np.inf)
        i, j = _candidates(a, b, a_wedges, b_wedges)
        seen = self._seen(a[i], b[j])
        i, j = i[seen], j[seen]
        out[i, j] = np.hypot(*(a[i] - b[j]).T)
        return out

    def distances(self, sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Shortest free-space path lengths, (len(sources), len(targets)), m (inf if none)."""
        src, src_free = self.snap(sources)
        dst, dst_free = self.snap(targets)
        legs = np.vstack([self._visibility(self.nodes, dst, self._wedges), self._visibility(src, dst)])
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
        legs = self._region_legs(np.vstack([self.nodes, src]), region, self._wedges)
        dist = self._search(src, legs[:, None])[:, 0]
        dist[~src_free] = np.inf
        return dist

    def _region_legs(self, points: np.ndarray, region: shapely.Geometry, wedges: np.ndarray) -> np.ndarray:
        """Shortest free straight leg from each point to the region, (len(points),), inf if none;
        the first len(wedges) points are nodes, whose legs must be tangent there (:func:`_candidates`)."""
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
        d = cand - points[:, None]
        length = np.hypot(d[..., 0], d[..., 1])
        short = length < SLACK
        keep = ~short
        k = len(wedges)
        keep[:k] &= _tangent(wedges[:, None], d[:k, :, 0], d[:k, :, 1], length[:k] ** 2)
        i, j = np.nonzero(keep)
        free = short
        free[i, j] = shapely.covers(self._leg_space, shapely.linestrings(np.stack([points[i], cand[i, j]], axis=1)))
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
        seen = self._seen(src, dst)
        direct[np.arange(s), np.arange(s)] = np.where(seen, np.hypot(*(src - dst).T), np.inf)
        legs = np.vstack([self._visibility(self.nodes, dst, self._wedges), direct])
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
        first = self._visibility(src, self.nodes, None, self._wedges)
        r1, c1 = np.nonzero(np.isfinite(first))
        r2, c2 = np.nonzero(np.isfinite(legs))
        rows = np.concatenate([self._edges[0], k + r1, r2])
        cols = np.concatenate([self._edges[1], c1, k + s + c2])
        # Zero-length edges would vanish in a sparse matrix: keep them as tiny weights.
        weights = np.maximum(np.concatenate([self._edges[2], first[r1, c1], legs[r2, c2]]), 1e-300)
        return coo_matrix((weights, (rows, cols)), shape=(size, size)).tocsr()

    def _search(self, src: np.ndarray, legs: np.ndarray) -> np.ndarray:
        """Dijkstra from ``src`` over the node graph to targets reached by ``legs``.

        ``legs`` (nodes + sources, t) are the final straight legs' lengths (inf if none),
        rows in the order nodes, then sources. Returns (len(src), t) path lengths.
        """
        k, s = len(self.nodes), len(src)
        dist = dijkstra(self._graph(src, legs), directed=True, indices=np.arange(k, k + s))[:, k + s:]
        return np.where(dist < 1e-200, 0.0, dist)  # sums of the stand-ins are 0


_built: OrderedDict[tuple, ShortestPaths] = OrderedDict()


def shortest_paths(scenario: Scenario) -> ShortestPaths:
    """:class:`ShortestPaths` in the free space of ``scenario``, built once per map and radius.

    Free space depends on the bounds, the obstacles and ``mav_radius`` alone, so scenarios
    that share them (the same file read twice, another team or goal) share one graph; the
    last :data:`CACHED` are kept. The object is not changed by its queries.
    """
    w = scenario.world
    key = (tuple(w.bounds), scenario.team.mav_radius, QUAD_SEGS, tuple((o.shape, o.tobytes()) for o in w.obstacles))
    if key in _built:
        _built.move_to_end(key)
    else:
        _built[key] = ShortestPaths(scenario)
        while len(_built) > CACHED:
            _built.popitem(last=False)
    return _built[key]
