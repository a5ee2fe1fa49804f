"""Independent reference implementation (test oracle) of the swarmpath contract.

Written from ``shared/docs/formats.md`` alone, without reading or importing anything
from the ``swarmpath`` package, so that the two can be checked against each
other.  Clarity is preferred over speed: feasibility is checked by brute-force
dense sampling of every synchronized segment, the lower bound by an all-vertex
visibility graph, and the coverage value by an exact cell decomposition.

Entry points (all take the *raw* scenario dict as parsed from YAML/JSON):

    sample_path(W, per_segment) -> (P, seg, s)
    config_violations(scn, q) -> set[str]
    localization_edges(scn, q) -> (n, n) bool
    path_violations(scn, W, per_segment=2000, refine=True) -> set[str]
    path_violation_witnesses(scn, W, per_segment=2000, refine=True) -> dict
    samples_violations(scn, positions) -> set[str]
    length(W) -> float
    lower_bound(scn, W, reflex_only=False) -> float
    coverage(scn, q_end) -> float
    coverage_value(scn, q_end) -> float
    verify(scn, W, per_segment=2000, refine=True) -> dict

Rule names are exactly ``'bounds'``, ``'obstacles'``, ``'separation'`` and
``'localization'``.  Numerical slack is ``TOL = 1e-6`` m, always applied in the
lenient direction (a value within TOL of its limit is accepted).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path
from shapely.geometry import LineString, Point, Polygon, box
from shapely.geometry.polygon import orient
from shapely.ops import nearest_points

TOL = 1e-6
RULES = ("bounds", "obstacles", "separation", "localization")

# Tolerance used only to rescue visibility edges that shapely's exact `covers`
# rejects because a vertex of F was itself computed (e.g. where a buffered
# obstacle crosses the shrunk bounds) and so is not exactly on the lines it
# should lie on.  Far below TOL.
_VIS_TOL = 1e-9


# --------------------------------------------------------------------------
# Scenario with docs/formats.md defaults applied
# --------------------------------------------------------------------------


@dataclass
class _Scenario:
    bounds: tuple  # xmin, ymin, xmax, ymax
    obstacles: list  # list[Polygon]
    obstacle_union: object  # Polygon / MultiPolygon, or None when no obstacles
    goal_union: object  # Polygon / MultiPolygon
    start: np.ndarray  # (n, 2)
    mav_radius: float
    min_separation: float
    max_range: float
    localization: str
    min_neighbors: int
    line_of_sight: bool
    footprint: tuple  # w, h

    # derived from obstacle_union (None when there are no obstacles)
    union_boundary: object  # boundary of the union, for the depth of points inside it
    eroded_union: object  # union shrunk by TOL (points of depth >= TOL); None if empty
    tree: object  # STRtree of the obstacle polygons
    # for mav_radius = 0 the outside of the bounds joins the union (docs/formats.md rule 2: no slit)
    solid_union: object = None
    solid_boundary: object = None

    @property
    def n(self) -> int:
        return len(self.start)


def _polygon(coords) -> Polygon:
    return Polygon([(float(x), float(y)) for x, y in coords])


def parse_scenario(scn: dict) -> _Scenario:
    """Apply the docs/formats.md defaults to a raw scenario dict."""
    if isinstance(scn, _Scenario):
        return scn
    world = scn["world"]
    team = scn["team"]
    cons = scn["constraints"]
    camera = scn.get("camera") or {}
    bounds = tuple(float(v) for v in world["bounds"])
    obstacles = [_polygon(o) for o in (world.get("obstacles") or [])]
    union = shapely.union_all(obstacles) if obstacles else None
    if union is not None:
        shapely.prepare(union)
    goals = shapely.union_all([_polygon(g) for g in world["goal_areas"]])
    shapely.prepare(goals)
    fp = camera.get("footprint")
    fp = (1.0, 1.0) if fp is None else (float(fp[0]), float(fp[1]))
    mr = team.get("mav_radius")
    mn = cons.get("min_neighbors")
    los = cons.get("line_of_sight")
    boundary = eroded = tree = None
    if union is not None:
        boundary = union.boundary
        shapely.prepare(boundary)
        eroded = union.buffer(-TOL)
        if eroded.is_empty:
            eroded = None
        else:
            shapely.prepare(eroded)
        tree = shapely.STRtree(obstacles)
    solid = solid_boundary = None
    if union is not None:
        xmin, ymin, xmax, ymax = bounds
        outside = shapely.box(xmin - 1, ymin - 1, xmax + 1, ymax + 1).difference(shapely.box(*bounds))
        solid = shapely.union(union, outside)
        solid_boundary = solid.boundary
        shapely.prepare(solid)
        shapely.prepare(solid_boundary)
    return _Scenario(
        bounds=bounds,
        obstacles=obstacles,
        obstacle_union=union,
        goal_union=goals,
        start=np.asarray(team["start"], dtype=float).reshape(-1, 2),
        mav_radius=0.0 if mr is None else float(mr),
        min_separation=float(cons["min_separation"]),
        max_range=float(cons["max_range"]),
        localization=cons.get("localization") or "connected",
        min_neighbors=1 if mn is None else int(mn),
        line_of_sight=False if los is None else bool(los),
        footprint=fp,
        union_boundary=boundary,
        eroded_union=eroded,
        tree=tree,
        solid_union=solid,
        solid_boundary=solid_boundary,
    )


# --------------------------------------------------------------------------
# Sampling
# --------------------------------------------------------------------------


def sample_path(W, per_segment: int):
    """Dense sampling of the synchronized straight segments.

    Returns ``P`` (m, n, 2), ``seg`` (m,) segment index and ``s`` (m,) progress,
    with ``per_segment + 1`` evenly spaced ``s`` in [0, 1] per segment (so the
    shared configuration between two segments appears twice).  A path with a
    single configuration yields that one configuration with seg 0, s 0.
    """
    W = np.asarray(W, dtype=float)
    r, n, _ = W.shape
    if r == 1:
        return W.copy(), np.zeros(1, dtype=int), np.zeros(1)
    s = np.linspace(0.0, 1.0, int(per_segment) + 1)
    a = W[:-1, None, :, :]  # (r-1, 1, n, 2)
    b = W[1:, None, :, :]
    ss = s[None, :, None, None]
    P = (1.0 - ss) * a + ss * b  # (r-1, S, n, 2)
    P = P.reshape(-1, n, 2)
    seg = np.repeat(np.arange(r - 1), len(s))
    s_all = np.tile(s, r - 1)
    return P, seg, s_all


def _positions(W, seg, s):
    W = np.asarray(W, dtype=float)
    if len(W) == 1:
        return np.repeat(W[:1], len(seg), axis=0)
    ss = np.asarray(s, dtype=float)[:, None, None]
    return (1.0 - ss) * W[seg] + ss * W[seg + 1]


# --------------------------------------------------------------------------
# Rules at configurations (batched over many configurations at once)
# --------------------------------------------------------------------------


def _flags(sc: _Scenario, P: np.ndarray) -> dict:
    """For a batch of configurations P (m, n, 2): rule -> bool array (m,), True = violated."""
    P = np.asarray(P, dtype=float)
    m, n, _ = P.shape
    r = sc.mav_radius
    xmin, ymin, xmax, ymax = sc.bounds
    x, y = P[..., 0], P[..., 1]

    # 1. bounds, shrunk by mav_radius
    out_b = (
        (x < xmin + r - TOL) | (x > xmax - r + TOL) | (y < ymin + r - TOL) | (y > ymax - r + TOL)
    )
    bounds = out_b.any(axis=1)

    # 2. obstacles
    obst = np.zeros(m, dtype=bool)
    if sc.obstacle_union is not None:
        flat = P.reshape(-1, 2)
        bad = np.zeros(len(flat), dtype=bool)
        if r == 0.0:
            # inside the (open) union, the outside of the bounds included, at depth > TOL
            inside = shapely.contains_xy(sc.solid_union, flat[:, 0], flat[:, 1])
            idx = np.nonzero(inside)[0]
            if len(idx):
                depth = shapely.distance(sc.solid_boundary, shapely.points(flat[idx]))
                bad[idx] = depth > TOL
        else:
            # centre closer than r - TOL to the union (distance 0 inside it)
            pts = shapely.points(flat)
            hit = sc.tree.query(pts, predicate="dwithin", distance=r)
            idx = np.unique(hit[0])
            if len(idx):
                d = shapely.distance(sc.obstacle_union, pts[idx])
                bad[idx] = d < r - TOL
        obst = bad.reshape(m, n).any(axis=1)

    # pairwise distances
    iu, ju = np.triu_indices(n, k=1)
    diff = P[:, :, None, :] - P[:, None, :, :]
    dist = np.sqrt((diff**2).sum(axis=-1))  # (m, n, n)

    # 3. separation
    sep = (dist[:, iu, ju] < sc.min_separation - TOL).any(axis=1)

    # 4. localization
    A = _edges(sc, P, dist)
    if sc.localization == "all":
        loc = ~A[:, iu, ju].all(axis=1)
    elif sc.localization == "nearest":
        loc = (A.sum(axis=2) < sc.min_neighbors).any(axis=1)
    elif sc.localization == "connected":
        loc = ~_reaches_all(A)
    else:
        raise ValueError(f"constraints.localization: unknown value {sc.localization!r}")

    return {"bounds": bounds, "obstacles": obst, "separation": sep, "localization": loc}


def _reaches_all(A: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """For range graphs A (m, n, n), bool symmetric: whether MAV 0 reaches every MAV.

    Reachability by squaring (A + I) until it spans paths of n - 1 edges, a batch of
    graphs at a time; exact, the entries are 0/1 and their sums at most n.
    """
    m, n, _ = A.shape
    steps = max(1, math.ceil(math.log2(max(n - 1, 1))))
    out = np.empty(m, dtype=bool)
    for lo in range(0, m, chunk):
        R = (A[lo:lo + chunk] | np.eye(n, dtype=bool)).astype(np.float32)
        for _ in range(steps):
            R = (R @ R > 0).astype(np.float32)
        out[lo:lo + chunk] = (R[:, 0, :] > 0).all(axis=1)
    return out


def _edges(sc: _Scenario, P: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Localization edges (m, n, n) of configurations P (m, n, 2) with pair distances dist."""
    n = P.shape[1]
    A = dist <= sc.max_range + TOL
    A[:, np.arange(n), np.arange(n)] = False
    if sc.line_of_sight and sc.obstacle_union is not None and sc.eroded_union is not None:
        kk, ii, jj = np.nonzero(np.triu(A, k=1))
        if len(kk):
            segs = np.stack([P[kk, ii], P[kk, jj]], axis=1)  # (e, 2, 2)
            lines = shapely.linestrings(segs)
            blocked = shapely.intersects(sc.eroded_union, lines)
            A[kk[blocked], ii[blocked], jj[blocked]] = False
            A[kk[blocked], jj[blocked], ii[blocked]] = False
    return A


