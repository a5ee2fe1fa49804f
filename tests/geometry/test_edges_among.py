"""``FeasibilityChecker.edges_among``: rule 4's edges among candidate points, against the
brute-force oracle (every pair's distance, sight by a plain shapely test) and by hand."""

import numpy as np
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


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(0, 40), reach=st.floats(1.0, 9.0), sight=st.booleans(),
       obstacles=st.booleans())
def test_edges_among_points_agree_with_every_pair_judged(seed, m, reach, sight, obstacles):
    rng = np.random.default_rng(seed)
    scn = scenario_dict(world={"obstacles": OBSTACLES if obstacles else []},
                        constraints={"max_range": reach, "line_of_sight": sight})
    checker = FeasibilityChecker(scenario_from_mapping(scn, label="test.yaml"))
    P = rng.uniform(0.0, 10.0, (m, 2))
    if m >= 4:  # pairs at the range exactly, just inside and just beyond it
        for k, d in zip(range(1, 4), (reach, reach + 0.5e-6, reach + 2e-6)):
            angle = rng.uniform(0, 2 * np.pi)
            P[k] = P[0] + d * np.array([np.cos(angle), np.sin(angle)])
    A = checker.edges_among(P)
    assert A.shape == (m, m) and np.array_equal(A, A.T) and not A.diagonal().any()
    assert np.array_equal(A, oracle.localization_edges(scn, P))


def test_edges_among_by_hand():
    scn = scenario_dict(world={"obstacles": OBSTACLES}, constraints={"max_range": 4.0, "line_of_sight": True})
    checker = FeasibilityChecker(scenario_from_mapping(scn, label="test.yaml"))
    P = np.array([[3.0, 5.0], [7.0, 5.0], [3.0, 1.0], [7.0, 1.0], [3.0, 3.0]])
    A = checker.edges_among(P)
    assert not A[0, 1]  # 4 m apart, in range, but the square is between them
    assert A[0, 4] and A[2, 4] and A[0, 2]  # along x = 3, in sight, 2, 2 and 4 m (the range exactly)
    assert A[2, 3]  # 4 m along y = 1, under the square
    assert not A[1, 2]  # beyond the range
    # the same points as a team's configuration: the checker's graph there
    team = FeasibilityChecker(scenario_from_mapping(dict(scn, team={"start": P.tolist()}), label="test.yaml"))
    assert np.array_equal(A[np.triu_indices(5, 1)], team.edges_throughout(P[None], P[None])[0])
    assert checker.edges_among(P[:1]).shape == (1, 1) and checker.edges_among(np.zeros((0, 2))).shape == (0, 0)
