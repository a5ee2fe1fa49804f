"""Plan metrics exactly as docs/formats.md defines them: length, lower bounds, margins, coverage.

Metrics are measurements, not verdicts: the feasibility checker alone decides rules 1 to 4;
the margins here say by how much a plan keeps them (>= 0, up to the slack, when feasible).
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import lerp, min_sq_distance, pair_distances, pair_indices, pair_offsets
from swarmpath.geometry.tolerances import SLACK
from swarmpath.geometry.visibility import ShortestPaths, obstacle_union, shortest_paths
from swarmpath.scenario.model import Scenario

#: Relative tolerance on the coverage value for a plan's end to count as ideal.
IDEAL_RTOL = 1e-9


def length(W: np.ndarray) -> float:
    """Total length flown by the team along a joint path (r, n, 2), m."""
    W = np.asarray(W, dtype=float)
    return float(np.linalg.norm(np.diff(W, axis=0), axis=-1).sum())


def lower_bound(scenario: Scenario, W: np.ndarray, *, paths: ShortestPaths | None = None) -> float:
    """Least total of free-space shortest paths from the starts to the plan's final positions.

    Minimised over assignments of MAVs to the final positions (MAVs are interchangeable),
    with ``scipy.optimize.linear_sum_assignment``; ``paths`` (default: the scenario's,
    :func:`~swarmpath.geometry.visibility.shortest_paths`) holds the visibility graph. Returns inf if some final position is unreachable (outside free
    space, or cut off from the starts).
    """
    paths = paths or shortest_paths(scenario)
    cost = paths.distances(scenario.team.start, np.asarray(W, dtype=float)[-1])
    # linear_sum_assignment refuses inf; a big finite stand-in keeps the assignment.
    rows, cols = linear_sum_assignment(np.where(np.isfinite(cost), cost, 1e12))
    return float(cost[rows, cols].sum())


def goal_region(scenario: Scenario) -> shapely.Geometry:
    """The union of the goal areas."""
    return shapely.union_all([shapely.Polygon(p) for p in scenario.world.goal_areas])


def footprints(scenario: Scenario, q: np.ndarray) -> np.ndarray:
    """Camera footprints of a configuration (n, 2): axis-aligned boxes, an array of polygons."""
    w, h = scenario.camera.footprint
    q = np.asarray(q, dtype=float)
    return shapely.box(q[:, 0] - w / 2, q[:, 1] - h / 2, q[:, 0] + w / 2, q[:, 1] + h / 2)


def coverage(scenario: Scenario, q: np.ndarray, *, goal: shapely.Geometry | None = None) -> float:
    """Share of the goal areas' union inside the union of the footprints of ``q``, in [0, 1]."""
    goal = goal if goal is not None else goal_region(scenario)
    seen = shapely.intersection(goal, shapely.union_all(footprints(scenario, q)))
    return float(seen.area / goal.area)


def coverage_value(scenario: Scenario, q: np.ndarray, *, goal: shapely.Geometry | None = None,
                   window: tuple[float, float, float, float] | None = None) -> float:
    """Integral over the goal areas of ``log2(1 + c(x))``, c the footprints covering x, m^2.

    Exact: the footprints' edges cut the plane into a grid of cells, each covered by a
    constant number of footprints; each covered cell contributes its area inside the
    goal region times ``log2(1 + count)``. With ``window`` (xmin, ymin, xmax, ymax) the
    integral runs over the goal areas inside that box only (where one MAV's move
    changes the value, :mod:`swarmpath.optimisation.free_end`).
    """
    goal = goal if goal is not None else goal_region(scenario)
    w, h = scenario.camera.footprint
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    gx0, gy0, gx1, gy1 = goal.bounds
    box = _is_box(goal)
    if window is not None:
        gx0, gy0 = max(gx0, window[0]), max(gy0, window[1])
        gx1, gy1 = min(gx1, window[2]), min(gy1, window[3])
        if not (gx0 < gx1 and gy0 < gy1):
            return 0.0
        if not box:
            goal = shapely.intersection(goal, shapely.box(gx0, gy0, gx1, gy1))
        # Footprints wholly outside the window add nothing inside it.
        q = q[(q[:, 0] + w / 2 > gx0) & (q[:, 0] - w / 2 < gx1) & (q[:, 1] + h / 2 > gy0) & (q[:, 1] - h / 2 < gy1)]
    x0, x1 = q[:, 0] - w / 2, q[:, 0] + w / 2
    y0, y1 = q[:, 1] - h / 2, q[:, 1] + h / 2
    xs = np.unique(np.clip(np.concatenate([x0, x1]), gx0, gx1))
    ys = np.unique(np.clip(np.concatenate([y0, y1]), gy0, gy1))
    if xs.size < 2 or ys.size < 2:
        return 0.0
    cx = 0.5 * (xs[:-1] + xs[1:])
    cy = 0.5 * (ys[:-1] + ys[1:])
    inside_x = (x0[None, :] < cx[:, None]) & (cx[:, None] < x1[None, :])  # (cells in x, n)
    inside_y = (y0[None, :] < cy[:, None]) & (cy[:, None] < y1[None, :])
    # Counts by a floating-point product (BLAS; exact for counts below 2^53).
    count = inside_x.astype(float) @ inside_y.T.astype(float)  # (cells x, cells y)
    ix, iy = np.nonzero(count)
    if ix.size == 0:
        return 0.0
    area = (xs[ix + 1] - xs[ix]) * (ys[iy + 1] - ys[iy])
    # The cuts are clipped to the goal's bounds: a goal region that is its own bounding
    # box holds every cell whole (the free end asks this at every trial end). Otherwise
    # cells inside the goal region count whole, and only those across its boundary need
    # an intersection (a team's grid of footprints is mostly inside: 50 MAVs, 10^4 cells).
    if not box:
        cells = shapely.box(xs[ix], ys[iy], xs[ix + 1], ys[iy + 1])
        shapely.prepare(goal)
        edge = ~shapely.contains_properly(goal, cells)
        area[edge] = shapely.area(shapely.intersection(cells[edge], goal))
    return float(np.sum(area * np.log2(1.0 + count[ix, iy])))