def localization_edges(scn, q) -> np.ndarray:
    """The localization graph (n, n) bool of MAVs at rest at q (n, 2), any n: in range and,
    with line of sight, in sight (True off the diagonal where the pair is an edge)."""
    sc = parse_scenario(scn)
    P = np.asarray(q, dtype=float).reshape(1, -1, 2)
    dist = np.sqrt(((P[:, :, None, :] - P[:, None, :, :]) ** 2).sum(axis=-1))
    return _edges(sc, P, dist)[0]


def config_violations(scn, q) -> set:
    """Set of rule names violated at the single configuration q (n, 2)."""
    sc = parse_scenario(scn)
    q = np.asarray(q, dtype=float).reshape(1, -1, 2)
    f = _flags(sc, q)
    return {rule for rule in RULES if f[rule][0]}


# --------------------------------------------------------------------------
# Rules along a path
# --------------------------------------------------------------------------


def _pair_quadratic(a0, a1, b0, b1):
    """|p_i(s) - p_j(s)|^2 = A s^2 + B s + C for the pair (i, j) along one segment."""
    D0 = a0 - b0
    V = (a1 - b1) - D0
    return float(V @ V), float(2.0 * D0 @ V), float(D0 @ D0)


def _roots_in_01(A, B, C):
    """Real roots of A s^2 + B s + C = 0 in (0, 1)."""
    roots = []
    if A > 0.0:
        disc = B * B - 4.0 * A * C
        if disc >= 0.0:
            sq = math.sqrt(disc)
            roots = [(-B - sq) / (2.0 * A), (-B + sq) / (2.0 * A)]
    elif B != 0.0:
        roots = [-C / B]
    return [t for t in roots if 0.0 < t < 1.0]


