"""Configurations of large teams are judged on the pairs within reach only
(``_valid_configs_near``): the same verdicts as judging every pair (``_valid(P, P)``)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_scenario
from swarmpath.geometry import feasibility as F
from swarmpath.geometry.feasibility import FeasibilityChecker


def grid(side: int, spacing: float) -> list[list[float]]:
    return [[0.5 + spacing * x, 0.5 + spacing * y] for x in range(side) for y in range(side)]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000), side=st.integers(2, 4), mode=st.sampled_from(["connected", "nearest", "all"]),
       obstacles=st.booleans(), noise=st.sampled_from([0.05, 0.3, 1.0, 3.0]))
def test_the_verdicts_of_judging_every_pair(seed, side, mode, obstacles, noise):
    rng = np.random.default_rng(seed)
    start = grid(side, 0.9)
    world = {"obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]]] if obstacles else []}
    checker = FeasibilityChecker(make_scenario(
        team={"start": start}, world=world,
        constraints={"min_separation": 0.5, "max_range": 4.0 if mode == "all" else 1.5, "localization": mode,
                     "min_neighbors": 2}))
    # Round the start: some configurations keep every rule, some break separation,
    # range, bounds or obstacles; some pairs exactly at the limits.
    P = np.array(start) + rng.normal(0, noise, (40, side * side, 2)) * rng.random((40, 1, 1))
    P[::7, 1] = P[::7, 0] + [0.5, 0.0]
    P[1::7, 1] = P[1::7, 0] + [checker.max_range, 0.0]
    P[2::7] += [4.0, 4.0]
    saved, F.NEAR_PAIRS_FROM = F.NEAR_PAIRS_FROM, 1
    try:
        near = checker.is_valid_configs(P)
        one = [checker.is_valid_config(p) for p in P[:5]]
    finally:
        F.NEAR_PAIRS_FROM = saved
    every = checker._valid(P, P)
    assert np.array_equal(near, every)
    assert one == every[:5].tolist()


def test_a_large_team_takes_the_near_pairs_and_agrees():
    """A 64-MAV grid (the default size on) in and out of its rules."""
    start = grid(8, 1.0)
    checker = FeasibilityChecker(make_scenario(team={"start": start}, world={"bounds": [0, 0, 20, 20], "obstacles": []},
                                               constraints={"min_separation": 0.5, "max_range": 1.2}))
    assert checker.n >= F.NEAR_PAIRS_FROM
    rng = np.random.default_rng(3)
    P = np.array(start) + rng.normal(0, 0.2, (30, 64, 2))
    P[0] = start
    P[1, 9] = P[1, 0] + [0.3, 0.0]  # too close
    P[2, 63] = [19.0, 19.0]  # cut off
    got = checker.is_valid_configs(P)
    assert np.array_equal(got, checker._valid(P, P))
    assert got[0] and not got[1] and not got[2]


def test_line_of_sight_takes_the_general_path(monkeypatch):
    checker = FeasibilityChecker(make_scenario(constraints={"min_separation": 0.5, "max_range": 4.0, "line_of_sight": True}))
    monkeypatch.setattr(F, "NEAR_PAIRS_FROM", 1)
    monkeypatch.setattr(checker, "_valid_configs_near", lambda P: pytest.fail("line of sight needs the events"))
    assert checker.is_valid_config(np.array([[1.0, 1.0], [2.0, 1.0]]))
