"""Length minimisation (Hobza 2015, section 4.3): never longer, never infeasible, optimal."""

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "smoothing"))

from conftest import make_scenario, seg  # noqa: E402
from detour_paths import FOREST10_ROUTE, ROUTES, bundled, detour_path  # noqa: E402
from swarmpath import metrics  # noqa: E402
from swarmpath.geometry.feasibility import FeasibilityChecker  # noqa: E402
from swarmpath.optimisation import METHODS, OptimisationResult, Status, optimise_length  # noqa: E402
from swarmpath.smoothing import shortcut  # noqa: E402

EMPTY = {"obstacles": []}


@pytest.fixture(scope="module")
def shortcut_paths():
    """Per bundled 3-MAV scenario: (scenario, detour shortcut to 5 configurations)."""
    out = {}
    for name, route in ROUTES.items():
        scenario, checker = bundled(name)
        raw = detour_path(checker, route, rng=np.random.default_rng(3))
        out[name] = scenario, shortcut(raw, checker, rng=np.random.default_rng(3), min_points=5).W
    return out


def assert_sound(scenario, W, res: OptimisationResult):
    fresh = FeasibilityChecker(scenario)
    assert fresh.is_valid_path(res.W), fresh.violations(res.W)[:3]
    assert metrics.length(res.W) <= metrics.length(W)
    assert res.length_before == pytest.approx(metrics.length(W))
    assert res.length_after == pytest.approx(metrics.length(res.W))
    np.testing.assert_array_equal(res.W[0], W[0])
    np.testing.assert_array_equal(res.W[-1], W[-1])
    assert isinstance(res.status, Status) and res.success == (res.status is Status.CONVERGED)


@pytest.mark.parametrize("name", sorted(ROUTES))
def test_fast_is_certified_shorter_and_near_the_lower_bound(shortcut_paths, name):
    scenario, W = shortcut_paths[name]
    before = W.copy()
    res = optimise_length(W, FeasibilityChecker(scenario))
    assert np.array_equal(W, before), "the input must be untouched"
    assert_sound(scenario, W, res)
    assert res.status is Status.CONVERGED
    assert res.length_after / metrics.lower_bound(scenario, W) < 1.01


def test_nelder_mead_is_certified_and_never_longer(shortcut_paths):
    scenario, W = shortcut_paths["forest"]
    res = optimise_length(W, FeasibilityChecker(scenario), method="nelder-mead", max_fev=400)
    assert_sound(scenario, W, res)
    assert res.W.shape == W.shape
    assert res.status in (Status.MAX_ITERATIONS, Status.CONVERGED, Status.NO_IMPROVEMENT)


def test_fast_beats_nelder_mead(shortcut_paths):
    scenario, W = shortcut_paths["corridor"]
    nm = optimise_length(W, FeasibilityChecker(scenario), method="nelder-mead", max_fev=2000)
    fast = optimise_length(W, FeasibilityChecker(scenario))
    assert fast.length_after <= nm.length_after


@pytest.mark.parametrize("method", sorted(METHODS))
def test_known_optimum_two_mavs_one_waypoint(method):
    """Empty map, one interior waypoint off the line: the optimum is the straight line."""
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    W = seg([[1, 1], [2, 1]], [[3, 3.5], [4, 3.5]], [[7, 2], [8, 2]])
    straight = 2 * np.hypot(6.0, 1.0)
    res = optimise_length(W, c, method=method)
    assert_sound(c.scenario, W, res)
    assert res.length_after == pytest.approx(straight, rel=1e-4)


def test_methods_agree_on_the_known_optimum():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    W = seg([[1, 1], [2, 1]], [[3, 3.5], [4, 3.5]], [[7, 2], [8, 2]])
    fast = optimise_length(W, c, method="fast")
    nm = optimise_length(W, c, method="nelder-mead")
    assert fast.length_after == pytest.approx(nm.length_after, rel=1e-4)