def _critical_samples(sc: _Scenario, W: np.ndarray, ds: float):
    """Extra (segment, s) samples where a uniform grid could miss a violation.

    Each is only a *candidate*: the rule check at that configuration decides.

    - separation: the closest approach of every pair whose closed-form minimum
      is below the limit;
    - localization (distance part): between two consecutive instants where some
      pair crosses max_range + TOL the range graph is constant, so the midpoint
      of every such interval shorter than 2 grid steps is added;
    - obstacles: per MAV and segment, the exact point of the straight segment
      nearest to the union (mav_radius > 0) or the middle of its deepest
      crossing of the union eroded by TOL (mav_radius = 0).
    Bounds are linear in s (extremes at the sampled end points) and line of
    sight is allowed to be sampled, so neither needs extra samples.
    """
    r_, n, _ = W.shape
    extra = []
    smin2 = (sc.min_separation - TOL) ** 2
    rmax2 = (sc.max_range + TOL) ** 2
    for k in range(r_ - 1):
        events = [0.0, 1.0]
        for i in range(n):
            for j in range(i + 1, n):
                A, B, C = _pair_quadratic(W[k, i], W[k + 1, i], W[k, j], W[k + 1, j])
                if A > 0.0:
                    t = min(1.0, max(0.0, -B / (2.0 * A)))
                    if A * t * t + B * t + C < smin2:
                        extra.append((k, t))
                events.extend(_roots_in_01(A, B, C - rmax2))
        events = np.unique(events)
        gaps = np.diff(events)
        for lo, g in zip(events[:-1], gaps):
            if 0.0 < g <= 2.0 * ds:
                extra.append((k, lo + 0.5 * g))

        if sc.obstacle_union is None:
            continue
        for i in range(n):
            a, b = W[k, i], W[k + 1, i]
            if np.array_equal(a, b):
                continue  # stationary: its end points are already sampled
            line = LineString([a, b])
            if sc.mav_radius > 0.0:
                if line.distance(sc.obstacle_union) < sc.mav_radius - TOL:
                    p_line, _ = nearest_points(line, sc.obstacle_union)
                    extra.append((k, line.project(p_line, normalized=True)))
            elif sc.eroded_union is not None and line.intersects(sc.eroded_union):
                inter = line.intersection(sc.eroded_union)
                parts = getattr(inter, "geoms", [inter])
                for part in parts:
                    if part.is_empty:
                        continue
                    if part.geom_type == "LineString":
                        mid = part.interpolate(0.5, normalized=True)
                    else:
                        mid = part.representative_point()
                    extra.append((k, line.project(mid, normalized=True)))
    return extra


