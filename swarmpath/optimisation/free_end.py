"""A free end: the final configuration moves where the path gets shorter, keeping its coverage value.

The minimiser (:mod:`swarmpath.optimisation.fast`) keeps ``W[0]`` and ``W[-1]`` fixed, as
the thesis does; but the planner's last configuration is only one of many with the same
coverage value (an RRT often stops deep inside the goal). :func:`relax_end` moves each
MAV's end straight back towards where it came from (``W[-2]``), as far as the coverage
value does not drop (for an ideal end: its footprint stays inside the goal areas and
disjoint from the others) and the checker accepts the last segment; the minimiser then
runs again with the new end, and the two alternate while the end moves.
"""

from __future__ import annotations

import numpy as np

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker

#: Relative loss of coverage value taken as float noise, not as a loss.
VALUE_RTOL = 1e-9


def relax_end(W: np.ndarray, checker: FeasibilityChecker, *, passes: int = 3, bisections: int = 10) -> np.ndarray:
    """The path with its final configuration moved towards ``W[-2]``, MAV by MAV (see module).

    Parameters
    ----------
    W : (r, n, 2) array
        a feasible joint path, m; not modified.
    checker : FeasibilityChecker
        its scenario's goal areas and camera footprint give the coverage value; it
        certifies every moved last segment.
    passes : int
        sweeps over the MAVs (a MAV may move further once a neighbour has moved).
    bisections : int
        halvings of the step of one MAV when the whole way back is refused.

    Returns
    -------
    (r, n, 2) array
        feasible, never longer, ``W[:-1]`` unchanged, and a final coverage value no lower
        than the input's (up to :data:`VALUE_RTOL`).
    """
    W = np.array(W, dtype=float)
    if W.shape[0] < 2:
        return W
    scenario = checker.scenario
    goal = metrics.goal_region(scenario)
    floor = metrics.coverage_value(scenario, W[-1], goal=goal)
    floor -= VALUE_RTOL * max(1.0, floor)
    prev = W[-2]

    def keeps(q: np.ndarray) -> bool:
        return metrics.coverage_value(scenario, q, goal=goal) >= floor and checker.is_valid_motion(prev, q)

    for _ in range(passes):
        moved = False
        order = np.argsort(-np.linalg.norm(prev - W[-1], axis=1))  # the longest way back first
        for i in order:
            a, b = W[-1, i].copy(), prev[i]
            if np.linalg.norm(b - a) < 1e-9:
                continue
            q = W[-1].copy()
            best, lo, hi = 0.0, 0.0, 1.0
            for t in [1.0] + [None] * bisections:
                t = hi if t is not None else 0.5 * (lo + hi)
                q[i] = a + t * (b - a)
                if keeps(q):
                    best = lo = t
                    if t == hi:
                        break
                else:
                    hi = t
            if best * np.linalg.norm(b - a) > 1e-6:
                W[-1, i] = a + best * (b - a)
                moved = True
        if not moved:
            break
    return W
