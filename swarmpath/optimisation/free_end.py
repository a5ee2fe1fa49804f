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
    value = metrics.coverage_value(scenario, W[-1], goal=goal)
    floor = value - VALUE_RTOL * max(1.0, value)
    prev = W[-2]
    if not checker.is_valid_motion(prev, W[-1]):
        return W  # the rules below assume a feasible last segment to start from
    half = 0.5 * np.asarray(scenario.camera.footprint, dtype=float)
    others = np.ones(W.shape[1], dtype=bool)
    state = {"value": value, "trial": value}

    def keeps(q: np.ndarray, i: int) -> bool:
        # The last segment passes the checker with the end before MAV i moves, so only
        # the rules MAV i takes part in can change: its own segment, its pairs, and the
        # localization graph (the checker's building blocks; the whole segment is
        # certified once at the end). The coverage value changes only in the box the
        # footprint of MAV i sweeps.
        others[:] = True
        others[i] = False
        if not (checker.mav_motions_valid(prev[i], q[i])[0]
                and checker.pair_motions_valid(prev[i], q[i], prev[others], q[others]).all()):
            return False
        window = (*(np.minimum(W[-1, i], q[i]) - half), *(np.maximum(W[-1, i], q[i]) + half))
        v = (state["value"] + metrics.coverage_value(scenario, q, goal=goal, window=window)
             - metrics.coverage_value(scenario, W[-1], goal=goal, window=window))
        if v >= floor and checker.localization_valid(prev[None], q[None])[0]:
            state["trial"] = v
            return True
        return False

    def moved(i: int) -> None:
        state["value"] = state["trial"]  # the last trial kept is the move made

    walk_back(W, keeps, moved, passes=passes, bisections=bisections)
    # The composed rules are the checker's and the windows split the value exactly (up to
    # rounding, far below VALUE_RTOL): the whole last segment and value once more.
    if not checker.is_valid_motion(prev, W[-1]) or metrics.coverage_value(scenario, W[-1], goal=goal) < floor:
        raise RuntimeError("internal error: relax_end moved the end where the checker or the coverage value refuse it")
    return W


def walk_back(W: np.ndarray, keeps, moved, *, passes: int, bisections: int) -> None:
    """Move each MAV's end ``W[-1, i]`` in place straight towards ``W[-2, i]``, the
    longest way back first: all the way if ``keeps(q, i)`` accepts the end q, else as
    far as bisection finds; ``moved(i)`` follows each move (the last accepted trial is
    the move). At most ``passes`` sweeps, until one moves nothing."""
    prev = W[-2]
    for _ in range(passes):
        any_moved = False
        for i in np.argsort(-np.linalg.norm(prev - W[-1], axis=1)):
            a, b = W[-1, i].copy(), prev[i]
            if np.linalg.norm(b - a) < 1e-9:
                continue
            q = W[-1].copy()
            best, lo, hi = 0.0, 0.0, 1.0
            for t in [1.0] + [None] * bisections:
                t = hi if t is not None else 0.5 * (lo + hi)
                q[i] = a + t * (b - a)
                if keeps(q, i):
                    best = lo = t
                    if t == hi:
                        break
                else:
                    hi = t
            if best * np.linalg.norm(b - a) > 1e-6:
                W[-1, i] = a + best * (b - a)
                moved(i)
                any_moved = True
        if not any_moved:
            break
