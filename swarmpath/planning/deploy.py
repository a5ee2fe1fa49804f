"""The deployment planner: choose where the team ends, then fly there along shortest paths.

The RRT (:mod:`swarmpath.planning.rrt`) ends where its tree happened to reach the best
coverage value: often deep inside the goal, or crowded at one corner of a large one.
This planner decides the end first and plans the way to it after:

1. *Formation.* Centres on a lattice of footprint-sized cells (``w x h``, at least
   ``min_separation`` apart) whose footprints lie inside a goal area and whose centres
   lie in free space: n disjoint footprints there have the ideal coverage value. One
   lattice per goal area and corner it is aligned with; on each, cells are taken
   cheapest first (mean shortest-path length from the starts), each next to one taken
   (within ``max_range``, in sight where the rules ask for it), so the team's graph at
   the end is connected and it ends at the near edge of the goal, where it arrives.
   For large teams the cells fill the goal from that edge inwards. Where the goals hold
   fewer than n such cells, a formation of the best coverage value the greedy choice
   finds (:func:`best_coverage_end`) replaces it.
2. *Assignment.* MAVs go to cells by optimal assignment on their squared shortest-path
   lengths (``scipy.optimize.linear_sum_assignment``); the lattice of least total length
   is kept. Squares, not lengths: in free space MAVs moving in step along straight lines
   to the squares' assignment keep at least ``1/sqrt(2)`` of the smaller of the start's
   and the formation's spacings (Turpin, Michael and Kumar's C-CAPT, 2014); assigned on
   lengths, fields-50's routes ran into one another half-way and the team stalled. Round
   obstacles the guarantee is gone: where the team stalls on the squares' routes, the
   assignment on lengths is tried (plaza-20 reaches its formation only so).
3. *Coordinated motion.* Every MAV flies its own shortest path (rules 1 and 2,
   :meth:`~swarmpath.geometry.visibility.ShortestPaths.routes`, with a millimetre of
   clearance); all advance at one pace, each the same share of its own route, so the
   team keeps its shape and arrives together. Each joint step is checked by the
   checker with a batch of proposals (everyone at full or half stride; MAVs in
   conflicting pairs held; the MAVs ahead held; random waits) and the feasible one that
   moves the team furthest is kept: MAVs wait where separation or localization binds.
   A MAV's step ends at the next bend of its route, so every MAV flies straight
   pieces of its route and the length flown is the sum of the assigned shortest paths.
4. *Waypoint formations.* A team wider than the range whose routes split round an
   obstacle cannot keep step 3's shape: in the obstacle's wake its two streams are more
   than the range apart and no waiting joins them (fields-100 stalled so, 35 % of the
   way). Where the team does not keep rule 4 flying its routes in step (a forecast at
   100 instants, :func:`in_step_connected`), it flies as a compact group instead, and
   step 3 is the fallback (the other way round otherwise). A spine, the shortest path
   from the start's middle MAV to the formation's, keeps the group's radius from the
   obstacles where the map leaves room (:func:`spine`); every :data:`HOP` m along it a
   formation of n cells on a square lattice ``1.1 sqrt(2) min_separation`` apart, the
   point's own, nearest first along free paths and connected (:func:`formation_at`),
   half a hop from obstacles where there is room: a straight move of at most a hop
   between two such cells misses every obstacle. Hop by hop the team flies straight to
   the next formation on the squared distances' assignment (C-CAPT: in free space at
   least ``1.1 min_separation`` apart throughout; between translates it is the
   translation, so on open ground consecutive hops merge into one segment). A hop the
   checker refuses is halved, up to :data:`SUBDIVISIONS` times; the shortest is flown as
   in step 3. The last hop goes to step 1's formation.
5. *In file.* Where MAVs flying their routes in step meet (a forecast of separation at
   100 instants, :func:`in_step_separated`), the routes meet in a door or an aisle
   narrower than the team, where no waiting in step lets it through (generated
   warehouse and passages maps of 32-60 MAVs stalled or ran out of budget so). The team
   then flies one behind the other into a compact formation of lattice neighbours
   (:func:`file_end`), after step 3 on a budget of joint steps (two per stride of the
   longest route and per MAV: a few MAVs wait their turn so, a crowd does not), before
   step 3 in full (after step 4 where it goes first); elsewhere the file is the last resort
   (:mod:`swarmpath.planning.deploy_file`).

The path is then shortcut and minimised as every planner's is (:mod:`swarmpath.pipeline`).
Raises :class:`~swarmpath.errors.SwarmpathError` (one line) when no connected formation
reaching the goals keeps the rules, or the team stalls on the way; the pipeline then
falls back to the RRT.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import shapely
import shapely.ops
from scipy.optimize import linear_sum_assignment

from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.visibility import ShortestPaths, obstacle_union
from swarmpath.planning.base import PlanResult, PlanStatus
from swarmpath.planning.deploy_file import Routes as _Routes
from swarmpath.planning.deploy_file import cell_tree, file_order, fly_file, neighbour_links

#: Distance the routes keep from obstacles and bounds beyond the planning radius, m: the
#: checker's slack is 1e-6 m, so routes touching corners exactly would be refused by rounding.
ROUTE_CLEARANCE = 1e-3
#: Longest step of any MAV per joint configuration, m.
STRIDE = 1.0
#: Joint steps without progress, each letting the leaders run a pace further ahead, before giving up.
PATIENCE = 40
#: Clock leads tried in one checker call per joint step (see :func:`coordinate`).
LEADS = 3
#: Random waiting proposals per joint step and lead.
RANDOM_PROPOSALS = 6
#: Assignments tried in turn, on shortest-path lengths to these powers (see module, step 2).
ASSIGNMENT_POWERS = (2, 1)
#: Distance between waypoint formations along the spine, m (see module, step 4).
HOP = 2.0
#: Lattice spacing of waypoint formations, in min_separation: C-CAPT keeps 1/sqrt(2) of it in free space.
FORMATION_SPACING = 1.1 * np.sqrt(2)
#: Halvings of a hop whose straight motion the checker refuses before the MAVs coordinate along routes.
SUBDIVISIONS = 3
#: Raster cells across a footprint's smaller side that steer the best-coverage formation.
COVER_RASTER = 16


class DeployPlanner:
    """:class:`~swarmpath.planning.base.Planner`: formation, assignment, coordinated motion."""

    def plan(self, scenario, checker, *, rng=None, config=None) -> PlanResult:
        """See :func:`deploy`."""
        return deploy(scenario, checker, rng=rng)


def route_space(checker) -> ShortestPaths:
    """Shortest paths in the planning free space shrunk by :data:`ROUTE_CLEARANCE`.

    Obstacles are grown with mitred corners: a superset of the rounded growth (so routes
    keep the planning radius) with one vertex per corner, where an arc's many short
    chords would make many bends.
    """
    s = checker.scenario
    r = s.team.mav_radius + ROUTE_CLEARANCE
    xmin, ymin, xmax, ymax = s.world.bounds
    space = shapely.box(xmin + r, ymin + r, xmax - r, ymax - r)
    union = obstacle_union(s)
    if union is not None:
        space = shapely.normalize(space.difference(union.buffer(r, join_style="mitre", mitre_limit=10.0)))
    return ShortestPaths(s, space=space)


def lattices(scenario, checker) -> list[np.ndarray]:
    """Candidate cell centres (m, 2), one lattice per goal area and corner it is aligned with.

    Cells are ``max(w, min_separation)`` by ``max(h, min_separation)`` apart (the checker's
    separation, with its safety margin), so their
    footprints are disjoint and their centres keep separation; each footprint lies inside
    the union of the goal areas and each centre where the checker lets a MAV stand (rules
    1 and 2).
    """
    w, h = scenario.camera.footprint
    sep = checker.min_separation
    sx, sy = max(w, sep), max(h, sep)
    goal = metrics.goal_region(scenario)
    shapely.prepare(goal)
    out = []
    for area in scenario.world.goal_areas:
        x0, y0 = np.min(area, axis=0)
        x1, y1 = np.max(area, axis=0)
        nx, ny = int(np.floor((x1 - x0 - w) / sx + 1e-9)) + 1, int(np.floor((y1 - y0 - h) / sy + 1e-9)) + 1
        if nx < 1 or ny < 1:
            continue
        for xs in (x0 + w / 2 + sx * np.arange(nx), x1 - w / 2 - sx * np.arange(nx)):
            for ys in (y0 + h / 2 + sy * np.arange(ny), y1 - h / 2 - sy * np.arange(ny)):
                P = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
                e = 1e-9  # footprints exactly on the goal's edge count as inside
                boxes = shapely.box(P[:, 0] - w / 2 + e, P[:, 1] - h / 2 + e, P[:, 0] + w / 2 - e, P[:, 1] + h / 2 - e)
                keep = shapely.covers(goal, boxes) & checker.mav_motions_valid(P, P)
                P = P[keep][np.lexsort(P[keep].T)]
                # A goal a whole number of cells wide gives one lattice from every corner.
                if len(P) and not any(len(Q) == len(P) and np.allclose(Q, P) for Q in out):
                    out.append(P)
    return out


def grow_formation(cells: np.ndarray, score: np.ndarray, n: int, checker) -> np.ndarray | None:
    """Indices of n cells, cheapest first, each next to one already taken; None if too few
    (see :func:`_grow`)."""
    if len(cells) < n:
        return None
    return _grow(checker.edges_among(cells), n, checker, lambda options: options[np.argmin(score[options])])


def _grow(near: np.ndarray, n: int, checker, take) -> np.ndarray | None:
    """Indices of n cells, each ``take(options)`` of the free cells next to one taken (any
    at first; for ``all``, next to every one taken), so the formation's graph is connected;
    None where no cell is left to take."""
    every = checker.mode == "all"
    free = np.ones(len(near), dtype=bool)
    linked = np.ones(len(near), dtype=bool)
    taken: list[int] = []
    while len(taken) < n:
        options = np.flatnonzero(free & linked)
        if options.size == 0:
            return None
        k = int(take(options))
        taken.append(k)
        free[k] = False
        linked = near[k] if len(taken) == 1 else (linked & near[k]) if every else (linked | near[k])
    return np.array(taken)


def choose_end(scenario, checker, paths: ShortestPaths, power: int = 2) -> np.ndarray:
    """The formation (n, 2), row i MAV i's end: assigned on shortest-path lengths to the
    ``power``, the lattice of least total length kept (see module)."""
    start = np.asarray(scenario.team.start, dtype=float)
    n = len(start)
    best, best_cost = None, np.inf
    for cells in lattices(scenario, checker):
        D = paths.distances(start, cells)
        reach = np.isfinite(D).all(axis=0)
        cells, D = cells[reach], D[:, reach]
        taken = grow_formation(cells, D.mean(axis=0), n, checker)
        if taken is None:
            continue
        end, cost = _assigned(cells[taken], D[:, taken], power)
        if cost < best_cost and checker.is_valid_config(end):
            best, best_cost = end, cost
    if best is None:
        best = best_coverage_end(scenario, checker, paths, power)
    if best is None:
        raise SwarmpathError(f"{scenario.source}: deploy planner: the goal areas hold no connected formation of "
                             f"{n} disjoint footprints that keeps the rules, and no formation reaching them does")
    return best


def _assigned(cells: np.ndarray, D: np.ndarray, power: int) -> tuple[np.ndarray, float]:
    """The n cells as the formation, row i MAV i's place on the optimal assignment of the
    shortest-path lengths ``D`` (n, n) to the ``power``, and its total length."""
    rows, cols = linear_sum_assignment(D ** power)
    return cells[cols], float(D[rows, cols].sum())


def best_coverage_end(scenario, checker, paths: ShortestPaths, power: int = 2) -> np.ndarray | None:
    """Where the goals hold no connected formation of n disjoint footprints: n cells of a
    lattice, taken one by one for the coverage value each adds, each next to one taken
    (as :func:`grow_formation`'s), so footprints cover the goals as far as separation
    allows and the rest of the team keeps them linked, at the near side (ties go to the
    least mean shortest-path length). Two lattices from the goals' corner: footprint-sized
    cells (disjoint footprints tile the goal) and :data:`FORMATION_SPACING`
    ``min_separation`` cells (overlapping ones); at least that far apart, as the
    waypoint formations, so C-CAPT's straight moves into them keep separation. The value
    is submodular in the cells (``log2(1 + c)`` is concave): where the linking rule does
    not bind, the greedy choice keeps at least ``1 - 1/e`` of the best on its lattice. It
    is steered on a raster (:data:`COVER_RASTER` cells across a footprint); the exact
    value decides between the lattices. Returns the formation (n, 2), assigned as
    :func:`choose_end`'s, or None (also where no footprint would reach a goal)."""
    start = np.asarray(scenario.team.start, dtype=float)
    n = len(start)
    w, h = scenario.camera.footprint
    least = FORMATION_SPACING * checker.min_separation
    goal = metrics.goal_region(scenario)
    best, best_key = None, None
    for sx, sy in dict.fromkeys([(max(w, least), max(h, least)), (least, least)]):
        cells = _cover_lattice(goal, (w, h), (sx, sy), n, checker)
        D = paths.distances(start, cells)
        reach = np.isfinite(D).all(axis=0)
        taken = _greedy_cover(cells[reach], D[:, reach].mean(axis=0), goal, (w, h), n, checker)
        if taken is None:
            continue
        end, cost = _assigned(cells[reach][taken], D[:, reach][:, taken], power)
        key = (-round(metrics.coverage_value(scenario, end, goal=goal), 9), cost)
        if key[0] < 0 and (best_key is None or key < best_key) and checker.is_valid_config(end):
            best, best_key = end, key
    return best


def _cover_lattice(goal, footprint, spacing, n: int, checker) -> np.ndarray:
    """Lattice cells (m, 2) ``spacing`` apart, aligned with the goals' lower-left corner
    (a footprint's half inside it), over the goals' box and room round it for a compact
    team of n, their centres where the checker lets a MAV stand (rules 1 and 2)."""
    (w, h), (sx, sy) = footprint, spacing
    gx0, gy0, gx1, gy1 = goal.bounds
    pad = max(w, h) + max(sx, sy) * np.ceil(np.sqrt(n))
    xs = gx0 + w / 2 + sx * np.arange(-np.ceil(pad / sx), np.ceil((gx1 - gx0 + pad) / sx) + 1)
    ys = gy0 + h / 2 + sy * np.arange(-np.ceil(pad / sy), np.ceil((gy1 - gy0 + pad) / sy) + 1)
    cells = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    return cells[checker.mav_motions_valid(cells, cells)]


def _greedy_cover(cells: np.ndarray, score: np.ndarray, goal, footprint, n: int, checker) -> np.ndarray | None:
    """Indices of n cells, each adding the most coverage value on a raster of the goals
    (ties: the least ``score``), each next to one taken; None if too few."""
    if len(cells) < n:
        return None
    w, h = footprint
    gx0, gy0, gx1, gy1 = goal.bounds
    res = min(w, h) / COVER_RASTER
    rx = gx0 + res * (np.arange(int(np.ceil((gx1 - gx0) / res))) + 0.5)
    ry = gy0 + res * (np.arange(int(np.ceil((gy1 - gy0) / res))) + 0.5)
    RX, RY = np.meshgrid(rx, ry, indexing="ij")
    inside = shapely.contains_xy(goal, RX, RY).astype(float) * res * res
    # Each cell's footprint as an index block [i0, i1) x [j0, j1) of the raster.
    i0 = np.clip(np.ceil((cells[:, 0] - w / 2 - gx0) / res - 0.5), 0, len(rx)).astype(int)
    i1 = np.clip(np.floor((cells[:, 0] + w / 2 - gx0) / res - 0.5) + 1, 0, len(rx)).astype(int)
    j0 = np.clip(np.ceil((cells[:, 1] - h / 2 - gy0) / res - 0.5), 0, len(ry)).astype(int)
    j1 = np.clip(np.floor((cells[:, 1] + h / 2 - gy0) / res - 0.5) + 1, 0, len(ry)).astype(int)
    i1, j1 = np.maximum(i1, i0), np.maximum(j1, j0)
    count = np.zeros_like(inside)

    def take(options):
        # What each option adds, log2(2 + c) - log2(1 + c) over its block (an integral image).
        table = np.zeros((len(rx) + 1, len(ry) + 1))
        table[1:, 1:] = np.cumsum(np.cumsum(inside * (np.log2(2 + count) - np.log2(1 + count)), 0), 1)
        a, b, c, e = i0[options], i1[options], j0[options], j1[options]
        adds = table[b, e] - table[a, e] - table[b, c] + table[a, c]
        top = options[adds >= adds.max() - 1e-9 * (1 + adds.max())]
        k = int(top[np.argmin(score[top])])
        count[i0[k]:i1[k], j0[k]:j1[k]] += 1
        return k

    return _grow(checker.edges_among(cells), n, checker, take)


def coordinate(routes: list[np.ndarray], checker, paths: ShortestPaths, *, rng: np.random.Generator,
               stride: float = STRIDE, patience: int = PATIENCE,
               budget: int | None = None) -> tuple[np.ndarray, int, int]:
    """A feasible joint path along the routes (see module, step 3), within ``budget`` joint
    steps (default: 50 per stride of the longest route and per MAV, and 1000).

    Returns W (r, n, 2), the joint steps tried and the places swapped. A MAV that stands
    at its place in the way of another's route there trades places with it (the standing
    MAV flies on to the other's place, the other to the freed one; as in goal swapping for
    multi-agent paths), since no waiting lets the other pass.
    """
    routes = list(routes)
    R = _Routes(routes)
    n = len(routes)
    s = np.zeros(n)
    # A shared clock paces the team: MAV i is due at s = (tau - t0_i) v_i on its route; the
    # first routes take the clock from 0 to 1 (all arrive together), a traded route starts
    # at the present time at the fastest speed. Each step takes the clock `lead` paces past
    # the MAV furthest behind its due, so the team keeps its shape; stuck, it lets more.
    t0, v = np.zeros(n), np.maximum(R.length, 1e-12)
    W = [R.at(s)]
    rounds, stuck, lead, swaps = 0, 0, 1, 0
    I, J = np.triu_indices(n, 1)
    budget = budget or 50 * (int(R.length.max() / stride) + n) + 1000
    while np.any(s < R.length - 1e-12):
        rounds += 1
        L = R.length
        if rounds > budget:
            raise SwarmpathError(f"deploy planner: no formation reached within {budget} joint steps")
        done = s >= L - 1e-12
        due = np.where(done, np.inf, t0 + s / v)  # each MAV's time on the clock
        clock, pace = due.min(), stride / v.max()
        q0 = W[-1]
        # Pairs that may meet within one step (each MAV moves at most `stride`).
        near = np.linalg.norm(q0[I] - q0[J], axis=1) < checker.min_separation + 2 * stride
        # Proposals for LEADS clock leads at once; the least lead that moves anyone wins.
        bend = R.next_bend(s)
        targets = [np.maximum(np.minimum(np.minimum(np.minimum(
            L, np.maximum(clock + (lead + extra) * pace - t0, 0.0) * v), s + stride), bend), s) for extra in range(LEADS)]
        # Everyone at full stride moves furthest; most steps need nothing else.
        q1 = R.at(targets[0])
        if np.any(targets[0] > s + 1e-12) and checker.is_valid_motion(q0, q1):
            s = targets[0]
            W.append(q1)
            stuck, lead = 0, 1
            continue
        proposals, leads = [], []
        for extra, target in enumerate(targets):
            batch = _proposals(s, target, due, R, checker, I[near], J[near], rng)
            proposals += batch
            leads += [extra] * len(batch)
        Q1 = R.at(np.stack(proposals))
        ok = checker.is_valid_motions(np.broadcast_to(q0, Q1.shape), Q1)
        gain = np.array([np.sum(p - s) for p in proposals])
        moved = ok & (gain > 1e-12)
        if moved.any():
            first = min(np.array(leads)[moved])
            k = int(np.argmax(np.where(moved & (np.array(leads) == first), gain, -1.0)))
            stuck, lead = 0, 1
            s = proposals[k]
            W.append(Q1[k])
            continue
        stuck += 1
        lead += LEADS  # let the leaders run further ahead of the last
        traded = _swap_blocking(routes, s, R, q0, checker, paths) if stuck > 1 else None
        if traded is not None:
            swaps += 1
            traded = list(traded)
            R = _Routes(routes)
            s[traded] = 0.0  # their new routes start where they are
            t0[traded], v[traded] = clock, v.max()
            stuck, lead = 0, 1
            continue
        if stuck > patience:
            raise SwarmpathError(
                f"deploy planner: the team stalled {np.count_nonzero(s < L - 1e-12)} MAVs short of the formation")
    return np.array(W), rounds, swaps


def _swap_blocking(routes, s, R, q, checker, paths) -> tuple[int, int] | None:
    """Trade places between a MAV standing at its end in the way of another's route and that other.

    Rewrites ``routes`` in place (both new routes start where the two MAVs are now);
    returns the pair that traded, or None.
    """
    done = s >= R.length - 1e-12
    standing = q[done][None]
    for j in np.flatnonzero(~done):
        rest = np.vstack([q[j], R.pts[j][R.cum[j] > s[j]], R.pts[j][-1:]])
        # In the way: flying the rest of its route past a standing MAV, j breaks separation.
        near = ~checker.pair_motions_valid(rest[:-1, None], rest[1:, None], standing, standing).all(axis=0)
        if near.any():
            i = np.flatnonzero(done)[np.argmax(near)]
            new = paths.routes(np.stack([q[i], q[j]]), np.stack([routes[j][-1], routes[i][-1]]))
            if any(r is None for r in new):
                continue
            routes[i], routes[j] = new
            return int(i), int(j)
    return None


def _proposals(s, target, due, R, checker, I, J, rng) -> list[np.ndarray]:
    """Candidate progress vectors for one joint step (see module, step 3).

    ``due`` (n,) is each MAV's time on the team's clock; ``I, J`` the pairs near enough
    to meet in one step.
    """
    A0 = R.at(s)
    half = s + 0.5 * (target - s)
    apart = [_held_apart(s, target, A0, R, checker, I, J, ahead=ahead) for ahead in (True, False)]
    out = [target, half, *apart]
    # The MAVs furthest ahead wait as well (localization: the tail catches up).
    order = np.argsort(due)  # behind first
    for p0 in (target, *apart):
        movers = order[(p0 > s + 1e-12)[order]]
        for f in (0.75, 0.5, 0.25, 0.0):
            keep = movers[: max(1, int(np.ceil(f * movers.size)))]
            p = s.copy()
            p[keep] = p0[keep]
            out.append(p)
    for k in range(RANDOM_PROPOSALS):
        wait = rng.random(len(s)) < rng.uniform(0.2, 0.6)
        out.append(np.where(wait, s, apart[k % 2]))
    return out


def _held_apart(s, target, A0, R, checker, I, J, *, ahead: bool) -> np.ndarray:
    """Progress with MAVs held until no pair's motions break separation.

    Of a pair of movers that collide, the one ahead (less of its route to go: in a file
    along one route, the one in front) waits (``ahead``) or the one behind; a mover that
    collides with a waiting MAV waits too.
    """
    togo = R.length - s
    p = target.copy()
    for _ in range(len(s)):  # each round holds one more MAV at least: a pair both held is still, valid
        A1 = R.at(p)
        bad = ~checker.pair_motions_valid(A0[I], A1[I], A0[J], A1[J])
        if not bad.any():
            break
        held = p <= s
        new = np.zeros_like(held)
        for a, b in zip(I[bad], J[bad]):
            if (held[a] and held[b]) or new[a] or new[b]:
                continue  # a pair with a MAV held just now is judged again next round
            if held[a] or held[b]:
                new[b if held[a] else a] = True
            else:
                new[a if (togo[a] < togo[b]) == ahead else b] = True
        p = np.where(held | new, s, p)
    return p


def merge_steps(W: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """W without configurations that lie on the joint segment between their neighbours.

    A configuration ``W[k] = (1 - t) W[k-1] + t W[k+1]`` with one t for every MAV is
    passed by the joint segment ``W[k-1] -> W[k+1]`` at the same instant anyway: dropping
    it changes neither the motion nor its feasibility, only the count the later stages
    have to work through (a team in free flight takes many equal steps).
    """
    keep = [W[0]]
    for k in range(1, len(W) - 1):
        a, b, c = keep[-1], W[k], W[k + 1]
        d = c - a
        dd = np.einsum("ij,ij->", d, d)
        t = np.einsum("ij,ij->", b - a, d) / dd if dd > 0 else 0.0
        if not (0 < t < 1 and np.abs((1 - t) * a + t * c - b).max() <= tol):
            keep.append(b)
    keep.append(W[-1])
    return np.array(keep)


def one_way(routes: list[np.ndarray], start: np.ndarray, end: np.ndarray, checker, paths: ShortestPaths) -> list[np.ndarray]:
    """Routes that pass wide obstacles on the same side as the team's middle MAV's route.

    Shortest routes from a wide team split around an obstacle in its way, and halves
    more than ``max_range`` apart cannot keep the team's graph connected. A route that
    encloses with the middle MAV's route (the spine) obstacle wider than the range
    is replaced by shortest paths from its start through the spine's bends to its end.
    """
    union = checker.union
    c = int(np.argmin(np.linalg.norm(start - start.mean(axis=0), axis=1)))
    spine = routes[c]
    bends = spine[1:-1]
    if union is None or len(bends) == 0:
        return routes
    out = list(routes)
    for i, route in enumerate(routes):
        loop = shapely.make_valid(shapely.Polygon(np.vstack([route, spine[::-1]])))
        between = shapely.intersection(loop, union)
        x0, y0, x1, y1 = between.bounds if not between.is_empty else (0, 0, 0, 0)
        if max(x1 - x0, y1 - y0) <= checker.max_range:
            continue
        legs = paths.routes(np.vstack([start[i], bends]), np.vstack([bends, end[i]]))
        if all(leg is not None for leg in legs):
            joined = np.vstack([legs[0]] + [leg[1:] for leg in legs[1:]])
            keep = np.concatenate([[True], np.linalg.norm(np.diff(joined, axis=0), axis=1) > 1e-9])
            out[i] = joined[keep]
    return out


def _routes_to(scenario, checker, paths: ShortestPaths, start: np.ndarray, power: int):
    """The formation assigned on lengths to the ``power`` and each MAV's shortest route to its place."""
    end = choose_end(scenario, checker, paths, power)
    routes = paths.routes(start, end)
    if any(r is None for r in routes):
        raise SwarmpathError(f"{scenario.source}: deploy planner: some MAV has no free path to its place")
    return end, routes


def _route_sets(scenario, checker, paths: ShortestPaths, start: np.ndarray, first):
    """Route sets to coordinate, in turn, each made only when the ones before it stalled:
    per assignment of :data:`ASSIGNMENT_POWERS` (a formation already tried is skipped;
    ``first`` is the first power's end and routes), round wide obstacles on one side
    first (where that differs), then the shortest."""
    ends = []
    for power in ASSIGNMENT_POWERS:
        end, routes = first if power == ASSIGNMENT_POWERS[0] else _routes_to(scenario, checker, paths, start, power)
        if any(np.array_equal(end, e) for e in ends):
            continue
        ends.append(end)
        spine = one_way(routes, start, end, checker, paths)
        if any(a is not b for a, b in zip(spine, routes)):
            yield spine
        yield routes


def _attempts(scenario, checker, paths: ShortestPaths, start: np.ndarray, rng):
    """Ways to the formation, in turn, each made only when the ones before it failed:
    each returns (W, joint steps, how). Along the MAVs' own routes first, then waypoint
    formations; the other way round when the team does not stay connected in step on
    its routes (see module, step 4); in file before the routes in full where MAVs meet
    on them (step 5), last elsewhere."""
    first = _routes_to(scenario, checker, paths, start, ASSIGNMENT_POWERS[0])

    def formations():
        W, rounds, flown = fly_formations(start, first[0], checker, paths, rng=rng)
        return W, rounds, f"through {flown} waypoint formations"

    def along(routes, budget=None):
        W, rounds, swaps = coordinate(routes, checker, paths, rng=rng, budget=budget)
        return W, rounds, f"along the MAVs' routes ({swaps} places traded)"

    def in_file():
        end = file_end(scenario, checker, paths, start)
        W, rounds = file_attempt(start, first[0] if end is None else end, checker, paths)
        return W, rounds, "in file"

    wide = not in_step_connected(first[1], checker)
    # Routes whose MAVs meet flown in step meet in a door or an aisle narrower than the
    # team: in file first (and last wherever else).
    crowded = not in_step_separated(first[1], checker)
    if wide:
        yield formations
    if crowded:  # a few MAVs wait their turn along their routes at once, a crowd does not
        longest = max(float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1))) for r in first[1])
        yield lambda: along(first[1], budget=2 * (int(np.ceil(longest / STRIDE)) + len(start)))
        yield in_file
    for routes in _route_sets(scenario, checker, paths, start, first):
        yield lambda routes=routes: along(routes)
    if not wide:
        yield formations
    if not crowded:
        yield in_file


