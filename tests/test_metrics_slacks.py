"""metrics.slacks_at, the per-configuration margins that `robust` measures flights with:
equal to the plan-wide metrics on one configuration where those are defined, and its sign
is the checker's verdict (one source of truth for the rules)."""

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT
from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.tolerances import SLACK
from swarmpath.scenario.io import load_scenario

FOREST = load_scenario(ROOT / "swarmpath" / "scenarios" / "forest.yaml")
CHECKER = FeasibilityChecker(FOREST)


def _configs(seed: int, m: int = 200) -> np.ndarray:
    """Teams scattered near the start and over the map: some feasible, many not."""
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = FOREST.world.bounds
    centre = rng.uniform([xmin - 0.5, ymin - 0.5], [xmax + 0.5, ymax + 0.5], (m, 1, 2))
    return centre + rng.normal(0.0, rng.uniform(0.2, 2.0), (m, FOREST.n, 2))


@settings(max_examples=15)
@given(st.integers(0, 2**32 - 1))
def test_sign_is_the_checkers_verdict(seed):
    P = _configs(seed)
    least = metrics.slacks_at(FOREST, P).min(axis=1)
    valid = CHECKER.is_valid_configs(P)
    decided = np.abs(least) > 2 * SLACK  # the checker's slack decides within it
    assert np.array_equal(valid[decided], least[decided] > 0)


@settings(max_examples=10)
@given(st.integers(0, 2**32 - 1))
def test_equals_the_plan_metrics_on_one_configuration(seed):
    P = _configs(seed, 40)
    S = metrics.slacks_at(FOREST, P)
    for q, (clear, sep, rng) in zip(P, S):
        W = q[None]
        if clear > 0:  # the plan metric is 0 inside an obstacle; slacks_at says how deep
            assert np.isclose(clear, metrics.clearance(FOREST, W), atol=1e-9)
        assert np.isclose(sep, metrics.separation_slack(FOREST, W), atol=1e-9)
        assert np.isclose(rng, metrics.range_slack(FOREST, W), atol=1e-7)


@settings(max_examples=10)
@given(st.integers(0, 2**32 - 1))
def test_each_mavs_clearance_and_the_point_it_is_measured_to(seed):
    # the replay's readout: per MAV, against shapely point by point (inside the bounds)
    P = _configs(seed, 30)
    xmin, ymin, xmax, ymax = FOREST.world.bounds
    P = np.clip(P, [xmin + 1e-3, ymin + 1e-3], [xmax - 1e-3, ymax - 1e-3])
    C = metrics.clearances_at(FOREST, P)
    assert np.allclose(C.min(axis=1), metrics.slacks_at(FOREST, P)[:, 0])
    obstacles = [shapely.Polygon(o) for o in FOREST.world.obstacles]
    edges = [o.exterior for o in obstacles] + [shapely.box(xmin, ymin, xmax, ymax).exterior]
    q = P.reshape(-1, 2)
    to = metrics.clearance_points(FOREST, q)
    for p, c, t in zip(q, C.reshape(-1), to):
        point = shapely.Point(p)
        inside = any(o.contains(point) for o in obstacles)
        d = min(e.distance(point) for e in edges)
        assert np.isclose(c, -d if inside else d, atol=1e-9)
        assert np.isclose(np.linalg.norm(t - p), d, atol=1e-9)  # that far away...
        assert min(e.distance(shapely.Point(t)) for e in edges) <= 1e-9  # ...on an edge