def _path_samples(sc: _Scenario, W: np.ndarray, per_segment: int, refine: bool):
    W = np.asarray(W, dtype=float)
    # line of sight is sampled: make sure no MAV moves more than 0.05 m between samples
    if len(W) > 1:
        max_move = float(np.linalg.norm(np.diff(W, axis=0), axis=-1).max())
        per_segment = max(int(per_segment), int(math.ceil(max_move / 0.05)))
    _, seg, s = sample_path(W, per_segment)
    if refine and len(W) > 1:
        extra = _critical_samples(sc, W, 1.0 / per_segment)
        if extra:
            seg = np.concatenate([seg, np.array([e[0] for e in extra], dtype=int)])
            s = np.concatenate([s, np.array([e[1] for e in extra], dtype=float)])
    return seg, s


def samples_violations(scn, positions) -> set:
    """Union of config_violations over given configurations (m, n, 2), e.g. a plan's ``samples``."""
    sc = parse_scenario(scn)
    positions = np.asarray(positions, dtype=float)
    n = positions.shape[1]
    chunk = max(1, 2_000_000 // max(1, n * n))
    found = set()
    for lo in range(0, len(positions), chunk):
        f = _flags(sc, positions[lo : lo + chunk])
        found |= {rule for rule in RULES if f[rule].any()}
    return found


def path_violation_witnesses(scn, W, per_segment: int = 2000, refine: bool = True) -> dict:
    """rule -> (segment, s) of its first violating sample, for every violated rule."""
    sc = parse_scenario(scn)
    W = np.asarray(W, dtype=float)
    seg, s = _path_samples(sc, W, per_segment, refine)
    order = np.lexsort((s, seg))
    seg, s = seg[order], s[order]
    n = W.shape[1]
    chunk = max(1, 2_000_000 // max(1, n * n))
    found = {}
    for lo in range(0, len(seg), chunk):
        P = _positions(W, seg[lo : lo + chunk], s[lo : lo + chunk])
        f = _flags(sc, P)
        for rule in RULES:
            if rule not in found and f[rule].any():
                k = lo + int(np.argmax(f[rule]))
                found[rule] = (int(seg[k]), float(s[k]))
    return found


def path_violations(scn, W, per_segment: int = 2000, refine: bool = True) -> set:
    """Union of config_violations over the dense sampling of the path.

    With ``refine`` (default) the uniform grid is complemented by the candidate
    instants of ``_critical_samples``; ``refine=False`` is the plain grid.
    """
    return set(path_violation_witnesses(scn, W, per_segment, refine))


# --------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------


def length(W) -> float:
    """Sum over MAVs and segments of the segment lengths."""
    W = np.asarray(W, dtype=float)
    if len(W) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(W, axis=0), axis=-1).sum())