def in_step_separated(routes: list[np.ndarray], checker, samples: int = 100) -> bool:
    """Whether the MAVs keep separation (the checker's rule 3, every pair) at ``samples``
    instants flying their routes in step (as :func:`in_step_connected`): where the routes
    meet in a door or an aisle they do not. A forecast, not a certificate."""
    R = _Routes(routes)
    P = R.at(np.linspace(0.0, 1.0, samples + 1)[:, None] * R.length[None])
    I, J = np.triu_indices(len(routes), 1)
    return bool(checker.pair_motions_valid(P[:, I], P[:, I], P[:, J], P[:, J]).all())


def file_end(scenario, checker, paths: ShortestPaths, start: np.ndarray) -> np.ndarray | None:
    """A compact formation (n, 2) for the file: n cells of one of :func:`lattices`, nearest
    the team first, each a lattice neighbour of one taken
    (:func:`~swarmpath.planning.deploy_file.neighbour_links`), so links in it keep the
    slack of a cell's spacing to the range; the lattice of least mean length kept. None
    where no lattice holds n so."""
    n = len(start)
    best, best_cost = None, np.inf
    for cells in lattices(scenario, checker):
        D = paths.distances(start, cells).mean(axis=0)
        cells, D = cells[np.isfinite(D)], D[np.isfinite(D)]
        if len(cells) < n:
            continue
        taken = _grow(neighbour_links(cells, checker), n, checker, lambda options: options[np.argmin(D[options])])
        if taken is not None and D[taken].sum() < best_cost and checker.is_valid_config(cells[taken]):
            best, best_cost = cells[taken], D[taken].sum()
    return best