def test_nothing_to_gain_returns_a_copy_of_the_input():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    W = seg([[1, 1], [2, 1]], [[4, 1], [5, 1]], [[7, 1], [8, 1]])  # already straight
    for method in METHODS:
        res = optimise_length(W, c, method=method)
        assert res.status is Status.NO_IMPROVEMENT and not res.success
        assert res.W is not W and np.array_equal(res.W, W)


def test_a_path_around_an_obstacle_wraps_its_corner():
    """A MAV pair left of a square: the optimum bends both at its corner (4, 6).

    The input has no configuration there: one is inserted. (The lower bound sends MAV 1
    round the other side, another homotopy, out of a local method's reach.)
    """
    c = FeasibilityChecker(make_scenario())  # the square [4, 6]^2
    W = seg([[1, 1], [2, 1]], [[3, 8], [4, 8]], [[8, 8.5], [9, 8.5]])
    assert c.is_valid_path(W)
    res = optimise_length(W, c)
    assert_sound(c.scenario, W, res)
    corner = np.array([4.0, 6.0])
    around = sum(np.linalg.norm(corner - W[0, i]) + np.linalg.norm(W[-1, i] - corner) for i in range(2))
    assert res.length_after == pytest.approx(around, rel=1e-4)
    assert res.W.shape[0] > W.shape[0] - 1


def test_clearance_with_a_mav_radius():
    c = FeasibilityChecker(make_scenario(team={"start": [[1, 1], [2, 1]], "mav_radius": 0.3}))
    W = seg([[1, 1], [2, 1]], [[3, 8], [4, 8]], [[8, 8.5], [9, 8.5]])
    assert c.is_valid_path(W)
    res = optimise_length(W, c)
    assert_sound(c.scenario, W, res)
    assert res.length_after < 0.95 * metrics.length(W)


@pytest.mark.parametrize(
    "constraints",
    [
        {"localization": "all", "max_range": 3.0},
        {"localization": "nearest", "min_neighbors": 1, "max_range": 2.5},
        {"localization": "connected", "max_range": 2.5, "line_of_sight": True},
    ],
    ids=["all", "nearest", "line-of-sight"],
)
def test_localization_modes(constraints):
    start = [[1, 1], [2, 1], [1.5, 2]]
    c = FeasibilityChecker(make_scenario(team={"start": start}, constraints=constraints))
    a = np.array(start, dtype=float)
    W = np.stack([a, a + [2.0, 6.5], a + [6.5, 7.0]])
    assert c.is_valid_path(W)
    res = optimise_length(W, c)
    assert_sound(c.scenario, W, res)
    assert res.length_after < metrics.length(W)


def test_the_team_squeezes_through_a_gap():
    """Two MAVs through a 1 m gap: separation and obstacles meet in the optimum."""
    walls = [[[4, 0], [5, 0], [5, 4.5], [4, 4.5]], [[4, 5.5], [5, 5.5], [5, 10], [4, 10]]]
    c = FeasibilityChecker(make_scenario(world={"obstacles": walls}))
    W = seg([[1, 1], [2, 1]], [[2.5, 5.0], [3.5, 5.0]], [[4.5, 5.0], [5.5, 5.0]], [[8, 8], [9, 8]])
    assert c.is_valid_path(W)
    res = optimise_length(W, c)
    assert_sound(c.scenario, W, res)
    assert res.length_after < metrics.length(W)


@settings(max_examples=12)
@given(seed=st.integers(0, 2**32 - 1), name=st.sampled_from(sorted(ROUTES)), keep=st.integers(3, 8))
def test_never_longer_never_infeasible(seed, name, keep):
    scenario, checker = bundled(name)
    rng = np.random.default_rng(seed)
    raw = detour_path(checker, ROUTES[name], rng=rng, step=3.0, jitter=0.6)
    W = shortcut(raw, checker, rng=rng, min_points=keep, max_iters=40).W
    res = optimise_length(W, FeasibilityChecker(scenario), max_rounds=4)
    assert_sound(scenario, W, res)