def free_space(scn):
    """F = bounds shrunk by mav_radius minus the obstacles inflated by mav_radius."""
    sc = parse_scenario(scn)
    r = sc.mav_radius
    xmin, ymin, xmax, ymax = sc.bounds
    F = box(xmin + r, ymin + r, xmax - r, ymax - r)
    if sc.obstacle_union is not None:
        obst = sc.obstacle_union if r == 0.0 else sc.obstacle_union.buffer(r, quad_segs=64)
        F = F.difference(obst)
    return F


def _ring_vertices(F, reflex_only: bool) -> np.ndarray:
    polys = list(getattr(F, "geoms", [F]))
    pts = []
    for p in polys:
        if p.is_empty or p.geom_type != "Polygon":
            continue
        p = orient(p, sign=1.0)  # exterior CCW, holes CW: interior always on the left
        for ring in [p.exterior, *p.interiors]:
            c = np.asarray(ring.coords)[:-1]
            if not reflex_only:
                pts.append(c)
                continue
            prev = np.roll(c, 1, axis=0)
            nxt = np.roll(c, -1, axis=0)
            e1, e2 = c - prev, nxt - c
            cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
            pts.append(c[cross < 0.0])  # right turn = reflex vertex of F
    return np.vstack(pts) if pts else np.zeros((0, 2))


def _snap(F, p):
    """p itself if F covers it, else its nearest point of F if within TOL, else None."""
    pt = Point(p)
    if F.covers(pt):
        return np.asarray(p, dtype=float)
    if F.distance(pt) <= TOL:
        q, _ = nearest_points(F, pt)
        return np.array([q.x, q.y])
    return None