def _is_box(region: shapely.Geometry) -> bool:
    """Whether a region is exactly the axis-aligned box of its bounds: one polygon
    without holes whose ring is the box's four corners."""
    if shapely.get_type_id(region) != 3 or shapely.get_num_interior_rings(region) != 0:
        return False
    xy = shapely.get_coordinates(region)
    if len(xy) != 5:
        return False
    x0, y0, x1, y1 = region.bounds
    return set(map(tuple, xy[:4].tolist())) == {(x0, y0), (x1, y0), (x1, y1), (x0, y1)}


# ----------------------------------------------------------------- ideal end


def is_ideal_end(scenario: Scenario, q: np.ndarray) -> bool:
    """Whether ``q`` reaches the ideal coverage value: n disjoint footprints inside the goals."""
    w, h = scenario.camera.footprint
    ideal = scenario.n * w * h  # each footprint point counts log2(1 + 1) = 1
    return coverage_value(scenario, q) >= ideal * (1.0 - IDEAL_RTOL)


def erode_by_box(region: shapely.Geometry, hw: float, hh: float) -> shapely.Geometry:
    """Centres c whose box ``c + [-hw, hw] x [-hh, hh]`` lies inside ``region``.

    Exact for any polygonal region, convex or not, with holes: a box centred in the
    region leaves it only if it meets the outline (a box is connected), so the erosion
    is the region minus the Minkowski sum of the outline with the box: the union over
    outline edges of the convex hull of the edge's 8 shifted end points. (A mitre buffer
    is that sum only for axis-aligned edges.) GEOS keeps the closure of the interior, so
    parts without area (a goal exactly one box wide) are lost; :func:`ideal_centres`
    shrinks the box by the slack against that.
    """
    rings = shapely.get_rings(shapely.get_parts(region))
    coords, owner = shapely.get_coordinates(rings, return_index=True)
    edge = np.flatnonzero(owner[1:] == owner[:-1])
    corners = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
    ends = np.concatenate([coords[edge, None] + corners, coords[edge + 1, None] + corners], axis=1)
    return shapely.difference(region, shapely.union_all(shapely.convex_hull(shapely.multipoints(ends))))


def ideal_centres(scenario: Scenario, space: shapely.Geometry) -> shapely.Geometry:
    """C of docs/formats.md: free centres (in ``space``) whose footprint lies inside the goal union.

    The footprint is shrunk by the slack on each side, so C holds every centre within
    the slack of the exact set (and a goal exactly one footprint wide keeps its centre):
    C only grows, and distances to it stay lower bounds.
    """
    w, h = scenario.camera.footprint
    inside = erode_by_box(goal_region(scenario), max(w / 2 - SLACK, 0.0), max(h / 2 - SLACK, 0.0))
    return shapely.intersection(inside, space)


