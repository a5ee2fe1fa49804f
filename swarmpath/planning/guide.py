"""A navigation function for the planner: free-space distance to each goal area, on a grid.

The thesis's RRT samples the whole map and steers each MAV towards a random point; on a
map of shelves and doors nearly every such step runs into a wall, and the goal is found,
if at all, by chance. A navigation function says, for every point, how far a MAV still
has to fly to see a goal area, around the obstacles: its descent leads through the
passages. It is computed once per run:

* the grid covers the bounds with square cells of side ``h``, half of
  ``min_separation`` (at most ``MAX_CELL``, coarser if the map would need more than
  ``MAX_CELLS`` cells); a cell is free when its centre lies in free space (rules 1 and 2,
  :func:`~swarmpath.geometry.visibility.free_space`) eroded by a ``clearance``, so the
  guide keeps to the middle of passages the team can use and ignores slits it cannot;
* the sources of goal area g are the free cells whose camera footprint overlaps g (a
  MAV there reaches the goal in the planner's sense);
* distances are Dijkstra's over the 8-connected free cells (``scipy.sparse.csgraph``),
  one field per goal area, so a team can be sent to one goal rather than split between
  several; cells between the eroded and the true free space take the value of the
  nearest free cell plus the distance to it, so a MAV near a wall is drawn back to the
  middle, and cells a MAV may not take (in or near obstacles) are ``inf``, so no step
  into a wall looks like a short cut.

* the *route* to goal g is the grid's shortest path from the team's start; a second
  Dijkstra from all its cells gives every cell its way to the route (along free space)
  and the route cell it arrives at, so that "distance to go along the route" is that
  cell's distance to the goal plus ``detour`` times the way to the route. In a
  warehouse many aisles are nearly as short as the shortest; MAVs that each descend
  the plain distance spread over several, with shelves cutting their localization
  links, while MAVs that descend the route file down one.

Values are read by bilinear interpolation (nearest cell where a neighbour is
unreachable), in metres; ``inf`` where no free path leads to that goal. The grid's
8-neighbour metric overestimates Euclidean lengths by at most 8 %: the field guides,
the feasibility checker still decides every step.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from swarmpath.geometry.visibility import free_space

#: Largest grid, cells: one Dijkstra over it per goal area takes some 20 ms.
MAX_CELLS = 40_000
#: Coarsest cell side, m (unless the map needs more than MAX_CELLS of this size).
MAX_CELL = 0.5


class Guide:
    """Free-space distance to each goal area, and along one route to it, on a grid.

    Parameters
    ----------
    scenario : Scenario
        bounds, obstacles, ``mav_radius``, goal areas and camera footprint are used.
    clearance : float
        extra distance from obstacles and bounds, m, beyond ``mav_radius``, that the
        guide's free cells keep. When no goal can be reached so, the guide falls back
        to clearance 0 (``self.clearance`` says which was used).
    start : (2,) array, optional
        where the team starts (m): the shortest path from there to each goal is the
        *route* that :meth:`along` follows.
    detour : float
        what a metre away from the route costs in :meth:`along`, in metres of route.

    Attributes
    ----------
    reachable : (G,) bool
        whether goal area g can be reached from ``start`` (from some free cell, without).
    """

    def __init__(self, scenario, *, clearance: float = 0.0, start=None, detour: float = 2.0):
        xmin, ymin, xmax, ymax = scenario.world.bounds
        area = (xmax - xmin) * (ymax - ymin)
        # Half the separation resolves every passage the team can use (its middle, eroded
        # by the clearance, is still two cells across); finer only costs time.
        self.h = h = max(math.sqrt(area / MAX_CELLS), min(MAX_CELL, scenario.constraints.min_separation / 2))
        self.origin = np.array([xmin, ymin])
        self.shape = (max(1, int(math.ceil((xmax - xmin) / h))), max(1, int(math.ceil((ymax - ymin) / h))))
        nx, ny = self.shape
        X, Y = np.meshgrid(xmin + (np.arange(nx) + 0.5) * h, ymin + (np.arange(ny) + 0.5) * h, indexing="ij")
        space = free_space(scenario)
        half = np.asarray(scenario.camera.footprint, dtype=float) / 2 - 1e-9
        goals = [shapely.Polygon(g) for g in scenario.world.goal_areas]
        valid = _inside(space, X, Y)
        cell = self._cell(start) if start is not None else None
        for c in dict.fromkeys((clearance, 0.0)):  # the given clearance, then none
            free = _inside(space.buffer(-c), X, Y) if c > 0 else valid
            fields, routes = _fields(free, X, Y, half, goals, h, cell, detour)
            fields = np.where(valid, fields, np.inf)  # (G, nx, ny), m
            if cell is not None:
                self.reachable = np.isfinite(fields[:, cell[0], cell[1]])
            else:
                self.reachable = np.isfinite(fields).reshape(len(goals), -1).any(axis=1)
            if self.reachable.any():
                break
        self.clearance = c
        self.fields = fields
        self.routes = np.where(valid, routes, np.inf)

    @property
    def n_goals(self) -> int:
        return self.fields.shape[0]

    def distance(self, P: np.ndarray, goal: int | np.ndarray | None = None) -> np.ndarray:
        """Distance, m, from each point P (..., 2) to goal area ``goal`` (an index, or an
        array of indices broadcasting with P's leading shape), or to the nearest one (None)."""
        if goal is None:
            return self._lookup(self.fields.min(axis=0)[None], P, 0)
        return self._lookup(self.fields, P, goal)

    def along(self, P: np.ndarray, goal: int | np.ndarray) -> np.ndarray:
        """Distance to go along the route to ``goal`` (see :meth:`distance`), m: the route
        from the route point nearest along free space, plus ``detour`` times the way there.

        Every MAV of a team descending it heads for the same route, so the team files
        down one aisle instead of spreading over parallel ones with shelves between
        them (where the localization links break); without a start, the distance."""
        return self._lookup(self.routes, P, goal)

    def _cell(self, p) -> tuple[int, int]:
        i, j = np.floor((np.asarray(p, dtype=float) - self.origin) / self.h).astype(int)
        return int(np.clip(i, 0, self.shape[0] - 1)), int(np.clip(j, 0, self.shape[1] - 1))

    def _lookup(self, F: np.ndarray, P: np.ndarray, goal) -> np.ndarray:
        """Bilinear interpolation of the fields F (G, nx, ny) at P (..., 2); the nearest
        cell's value where a neighbour is unreachable."""
        P = np.asarray(P, dtype=float)
        u = (P - self.origin) / self.h - 0.5  # cell coordinates of the centres
        nx, ny = self.shape
        i0 = np.clip(np.floor(u[..., 0]).astype(np.int64), 0, max(nx - 2, 0))
        j0 = np.clip(np.floor(u[..., 1]).astype(np.int64), 0, max(ny - 2, 0))
        i1, j1 = np.minimum(i0 + 1, nx - 1), np.minimum(j0 + 1, ny - 1)
        fx = np.clip(u[..., 0] - i0, 0.0, 1.0)
        fy = np.clip(u[..., 1] - j0, 0.0, 1.0)
        g = np.broadcast_to(goal, P.shape[:-1])
        v00, v10, v01, v11 = F[g, i0, j0], F[g, i1, j0], F[g, i0, j1], F[g, i1, j1]
        with np.errstate(invalid="ignore"):
            value = (v00 * (1 - fx) + v10 * fx) * (1 - fy) + (v01 * (1 - fx) + v11 * fx) * fy
        near = F[g, np.where(fx < 0.5, i0, i1), np.where(fy < 0.5, j0, j1)]
        return np.where(np.isfinite(value), value, near)


def _inside(space, X, Y) -> np.ndarray:
    shapely.prepare(space)
    return shapely.contains_xy(space, X, Y) if not space.is_empty else np.zeros(X.shape, dtype=bool)


def _fields(free, X, Y, half, goals, h, start, detour) -> tuple[np.ndarray, np.ndarray]:
    """(G, nx, ny) distances to each goal's sources over the free cells, and along the route
    from the ``start`` cell (or None) to each, both extended to all cells."""
    nx, ny = free.shape
    out = np.full((len(goals), nx, ny), np.inf)
    along = out.copy()
    if not free.any():
        return out, along
    graph = _grid_graph(free, h)
    # Each cell outside the free ones takes its nearest free cell's value plus the way there.
    gap, (ni, nj) = ndimage.distance_transform_edt(~free, return_indices=True)
    for g, goal in enumerate(goals):
        seen = _footprint_reach(goal, half)
        shapely.prepare(seen)
        sources = np.flatnonzero((free & shapely.contains_xy(seen, X, Y)).ravel())
        if sources.size == 0:
            continue
        d, pred, _ = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
        d = np.where(free.ravel(), d, np.inf)
        out[g] = d.reshape(nx, ny)[ni, nj] + gap * h
        along[g] = out[g]
        if start is None:
            continue
        s = int(ni[start] * ny + nj[start])  # the free cell nearest to the start
        if not np.isfinite(d[s]):
            continue
        route = [s]
        while pred[route[-1]] >= 0:
            route.append(int(pred[route[-1]]))
        off, _, foot = dijkstra(graph, directed=False, indices=route, min_only=True, return_predecessors=True)
        a = np.where(free.ravel() & (foot >= 0), d[np.maximum(foot, 0)] + detour * off, np.inf)
        a[sources] = 0.0  # wherever a footprint meets the goal, the route has done its work
        along[g] = a.reshape(nx, ny)[ni, nj] + detour * gap * h
    return out, along


def _footprint_reach(goal, half) -> shapely.Geometry:
    """Centres whose footprint (half sides ``half``) overlaps ``goal``: the Minkowski sum of
    the goal with the footprint, the goal and every edge swept by the rectangle."""
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    ring = np.asarray(goal.exterior.coords)
    ends = np.stack([ring[:-1], ring[1:]], axis=1)  # (E, 2, 2)
    pts = (ends[:, :, None, :] + corners[None, None]).reshape(len(ends), 8, 2)
    hulls = shapely.convex_hull(shapely.multipoints(pts))
    return shapely.union_all([goal, *hulls])


def _grid_graph(free: np.ndarray, h: float):
    """Sparse 8-neighbour graph of the free cells (edge lengths h and h * sqrt 2), all cells indexed."""
    nx, ny = free.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, weights = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = free[max(0, -di): nx - max(0, di), max(0, -dj): ny - max(0, dj)]
        b = free[max(0, di): nx - max(0, -di), max(0, dj): ny - max(0, -dj)]
        ok = a & b
        ia = index[max(0, -di): nx - max(0, di), max(0, -dj): ny - max(0, dj)][ok]
        ib = index[max(0, di): nx - max(0, -di), max(0, dj): ny - max(0, -dj)][ok]
        rows.append(ia)
        cols.append(ib)
        weights.append(np.full(ia.size, h * math.hypot(di, dj)))
    return coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(nx * ny, nx * ny)).tocsr()