def shortest_path_matrix(scn, starts, ends, reflex_only: bool = False) -> np.ndarray:
    """C[i, j] = length of the shortest path obeying rules 1 and 2 from starts[i] to ends[j].

    Visibility graph over the vertices of F's rings (all of them, or only the
    reflex ones with ``reflex_only``) plus the snapped start and end points; an
    edge wherever F covers the straight segment.  Unreachable or off-F points
    give inf.
    """
    F = free_space(scn)
    shapely.prepare(F)
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    ends = np.asarray(ends, dtype=float).reshape(-1, 2)
    terminals = [_snap(F, p) for p in np.vstack([starts, ends])]
    ok = np.array([t is not None for t in terminals])
    term_xy = np.array([t if t is not None else (np.nan, np.nan) for t in terminals])

    verts = _ring_vertices(F, reflex_only)
    pts = np.vstack([verts, term_xy[ok]])
    nodes, inverse = np.unique(pts, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    term_node = np.full(len(terminals), -1)
    term_node[ok] = inverse[len(verts) :]

    N = len(nodes)
    iu, ju = np.triu_indices(N, k=1)
    lines = shapely.linestrings(np.stack([nodes[iu], nodes[ju]], axis=1))
    vis = shapely.covers(F, lines)
    if not vis.all():
        F_tol = F.buffer(_VIS_TOL)
        shapely.prepare(F_tol)
        rest = np.nonzero(~vis)[0]
        vis[rest] = shapely.covers(F_tol, lines[rest])
    w = np.linalg.norm(nodes[iu[vis]] - nodes[ju[vis]], axis=1)
    G = csr_matrix((w, (iu[vis], ju[vis])), shape=(N, N))

    ns = len(starts)
    C = np.full((ns, len(ends)), np.inf)
    src = [term_node[i] for i in range(ns) if term_node[i] >= 0]
    if src:
        D = shortest_path(G, method="D", directed=False, indices=src)
        row = 0
        for i in range(ns):
            if term_node[i] < 0:
                continue
            for j in range(len(ends)):
                tj = term_node[ns + j]
                if tj >= 0:
                    C[i, j] = D[row, tj]
            row += 1
    return C


def _min_assignment(C: np.ndarray) -> float:
    n = C.shape[0]
    if n <= 8:
        perms = np.array(list(itertools.permutations(range(n))), dtype=int)
        with np.errstate(invalid="ignore"):
            totals = C[np.arange(n)[None, :], perms].sum(axis=1)
        return float(totals.min())
    finite = np.isfinite(C)
    big = (C[finite].sum() + 1.0) * (n + 1) if finite.any() else 1.0
    Cf = np.where(finite, C, big)
    ri, ci = linear_sum_assignment(Cf)
    total = C[ri, ci].sum()
    return float(total)


def lower_bound(scn, W, reflex_only: bool = False) -> float:
    """min over assignments sigma of sum_i SP(start_i, W[-1, sigma(i)]).

    start_i is ``team.start`` (which W[0] must equal).  inf if some final
    position is off the free space by more than TOL or unreachable.
    """
    sc = parse_scenario(scn)
    W = np.asarray(W, dtype=float)
    C = shortest_path_matrix(sc, sc.start, W[-1], reflex_only=reflex_only)
    return _min_assignment(C)


def _footprints(sc: _Scenario, q) -> np.ndarray:
    """(n, 4) rectangles x0, y0, x1, y1 centred on each MAV."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    w, h = sc.footprint
    return np.column_stack([q[:, 0] - w / 2, q[:, 1] - h / 2, q[:, 0] + w / 2, q[:, 1] + h / 2])


def coverage(scn, q_end) -> float:
    """area(goal union ∩ footprint union) / area(goal union)."""
    sc = parse_scenario(scn)
    rects = _footprints(sc, q_end)
    fp_union = shapely.union_all(shapely.box(rects[:, 0], rects[:, 1], rects[:, 2], rects[:, 3]))
    G = sc.goal_union
    return float(G.intersection(fp_union).area / G.area)


def coverage_levels(scn, q_end) -> np.ndarray:
    """a[k-1] = area of the goal union covered by exactly k footprints, k = 1..n.

    Exact cell decomposition: the sorted unique x and y coordinates of all
    footprint edges split the plane into cells in each of which the count is
    constant; each cell is clipped to the goal union with shapely.
    """
    sc = parse_scenario(scn)
    rects = _footprints(sc, q_end)
    n = len(rects)
    xs = np.unique(np.concatenate([rects[:, 0], rects[:, 2]]))
    ys = np.unique(np.concatenate([rects[:, 1], rects[:, 3]]))
    levels = np.zeros(n)
    if len(xs) < 2 or len(ys) < 2:
        return levels
    xc = 0.5 * (xs[:-1] + xs[1:])
    yc = 0.5 * (ys[:-1] + ys[1:])
    X, Y = np.meshgrid(xc, yc, indexing="ij")  # (nx-1, ny-1)
    inside = (
        (rects[None, None, :, 0] <= X[..., None])
        & (X[..., None] <= rects[None, None, :, 2])
        & (rects[None, None, :, 1] <= Y[..., None])
        & (Y[..., None] <= rects[None, None, :, 3])
    )
    count = inside.sum(axis=-1)
    ii, jj = np.nonzero(count > 0)
    if len(ii) == 0:
        return levels
    cells = shapely.box(xs[ii], ys[jj], xs[ii + 1], ys[jj + 1])
    areas = shapely.area(shapely.intersection(cells, sc.goal_union))
    np.add.at(levels, count[ii, jj] - 1, areas)
    return levels


def coverage_value(scn, q_end) -> float:
    """Integral over the goal union of log2(1 + c(x)), c = number of footprints covering x."""
    levels = coverage_levels(scn, q_end)
    k = np.arange(1, len(levels) + 1)
    return float((levels * np.log2(1.0 + k)).sum())


def verify(scn, W, per_segment: int = 2000, refine: bool = True) -> dict:
    sc = parse_scenario(scn)
    W = np.asarray(W, dtype=float)
    rules = sorted(path_violations(sc, W, per_segment, refine))
    return {
        "feasible": not rules,
        "rules": rules,
        "length": length(W),
        "lower_bound": lower_bound(sc, W),
        "coverage": coverage(sc, W[-1]),
        "coverage_value": coverage_value(sc, W[-1]),
    }
