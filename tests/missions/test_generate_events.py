"""Random mission events (swarmpath.missions.generate.random_events): what each kind promises."""

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import oracle
from swarmpath.missions.events import events_from_mapping
from swarmpath.missions.generate import BRAKE_S, OBSTACLE_CLEARANCE, SHIFT_S, random_events
from swarmpath.scenario.generate import is_passable
from swarmpath.scenario.io import scenario_from_mapping

#: Five MAVs in a chain 1.2 m apart (range 2 m: each links its neighbours only), flying along x.
CHAIN = {
    "name": "chain",
    "world": {"bounds": [0, 0, 30, 12], "obstacles": [[[12, 8], [14, 8], [14, 12], [12, 12]]],
              "goal_areas": [[[24, 3], [29, 3], [29, 9], [24, 9]]]},
    "team": {"start": [[1 + 1.2 * i, 6] for i in range(5)]},
    "constraints": {"min_separation": 0.5, "max_range": 2.0},
}


def chain_trace():
    t = np.arange(0, 20.01, 0.1)
    P = np.array(CHAIN["team"]["start"], dtype=float)[None] + np.stack([np.minimum(t, 18.0), 0 * t], -1)[:, None]
    return t, P


def at(t, P, s):
    return np.array([np.interp(s, t, P[:, i, k]) for i in range(P.shape[1]) for k in range(2)]).reshape(-1, 2)


@settings(max_examples=40)
@given(st.integers(0, 2**31 - 1))
def test_losses_never_split_the_rest_and_obstacles_never_appear_on_a_mav(seed):
    t, P = chain_trace()
    events = random_events(np.random.default_rng(seed), CHAIN, (t, P), count=(1, 3), margin=0.1)["events"]
    assert 1 <= len(events) <= 3
    scenario = scenario_from_mapping(CHAIN)
    events_from_mapping({"events": events}, scenario)  # a valid events file
    times = [e["t"] for e in events]
    assert times == sorted(times) and all(b - a >= 1.5 - 1e-9 for a, b in zip(times, times[1:]))
    lost = set()
    for e in events:
        flying = [i for i in range(5) if i not in lost]
        if e["kind"] == "lose":
            rest = [i for i in flying if i != e["mav"]]
            for s in np.arange(e["t"] - SHIFT_S, e["t"] + SHIFT_S + 1e-9, 0.25):  # and round it
                q = at(t, P, s)[rest]
                sub = {**CHAIN, "team": {"start": q.tolist()}}
                assert "localization" not in oracle.config_violations(sub, q)  # the brute-force oracle's rule 4
            assert e["mav"] in (min(flying), max(flying))  # in a chain only an end may go
            lost.add(e["mav"])
        elif e["kind"] == "obstacle":
            poly = shapely.Polygon(e["polygon"])
            assert shapely.box(*CHAIN["world"]["bounds"]).covers(poly)
            assert not poly.intersects(shapely.Polygon(CHAIN["world"]["goal_areas"][0]))
            for s in np.arange(e["t"] - SHIFT_S, e["t"] + e["warning"] + BRAKE_S, 0.05):
                d = shapely.distance(poly, shapely.points(at(t, P, s)[flying]))
                assert d.min() >= 0.1 + OBSTACLE_CLEARANCE - 1e-3  # never on a MAV (nor near one)
        elif e["kind"] == "goal":
            g = shapely.Polygon(e["goal_areas"][0])
            assert g.area >= len(flying) * 1.0 and shapely.box(*CHAIN["world"]["bounds"]).covers(g)
            assert is_passable({**CHAIN, "world": {**CHAIN["world"], "goal_areas": e["goal_areas"]},
                                "team": {"start": at(t, P, e["t"])[flying].tolist()}})
        else:
            assert 0.5 <= np.hypot(*e["wind"]) <= 2.0 + 1e-3 and 2.0 <= e["duration"] <= 8.0 + 1e-3


def test_a_forecast_that_refuses_an_event_has_it_drawn_again():
    t, P = chain_trace()
    asked = []

    def trace(events):
        asked.append(len(events))
        if events and events[-1]["kind"] != "wind":
            return None  # the mission's re-planning could not take it
        return t, P

    events = random_events(np.random.default_rng(3), CHAIN, trace, count=(3, 3))["events"]
    assert [e["kind"] for e in events] == ["wind"] * 3
    assert asked[0] == 0 and max(asked) == 3


def test_the_same_seed_draws_the_same_events():
    t, P = chain_trace()
    a = random_events(np.random.default_rng(11), CHAIN, (t, P))
    b = random_events(np.random.default_rng(11), CHAIN, (t, P))
    assert a == b and a["format"] == "swarmpath.events/1"


@pytest.mark.parametrize("kinds", [("lose",), ("obstacle",), ("goal",)])
def test_each_kind_can_be_drawn_alone(kinds):
    t, P = chain_trace()
    events = random_events(np.random.default_rng(5), CHAIN, (t, P), kinds=kinds, count=(2, 2))["events"]
    assert events and {e["kind"] for e in events} == set(kinds)


@pytest.mark.parametrize("spacing, drawn", [(1.85, True), (1.95, False)])
def test_a_loss_is_drawn_only_where_every_link_of_the_rest_holds_with_the_margin(spacing, drawn):
    # MAVs 0 and 1 `spacing` apart, MAV 2 between them 0.5 m aside (range 2 m): losing MAV 2
    # leaves the link 0-1, which holds with a 0.1 m margin at 1.85 m, not at 1.95 m (as written
    # it does); losing 0 or 1 leaves a 1.1 m link
    start = [[5, 6], [5 + spacing, 6], [5 + spacing / 2, 6.5]]
    trio = {**CHAIN, "team": {"start": start}}
    t = np.arange(0, 20.01, 0.1)
    P = np.array(start, dtype=float)[None] + np.stack([0.5 * t, 0 * t], -1)[:, None]
    lost = [e["mav"] for seed in range(12)
            for e in random_events(np.random.default_rng(seed), trio, (t, P), kinds=("lose",), count=(1, 1),
                                   margin=0.1)["events"]]
    assert len(lost) == 12 and (2 in lost) == drawn
