"""The sight hulls' box prefilter (``hulls_sight_clear``): the hulls' verdict, with fewer hulls built."""

import numpy as np
import pytest

from swarmpath.geometry import curves
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.scenario.generate import random_scenario
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.timing.parametrise import parametrise


def sight_scenario(seed):
    for k in range(40):
        m = random_scenario(np.random.default_rng([seed, k]), mavs=(4, 8), size=(12.0, 20.0))
        if m["constraints"]["line_of_sight"] and m["world"]["obstacles"]:
            return scenario_from_mapping(m)
    raise AssertionError("no map with line of sight drawn")


def without_prefilter(checker):
    """A copy of the checker whose one box covers everything: every set builds its hull."""
    bare = FeasibilityChecker(checker.scenario)
    bare._sight_boxes = np.array([[-np.inf, -np.inf, np.inf, np.inf]])
    return bare


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_prefilter_gives_the_hulls_verdict_on_random_point_sets(seed):
    checker = FeasibilityChecker(sight_scenario(seed))
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = checker.scenario.world.bounds
    centres = rng.uniform([x0, y0], [x1, y1], (600, 1, 2))
    points = centres + rng.normal(0.0, rng.choice([0.1, 0.5, 2.0], (600, 1, 1)), (600, 6, 2))
    got = checker.hulls_sight_clear(points)
    want = checker.sight_clear(curves.hulls(points))
    assert np.array_equal(got, want)
    assert got.any() and (~got).any()  # both verdicts met


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_motions_and_pieces_get_the_same_verdicts_with_and_without_it(seed):
    scenario = sight_scenario(seed)
    checker = FeasibilityChecker(scenario)
    bare = without_prefilter(checker)
    rng = np.random.default_rng(seed)
    start = np.asarray(scenario.team.start, dtype=float)
    # the team moved rigidly (a little jitter each), so that separation and range mostly hold
    Q0 = start[None] + rng.normal(0.0, 0.03, (300, *start.shape))
    Q1 = Q0 + rng.normal(0.0, 2.0, (300, 1, 2)) + rng.normal(0.0, 0.05, Q0.shape)
    got, want = checker.is_valid_motions(Q0, Q1), bare.is_valid_motions(Q0, Q1)
    assert np.array_equal(got, want)
    assert want.any() and (~want).any()
    # timed pieces of feasible short paths (curved corners: the hulls decide them)
    timed = 0
    for k in np.flatnonzero(want)[:20]:
        turn = (Q1[k] - Q0[k]).mean(axis=0)[::-1] * [1, -1] * 0.5
        W = np.stack([Q0[k], Q1[k], Q1[k] + turn])
        if not bare.is_valid_path(W):
            continue
        T, C = parametrise(W, bare, profile="snap").path.pieces()
        assert np.array_equal(checker.is_valid_pieces(T, C), bare.is_valid_pieces(T, C))
        timed += 1
    assert timed