def lower_bound_ideal_end(scenario: Scenario, W: np.ndarray, *, paths: ShortestPaths | None = None) -> float | None:
    """``sum_i SP(start_i, C)``: no plan that ends with the ideal coverage value is shorter.

    SP is the rules-1-2 shortest path to the nearest point of C (:func:`ideal_centres`),
    exact on the visibility graph (:meth:`ShortestPaths.region_distances`) up to the
    free-space polygon, which is never smaller than true free space, and C's slack, which
    only grows C: never above the true value. MAVs may share a nearest point, so it does not
    need an assignment. None when the plan's own end is below the ideal coverage value, or
    when C is empty or out of reach of some start.
    """
    if not is_ideal_end(scenario, np.asarray(W, dtype=float)[-1]):
        return None
    paths = paths or shortest_paths(scenario)
    total = float(paths.region_distances(scenario.team.start, ideal_centres(scenario, paths.space)).sum())
    return total if np.isfinite(total) else None


# ----------------------------------------------------------------- margins


def _segments(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment ends (S, n, 2) of a joint path; one still segment for a single configuration."""
    W = np.asarray(W, dtype=float)
    return (W[:-1], W[1:]) if W.shape[0] > 1 else (W, W)


def clearance(scenario: Scenario, W: np.ndarray) -> float:
    """Least distance from any MAV centre, at any instant, to an obstacle or the bounds, minus mav_radius, m.

    Exact: the distance to the bounds (negative outside them) is linear along a straight
    segment, so the configurations decide it; to the obstacles it is GEOS's distance of
    each MAV's segment to their union (0 inside an obstacle: the checker says how deep).
    """
    Q0, Q1 = _segments(W)
    xmin, ymin, xmax, ymax = scenario.world.bounds
    P = np.concatenate([Q0, Q1]).reshape(-1, 2)
    least = np.min([P[:, 0] - xmin, xmax - P[:, 0], P[:, 1] - ymin, ymax - P[:, 1]])
    union = obstacle_union(scenario)
    if union is not None:
        lines = shapely.linestrings(np.stack([Q0.reshape(-1, 2), Q1.reshape(-1, 2)], axis=1))
        least = min(least, float(shapely.distance(lines, union).min()))
    return float(least - scenario.team.mav_radius)


def separation_slack(scenario: Scenario, W: np.ndarray) -> float:
    """Least distance of any pair at any instant minus min_separation, m (exact: closed form)."""
    d2, _ = min_sq_distance(*pair_offsets(*_segments(W)))
    return float(np.sqrt(d2.min()) - scenario.constraints.min_separation)


def range_slack(
    scenario: Scenario,
    W: np.ndarray,
    *,
    checker: FeasibilityChecker | None = None,
    tol: float = 1e-9,
    step: float = 0.5,
    max_intervals: int = 200_000,
) -> float | None:
    """Least over instants of the largest ``max_range - d`` of an edge set keeping rule 4, m.

    At an instant the best edge set's longest edge ``g(s)`` is, for ``connected``, the
    bottleneck of the minimum spanning tree; for ``nearest``, the worst MAV's
    ``min_neighbors``-th nearest neighbour; for ``all``, the longest pair. With line of
    sight only pairs the checker finds in sight count. The result is
    ``max_range - max g``, a certified bound from below: over a sub-interval of a
    segment each pair's distance is convex in s, so its larger end value bounds it, and
    the sight of a pair is clear throughout if the hull of its two MAVs' sub-segments is
    (``FeasibilityChecker.sight_clear``); the best edge set under those bounds bounds g
    from above on the whole sub-interval. Sub-intervals (at first no MAV moves more than
    ``step``) are halved while their bound exceeds the largest g found at an instant by
    more than ``tol``, so the result is within ``tol`` of the exact value (unless
    ``max_intervals`` stops refining first, leaving a looser bound). None where at some
    instant line of sight leaves no edge set that keeps rule 4.
    """
    c = scenario.constraints
    Q0, Q1 = _segments(W)
    n = Q0.shape[1]
    sight = c.line_of_sight and bool(scenario.world.obstacles)
    if sight:
        checker = checker or FeasibilityChecker(scenario)
    pieces = np.maximum(np.ceil(np.linalg.norm(Q1 - Q0, axis=-1).max(axis=1) / step), 1).astype(int)
    seg = np.repeat(np.arange(len(Q0)), pieces)
    first = np.repeat(np.cumsum(pieces) - pieces, pieces)
    a = (np.arange(seg.size) - first) / pieces[seg]
    b = a + 1.0 / pieces[seg]
    found, settled = -np.inf, -np.inf  # largest g at an instant; largest bound of a finished interval
    while seg.size:
        A, B = lerp(Q0[seg], Q1[seg], a), lerp(Q0[seg], Q1[seg], b)
        da, db = pair_distances(A), pair_distances(B)
        du = np.maximum(da, db)
        if sight:
            da, db, du = _sight_filtered(checker, A, B, da, db, du)
        found = max(found, _best_edge_set(da, n, c).max(), _best_edge_set(db, n, c).max())
        if not np.isfinite(found):
            return None
        bound = _best_edge_set(du, n, c)
        split = bound > found + tol
        if seg.size + np.count_nonzero(split) > max_intervals:
            split[:] = False
        split &= (b - a) > 1e-12
        settled = max(settled, bound[~split].max(initial=-np.inf))
        mid = 0.5 * (a + b)
        seg = np.repeat(seg[split], 2)
        a, b = np.stack([a[split], mid[split]], 1).ravel(), np.stack([mid[split], b[split]], 1).ravel()
    top = max(found, settled)
    return float(c.max_range - top) if np.isfinite(top) else None


SLACK_NAMES = ("clearance", "separation_slack", "range_slack")


def signed_distance(region: shapely.Geometry, points: np.ndarray) -> np.ndarray:
    """Distance of each point (k, 2) to ``region``, negative inside it by the depth (to its boundary), m."""
    shapely.prepare(region)
    geoms = shapely.points(points)
    d = shapely.distance(region, geoms)
    inside = np.flatnonzero(d == 0.0)
    if inside.size:
        d[inside] = -shapely.distance(region.boundary, geoms[inside])
    return d


def slacks_at(scenario: Scenario, P: np.ndarray, *, checker: FeasibilityChecker | None = None) -> np.ndarray:
    """The three margins of :data:`SLACK_NAMES` at each configuration of P (m, n, 2): (m, 3), m.

    Per configuration, as the plan-wide metrics above but signed for motion that breaks a
    rule (flown samples): ``clearance``, the least distance of a centre to the bounds or an
    obstacle minus mav_radius, negative outside the bounds or inside an obstacle (by the
    depth); ``separation_slack``, the least pair distance minus min_separation;
    ``range_slack``, max_range minus the longest edge of the best edge set keeping rule 4
    (negative when only longer edges would keep it, -inf when none can, line of sight).
    """
    P = np.asarray(P, dtype=float)
    P = np.asarray(P, dtype=float)
    clear = clearances_at(scenario, P).min(axis=1)
    return np.column_stack([clear, *_pair_slacks(scenario, P, checker)])


def least_slacks(scenario: Scenario, P: np.ndarray, *, checker: FeasibilityChecker | None = None,
                 least_distance: float | None = None) -> np.ndarray:
    """``slacks_at(scenario, P).min(axis=0)``, (3,) m, with the costly part known: the least
    signed distance of any centre of P to the obstacle union (``least_distance``; measured
    when None). Flights are judged by their least slacks, and the least distance over
    thousands of samples needs exact distances only where it may be least
    (:func:`swarmpath.simulation.verdict.judge`)."""
    P = np.asarray(P, dtype=float)
    if least_distance is None or not scenario.world.obstacles:
        clear = float(clearances_at(scenario, P).min())
    else:
        clear = min(float(_bounds_distance(scenario, P).min()), least_distance) - scenario.team.mav_radius
    m, n = P.shape[:2]
    size = max(1, 2_000_000 // max(1, n * (n - 1) // 2))  # all-pairs arrays stay small for big teams
    parts = [_pair_slacks(scenario, P[k:k + size], checker) for k in range(0, m, size)]
    return np.array([clear, min(p[0].min() for p in parts), min(p[1].min() for p in parts)])


def _pair_slacks(scenario: Scenario, P: np.ndarray, checker) -> tuple[np.ndarray, np.ndarray]:
    """``separation_slack`` and ``range_slack`` of each configuration of P (m, n, 2): two (m,)."""
    c = scenario.constraints
    n = P.shape[1]
    d = pair_distances(P)
    if c.line_of_sight and scenario.world.obstacles:
        checker = checker or FeasibilityChecker(scenario)
        I, J = pair_indices(n)
        sight = checker.sight_clear(shapely.linestrings(np.stack([P[:, I], P[:, J]], axis=2).reshape(-1, 2, 2)))
        d = np.where(sight.reshape(d.shape), d, np.inf)
    return d.min(axis=1) - c.min_separation, c.max_range - _best_edge_set(d, n, c)


def clearances_at(scenario: Scenario, P: np.ndarray) -> np.ndarray:
    """Each MAV's clearance at each configuration of P (m, n, 2): (m, n), m.

    The distance of its centre to the bounds or an obstacle, whichever is nearer, minus
    mav_radius; negative outside the bounds or inside an obstacle (by the depth).
    """
    P = np.asarray(P, dtype=float)
    clear = _bounds_distance(scenario, P)
    union = obstacle_union(scenario)
    if union is not None:
        clear = np.minimum(clear, signed_distance(union, P.reshape(-1, 2)).reshape(P.shape[:-1]))
    return clear - scenario.team.mav_radius


def _bounds_distance(scenario: Scenario, P: np.ndarray) -> np.ndarray:
    """Each centre's distance to the bounds' edge, negative outside: P (..., 2) -> (...)."""
    xmin, ymin, xmax, ymax = scenario.world.bounds
    x, y = P[..., 0], P[..., 1]
    return np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])


def clearance_points(scenario: Scenario, points: np.ndarray) -> np.ndarray:
    """Where :func:`clearances_at` measures each point (k, 2) to: the nearest point of the
    bounds' edge or of an obstacle's boundary, whichever is nearer, (k, 2) m."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    xmin, ymin, xmax, ymax = scenario.world.bounds
    sides = np.stack([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]], axis=1)
    side = sides.argmin(axis=1)
    out = np.clip(p, [xmin, ymin], [xmax, ymax])  # outside the bounds: the nearest point of the box
    inside = sides.min(axis=1) > 0
    out[inside & (side == 0), 0], out[inside & (side == 1), 0] = xmin, xmax
    out[inside & (side == 2), 1], out[inside & (side == 3), 1] = ymin, ymax
    union = obstacle_union(scenario)
    if union is not None:
        d = signed_distance(union, p)
        target = np.where(d > 0, union, union.boundary)  # inside: the way out
        ends = shapely.get_coordinates(shapely.shortest_line(shapely.points(p), target)).reshape(-1, 2, 2)[:, 1]
        nearer = d < sides.min(axis=1)
        out[nearer] = ends[nearer]
    return out


