"""Plan metrics exactly as FORMATS.md defines them: length, lower bound, coverage."""

from __future__ import annotations

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment

from swarmpath.geometry.visibility import ShortestPaths
from swarmpath.scenario.model import Scenario


def length(W: np.ndarray) -> float:
    """Total length flown by the team along a joint path (r, n, 2), m."""
    W = np.asarray(W, dtype=float)
    return float(np.linalg.norm(np.diff(W, axis=0), axis=-1).sum())


def lower_bound(scenario: Scenario, W: np.ndarray, *, paths: ShortestPaths | None = None) -> float:
    """Least total of free-space shortest paths from the starts to the plan's final positions.

    Minimised over assignments of MAVs to the final positions (MAVs are interchangeable),
    with ``scipy.optimize.linear_sum_assignment``; ``paths`` may be passed to reuse its
    visibility graph. Returns inf if some final position is unreachable (outside free
    space, or cut off from the starts).
    """
    paths = paths or ShortestPaths(scenario)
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


def coverage_value(scenario: Scenario, q: np.ndarray, *, goal: shapely.Geometry | None = None) -> float:
    """Integral over the goal areas of ``log2(1 + c(x))``, c the footprints covering x, m^2.

    Exact: the footprints' edges cut the plane into a grid of cells, each covered by a
    constant number of footprints; each covered cell contributes its area inside the
    goal region times ``log2(1 + count)``.
    """
    goal = goal if goal is not None else goal_region(scenario)
    w, h = scenario.camera.footprint
    q = np.asarray(q, dtype=float)
    x0, x1 = q[:, 0] - w / 2, q[:, 0] + w / 2
    y0, y1 = q[:, 1] - h / 2, q[:, 1] + h / 2
    gx0, gy0, gx1, gy1 = goal.bounds
    xs = np.unique(np.clip(np.concatenate([x0, x1]), gx0, gx1))
    ys = np.unique(np.clip(np.concatenate([y0, y1]), gy0, gy1))
    if xs.size < 2 or ys.size < 2:
        return 0.0
    cx = 0.5 * (xs[:-1] + xs[1:])
    cy = 0.5 * (ys[:-1] + ys[1:])
    inside_x = (x0[None, :] < cx[:, None]) & (cx[:, None] < x1[None, :])  # (cells in x, n)
    inside_y = (y0[None, :] < cy[:, None]) & (cy[:, None] < y1[None, :])
    count = inside_x.astype(np.int32) @ inside_y.T.astype(np.int32)  # (cells x, cells y)
    ix, iy = np.nonzero(count)
    if ix.size == 0:
        return 0.0
    cells = shapely.box(xs[ix], ys[iy], xs[ix + 1], ys[iy + 1])
    area = shapely.area(shapely.intersection(cells, goal))
    return float(np.sum(area * np.log2(1.0 + count[ix, iy])))
