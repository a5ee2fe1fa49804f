"""The exact checker against dense brute-force sampling (tests/oracle.py).

Two properties, on random synchronized segments in small maps that exercise every rule:
the exact check never calls feasible what sampling shows violated, and every violation
it reports is real at the s it names.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import oracle
from conftest import scenario_dict
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.scenario.io import scenario_from_mapping

OBSTACLES = [
    [[4, 4], [6, 4], [6, 6], [4, 6]],
    [[1, 6], [3, 6], [3, 9], [2.5, 9], [2.5, 6.5], [1, 6.5]],  # non-convex L
    [[7, 1], [8, 1], [8, 3], [7, 3]],
    [[8, 1], [9, 1], [9, 3], [8, 3]],  # shares an edge with the previous one
]
START3 = [[0.5, 0.5], [1.5, 0.5], [1.0, 1.3]]
START4 = START3 + [[2.0, 1.3]]

CASES = {
    "connected": scenario_dict(world={"obstacles": OBSTACLES}, team={"start": START3}),
    "radius-nearest": scenario_dict(
        world={"obstacles": OBSTACLES},
        team={"start": [[0.6, 0.6], [1.6, 0.6], [1.1, 1.4], [2.1, 1.4]], "mav_radius": 0.3},
        constraints={"min_separation": 0.8, "max_range": 3.0, "localization": "nearest", "min_neighbors": 2},
    ),
    "line-of-sight": scenario_dict(
        world={"obstacles": OBSTACLES}, team={"start": START3}, constraints={"line_of_sight": True, "max_range": 5.0}
    ),
    "all": scenario_dict(
        world={"obstacles": OBSTACLES}, team={"start": START4}, constraints={"localization": "all", "max_range": 3.0}
    ),
}
CHECKERS = {k: FeasibilityChecker(scenario_from_mapping(v, label=f"{k}.yaml")) for k, v in CASES.items()}


def random_segments(rng, count, n, sep=0.5, reach=4.0):
    """Loose formations moving a little, so that every rule holds and fails by turns."""
    base = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.9], [1.5, 0.9]])[:n]
    angle = rng.uniform(0, 2 * np.pi, count)
    rot = np.stack([np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)], -1).reshape(count, 2, 2)
    scale = rng.uniform(1.2 * sep, 0.8 * reach, (count, 1, 1))
    q0 = rng.uniform(0.5, 8.5, (count, 1, 2)) + scale * base @ rot + rng.normal(0, 0.15, (count, n, 2))
    move = rng.normal(0, 0.8, (count, 1, 2)) + rng.normal(0, 0.5, (count, n, 2))
    return q0, q0 + move


def shape(scn):
    c = scn["constraints"]
    return len(scn["team"]["start"]), c["min_separation"], c["max_range"]


@pytest.mark.parametrize("case", sorted(CASES))
@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1))
def test_exact_agrees_with_dense_sampling(case, seed):
    scn, checker = CASES[case], CHECKERS[case]
    Q0, Q1 = random_segments(np.random.default_rng(seed), 8, *shape(scn))
    verdict = checker.is_valid_motions(Q0, Q1)
    for k in range(len(Q0)):
        W = np.stack([Q0[k], Q1[k]])
        records = checker.violations(W)
        assert verdict[k] == (not records)
        if verdict[k]:
            assert oracle.path_violations(scn, W, per_segment=1500) == set(), "exact called a violated segment feasible"
        for v in records:
            q = Q0[k] + v.s * (Q1[k] - Q0[k])
            assert v.rule in oracle.config_violations(scn, q), f"reported {v} is not real at s={v.s}"


def test_generator_exercises_both_outcomes():
    """The property above is only as good as its mix of feasible and infeasible segments."""
    for case, checker in CHECKERS.items():
        Q0, Q1 = random_segments(np.random.default_rng(0), 400, *shape(CASES[case]))
        share = checker.is_valid_motions(Q0, Q1).mean()
        assert 0.04 < share < 0.95, (case, share)
        rules = {v.rule for k in range(200) for v in checker.violations(np.stack([Q0[k], Q1[k]]))}
        assert rules == {"bounds", "obstacles", "separation", "localization"}, (case, rules)