def test_ten_mavs():
    scenario, checker = bundled("forest-10")
    raw = detour_path(checker, FOREST10_ROUTE, rng=np.random.default_rng(0), step=3.0)
    W = shortcut(raw, checker, rng=np.random.default_rng(0), min_points=4).W
    res = optimise_length(W, checker, max_rounds=4)
    assert_sound(scenario, W, res)
    assert res.length_after < metrics.length(W)


def test_bad_input():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    with pytest.raises(ValueError, match="infeasible"):
        optimise_length(seg([[1, 1], [2, 1]], [[1.5, 5], [1.6, 5]], [[3, 1], [4, 1]]), c)
    with pytest.raises(ValueError, match="unknown method"):
        optimise_length(seg([[1, 1], [2, 1]], [[3, 1], [4, 1]]), c, method="simplex")
    with pytest.raises(ValueError, match="shape"):
        optimise_length(np.zeros((3, 4, 2)), c)


def test_a_callable_method():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    W = seg([[1, 1], [2, 1]], [[3, 3.5], [4, 3.5]], [[7, 2], [8, 2]])
    seen = {}

    def mine(W, checker, **options):
        seen.update(options)
        return METHODS["fast"](W, checker)

    res = optimise_length(W, c, method=mine, flag=1)
    assert seen == {"flag": 1} and res.length_after < metrics.length(W)


def test_fifty_mavs_one_round():
    scenario, checker = bundled("fields-50")
    start = np.asarray(scenario.team.start)
    W = np.stack([start + np.array(p) for p in [[0.0, 0.0], [8.0, 2.0], [14.0, 9.0], [22.0, 10.0]]])
    assert checker.is_valid_path(W)
    res = optimise_length(W, checker, max_rounds=1)
    assert_sound(scenario, W, res)
    assert res.length_after < metrics.length(W)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(sorted(ROUTES)))
def test_prune_keeps_what_it_is_told_and_the_inserted_are_found(seed, name):
    # Configurations inserted on the segments are redundant (the segments passed before):
    # prune drops them all but those it must keep; _inserted finds exactly the new ones.
    from swarmpath.optimisation.fast import _inserted
    from swarmpath.optimisation.refine import prune, subdivide

    scenario, checker = bundled(name)
    W = detour_path(checker, ROUTES[name], rng=np.random.default_rng(seed % 7), step=3.0)
    rng = np.random.default_rng(seed)
    cuts = {int(k): list(rng.uniform(0.1, 0.9, int(rng.integers(1, 3)))) for k in rng.choice(W.shape[0] - 1, 3)}
    finer = subdivide(W, cuts)
    new = _inserted(W, finer)
    assert new.sum() == finer.shape[0] - W.shape[0] > 0
    np.testing.assert_array_equal(finer[~new], W)
    keep = new & (rng.random(new.size) < 0.5)
    out = prune(finer, checker, keep=keep)
    assert checker.is_valid_path(out) and metrics.length(out) <= metrics.length(finer) + 1e-9
    for q in finer[keep]:
        assert any(np.array_equal(q, p) for p in out)
    if not keep.any():
        assert metrics.length(out) <= metrics.length(W) + 1e-9


def test_pruning_every_round_stays_certified_and_never_longer():
    scenario, checker = bundled("fields-50")
    start = np.asarray(scenario.team.start)
    W = np.stack([start + np.array(p) for p in [[0.0, 0.0], [4.0, 1.0], [8.0, 2.0], [11.0, 5.0], [14.0, 9.0], [22.0, 10.0]]])
    assert checker.is_valid_path(W)
    for prune_rounds in (True, False):
        res = optimise_length(W, checker, max_rounds=3, prune_rounds=prune_rounds)
        assert_sound(scenario, W, res)