def file_attempt(start: np.ndarray, end: np.ndarray, checker, paths: ShortestPaths) -> tuple[np.ndarray, int]:
    """The team flown in file into the formation's cells (:mod:`swarmpath.planning.deploy_file`):
    W (r, n, 2) and the joint steps tried."""
    entry = int(np.argmin(paths.distances(start, end).min(axis=0)))  # the cell nearest the team
    tree = cell_tree(end, entry, checker)
    rank, cells = file_order(paths.distances(start, end[entry][None])[:, 0], tree)
    heads = paths.routes(start, np.repeat(end[entry][None], len(start), axis=0))
    if any(r is None for r in heads):
        raise SwarmpathError("deploy planner: some MAV has no free path to the formation")
    routes = [None] * len(start)
    for mav, cell in zip(rank, cells):  # to the entry, then down the tree
        routes[mav] = np.vstack([heads[mav], tree.path(cell)[1:]])
    return fly_file(routes, rank, end[entry], checker, stride=STRIDE)


def in_step_connected(routes: list[np.ndarray], checker, samples: int = 100) -> bool:
    """Whether the team keeps rule 4 at ``samples`` instants flying its routes in step,
    each MAV the same share of its own route (separation and waiting left aside): the
    routes of a team wider than the range that split round an obstacle do not, and no
    waiting joins the two streams in the obstacle's wake (see module, step 4). A
    forecast, not a certificate."""
    R = _Routes(routes)
    P = R.at(np.linspace(0.0, 1.0, samples + 1)[:, None] * R.length[None])
    return bool(checker.localization_valid(P, P).all())


