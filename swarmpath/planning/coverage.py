"""Exact ``coverage_value`` (docs/formats.md, section Metrics), fast enough to steer a search.

:func:`swarmpath.metrics.coverage_value` is exact but builds Shapely boxes for every
cell, about a millisecond per configuration. The planner asks for the value of many
candidate configurations and for the marginal gain of many single-MAV steps, so this
module computes the very same integral with arrays:

* the goal region (union of the goal areas) is split once into disjoint axis-aligned
  rectangles when all its edges are axis-aligned (every bundled scenario); the area of
  a box inside the goal is then a clipped product of interval lengths. Other goal
  shapes fall back on Shapely for that one step, still exactly;
* the value of a configuration is the cell decomposition of ``metrics.coverage_value``,
  vectorised over many configurations at once;
* the gain of adding one footprint F to others is
  ``sum over cells of F of area(cell & goal) * (log2(2 + m) - log2(1 + m))``, m the
  others covering the cell, computed only with the others that overlap F. Since
  ``value(q) = value(q without i) + gain(F_i | others)``, comparing gains ranks the
  steps of MAV i by the value of the whole configuration, exactly.
"""

from __future__ import annotations

import numpy as np
import shapely

from swarmpath.metrics import goal_region
from swarmpath.scenario.model import Scenario


