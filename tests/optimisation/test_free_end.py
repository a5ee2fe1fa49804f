"""A free end (optimisation.free_end) never lowers the coverage value, never lengthens, stays feasible."""

import numpy as np
import pytest

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.optimisation.free_end import relax_end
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