def spine(a: np.ndarray, b: np.ndarray, clearance: float, checker, paths: ShortestPaths) -> np.ndarray | None:
    """A shortest path a -> b keeping ``clearance`` from obstacles and bounds where it can.

    Tried in route space shrunk by the clearance, half, a quarter, then not at all: the
    first that joins its points nearest a and b is returned, with straight legs from a
    and to b; None where even route space does not join them. Only a guide: the
    formations along it lie in route space whatever the legs cross.
    """
    for c in (clearance, clearance / 2, clearance / 4, 0.0):
        space = _shrunk(paths, checker, c) if c > 0 else paths
        if space.space.is_empty:
            continue
        ends = [np.asarray(shapely.ops.nearest_points(space.space, shapely.points(p))[0].coords[0]) for p in (a, b)]
        route = space.routes(ends[0][None], ends[1][None])[0]
        if route is not None:
            return np.vstack([a, route, b])
    return None


def formation_at(p: np.ndarray, n: int, spacing: float, checker, spaces: list[ShortestPaths]) -> np.ndarray | None:
    """n cells of a square lattice ``spacing`` apart round p (n, 2), nearest first along
    free paths (:func:`grow_formation`: connected); None if there are too few.

    The lattice is p's own, so formations at points with no obstacle near are translates
    of one another. Cells lie in the first of ``spaces`` (route space shrunk by a
    clearance, then route space itself) that has enough of them in reach of p, in a
    window of 1.5 times the radius the cells need, doubled while too few (a wall or
    passage thins them out).
    """
    for paths in spaces:
        if paths.space.is_empty:  # shrunk by more than the map's widest passage
            continue
        point = shapely.points(p)
        q = p if shapely.covers(paths.space, point) else \
            np.asarray(shapely.ops.nearest_points(paths.space, point)[0].coords[0])
        radius = spacing * (1.5 * np.sqrt(n / np.pi) + 2)
        for _ in range(3):
            m = int(np.ceil(radius / spacing))
            g = np.arange(-m, m + 1) * spacing
            O = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
            P = q + O[np.einsum("ij,ij->i", O, O) <= radius ** 2]
            P = P[shapely.covers(paths.space, shapely.points(P))]
            d = np.linalg.norm(P - q, axis=1)
            seen = shapely.covers(paths.space, shapely.linestrings(np.stack([np.broadcast_to(q, P.shape), P], axis=1)))
            if not seen.all():  # round an obstacle: the free path's length
                d[~seen] = paths.distances(q[None], P[~seen])[0]
            P, d = P[np.isfinite(d)], d[np.isfinite(d)]
            taken = grow_formation(P, d, n, checker)
            if taken is not None:
                return P[taken]
            radius *= 2
    return None