def test_a_segment_through_an_obstacle_corner():
    # Without a radius a segment may pass through a corner of the square: the corner's
    # distance to it is 0 mid-segment, where the curvature of that distance is unbounded
    # (the compiled solve divided by it).
    c = FeasibilityChecker(make_scenario(team={"start": [[3, 5], [3, 3]]}))
    W = seg([[3, 5], [3, 3]], [[5, 7], [3, 4]], [[9, 7], [7.5, 3.5]])
    assert c.is_valid_path(W)
    res = optimise_length(W, c)
    assert_sound(c.scenario, W, res)
    assert res.length_after < metrics.length(W)


@settings(max_examples=10)
@given(seed=st.integers(0, 2**32 - 1), name=st.sampled_from(sorted(ROUTES)), stop=st.sampled_from([1e-3, 1e-2, 0.1, 0.5]))
def test_an_early_stop_returns_a_certified_path_no_later(seed, name, stop):
    scenario, checker = bundled(name)
    rng = np.random.default_rng(seed)
    raw = detour_path(checker, ROUTES[name], rng=rng, step=3.0, jitter=0.6)
    W = shortcut(raw, checker, rng=rng, min_points=5, max_iters=40).W
    early = optimise_length(W, FeasibilityChecker(scenario), stop_gain=stop)
    assert_sound(scenario, W, early)
    full = optimise_length(W, FeasibilityChecker(scenario), stop_gain=0.0)
    assert early.n_iter <= full.n_iter
    if "gained less than" in early.message:
        assert early.status is Status.CONVERGED


def test_an_early_stop_ends_after_the_round_that_gains_too_little(shortcut_paths):
    scenario, W = shortcut_paths["corridor"]
    res = optimise_length(W, FeasibilityChecker(scenario), stop_gain=0.9)  # no round gains 90 %
    assert_sound(scenario, W, res)
    assert res.n_iter == 1 and "round 1 gained less than 0.9" in res.message
    assert res.n_newton > 0


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 300), size=st.integers(1, 130), turn=st.integers(0, 3), seed=st.integers(0, 2**32 - 1))
def test_spatial_groups_split_the_team_once_into_groups_of_at_most_size(n, size, turn, seed):
    from swarmpath.optimisation.fast import spatial_groups

    W = np.random.default_rng(seed).uniform(0, 50, size=(4, n, 2))
    groups = spatial_groups(W, size, turn)
    assert np.array_equal(np.sort(np.concatenate(groups)), np.arange(n))
    assert all(len(g) <= size and np.array_equal(g, np.sort(g)) for g in groups)
    assert (len(groups) == 1) == (n <= size)
    assert len(groups) & (len(groups) - 1) == 0  # halvings: a power of two
    if len(groups) == 2:  # the first cut is across the axis the turn names, at the median
        axis = turn % 2
        centre = W.mean(axis=0)[:, axis]
        assert centre[groups[0]].max() <= centre[groups[1]].min()


def test_a_team_minimised_in_groups_stays_certified_and_close_to_the_whole_solve():
    scenario, checker = bundled("fields-50")
    start = np.asarray(scenario.team.start)
    W = np.stack([start + np.array(p) for p in [[0.0, 0.0], [4.0, 1.0], [8.0, 2.0], [11.0, 5.0], [14.0, 9.0], [22.0, 10.0]]])
    whole = optimise_length(W, checker, max_rounds=3)
    assert whole.n_newton > 0
    for size in (50, 13):
        res = optimise_length(W, checker, max_rounds=3, group=size)
        assert_sound(scenario, W, res)
        if size == 50:  # the team fits in one group: the same solve
            np.testing.assert_array_equal(res.W, whole.W)
        # in four groups, held MAVs in turn: no more than 1 % longer than the whole solve
        assert res.length_after <= 1.01 * whole.length_after