class CoverageModel:
    """Coverage value and single-footprint gains of one scenario's goal areas.

    Parameters
    ----------
    scenario : Scenario
        its goal areas and camera footprint (w, h), m, are used.

    Examples
    --------
    >>> from swarmpath.scenario.io import scenario_from_mapping
    >>> s = scenario_from_mapping({"world": {"bounds": [0, 0, 10, 10],
    ...     "goal_areas": [[[0, 0], [4, 0], [4, 4], [0, 4]]]},
    ...     "team": {"start": [[1, 1], [2, 1]]},
    ...     "constraints": {"min_separation": 0.5, "max_range": 4}})
    >>> m = CoverageModel(s)
    >>> q = np.array([[1.0, 1.0], [1.5, 1.0]])  # 0.5 m^2 seen twice, 1 m^2 once
    >>> bool(abs(m.value(q) - (0.5 * np.log2(3) + 1.0)) < 1e-12)
    True
    >>> float(m.gains(np.array([[3.0, 3.0]]), q[None])[0])  # new, unseen ground
    1.0
    """

    def __init__(self, scenario: Scenario):
        self.goal = goal_region(scenario)
        shapely.prepare(self.goal)
        self.w, self.h = (float(v) for v in scenario.camera.footprint)
        self.half = np.array([self.w / 2, self.h / 2])
        #: n footprints, disjoint, inside the goal: the best value there can be, m^2.
        self.ideal = scenario.n * self.w * self.h
        self.rects = _rectangles(self.goal)  # (R, 4) xmin, ymin, xmax, ymax, or None

    # ------------------------------------------------------------------ areas

    def box_area(self, x0, y0, x1, y1) -> np.ndarray:
        """Area of each axis-aligned box ``[x0, x1] x [y0, y1]`` inside the goal region, m^2."""
        x0, y0, x1, y1 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x0, y0, x1, y1)))
        if self.rects is not None:
            r = self.rects
            ox = np.clip(np.minimum(x1[..., None], r[:, 2]) - np.maximum(x0[..., None], r[:, 0]), 0.0, None)
            oy = np.clip(np.minimum(y1[..., None], r[:, 3]) - np.maximum(y0[..., None], r[:, 1]), 0.0, None)
            return (ox * oy).sum(axis=-1)
        out = np.zeros(x0.shape)
        live = (x1 > x0) & (y1 > y0)
        if live.any():
            boxes = shapely.box(x0[live], y0[live], x1[live], y1[live])
            out[live] = shapely.area(shapely.intersection(boxes, self.goal))
        return out

    def _cell_areas(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Goal area of every cell of the grids with sorted edges xs (M, a+1), ys (M, b+1): (M, a, b)."""
        if self.rects is not None:
            r = self.rects
            ox = np.clip(np.minimum(xs[:, 1:, None], r[:, 2]) - np.maximum(xs[:, :-1, None], r[:, 0]), 0.0, None)
            oy = np.clip(np.minimum(ys[:, 1:, None], r[:, 3]) - np.maximum(ys[:, :-1, None], r[:, 1]), 0.0, None)
            return np.einsum("mar,mbr->mab", ox, oy)
        return self.box_area(xs[:, :-1, None], ys[:, None, :-1], xs[:, 1:, None], ys[:, None, 1:])

    def footprint_areas(self, P: np.ndarray) -> np.ndarray:
        """Goal area under the footprint centred at each point P (..., 2), m^2."""
        P = np.asarray(P, dtype=float)
        lo, hi = P - self.half, P + self.half
        return self.box_area(lo[..., 0], lo[..., 1], hi[..., 0], hi[..., 1])

    def touches(self, Q: np.ndarray) -> np.ndarray:
        """Whether some footprint of each configuration Q (M, n, 2) overlaps a goal area (positive area)."""
        return (self.footprint_areas(Q) > 0).any(axis=-1)

    def goal_distance(self, P: np.ndarray) -> np.ndarray:
        """Distance from each point P (..., 2) to the goal region (0 inside), m."""
        P = np.asarray(P, dtype=float)
        return shapely.distance(shapely.points(P.reshape(-1, 2)), self.goal).reshape(P.shape[:-1])

    # ------------------------------------------------------------------ values

    def value(self, q: np.ndarray) -> float:
        """``metrics.coverage_value`` of one configuration q (n, 2), m^2."""
        return float(self.values(np.asarray(q, dtype=float)[None])[0])

    def values(self, Q: np.ndarray) -> np.ndarray:
        """``metrics.coverage_value`` of each configuration Q (M, n, 2): (M,), m^2.

        The footprint edges cut the plane into cells each covered by a constant number
        c of footprints; each contributes ``area(cell & goal) * log2(1 + c)``.
        """
        Q = np.asarray(Q, dtype=float)
        if Q.shape[0] == 0:
            return np.zeros(0)
        lo, hi = Q - self.half, Q + self.half  # (M, n, 2)
        xs = np.sort(np.concatenate([lo[..., 0], hi[..., 0]], axis=1), axis=1)  # (M, 2n)
        ys = np.sort(np.concatenate([lo[..., 1], hi[..., 1]], axis=1), axis=1)
        count = _counts(xs, ys, lo, hi, np.ones(Q.shape[:2], dtype=bool))
        area = self._cell_areas(xs, ys)
        return np.einsum("mab,mab->m", area, np.log2(1.0 + count))

    def gains(self, P: np.ndarray, others: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Value added by one more footprint at each P (M, 2), given others (M, m, 2).

        Parameters
        ----------
        P : (M, 2) centres of the new footprints, m
        others : (M, m, 2) centres of the footprints already there, m
        mask : (M, m) bool, optional
            which of ``others`` count (default: all).

        Returns
        -------
        (M,) ``value(others + P) - value(others)``, m^2, exactly.
        """
        P = np.asarray(P, dtype=float)
        others = np.asarray(others, dtype=float)
        M = P.shape[0]
        if M == 0:
            return np.zeros(0)
        rel = np.all(np.abs(others - P[:, None, :]) < 2 * self.half, axis=-1)  # footprints overlap
        if mask is not None:
            rel &= mask
        m = int(rel.sum(axis=1).max()) if others.shape[1] else 0
        blo, bhi = P - self.half, P + self.half  # (M, 2)
        if m == 0:
            return self.box_area(blo[:, 0], blo[:, 1], bhi[:, 0], bhi[:, 1])
        pick = np.argsort(~rel, axis=1, kind="stable")[:, :m]
        rows = np.arange(M)[:, None]
        O = others[rows, pick]  # (M, m, 2) the overlapping ones first
        live = rel[rows, pick]
        # Clip the others to the new box; absent ones collapse onto its corner (no area).
        olo = np.where(live[..., None], np.clip(O - self.half, blo[:, None], bhi[:, None]), blo[:, None])
        ohi = np.where(live[..., None], np.clip(O + self.half, blo[:, None], bhi[:, None]), blo[:, None])
        xs = np.sort(np.concatenate([blo[:, :1], bhi[:, :1], olo[..., 0], ohi[..., 0]], axis=1), axis=1)
        ys = np.sort(np.concatenate([blo[:, 1:], bhi[:, 1:], olo[..., 1], ohi[..., 1]], axis=1), axis=1)
        count = _counts(xs, ys, olo, ohi, live)
        area = self._cell_areas(xs, ys)
        weight = np.log2(2.0 + count) - np.log2(1.0 + count)
        return np.einsum("mab,mab->m", area, weight)


def _counts(xs, ys, lo, hi, live) -> np.ndarray:
    """Footprints covering each cell of the grids xs (M, a+1), ys (M, b+1): (M, a, b).

    A footprint covers a cell when the cell's centre is strictly inside it, as in
    ``metrics.coverage_value``; cells of zero width have no area and do not matter.
    """
    cx = 0.5 * (xs[:, :-1] + xs[:, 1:])
    cy = 0.5 * (ys[:, :-1] + ys[:, 1:])
    in_x = (lo[:, None, :, 0] < cx[:, :, None]) & (cx[:, :, None] < hi[:, None, :, 0]) & live[:, None, :]
    in_y = (lo[:, None, :, 1] < cy[:, :, None]) & (cy[:, :, None] < hi[:, None, :, 1])
    return np.einsum("man,mbn->mab", in_x.astype(np.float64), in_y.astype(np.float64))


def _rectangles(goal: shapely.Geometry) -> np.ndarray | None:
    """Disjoint axis-aligned rectangles whose union is ``goal``, or None if it has slanted edges.

    The distinct vertex abscissae and ordinates cut a rectilinear region into grid
    cells each wholly inside or outside it; the inside ones, merged along x within a
    row, are the rectangles.
    """
    rings = []
    for poly in shapely.get_parts(goal):
        rings.append(np.asarray(poly.exterior.coords))
        rings.extend(np.asarray(r.coords) for r in poly.interiors)
    for ring in rings:
        d = np.diff(ring, axis=0)
        if np.any((d[:, 0] != 0) & (d[:, 1] != 0)):
            return None
    xs = np.unique(np.concatenate([r[:, 0] for r in rings]))
    ys = np.unique(np.concatenate([r[:, 1] for r in rings]))
    if xs.size * ys.size > 10_000:  # a rectilinear maze: Shapely is the better tool
        return None
    cx = 0.5 * (xs[:-1] + xs[1:])
    cy = 0.5 * (ys[:-1] + ys[1:])
    inside = shapely.contains_xy(goal, cx[:, None], cy[None, :])  # (a, b)
    out = []
    for j in range(cy.size):
        i = 0
        while i < cx.size:
            if not inside[i, j]:
                i += 1
                continue
            start = i
            while i < cx.size and inside[i, j]:
                i += 1
            out.append((xs[start], ys[j], xs[i], ys[j + 1]))
    return np.array(out, dtype=float).reshape(-1, 4)