def _hop(q: np.ndarray, cells: np.ndarray, checker, paths: ShortestPaths, rng, *,
         coordinated: bool) -> tuple[np.ndarray, int] | None:
    """A feasible joint path from q to the cells (assigned), and the joint steps tried.

    Straight, on the squared distances' assignment (C-CAPT), where the checker accepts
    it; otherwise, if ``coordinated``, along shortest routes on the squared lengths'
    assignment (:func:`coordinate`, which raises where the team stalls); else None."""
    E = np.linalg.norm(q[:, None] - cells[None], axis=-1)
    _, cols = linear_sum_assignment(E ** 2)
    if checker.is_valid_motion(q, cells[cols]):
        return np.stack([q, cells[cols]]), 1
    if not coordinated:
        return None
    _, cols = linear_sum_assignment(paths.distances(q, cells) ** 2)
    routes = paths.routes(q, cells[cols])
    if any(r is None for r in routes):
        raise SwarmpathError("deploy planner: a waypoint formation is out of some MAV's reach")
    W, rounds, _ = coordinate(routes, checker, paths, rng=rng)
    return W, rounds


def fly_formations(start: np.ndarray, end: np.ndarray, checker, paths: ShortestPaths, *, rng,
                   hop: float = HOP) -> tuple[np.ndarray, int, int]:
    """The team flown as a compact group along a spine to the end formation (see module, step 4).

    Returns W (r, n, 2), the joint steps tried and the waypoint formations flown through.
    """
    n = len(start)
    spacing = FORMATION_SPACING * checker.min_separation
    a = start[np.argmin(np.linalg.norm(start - start.mean(axis=0), axis=1))]
    b = end[np.argmin(np.linalg.norm(end - end.mean(axis=0), axis=1))]
    guide = spine(a, b, spacing * (np.sqrt(n / np.pi) + 1), checker, paths)
    if guide is None:
        raise SwarmpathError("deploy planner: no free path joins the team's middle to the formation's")
    seg = np.linalg.norm(np.diff(guide, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])

    def point(s):
        k = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
        t = (s - cum[k]) / seg[k] if seg[k] > 0 else 0.0
        return (1 - t) * guide[k] + t * guide[k + 1]

    # Cells a hop's half from obstacles: a straight move of at most a hop between two of
    # them stays clear of every obstacle (each point of it is within half a hop of an end).
    spaces = [_shrunk(paths, checker, hop / 2), paths]
    formations = {}

    def formation(s):  # the end formation at the spine's end
        if s not in formations:
            formations[s] = end if s >= cum[-1] else formation_at(point(s), n, spacing, checker, spaces)
        return formations[s]

    todo = list(np.linspace(0.0, cum[-1], max(1, int(np.ceil(cum[-1] / hop))) + 1)[:0:-1])  # a stack, nearest last
    W, q, here, rounds, flown = [start[None]], start, 0.0, 0, 0
    while todo:
        s = todo[-1]
        if formation(s) is None:
            todo.pop()
            continue  # the next formation's hop is longer
        piece = _hop(q, formation(s), checker, paths, rng, coordinated=s - here <= hop / 2 ** SUBDIVISIONS)
        if piece is None:  # the straight hop refused: a shorter one first, where there is a formation half-way
            mid = (here + s) / 2
            if formation(mid) is not None:
                todo.append(mid)
                continue
            piece = _hop(q, formation(s), checker, paths, rng, coordinated=True)
        todo.pop()
        W.append(piece[0][1:])
        q, here, rounds, flown = piece[0][-1], s, rounds + piece[1], flown + (s < cum[-1])
    return np.concatenate(W), rounds, flown