def _sight_filtered(checker, A, B, da, db, du):
    """Pair distances with pairs out of sight set to inf: at the instants A and B, and,
    conservatively, over the interval between (hull of the two sub-segments)."""
    I, J = pair_indices(A.shape[1])
    clear = checker.sight_clear
    at_a = clear(shapely.linestrings(np.stack([A[:, I], A[:, J]], axis=2).reshape(-1, 2, 2))).reshape(da.shape)
    at_b = clear(shapely.linestrings(np.stack([B[:, I], B[:, J]], axis=2).reshape(-1, 2, 2))).reshape(db.shape)
    hull = shapely.convex_hull(shapely.multipoints(np.stack([A[:, I], B[:, I], A[:, J], B[:, J]], axis=2).reshape(-1, 4, 2)))
    over = clear(hull).reshape(du.shape)
    return np.where(at_a, da, np.inf), np.where(at_b, db, np.inf), np.where(over, du, np.inf)


def _best_edge_set(d: np.ndarray, n: int, constraints, chunk: int = 1_000_000) -> np.ndarray:
    """Longest edge of the best edge set keeping rule 4, per graph of n MAVs: pair lengths (m, P) -> (m,).

    inf where no edge set keeps the rule (pairs unavailable are inf).
    """
    if constraints.localization == "all":
        return d.max(axis=1)
    m = d.shape[0]
    I, J = pair_indices(n)
    out = np.empty(m)
    rows = max(1, chunk // (n * n))
    for lo in range(0, m, rows):
        D = np.full((min(rows, m - lo), n, n), np.inf)
        D[:, I, J] = D[:, J, I] = d[lo:lo + rows]
        if constraints.localization == "nearest":
            k = constraints.min_neighbors
            out[lo:lo + rows] = np.partition(D, k - 1, axis=2)[:, :, k - 1].max(axis=1)
        else:
            out[lo:lo + rows] = _spanning_bottleneck(D)
    return out


def _spanning_bottleneck(D: np.ndarray) -> np.ndarray:
    """Longest edge of a minimum spanning tree of each graph (m, n, n): Prim, all graphs at once."""
    m, n, _ = D.shape
    rows = np.arange(m)
    key = D[:, 0].copy()
    done = np.zeros((m, n), dtype=bool)
    done[:, 0] = True
    worst = np.zeros(m)
    for _ in range(n - 1):
        free = np.where(done, np.inf, key)
        j = free.argmin(axis=1)
        worst = np.maximum(worst, free[rows, j])  # inf once the rest is cut off
        done[rows, j] = True
        key = np.minimum(key, D[rows, j])
    return worst
