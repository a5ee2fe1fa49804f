"""A moving start (FORMATS.md): the first piece continues the state and keeps the rules from t = 0."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from conftest import make_scenario, scenario_dict
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.api import run
from swarmpath.plans import Plan, plan_from_mapping, plan_to_mapping
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.timing.continuation import brake, brake_coefficients, continuation, peak_derivative
from swarmpath.timing.pieces import pieces_to_path
from swarmpath.timing.schedule import schedule
from swarmpath.verification import report

OPEN = {"world": {"obstacles": []}}


def moving(velocity, acceleration=None, start=((3, 3), (4, 3)), **sections):
    team = {"start": [list(p) for p in start], "start_velocity": velocity}
    if acceleration is not None:
        team["start_acceleration"] = acceleration
    return make_scenario(team=team, **sections)


def test_the_first_piece_matches_the_state_and_the_plan_keeps_the_rules():
    scn = moving([[1.0, 0.5], [1.2, 0.4]], [[0.3, 0.0], [0.0, -0.2]])
    result = run(scn, seed=1)
    W = result.final.W
    assert np.array_equal(W[0], scn.team.start)
    checker = FeasibilityChecker(scn)
    for profile in ("stop", "smooth", "blend", "snap"):
        plan, timing, _ = schedule(Plan(scn.name, W), checker, profile=profile, compare=())
        path = timing.path
        p, v, a = scn.team.state()
        assert np.abs(path.evaluate(0.0) - p).max() < 1e-6
        assert np.abs(path.evaluate(0.0, 1) - v).max() < 1e-6
        assert np.abs(path.evaluate(0.0, 2) - a).max() < 1e-6
        assert report(scn, plan)["feasible"], profile
        assert "fallback" not in plan.meta["timing"]
        # and it reads back through the plan file
        again = plan_from_mapping(plan_to_mapping(plan), scn)
        assert report(scn, again)["feasible"]


def test_verify_names_pieces_that_do_not_begin_at_the_state():
    scn = moving([[1.0, 0.0], [1.0, 0.0]])
    rest = scenario_from_mapping(scenario_dict(team={"start": [[3, 3], [4, 3]]}))
    W = run(rest, seed=1).final.W
    plan, _, _ = schedule(Plan(scn.name, W), FeasibilityChecker(rest), profile="smooth", compare=())
    found = report(scn, plan)
    assert not found["feasible"]
    assert any(v.startswith("start state: MAV 0") and "team.start_velocity" in v for v in found["violations"])


@given(st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4), st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
def test_the_brake_keeps_the_limits_against_dense_samples(vel, acc):
    v = np.array(vel).reshape(2, 2)
    a = np.array(acc).reshape(2, 2)
    v *= min(1.0, 1.8 / max(np.linalg.norm(v, axis=1).max(), 1e-9))  # within max_speed, room to brake
    a *= min(1.0, 1.0 / max(np.linalg.norm(a, axis=1).max(), 1e-9))
    p = np.zeros((2, 2))
    pieces = brake(p, v, a, max_speed=2.0, max_acceleration=1.0)
    path = pieces_to_path(list(pieces))
    duration = path.duration
    t = np.linspace(0.0, duration, 2001)
    assert np.linalg.norm(path.evaluate(t, 1), axis=-1).max() <= 2.0 + 1e-9
    assert np.linalg.norm(path.evaluate(t, 2), axis=-1).max() <= 1.0 + 1e-9
    assert np.abs(path.evaluate(0.0) - p).max() < 1e-12
    assert np.abs(path.evaluate(0.0, 1) - v).max() < 1e-12
    assert np.abs(path.evaluate(0.0, 2) - a).max() < 1e-12
    assert np.abs(path.poly(duration, 1)).max() < 1e-9  # at rest at the end
    assert np.abs(path.poly(duration, 2)).max() < 1e-9


@given(st.floats(0.1, 5.0), st.lists(st.floats(-3, 3), min_size=10, max_size=10))
def test_peak_derivative_bounds_the_samples_from_above(T, c):
    C = np.array(c).reshape(5, 1, 2)
    t = np.linspace(0, T, 501)
    for order in (1, 2):
        D = np.polynomial.polynomial.polyder(C[:, 0], order, axis=0)
        samples = np.linalg.norm(np.stack([np.polynomial.polynomial.polyval(t, D[:, k]) for k in range(2)], -1), axis=-1)
        assert samples.max() <= peak_derivative(C, T, order) + 1e-9


def test_without_acceleration_the_brake_is_a_synchronized_segment():
    v = np.array([[1.0, 0.0], [0.0, 2.0]])
    C = brake_coefficients(np.zeros((2, 2)), v, np.zeros((2, 2)), 3.0)
    t = np.linspace(0, 3, 31)
    assert np.allclose(C[5], 0.0)  # the free stop's quintic is the quartic
    progress = np.stack([np.einsum("k,knc->nc", s ** np.arange(C.shape[0]), C) for s in t])
    assert np.allclose(progress[:, 0, 1], 0.0) and np.allclose(progress[:, 1, 0], 0.0)  # each on its velocity's line
    assert np.allclose(progress[:, 0, 0] / 1.0, progress[:, 1, 1] / 2.0)


def test_a_state_that_cannot_stop_short_of_an_obstacle_is_an_input_error():
    # heading for the obstacle at (4..6, 4..6) at 2 m/s from 1.2 m away: braking takes 3 m
    scn = moving([[2.0, 0.0], [0.5, 0.0]], start=((2.8, 5.0), (2.8, 3.0)))
    with pytest.raises(SwarmpathError) as info:
        run(scn, seed=1)
    message = str(info.value)
    assert message.startswith("test.yaml: team.start_velocity: the team cannot come to rest") and "obstacles" in message
    with pytest.raises(SwarmpathError, match="team.start_velocity: the team cannot come to rest"):
        continuation(scn, FeasibilityChecker(scn))


def test_separation_on_the_brake_is_judged():
    # two MAVs flying at each other 1 m apart cannot stop 0.5 m apart
    scn = moving([[1.0, 0.0], [-1.0, 0.0]], start=((2.0, 2.0), (3.0, 2.0)), **OPEN)
    with pytest.raises(SwarmpathError, match="separation"):
        continuation(scn, FeasibilityChecker(scn))


@pytest.mark.parametrize("team, key, text", [
    ({"start_velocity": [[1, 0]]}, "team.start_velocity", "one [x, y] per MAV of team.start (2) (got 1)"),
    ({"start_velocity": [[3, 0], [0, 0]]}, "team.start_velocity[0]", "is 3 m/s, beyond motion.max_speed 2 m/s"),
    ({"start_acceleration": [[0, 0], [0, 1.5]]}, "team.start_acceleration[1]", "beyond motion.max_acceleration 1"),
    ({"start_velocity": [[1, "x"], [0, 0]]}, "team.start_velocity[0]", "must be a pair of numbers"),
    ({"start_velocities": [[1, 0], [0, 0]]}, "team.start_velocities", "is not a known key; did you mean 'start_velocity'?"),
])
def test_bad_start_states_are_named(team, key, text):
    data = scenario_dict(team={"start": [[1, 1], [2, 1]], **team})
    with pytest.raises(SwarmpathError) as info:
        scenario_from_mapping(data, label="s.yaml")
    assert str(info.value).startswith(f"s.yaml: {key} ") and text in str(info.value)


def test_a_zero_state_is_rest():
    scn = moving([[0, 0], [0, 0]], [[0, 0], [0, 0]])
    assert not scn.team.is_moving and scn.team.start_velocity is None
    assert continuation(scn, FeasibilityChecker(scn)) is None


@pytest.mark.parametrize("v, a, relaxed", [
    ([[1.95, 0.0]], [[0.9, 0.0]], True),    # near full speed and still speeding up
    ([[1.5, 0.0]], [[0.0, 1.0]], None),     # turning at full acceleration
    ([[2.0, 0.0]], [[0.0, 0.6]], None),     # full speed in a turn
])
def test_near_the_limits_the_brake_keeps_them_relaxing_its_acceleration_first_where_it_must(v, a, relaxed):
    p = np.zeros((1, 2))
    v, a = np.array(v), np.array(a)
    pieces = brake(p, v, a, max_speed=2.0, max_acceleration=1.0)
    if relaxed:
        assert len(pieces) == 2  # no quartic alone keeps the speed limit there
    path = pieces_to_path(list(pieces))
    t = np.linspace(0.0, path.duration, 4001)
    assert np.linalg.norm(path.evaluate(t, 1), axis=-1).max() <= 2.0 * (1 + 1e-5)
    assert np.linalg.norm(path.evaluate(t, 2), axis=-1).max() <= 1.0 * (1 + 1e-5)
    assert np.abs(path.evaluate(0.0, 2) - a).max() < 1e-12 and np.abs(path.poly(path.duration, 1)).max() < 1e-9


def test_a_moving_start_goes_through_the_file_mapping_and_back():
    import swarmpath

    scn = moving([[1.0, 0.5], [1.2, 0.4]], [[0.3, 0.0], [0.0, -0.2]])
    data = swarmpath.scenario_to_mapping(scn)
    assert data["team"]["start_velocity"] == [[1.0, 0.5], [1.2, 0.4]]
    again = swarmpath.load_scenario(data)
    assert all(np.array_equal(x, y) for x, y in zip(again.team.state(), scn.team.state()))
    rest = swarmpath.scenario_to_mapping(scenario_from_mapping(scenario_dict(team={"start": [[3, 3], [4, 3]]})))
    assert "start_velocity" not in rest["team"] and "start_acceleration" not in rest["team"]