def _shrunk(paths: ShortestPaths, checker, clearance: float) -> ShortestPaths:
    """Route space shrunk by ``clearance`` (obstacles and bounds), as shortest paths."""
    space = shapely.difference(paths.space, shapely.buffer(shapely.boundary(paths.space), clearance,
                                                           join_style="mitre", mitre_limit=10.0))
    return ShortestPaths(checker.scenario, space=shapely.normalize(space))


def deploy(scenario, checker, *, rng: np.random.Generator | None = None,
           paths: ShortestPaths | None = None) -> PlanResult:
    """Plan a feasible path to a formation of ideal coverage value, or where the goals are
    too small for n footprints of the best coverage value it finds (see module).

    ``paths``: the checker's :func:`route_space`, if made already (a mission re-plans in one
    world many times; the visibility graph is the world's, not the start's).

    Raises
    ------
    SwarmpathError
        one line: the start is infeasible, the goals hold no connected formation of n
        disjoint footprints that keeps the rules, some MAV has no route, or the team stalls.
    """
    t0 = time.perf_counter()
    rng = rng if rng is not None else np.random.default_rng(0)
    checks0 = checker.n_motion_checks
    start = np.asarray(scenario.team.start, dtype=float)
    if not checker.is_valid_config(start):
        v = checker.config_violations(start)[0]
        raise SwarmpathError(f"{scenario.source}: team.start is infeasible: {v.describe(with_index=False)}")
    paths = paths if paths is not None else route_space(checker)
    failure = None
    for attempt in _attempts(scenario, checker, paths, start, rng):
        try:
            W, rounds, how = attempt()
            break
        except SwarmpathError as exc:
            failure = exc
    else:
        raise failure
    W = merge_steps(W)
    w, h = scenario.camera.footprint
    value, ideal = metrics.coverage_value(scenario, W[-1]), scenario.n * w * h
    status, kind = PlanStatus.IDEAL, "ideal coverage"
    if value < ideal * (1 - 1e-9):  # the goals hold fewer than n footprints (best_coverage_end)
        status, kind = PlanStatus.BEST_COVERAGE, f"the best coverage it found ({value:.3f} of ideal {ideal:.3f} m^2)"
    return PlanResult(
        W=W, tree_nodes=W.copy(), tree_parent=np.arange(len(W)) - 1, iterations=rounds, nodes=len(W),
        checks=checker.n_motion_checks - checks0, time_s=time.perf_counter() - t0, coverage_value=value,
        ideal_value=ideal, reached_goal=True, status=status,
        message=f"deployed {scenario.n} MAVs to a formation of {kind} in {rounds} joint steps {how}",
        planner="deploy",
    )
