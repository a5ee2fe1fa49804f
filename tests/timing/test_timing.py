"""Timing: limits hold, synchronization, blends certified and never slower than stops."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT, make_scenario, seg
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing.parametrise import PROFILES, parametrise, trapezoid

EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"
TOL = 1e-9


@pytest.fixture(scope="module")
def corridor():
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    return scn, FeasibilityChecker(scn), load_plan(EXAMPLE, scn).waypoints


def random_path(rng, n=3, r=5):
    """A feasible-looking wandering formation in an empty 40 m map."""
    start = np.array([[1.0, 1.0], [2.0, 1.0], [1.5, 1.8]])[:n]
    steps = rng.normal(0, 3, (r - 1, 1, 2)) + rng.normal(0, 0.3, (r - 1, n, 2))
    return np.concatenate([start[None], start + np.cumsum(steps, axis=0)]) + 15.0


def limits_hold(result, v, a, *, check_accel=True):
    path = result.path
    t = np.concatenate([np.linspace(0, path.duration, 4001), path.breaks])
    t = np.concatenate([t, np.clip(path.breaks + 1e-9, 0, path.duration), np.clip(path.breaks - 1e-9, 0, path.duration)])
    speed = np.linalg.norm(path.evaluate(t, 1), axis=-1)
    assert speed.max() <= v * (1 + 1e-9)
    if check_accel:
        assert np.linalg.norm(path.evaluate(t, 2), axis=-1).max() <= a * (1 + 1e-9)


@settings(max_examples=30)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["stop", "smooth", "constant"]), st.floats(0.5, 4), st.floats(0.3, 3))
def test_limits_hold_and_waypoints_are_reached_together(seed, profile, v, a):
    W = random_path(np.random.default_rng(seed))
    result = parametrise(W, profile=profile, max_speed=v, max_acceleration=a)
    limits_hold(result, v, a, check_accel=profile != "constant")
    # every MAV is at W[k] at times[k]: the team arrives together
    assert np.abs(result.path.evaluate(result.times) - W).max() < 1e-9
    assert result.times[0] == 0 and np.all(np.diff(result.times) > 0)
    if profile != "constant":  # rest at every waypoint
        assert np.abs(result.path.evaluate(result.times, 1)).max() < 1e-9


def test_stop_matches_closed_form_trapezoid_on_one_segment():
    W = seg([[0, 0], [1, 0]], [[10, 0], [6, 0]])  # longest segment 10 m
    result = parametrise(W, profile="stop", max_speed=2.0, max_acceleration=1.0)
    assert result.duration == pytest.approx(10 / 2 + 2 / 1)
    assert trapezoid(10, 2, 1) == (7.0, 2.0)
    short = parametrise(W * 0.1, profile="stop", max_speed=2.0, max_acceleration=1.0)
    assert short.duration == pytest.approx(2 * np.sqrt(1.0 / 1.0))  # triangle over 1 m
    # MAV 1 flies 5 m in the same time: half the speed, on its straight line
    mid = result.path.evaluate(result.duration / 2)
    assert mid[0] == pytest.approx([5, 0]) and mid[1] == pytest.approx([3.5, 0])


def test_constant_is_thesis_dummy_speed():
    W = seg([[0, 0], [1, 0]], [[4, 3], [1, 2]])
    result = parametrise(W, profile="constant", max_speed=2.0, max_acceleration=1.0)
    assert result.duration == pytest.approx(5 / 2)
    assert np.linalg.norm(result.path.evaluate(1.0, 1)[0]) == pytest.approx(2.0)


def test_blend_on_corridor_certified_faster_and_within_limits(corridor):
    scn, checker, W = corridor
    stop = parametrise(W, checker, profile="stop")
    blend = parametrise(W, checker, profile="blend")
    assert blend.duration <= stop.duration
    assert blend.duration < 0.8 * stop.duration
    limits_hold(blend, scn.motion.max_speed, scn.motion.max_acceleration)
    t, P = blend.path.sample(0.05)
    assert checker.is_valid_samples(P)
    t, P = blend.path.sample(0.002)  # much finer than it was certified at
    assert checker.is_valid_samples(P)
    assert np.abs(blend.path.evaluate([0.0, blend.duration]) - W[[0, -1]]).max() < 1e-9


def test_blend_shrinks_or_stops_where_a_corner_cut_would_collide():
    # MAV 0 turns tightly around the obstacle's corner (6, 6): cutting it enters the obstacle.
    scn = make_scenario(team={"start": [[1, 6.05], [1, 7]]})
    checker = FeasibilityChecker(scn)
    W = seg([[1, 6.05], [1, 7]], [[6.05, 6.05], [7, 7]], [[6.05, 1.0], [7, 1.0]])
    assert checker.is_valid_path(W)
    blend = parametrise(W, checker, profile="blend")
    stop = parametrise(W, checker, profile="stop")
    t, P = blend.path.sample(0.001)
    assert checker.is_valid_samples(P)
    # the corner is not cut: it is flown through its waypoint, slowed, or stopped at
    assert blend.n_through + blend.n_blends_shrunk + blend.n_stops >= 1
    assert blend.duration <= stop.duration


def test_blend_never_infeasible_never_slower_than_stop():
    scn = make_scenario(world={"bounds": [0, 0, 40, 40], "obstacles": [[[18, 18], [22, 18], [22, 22], [18, 22]]],
                               "goal_areas": [[[30, 30], [35, 30], [35, 35]]]},
                        team={"start": [[16, 16], [17, 16], [16.5, 16.8]]})
    checker = FeasibilityChecker(scn)
    paths = [random_path(np.random.default_rng(seed)) for seed in range(60)]
    feasible = [W for W in paths if checker.is_valid_path(W)]
    assert len(feasible) >= 10
    for W in feasible:
        blend = parametrise(W, checker, profile="blend")
        stop = parametrise(W, checker, profile="stop")
        assert blend.duration <= stop.duration + 1e-9
        limits_hold(blend, scn.motion.max_speed, scn.motion.max_acceleration)
        assert checker.is_valid_samples(blend.path.sample(0.01)[1])


def test_hover_segments_and_errors():
    W = seg([[0, 0], [1, 0]], [[0, 0], [1, 0]], [[3, 0], [4, 0]])
    for profile in PROFILES[:3]:
        result = parametrise(W, profile=profile, max_speed=2, max_acceleration=1)
        assert np.all(np.diff(result.times) > 0)
    from swarmpath.errors import SwarmpathError

    with pytest.raises(SwarmpathError, match="single configuration"):
        parametrise(W[:1], profile="stop", max_speed=2, max_acceleration=1)
    with pytest.raises(SwarmpathError, match="^profile must be one of"):
        parametrise(W, profile="fast", max_speed=2, max_acceleration=1)
