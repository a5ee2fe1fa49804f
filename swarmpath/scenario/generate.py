"""Random scenarios for fuzzing and benchmarks: maps nobody tuned the planner for.

Every function here is pure: it draws from the ``numpy.random.Generator`` it is given
and returns a plain scenario mapping (docs/formats.md) that
:func:`~swarmpath.scenario.io.scenario_from_mapping` accepts, so tests, benchmarks and
files share one source of maps.

Each map is built so that the team *can* do its job, whatever else is random: every
MAV can reach every goal area through passages at least :func:`required_width`
``= 2 * (min_separation + mav_radius)`` wide (two MAVs abreast with their radii). The
maps are not drawn and then filtered; the passages are laid first and obstacles kept
off them:

* the start area (the team's formation plus that half-width all round), the goal areas
  and the channels between them (polylines thickened by the half-width, at least that
  far from the bounds) form a *protected* region;
* random obstacles are kept only where they miss it (``polygons``), or the layout
  leaves aisles and doors of at least the width by construction (``warehouse``,
  ``passages``).

:func:`is_passable` checks the promise independently of the construction (a disk of
the required width slides from every start to some goal area), and every generator
asserts it before returning. Families:

``polygons``
    convex and non-convex simple polygons, rectangles, pairs that touch or overlap,
    obstacles flush with the bounds;
``warehouse``
    rows of shelves with aisles a little wider than the team needs, cross aisles, a
    dock with the start, goal areas in aisles and in the open;
``passages``
    walls across the map, flush with both bounds, with doors only a little wider than
    the required width, in a zig-zag.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import shapely
import shapely.affinity

FAMILIES = ("polygons", "warehouse", "passages")

#: Decimals kept in the coordinates written (mm): readable files, exact re-loading.
DECIMALS = 3
#: Draws of team and map before :func:`random_scenario` gives up (a team too big for its map).
RETRIES = 20
#: Extra clearance, m, between protected passages and obstacles: rounding to mm and the
#: checker's slack never eat into the promised width.
SPARE = 0.01


def required_width(min_separation: float, mav_radius: float) -> float:
    """Passage width, m, the maps promise: ``2 * (min_separation + mav_radius)``.

    Two MAVs side by side, ``min_separation`` apart, each ``mav_radius`` from a wall.

    >>> required_width(0.5, 0.15)
    1.3
    """
    return 2.0 * (min_separation + mav_radius)


def team_parameters(rng: np.random.Generator, *, mavs: tuple[int, int] = (2, 12)) -> dict[str, Any]:
    """Random team and constraints: n in ``mavs`` (inclusive), radius 0 to 0.3 m, ...

    A quarter of the teams have ``mav_radius`` exactly 0 (rule 2's special case), half
    have line of sight on; ``max_range`` is 2.5 to 8 times ``min_separation`` so that a
    connected formation and a file through a door both exist.
    """
    n = int(rng.integers(mavs[0], mavs[1] + 1))
    radius = 0.0 if rng.random() < 0.25 else round(float(rng.uniform(0.02, 0.3)), 2)
    sep = round(float(rng.uniform(0.3, 1.0)), 2)
    return {
        "n": n,
        "mav_radius": radius,
        "min_separation": sep,
        "max_range": round(sep * float(rng.uniform(2.5, 8.0)), 2),
        "localization": "nearest" if rng.random() < 0.15 else "connected",
        "line_of_sight": bool(rng.random() < 0.5),
        "footprint": [round(float(rng.uniform(0.6, 1.6)), 2)] * 2,
    }


def random_scenario(
    rng: np.random.Generator,
    *,
    family: str | None = None,
    size: tuple[float, float] = (20.0, 40.0),
    mavs: tuple[int, int] = (2, 12),
    bounds: tuple[float, float, float, float] | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """A scenario of a random (or the given) family, ``mavs`` MAVs (inclusive range), in
    ``bounds`` or in a map whose sides are drawn in ``size`` m (the longer along x).

    >>> from swarmpath.scenario.io import scenario_from_mapping
    >>> m = random_scenario(np.random.default_rng(0), size=(12, 16), mavs=(2, 4))
    >>> scenario_from_mapping(m).n in (2, 3, 4)
    True
    """
    family = family or FAMILIES[int(rng.integers(len(FAMILIES)))]
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r} (known: {', '.join(FAMILIES)})")
    build = {"polygons": polygon_scenario, "warehouse": warehouse_scenario, "passages": passage_scenario}[family]
    for _ in range(RETRIES):  # a team too large for its map is drawn again, from the same generator
        team = team_parameters(rng, mavs=mavs)
        w, h = (float(rng.uniform(min(size), max(size))) for _ in range(2))
        box = bounds or (0.0, 0.0, round(max(w, h), 1), round(min(w, h), 1))
        try:
            return build(rng, team=team, bounds=box, name=name or family)
        except ValueError:
            continue
    raise ValueError(f"no {family} map of {size} m for {mavs} MAVs in {RETRIES} draws")


# ---------------------------------------------------------------------------- families


def polygon_scenario(
    rng: np.random.Generator,
    *,
    team: dict[str, Any] | None = None,
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 30.0, 20.0),
    obstacles: int | None = None,
    goals: int | None = None,
    name: str = "polygons",
) -> dict[str, Any]:
    """Random polygon obstacles around protected channels from the start to each goal.

    Obstacles are convex hulls, star-shaped (non-convex) polygons, rectangles, rotated
    rectangles, neighbours sharing an edge or overlapping one another, and rectangles
    flush with a side of the bounds; each one that would enter the protected region is
    dropped. ``obstacles`` is the number tried for (default: one per 12 m^2 of map, at
    most 60), ``goals`` 1 to 3 (default random).
    """
    team = team or team_parameters(rng)
    width = required_width(team["min_separation"], team["mav_radius"])
    box = shapely.box(*bounds)
    start, start_area = _start(rng, team, bounds, width, where=(0.0, 0.35))
    goal_list = _goals(rng, team, bounds, width, goals or int(rng.integers(1, 4)), avoid=start_area)
    protected = _protect(rng, bounds, width, start_area, goal_list)
    target = obstacles if obstacles is not None else min(60, int(box.area / 12))
    kept: list[shapely.Polygon] = []
    for _ in range(8 * target):
        if len(kept) >= target:
            break
        poly = _rounded(_random_obstacle(rng, bounds, kept).intersection(box))
        if poly is not None and box.contains(poly) and not poly.intersects(protected):
            kept.append(poly)
    return _mapping(name, bounds, kept, goal_list, start, team, width)


def warehouse_scenario(
    rng: np.random.Generator,
    *,
    team: dict[str, Any] | None = None,
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 40.0, 25.0),
    goals: int | None = None,
    aisle: float | None = None,
    shelf_depth: float | None = None,
    block: float | None = None,
    name: str = "warehouse",
) -> dict[str, Any]:
    """Rows of shelves with aisles at least ``aisle`` m wide (default: required width
    + 5 to 30 %).

    A dock on the left holds the start; shelves ``shelf_depth`` m deep (default 0.8 to
    1.6) run along x in blocks about ``block`` m long (default 5 to 10) with cross aisles
    between the blocks and an open strip along the far wall; the outer rows are flush
    with the bounds at random, and what height is left over widens the aisles evenly.
    Goal areas (``goals``, default 1 to 3) lie in aisles (n footprints long) or in the
    open strip.
    """
    team = team or team_parameters(rng)
    width = required_width(team["min_separation"], team["mav_radius"])
    xmin, ymin, xmax, ymax = bounds
    aisle = aisle if aisle is not None else round(width * float(rng.uniform(1.05, 1.3)), 2)
    depth = shelf_depth if shelf_depth is not None else round(float(rng.uniform(0.8, 1.6)), 2)
    block = block if block is not None else round(float(rng.uniform(5.0, 10.0)), 1)
    if aisle < width:
        raise ValueError(f"aisle {aisle:g} m is narrower than the required width {width:g} m")
    fw, fh = team["footprint"]
    start, start_area = _start(rng, team, bounds, width, where=(0.0, 0.0), fit_x=True)
    x0 = max(start_area.bounds[2], xmin + 2 * aisle)  # the dock ends where the shelves begin
    back = max(aisle, 1.2 * fw, (xmax - x0) * float(rng.uniform(0.08, 0.18)))  # open strip at the far wall
    x1 = xmax - back
    # Along y: shelves of the given depth, aisles of the given width between them, and
    # outside the outer rows unless those are flush; the outer aisles take the spare
    # height (when both rows are flush, the inner aisles share it).
    flush = rng.random(2) < 0.5
    outer = int(not flush[0]) + int(not flush[1])
    m = int((ymax - ymin + aisle * (1 - outer)) // (depth + aisle))
    spare = ymax - ymin - m * depth - (m - 1 + outer) * aisle
    inner = aisle + (spare / (m - 1) if not outer and m > 1 else 0.0)
    y = ymin + (0.0 if flush[0] else aisle + spare / max(outer, 1))
    rows = [(y + k * (depth + inner), y + k * (depth + inner) + depth) for k in range(m)]
    # Along x: blocks with cross aisles between them, filling [x0, x1].
    cross = aisle * float(rng.uniform(1.0, 1.5))
    mx = max(1, int((x1 - x0 + cross) // (block + cross)))
    length = (x1 - x0 - (mx - 1) * cross) / mx
    cols = [(x0 + k * (length + cross), x0 + k * (length + cross) + length) for k in range(mx)] if length >= 1.0 else []
    shelves = [p for p in (_rounded(shapely.box(a, b, c, d)) for (a, c) in cols for (b, d) in rows) if p is not None]
    edges = [ymin, *(v for r in rows for v in r), ymax]
    aisles = [(lo, hi) for lo, hi in zip(edges[::2], edges[1::2]) if hi - lo >= max(aisle, fh) - 1e-9]
    goal_list: list[shapely.Polygon] = []
    taken = start_area
    want = goals or int(rng.integers(1, 4))
    for _ in range(50 * want):
        if len(goal_list) >= want:
            break
        span = 1.05 * team["n"] * fw
        if aisles and cols and length >= span and rng.random() < 0.6:
            lo, hi = aisles[int(rng.integers(len(aisles)))]
            c0, c1 = cols[int(rng.integers(len(cols)))]
            gx = float(rng.uniform(c0, c1 - span))
            g = shapely.box(gx, lo, gx + span, hi)
        else:
            gw = min(back, _goal_side(team, fw, fh)[0])
            gh = min(ymax - ymin, 1.2 * team["n"] * fw * fh / gw)
            gy = float(rng.uniform(ymin, ymax - gh))
            g = shapely.box(xmax - gw, gy, xmax, gy + gh)
        g = _rounded(g)
        if g is not None and not g.intersects(taken):
            goal_list.append(g)
            taken = taken.union(g.buffer(width / 2))
    if not goal_list:
        raise ValueError(f"no room for a goal area in {bounds}")
    return _mapping(name, bounds, shelves, goal_list, start, team, width)


def passage_scenario(
    rng: np.random.Generator,
    *,
    team: dict[str, Any] | None = None,
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 30.0, 20.0),
    walls: int | None = None,
    goals: int | None = None,
    name: str = "passages",
) -> dict[str, Any]:
    """Walls across the map, flush with both bounds, each with a door 1 to 15 % wider
    than the required width; the doors alternate between the halves (a zig-zag), the
    start is left of the first wall, the goals right of the last (``walls`` default 1-3).
    """
    team = team or team_parameters(rng)
    width = required_width(team["min_separation"], team["mav_radius"])
    xmin, ymin, xmax, ymax = bounds
    start, start_area = _start(rng, team, bounds, width, where=(0.0, 0.0), fit_x=True)
    left = start_area.bounds[2] + width
    n_walls = walls or int(rng.integers(1, 4))
    fw, fh = team["footprint"]
    room = max(_goal_side(team, fw, fh)[0], 2 * width) + 2 * width
    span = (xmax - room - left)
    n_walls = max(0, min(n_walls, int(span // (2 * width + 0.6))))
    obstacles = []
    pitch = span / max(n_walls, 1)
    low = bool(rng.random() < 0.5)
    for k in range(n_walls):
        thick = float(rng.uniform(0.3, min(2.0, max(0.31, pitch - 2 * width))))
        wx = left + k * pitch + float(rng.uniform(0, max(0.0, pitch - thick - width)))
        door = width * float(rng.uniform(1.01, 1.15))
        half = (ymax - ymin) / 2
        lo = ymin + (0.0 if low else half)
        dy = float(rng.uniform(lo + SPARE, lo + max(SPARE, half - door - SPARE)))
        for a, b in ((ymin, dy), (dy + door, ymax)):
            if b - a > 0.05:
                obstacles.append(_rounded(shapely.box(wx, a, wx + thick, b)))
        low = not low
    obstacles = [o for o in obstacles if o is not None]
    x_goal = obstacles[-1].bounds[2] + width if obstacles else left
    goal_list = _goals(rng, team, (x_goal, ymin, xmax, ymax), width, goals or int(rng.integers(1, 4)),
                       avoid=start_area)
    return _mapping(name, bounds, obstacles, goal_list, start, team, width)


def tight_goals(mapping: dict[str, Any], *, spare: float = 0.05) -> dict[str, Any]:
    """The map with each goal area replaced by a rectangle about its centre that holds the
    team's footprints with little room, where that rectangle lies in the bounds clear of the
    obstacles (other goal areas are kept as drawn); a new mapping.

    The rectangle is the most nearly square grid of n cells ``max(footprint,
    min_separation)`` apart (the separation with the safety margin, if any), ``spare``
    larger in each direction: n disjoint footprints fit, their centres that far apart.

    >>> m = tight_goals(random_scenario(np.random.default_rng(0), size=(12, 16), mavs=(4, 4)))
    >>> len(m["world"]["goal_areas"][0])
    4
    """
    n = len(mapping["team"]["start"])
    fw, fh = mapping["camera"]["footprint"]
    sep = mapping["constraints"]["min_separation"] + mapping.get("safety", {}).get("separation_margin", 0.0)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    gw = (1 + spare) * (fw + (cols - 1) * max(fw, sep))
    gh = (1 + spare) * (fh + (rows - 1) * max(fh, sep))
    box = shapely.box(*mapping["world"]["bounds"])
    obstacles = [shapely.Polygon(p) for p in mapping["world"]["obstacles"]]
    union = shapely.union_all(obstacles) if obstacles else shapely.Polygon()
    goals = []
    for g in mapping["world"]["goal_areas"]:
        x, y = shapely.Polygon(g).centroid.coords[0]
        tight = shapely.box(x - gw / 2, y - gh / 2, x + gw / 2, y + gh / 2)
        goals.append(_ring(tight) if box.contains(tight) and not tight.intersects(union) else g)
    out = copy.deepcopy(mapping)
    out["world"]["goal_areas"] = goals
    return out


# ---------------------------------------------------------------------------- checks


def is_passable(mapping: dict[str, Any], width: float | None = None) -> bool:
    """Whether a disk ``width`` m across (default :func:`required_width`) slides from every
    MAV's start into some goal area, between obstacles and inside the bounds.

    Independent of how the map was made: free space eroded by ``width / 2`` (the
    centres such a disk may take), its component holding each start must meet a goal.
    """
    world, team, cons = mapping["world"], mapping["team"], mapping["constraints"]
    width = width if width is not None else required_width(cons["min_separation"], team.get("mav_radius", 0.0))
    half = width / 2 - 1e-6
    free = shapely.box(*world["bounds"]).buffer(-half, join_style="mitre")
    if world.get("obstacles"):
        blocked = shapely.union_all([shapely.Polygon(p) for p in world["obstacles"]]).buffer(half)
        free = free.difference(blocked)
    goals = shapely.union_all([shapely.Polygon(g) for g in world["goal_areas"]])
    parts = [p for p in shapely.get_parts(free) if p.intersects(goals)]
    starts = shapely.points(np.asarray(team["start"], dtype=float))
    return bool(parts) and all(any(p.covers(s) for p in parts) for s in starts)


# ---------------------------------------------------------------------------- pieces


def formation(rng: np.random.Generator, n: int, spacing: float) -> np.ndarray:
    """Offsets (n, 2), m, of a compact lattice with neighbours ``spacing`` apart.

    Square or hexagonal rows, centred on 0 and slightly jittered (at most 4 % of the
    spacing), so that every pair stays at least ``0.92 * spacing`` apart and grid
    neighbours within ``1.08 * spacing`` of each other (connected for any range above).
    """
    cols = math.ceil(math.sqrt(n))
    hexagonal = rng.random() < 0.5
    dy = spacing * (math.sqrt(3) / 2 if hexagonal else 1.0)
    k = np.arange(n)
    shift = ((k // cols) % 2) * spacing / 2 if hexagonal else 0.0
    P = np.stack([(k % cols) * spacing + shift, (k // cols) * dy], axis=1)
    P = P + rng.uniform(-0.04, 0.04, P.shape) * spacing
    return P - P.mean(axis=0)


def _start(rng, team, bounds, width, *, where, fit_x=False):
    """Start positions (n, 2) and the protected start area around them.

    The lattice spacing lies between 1.15 and 1.6 times ``min_separation`` (below 0.8
    of ``max_range``); the area is its bounding box grown by half the required width.
    ``where`` is the band of the map's width the centre is drawn from (as shares).
    """
    xmin, ymin, xmax, ymax = bounds
    sep, rng_max = team["min_separation"], team["max_range"]
    spacing = min(sep * float(rng.uniform(1.15, 1.6)), 0.8 * rng_max)
    P = formation(rng, team["n"], spacing)
    margin = width / 2 + SPARE
    lo, hi = P.min(axis=0) - margin, P.max(axis=0) + margin
    ext = hi - lo
    if ext[0] > xmax - xmin or ext[1] > ymax - ymin:
        raise ValueError(f"a team of {team['n']} does not fit in bounds {bounds}")
    fx = xmin - lo[0] + float(rng.uniform(*where)) * (xmax - xmin - ext[0])
    if fit_x:
        fx = xmin - lo[0]
    fy = ymin - lo[1] + float(rng.uniform(0, 1)) * (ymax - ymin - ext[1])
    P = np.round(P + [fx, fy], DECIMALS)
    area = shapely.box(*(P.min(axis=0) - margin), *(P.max(axis=0) + margin))
    return P, area


def _goal_side(team, fw, fh) -> tuple[float, float]:
    """Sides of a goal rectangle that holds the n footprints apart (a near-square grid)."""
    n = team["n"]
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    return (cols * fw * 1.1, rows * fh * 1.1)


def _goals(rng, team, bounds, width, count, *, avoid):
    """``count`` goal rectangles (some rotated) that hold the footprints, apart from ``avoid``."""
    xmin, ymin, xmax, ymax = bounds
    fw, fh = team["footprint"]
    out = []
    taken = avoid.buffer(width)
    for _ in range(100 * count):
        if len(out) >= count:
            break
        sx, sy = _goal_side(team, fw, fh)
        if rng.random() < 0.5:
            sx, sy = sy, sx
        sx, sy = sx * float(rng.uniform(1.0, 1.6)), sy * float(rng.uniform(1.0, 1.6))
        room = width / 2 + SPARE
        sx, sy = min(sx, xmax - xmin - 2 * room), min(sy, ymax - ymin - 2 * room)
        if min(sx, sy) < min(fw, fh):
            break  # not even one footprint fits
        gx = float(rng.uniform(xmin + room, xmax - room - sx))
        gy = float(rng.uniform(ymin + room, ymax - room - sy))
        g = shapely.box(gx, gy, gx + sx, gy + sy)
        if rng.random() < 0.2:  # slanted edges: the coverage model's Shapely path
            g = shapely.affinity.rotate(g, float(rng.uniform(10, 80)))
            g = shapely.intersection(g, shapely.box(xmin + room, ymin + room, xmax - room, ymax - room))
        g = _rounded(g)
        if g is not None and g.area >= team["n"] * fw * fh and not g.intersects(taken):
            out.append(g)
            taken = taken.union(g.buffer(width))
    if not out:
        raise ValueError(f"no room for a goal area in {bounds}")
    return out


def _protect(rng, bounds, width, start_area, goals):
    """Start area, goals and a channel from the start to each goal, grown for the obstacles.

    Each channel is a polyline through 0 to 2 random waypoints, all at least half the
    width from the bounds (the box shrunk so is convex: the whole polyline stays so).
    """
    xmin, ymin, xmax, ymax = bounds
    half = width / 2 + SPARE
    c0 = np.asarray(start_area.centroid.coords[0])
    lines = []
    for g in goals:
        pts = [c0]
        for _ in range(int(rng.integers(0, 3))):
            pts.append(rng.uniform([xmin + half, ymin + half], [xmax - half, ymax - half]))
        pts.append(np.asarray(g.representative_point().coords[0]))
        lines.append(shapely.LineString(pts))
    grown = [start_area.buffer(SPARE), *(g.buffer(half) for g in goals), *(ln.buffer(half) for ln in lines)]
    return shapely.union_all(grown)


def _random_obstacle(rng, bounds, kept):
    """One obstacle of a random kind, somewhere in ``bounds``."""
    xmin, ymin, xmax, ymax = bounds
    size = float(rng.uniform(0.5, 0.12 * min(xmax - xmin, ymax - ymin) + 0.6))
    c = rng.uniform([xmin, ymin], [xmax, ymax])
    kind = rng.random()
    if kind < 0.2:  # convex hull of random points
        poly = shapely.MultiPoint(c + rng.uniform(-size, size, (int(rng.integers(3, 9)), 2))).convex_hull
    elif kind < 0.45:  # star-shaped, non-convex: random radii at angles less than pi apart
        m = int(rng.integers(5, 11))
        a = (np.arange(m) + rng.uniform(0.0, 0.9, m)) * (2 * np.pi / m)
        r = size * rng.uniform(0.3, 1.0, m)
        poly = shapely.Polygon(c + np.stack([r * np.cos(a), r * np.sin(a)], axis=1))
    elif kind < 0.6:  # rectangle, maybe rotated
        w, h = rng.uniform(0.3, 2 * size, 2)
        poly = shapely.box(c[0] - w / 2, c[1] - h / 2, c[0] + w / 2, c[1] + h / 2)
        if rng.random() < 0.5:
            poly = shapely.affinity.rotate(poly, float(rng.uniform(0, 180)))
    elif kind < 0.8 and kept:  # sharing an edge with, or overlapping, an obstacle already kept
        other = kept[int(rng.integers(len(kept)))]
        x0, y0, x1, y1 = other.bounds
        w, h = rng.uniform(0.3, size, 2)
        overlap = rng.random() < 0.5
        step = -min(w, x1 - x0) / 2 if overlap else 0.0
        if rng.random() < 0.5:
            poly = shapely.box(x1 + step, y0, x1 + step + w, y0 + h)
        else:
            poly = shapely.box(x0, y1 + step, x0 + w, y1 + step + h)
    else:  # flush with a side of the bounds
        w, h = rng.uniform(0.3, 2 * size, 2)
        side = int(rng.integers(4))
        x = float(np.clip(c[0], xmin, xmax - w))
        y = float(np.clip(c[1], ymin, ymax - h))
        x = (xmin, x, xmax - w, x)[side]
        y = (y, ymin, y, ymax - h)[side]
        poly = shapely.box(x, y, x + w, y + h)
    return poly


def _rounded(poly):
    """The polygon with mm coordinates, or None if that made it invalid or tiny."""
    if poly is None or poly.is_empty or poly.geom_type != "Polygon":
        return None
    poly = shapely.set_precision(poly, 10.0**-DECIMALS)
    if poly.is_empty or poly.geom_type != "Polygon" or not poly.is_valid or poly.area < 0.05 or poly.interiors:
        return None
    return poly


def _ring(poly) -> list[list[float]]:
    """Exterior vertices as [x, y] lists, without the closing repeat."""
    return [[round(float(x), DECIMALS), round(float(y), DECIMALS)] for x, y in np.asarray(poly.exterior.coords)[:-1]]


def _mapping(name, bounds, obstacles, goals, start, team, width) -> dict[str, Any]:
    """The scenario mapping; asserts the passage promise (:func:`is_passable`)."""
    out = {
        "format": "swarmpath.scenario/1",
        "name": name,
        "world": {
            "bounds": [float(b) for b in bounds],
            "obstacles": [_ring(p) for p in obstacles],
            "goal_areas": [_ring(g) for g in goals],
        },
        "team": {"start": np.asarray(start, dtype=float).tolist(), "mav_radius": float(team["mav_radius"])},
        "constraints": {
            "min_separation": float(team["min_separation"]),
            "max_range": float(team["max_range"]),
            "localization": team.get("localization", "connected"),
            "min_neighbors": 1,
            "line_of_sight": bool(team["line_of_sight"]),
        },
        "camera": {"footprint": [float(v) for v in team.get("footprint", (1.0, 1.0))]},
    }
    if not is_passable(out, width):
        raise AssertionError(f"{name}: generated map breaks its passage promise (width {width:g} m)")
    return out

