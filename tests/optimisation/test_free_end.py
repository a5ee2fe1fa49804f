"""A free end (optimisation.free_end) never lowers the coverage value, never lengthens, stays feasible."""

import numpy as np
import pytest

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.optimisation.free_end import relax_end, walk_back
from swarmpath.pipeline import SmoothingConfig, smooth_stages
from swarmpath.planning import PlannerConfig, plan
from swarmpath.scenario.io import load_scenario
from conftest import ROOT


def scenario(name):
    return load_scenario(ROOT / "swarmpath" / "scenarios" / f"{name}.yaml")


def planned(name, seed):
    scn = scenario(name)
    checker = FeasibilityChecker(scn)
    W = plan(scn, checker, rng=np.random.default_rng(seed), config=PlannerConfig.from_scenario(scn)).W
    return scn, checker, W


@pytest.mark.parametrize("name, seed", [("corridor", 1), ("corridor", 2), ("forest", 3), ("rooms", 4)])
def test_relax_end_keeps_coverage_and_rules_and_shortens(name, seed):
    scn, checker, W = planned(name, seed)
    free = relax_end(W, checker)
    assert checker.is_valid_path(free) and np.array_equal(free[:-1], W[:-1])
    assert metrics.coverage_value(scn, free[-1]) >= metrics.coverage_value(scn, W[-1]) * (1 - 1e-9)
    assert metrics.length(free) <= metrics.length(W) + 1e-12


def test_relax_end_on_random_partial_ends():
    # Ends of random coverage (not ideal): the value may stay, never drop.
    scn, checker, W = planned("forest", 5)
    rng = np.random.default_rng(3)
    for _ in range(5):
        trial = W.copy()
        trial[-1] = W[-1] + rng.normal(0, 0.3, W[-1].shape)
        if not checker.is_valid_path(trial):
            continue
        free = relax_end(trial, checker)
        assert checker.is_valid_path(free)
        assert metrics.coverage_value(scn, free[-1]) >= metrics.coverage_value(scn, trial[-1]) * (1 - 1e-9)


def test_free_end_pipeline_never_worse_than_fixed():
    scn, _, W = planned("corridor", 1)
    checker = FeasibilityChecker(scn)
    fixed = smooth_stages(W, checker, seed=2, config=SmoothingConfig(fixed_end=True))[1]
    free = smooth_stages(W, checker, seed=2, config=SmoothingConfig())[1]
    rows = lambda q: q[np.lexsort(q.T)]  # the shortcut may trade MAVs' roles, not places
    assert np.array_equal(rows(fixed.W[-1]), rows(W[-1]))
    assert metrics.coverage_value(scn, free.W[-1]) >= metrics.coverage_value(scn, W[-1]) * (1 - 1e-9)
    assert free.length <= fixed.length + 1e-9 and checker.is_valid_path(free.W)
    assert metrics.lower_bound_ideal_end(scn, free.W) is not None  # the ideal end stays ideal


def _relax_end_whole_segment(W, checker, passes=3, bisections=10):
    """relax_end as first written: every trial end judged by the whole last segment and
    the whole coverage value."""
    W = np.array(W, dtype=float)
    scn, goal = checker.scenario, metrics.goal_region(checker.scenario)
    floor = metrics.coverage_value(scn, W[-1], goal=goal)
    floor -= 1e-9 * max(1.0, floor)
    keeps = lambda q, i: metrics.coverage_value(scn, q, goal=goal) >= floor and checker.is_valid_motion(W[-2], q)  # noqa: E731
    walk_back(W, keeps, lambda i: None, passes=passes, bisections=bisections)
    return W


@pytest.mark.parametrize("name, seed", [("corridor", 3), ("forest", 6), ("rooms", 7), ("forest-10", 1)])
def test_relax_end_judges_each_move_as_the_whole_segment_would(name, seed):
    # Only MAV i's rules are asked when MAV i moves; the ends must be the same, bit for
    # bit, as with the whole last segment judged at every trial (perturbed ends too,
    # where separation and range bind).
    scn, checker, W = planned(name, seed)
    rng = np.random.default_rng(seed)
    trials = [W]
    for _ in range(6):
        trial = W.copy()
        trial[-1] = W[-1] + rng.normal(0, 0.4, W[-1].shape)
        if checker.is_valid_path(trial):
            trials.append(trial)
    assert len(trials) >= 2
    for trial in trials:
        np.testing.assert_array_equal(relax_end(trial, checker), _relax_end_whole_segment(trial, checker))
