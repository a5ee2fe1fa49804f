"""Interchangeable shortcutting (Hobza 2015, section 4.2): feasible, never longer, swaps roles."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_scenario, seg
from detour_paths import ROUTES, bundled, detour_path
from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.smoothing import ShortcutResult, shortcut

EMPTY = {"obstacles": []}


@pytest.fixture(scope="module")
def detours():
    """Per bundled scenario: (scenario, raw detour path)."""
    out = {}
    for name, route in ROUTES.items():
        scenario, checker = bundled(name)
        out[name] = scenario, detour_path(checker, route, rng=np.random.default_rng(7))
    return out


def assert_shortcut_sound(scenario, W, res: ShortcutResult, min_points: int):
    fresh = FeasibilityChecker(scenario)
    assert fresh.is_valid_path(res.W), fresh.violations(res.W)[:3]
    assert metrics.length(res.W) <= metrics.length(W)
    assert np.array_equal(res.W[0], W[0])
    assert res.W.shape[0] >= min(min_points, W.shape[0])
    # Columns stay physical MAVs: the final positions are the input's, perhaps exchanged.
    assert sorted(map(tuple, res.W[-1])) == sorted(map(tuple, W[-1]))


@pytest.mark.parametrize("name", sorted(ROUTES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bundled_detours_shorten_and_stay_feasible(detours, name, seed):
    scenario, W = detours[name]
    before = W.copy()
    res = shortcut(W, FeasibilityChecker(scenario), rng=np.random.default_rng(seed), min_points=3)
    assert np.array_equal(W, before), "the input must be untouched"
    assert_shortcut_sound(scenario, W, res, 3)
    assert metrics.length(res.W) < 0.95 * metrics.length(W)
    assert res.n_accepted >= 1 and res.n_motion_checks >= res.n_accepted  # refused pairs are not asked twice
    assert res.time_s >= 0


@settings(max_examples=15)
@given(seed=st.integers(0, 2**32 - 1), min_points=st.integers(2, 12), name=st.sampled_from(sorted(ROUTES)))
def test_never_longer_never_infeasible(detours, seed, min_points, name):
    scenario, W = detours[name]
    res = shortcut(W, FeasibilityChecker(scenario), rng=np.random.default_rng(seed), min_points=min_points, max_iters=60)
    assert_shortcut_sound(scenario, W, res, min_points)


def test_deterministic_for_a_seed(detours):
    scenario, W = detours["corridor"]
    a = shortcut(W, FeasibilityChecker(scenario), rng=np.random.default_rng(5), min_points=4)
    b = shortcut(W, FeasibilityChecker(scenario), rng=np.random.default_rng(5), min_points=4)
    assert np.array_equal(a.W, b.W) and a.n_iter == b.n_iter and a.n_accepted == b.n_accepted


def test_stops_at_min_points_exactly_when_it_can():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    line = np.linspace(0.0, 6.0, 13)
    W = np.stack([np.array([[1.0 + x, 1.0], [1.0 + x, 2.0]]) for x in line])
    W[1::2, :, 1] += 0.5  # a zigzag
    for m in (2, 3, 5, 9):
        res = shortcut(W, c, rng=np.random.default_rng(0), min_points=m)
        assert res.W.shape[0] == m


def test_two_mavs_must_swap_roles():
    """MAV 0 ends where MAV 1 ends and back: the straight shortcut collides, the swap does not."""
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    W = seg([[1, 1], [3, 1]], [[2, 2], [2, 4]], [[3, 5], [1, 5]])
    assert c.is_valid_path(W)
    assert not c.is_valid_motion(W[0], W[2])  # the identity crosses at (2, 3) mid-way
    res = shortcut(W, c, rng=np.random.default_rng(0), min_points=2)
    assert res.W.shape[0] == 2 and res.n_permuted == 1
    np.testing.assert_array_equal(res.W[-1], [[1, 5], [3, 5]])  # MAV 0 took MAV 1's place
    assert FeasibilityChecker(make_scenario(world=EMPTY)).is_valid_path(res.W)
    assert metrics.length(res.W) == pytest.approx(8.0)


def test_no_swap_when_an_obstacle_blocks():
    """Assignments are tried only when the identity fails on MAV-to-MAV rules alone.

    The path of the swap test, with an obstacle where the identity's segments cross:
    the exchange would be clear of it, but the thesis's rule does not try it.
    """
    c = FeasibilityChecker(make_scenario(world={"obstacles": [[[1.8, 2.8], [2.2, 2.8], [2.2, 3.2], [1.8, 3.2]]]}))
    W = seg([[1, 1], [3, 1]], [[2, 2], [2, 4]], [[3, 5], [1, 5]])
    assert c.is_valid_path(W)
    assert c.is_valid_motion(W[0], W[2][::-1])
    res = shortcut(W, c, rng=np.random.default_rng(0), min_points=2)
    assert res.n_permuted == 0 and res.W.shape[0] == 3


def half_turn(n: int, *, steps: int = 9) -> tuple[FeasibilityChecker, np.ndarray]:
    """n MAVs in a row turning by 180 degrees about the row's centre while moving 4 m up.

    Feasible when sampled this finely; its straight shortcut with the identity sends
    every MAV through the centre at once, while the mirror exchange flies straight up.
    """
    start = [[1.0 + x, 1.0] for x in range(n)]
    c = FeasibilityChecker(make_scenario(team={"start": start}, world=EMPTY, constraints={"min_separation": 0.5, "max_range": n - 0.5}))
    a = np.array(start)
    centre = a.mean(axis=0)
    turns = [np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]) for t in np.linspace(0, np.pi, steps)]
    W = np.stack([centre + (a - centre) @ R.T for R in turns])
    W[:, :, 1] += np.linspace(0.0, 4.0, steps)[:, None]
    assert c.is_valid_path(W)
    assert not c.is_valid_motion(W[0], W[-1])
    return c, W


@pytest.mark.parametrize("exhaustive_up_to", [8, 1])
def test_many_mavs_reverse_their_order(exhaustive_up_to):
    """Six MAVs end mirrored; with ``exhaustive_up_to=1`` the least-distance assignment
    and pair repairs find the exchange, else all 6! assignments are tried."""
    c, W = half_turn(6)
    res = shortcut(W, c, rng=np.random.default_rng(1), min_points=2, exhaustive_up_to=exhaustive_up_to)
    assert res.W.shape[0] == 2 and res.n_permuted >= 1
    assert FeasibilityChecker(c.scenario).is_valid_path(res.W)
    assert metrics.length(res.W) < metrics.length(W)
    # The best exchange sends every MAV straight up by 4 m.
    np.testing.assert_allclose(res.W[-1], W[0] + [0.0, 4.0], atol=1e-12)


def test_fifty_mavs_shortcut_is_sound():
    scenario, checker = bundled("fields-50")
    start = np.asarray(scenario.team.start)
    legs = [[0.0, 0.0], [6.0, 4.0], [12.0, 2.0], [16.0, 8.0], [22.0, 10.0]]
    W = np.stack([start + np.array(p) for p in legs])
    W[1:-1] += np.random.default_rng(0).normal(scale=0.05, size=W[1:-1].shape)
    assert checker.is_valid_path(W)
    res = shortcut(W, checker, rng=np.random.default_rng(0), min_points=2)
    assert_shortcut_sound(scenario, W, res, 2)
    assert res.W.shape[0] < W.shape[0]


def test_bad_input():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    with pytest.raises(ValueError):
        shortcut(np.zeros((3, 3, 2)), c, rng=np.random.default_rng(0))
    with pytest.raises(ValueError):
        shortcut(seg([[1, 1], [2, 1]], [[1, 2], [2, 2]]), c, rng=np.random.default_rng(0), min_points=1)


def test_three_mavs_take_the_best_of_all_assignments():
    """For three MAVs every one of the 3! assignments is a candidate (the thesis)."""
    c, W = half_turn(3, steps=3)
    end = W[-1]
    res = shortcut(W, c, rng=np.random.default_rng(0), min_points=2)
    valid = [p for p in itertools.permutations(range(3)) if c.is_valid_motion(W[0], end[list(p)])]
    best = min(valid, key=lambda p: np.linalg.norm(W[0] - end[list(p)], axis=1).sum())
    np.testing.assert_array_equal(res.W[-1], end[list(best)])
    assert res.n_permuted == 1
