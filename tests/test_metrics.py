"""Metrics against hand-computed values and the independent oracle."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import oracle
from conftest import make_scenario, scenario_dict, seg
from swarmpath import metrics
from swarmpath.scenario.io import scenario_from_mapping


def test_length_sums_every_mav_and_segment():
    W = seg([[0, 0], [1, 0]], [[3, 4], [1, 1]], [[3, 4], [1, 3]])
    assert metrics.length(W) == pytest.approx(5 + 1 + 2)
    assert metrics.length(W[:1]) == 0.0


def test_lower_bound_is_straight_line_in_empty_map_with_best_assignment():
    scn = make_scenario(world={"obstacles": []})  # start (1, 1), (2, 1)
    W = seg([[1, 1], [2, 1]], [[2, 5], [1, 5]])  # crossed ends: assignment uncrosses them
    assert metrics.lower_bound(scn, W) == pytest.approx(8.0)
    W = seg([[1, 1], [2, 1]], [[7, 9], [1, 5]])
    assert metrics.lower_bound(scn, W) == pytest.approx(4.0 + np.hypot(5, 8))


def test_lower_bound_longer_around_a_wall():
    wall = {"obstacles": [[[4.9, 0], [5.1, 0], [5.1, 8], [4.9, 8]]]}
    scn = make_scenario(world=wall, team={"start": [[1, 1], [2, 1]]})
    W = seg([[1, 1], [2, 1]], [[8, 1], [9, 1]])
    # over the wall's top corners (4.9, 8) and (5.1, 8), whatever the assignment
    around = 2 * (np.hypot(3.9, 7) + np.hypot(2.9, 7)) + 2 * 0.2
    assert metrics.lower_bound(scn, W) == pytest.approx(around)
    assert metrics.lower_bound(scn, W) > 14.0


def test_lower_bound_with_radius_wraps_round_corners_from_below():
    r = 0.3
    wall = {"obstacles": [[[4.9, 0], [5.1, 0], [5.1, 8], [4.9, 8]]]}
    scn = make_scenario(world=wall, team={"start": [[1, 1], [1, 2.0]], "mav_radius": r})
    W = seg([[1, 1], [1, 2.0]], [[9, 1], [9, 2.0]])

    def leg(a, c):
        """Tangent from a to the circle (c, r), then the arc up to its top point."""
        d = np.linalg.norm(a - c)
        touch = np.arctan2(*(a - c)[::-1]) % (2 * np.pi) - np.arccos(r / d)
        return np.sqrt(d**2 - r**2) + r * (touch - np.pi / 2)

    corner = np.array([4.9, 8.0])
    exact = sum(2 * leg(np.array([1.0, y]), corner) + 0.2 for y in (1.0, 2.0))  # symmetric about x = 5
    lb = metrics.lower_bound(scn, W)
    assert lb <= exact and lb == pytest.approx(exact, rel=1e-4)


def test_coverage_and_value_by_hand():
    scn = make_scenario(world={"obstacles": []})  # goal [8, 9.5]^2: area 2.25
    inside = np.array([[8.5, 8.5], [8.5, 8.5]])  # two coincident footprints
    assert metrics.coverage(scn, inside) == pytest.approx(1 / 2.25)
    assert metrics.coverage_value(scn, inside) == pytest.approx(np.log2(3))
    apart = np.array([[8.5, 8.5], [9.0, 9.0]])  # overlap 0.5 x 0.5
    assert metrics.coverage_value(scn, apart) == pytest.approx(2 * 0.75 + 0.25 * np.log2(3))
    half_out = np.array([[9.5, 8.5], [1.0, 1.0]])
    assert metrics.coverage(scn, half_out) == pytest.approx(0.5 / 2.25)
    assert metrics.coverage_value(scn, half_out) == pytest.approx(0.5)
    assert metrics.coverage_value(scn, np.array([[1.0, 1.0], [2.0, 1.0]])) == 0.0


@settings(max_examples=40)
@given(st.integers(0, 2**32 - 1))
def test_coverage_value_matches_oracle(seed):
    rng = np.random.default_rng(seed)
    goals = [[[2, 2], [7, 2], [7, 5], [2, 5]], [[5, 4], [8, 4], [6.5, 8]]]  # overlapping, one a triangle
    data = scenario_dict(world={"obstacles": [], "goal_areas": goals}, camera={"footprint": [1.5, 0.8]})
    scn = scenario_from_mapping(data)
    q = rng.uniform(1, 9, (int(rng.integers(2, 12)), 2))
    assert metrics.coverage_value(scn, q) == pytest.approx(oracle.coverage_value(data, q), rel=1e-9, abs=1e-9)
    assert metrics.coverage(scn, q) == pytest.approx(oracle.coverage(data, q), rel=1e-9, abs=1e-9)


#: Goal areas of the box-goal tests, by name.
GOALS = {"box": [[[2, 2], [7, 2], [7, 6], [2, 6]]],
         "two halves of a box": [[[2, 2], [4.5, 2], [4.5, 6], [2, 6]], [[4.5, 2], [7, 2], [7, 6], [4.5, 6]]],
         "an L of two boxes": [[[2, 2], [7, 2], [7, 4], [2, 4]], [[2, 2], [4, 2], [4, 6], [2, 6]]],
         "box and triangle": [[[2, 2], [7, 2], [7, 5], [2, 5]], [[5, 4], [8, 4], [6.5, 8]]]}


@settings(max_examples=40)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["box", "two halves of a box", "an L of two boxes"]))
def test_coverage_value_of_box_goals_matches_oracle(seed, goal):
    # A goal region that is its own bounding box takes the shortcut without shapely;
    # one that only fills part of it (the L) does not.
    goals = GOALS[goal]
    rng = np.random.default_rng(seed)
    data = scenario_dict(world={"obstacles": [], "goal_areas": goals}, camera={"footprint": [1.5, 0.8]})
    scn = scenario_from_mapping(data)
    q = rng.uniform(1, 8, (int(rng.integers(2, 12)), 2))
    assert metrics.coverage_value(scn, q) == pytest.approx(oracle.coverage_value(data, q), rel=1e-9, abs=1e-9)


@settings(max_examples=40)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["box", "an L of two boxes", "box and triangle"]))
def test_coverage_value_in_windows_sums_to_the_whole(seed, goal):
    # Four windows tiling the plane at a random point split the integral exactly.
    goals = GOALS[goal]
    rng = np.random.default_rng(seed)
    scn = scenario_from_mapping(scenario_dict(world={"obstacles": [], "goal_areas": goals}, camera={"footprint": [1.5, 0.8]}))
    q = rng.uniform(1, 8, (int(rng.integers(1, 12)), 2))
    cx, cy = rng.uniform(1, 8, 2)
    big = 1e3
    parts = [metrics.coverage_value(scn, q, window=w) for w in
             [(-big, -big, cx, cy), (cx, -big, big, cy), (-big, cy, cx, big), (cx, cy, big, big)]]
    assert sum(parts) == pytest.approx(metrics.coverage_value(scn, q), rel=1e-9, abs=1e-9)
    assert metrics.coverage_value(scn, q, window=(20, 20, 30, 30)) == 0.0
