"""Feasible detour paths for smoothing and optimisation tests, built without a planner.

The team's start formation is translated rigidly through hand-picked waypoints of its
centre (a rigid translation keeps separation and localization; the waypoints keep every
MAV clear of the obstacles), the legs are cut into short segments, and the interior
configurations are jittered per MAV, each jitter kept only where the exact checker
passes both segments it touches. Shared with ``tests/optimisation`` (which puts this
directory on ``sys.path``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.scenario.io import load_scenario

BUNDLED = Path(__file__).resolve().parents[2] / "swarmpath" / "scenarios"

#: Centre waypoints, m, that take each bundled team's rigid start formation to its goal.
ROUTES = {
    "corridor": [[2.25, 1.93], [8.3, 4.83], [10.95, 8.73], [14.3, 10.83], [15.05, 12.13], [16.95, 16.73], [21.05, 16.73], [26.5, 16.5]],
    "rooms": [[2.25, 1.93], [6.95, 10.73], [10.95, 11.73], [20.3, 13.83], [21.05, 15.13], [21.05, 16.73], [20.5, 20.5]],
    "forest": [[2.25, 1.93], [12.53, 10.47], [25.0, 25.0]],
}
#: The same for the ten MAVs of forest-10 (its first two legs).
FOREST10_ROUTE = [[3.06, 2.46], [16.98, 5.92], [26.14, 18.23]]


def bundled(name: str):
    """The bundled scenario ``name`` and a checker for it."""
    scenario = load_scenario(BUNDLED / f"{name}.yaml")
    return scenario, FeasibilityChecker(scenario)


def detour_path(checker: FeasibilityChecker, route, *, rng: np.random.Generator, step: float = 1.5, jitter: float = 0.4) -> np.ndarray:
    """A feasible, wiggly joint path (r, n, 2) along the centre waypoints ``route``."""
    start = np.asarray(checker.scenario.team.start)
    centre = start.mean(axis=0)
    route = np.asarray(route, dtype=float)
    points = [route[0]]
    for a, b in zip(route[:-1], route[1:]):
        m = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        points += [a + t * (b - a) for t in np.linspace(0.0, 1.0, m + 1)[1:]]
    W = np.stack([start + (p - centre) for p in points])
    assert checker.is_valid_path(W), checker.violations(W)[:3]
    for k in range(1, W.shape[0] - 1):
        for _ in range(4):
            q = W[k] + rng.normal(scale=jitter, size=W[k].shape)
            if checker.is_valid_motions(np.stack([W[k - 1], q]), np.stack([q, W[k + 1]])).all():
                W[k] = q
                break
    assert checker.is_valid_path(W)
    return W
