"""A re-plan never stops the team short of the goal when a better end is there: the other
planner where the first falls short of the ideal coverage value, the best end found where
none reaches it, a hold only where nothing beats it."""

from types import SimpleNamespace

import numpy as np
import pytest

from swarmpath import metrics, pipeline
from swarmpath.errors import SwarmpathError
from swarmpath.missions.events import events_from_mapping
from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions, initial_plan
from swarmpath.missions.replan import Replanner, ideal_value
from swarmpath.missions.world import Timeline
from swarmpath.scenario.io import load_scenario, resolve_scenario, scenario_from_mapping
from swarmpath.scenario.model import Safety
from test_mission import OPTIONS, STRIP

#: The strip without its wall: straight flights from the start to these ends keep the rules.
OPEN = {**STRIP, "world": {**STRIP["world"], "obstacles": []}}
#: Three 1 m^2 footprints inside the goal area (x 12.5-15.5, y 2-6), the start's order kept.
INSIDE = np.array([[13.0, 3.0], [15.0, 3.0], [14.0, 4.5]])
HALF_IN = INSIDE - [2.0, 0.0]  # MAV 1's footprint in the goal area, the others' outside


def replanner():
    scenario = scenario_from_mapping(OPEN, label="open.yaml")
    return scenario, Replanner(Timeline(scenario, ()), OPTIONS.policy, seed=0)


def straight(q, end):
    return np.stack([q, end])


@pytest.mark.parametrize("trigger, order", [("lose", ["rrt", "deploy"]), ("goal", ["deploy"])])
def test_the_other_planner_is_asked_where_the_first_falls_short(monkeypatch, trigger, order):
    # after a loss the RRT first, short of the goal, then deploy; after a goal move deploy first,
    # at the ideal: the RRT is not asked
    from swarmpath.planning import deploy

    scenario, rp = replanner()
    q = np.asarray(scenario.team.start, dtype=float)
    asked = []

    def fake(sc, checker, *, seed, planner="rrt", planner_options=None):
        asked.append(planner)
        return SimpleNamespace(W=straight(q, HALF_IN if planner == "rrt" else INSIDE))

    monkeypatch.setattr(pipeline, "plan_stage", fake)
    monkeypatch.setattr(deploy, "deploy", lambda sc, checker, **kw: fake(sc, checker, seed=0, planner="deploy"))
    W = rp._full(q, scenario, rp.planning_checker(scenario), None, np.random.default_rng(0), trigger)
    assert asked == order
    assert metrics.coverage_value(scenario, W[-1]) == pytest.approx(ideal_value(scenario))


def test_the_best_end_short_of_the_ideal_beats_a_hold_and_says_so(monkeypatch):
    scenario, rp = replanner()
    q = np.asarray(scenario.team.start, dtype=float)
    monkeypatch.setattr(Replanner, "_full", lambda self, q, *a: straight(q, HALF_IN))
    repair = rp.from_rest(q, 0.0, (0, 1, 2), "goal", 0.0, None)
    value = metrics.coverage_value(scenario, HALF_IN)
    assert 0 < value < ideal_value(scenario)
    assert np.allclose(repair.plan.waypoints[-1], HALF_IN) and repair.strategy == "full"
    assert repair.short is not None and f"{value:.3f}" in repair.short
    # an end no better than where the team stands is not flown: a hold instead
    monkeypatch.setattr(Replanner, "_full", lambda self, q, *a: straight(q, q + [0.5, 0.0]))
    with pytest.raises(SwarmpathError, match="coverage value"):
        rp.from_rest(q, 0.0, (0, 1, 2), "goal", 0.0, None)


def test_an_ideal_end_is_not_reported_short(monkeypatch):
    scenario, rp = replanner()
    q = np.asarray(scenario.team.start, dtype=float)
    monkeypatch.setattr(Replanner, "_full", lambda self, q, *a: straight(q, INSIDE))
    assert rp.from_rest(q, 0.0, (0, 1, 2), "goal", 0.0, None).short is None


@pytest.mark.slow
def test_a_tight_goal_after_a_loss_is_reached():
    # benchmarks/bench_mission.py --seed 7, corridor moderate, under the fixed 0.15 m margins
    # missions had then: the RRT stalled at 1.995 of the ideal 2 m^2 and the team held short
    # (coverage value 0); the deploy planner reaches the ideal
    events = {"events": [{"t": 6.682, "kind": "lose", "mav": 2},
                         {"t": 8.182, "kind": "wind", "wind": [-0.732, 0.794], "duration": 3.985},
                         {"t": 16.614, "kind": "goal",
                          "goal_areas": [[[19.581, 1.85], [19.581, 3.188], [22.428, 3.188], [22.428, 1.85]]]}]}
    scenario = load_scenario(resolve_scenario("corridor"))
    options = MissionOptions(level="moderate", margins=Safety(0.15, 0.15, 0.15), latency=0.05, engine="reference")
    # the events were drawn against the RRT's plan before take-off (auto then chose the RRT)
    from dataclasses import replace

    initial = initial_plan(scenario, replace(options, planner="rrt"), seed=426601324)
    run = MissionRun(scenario, events_from_mapping(events, scenario), options=options, seed=426601324,
                     initial=initial)
    (result,) = fly_missions([run])
    assert result.success, result.verdict.reasons
    assert [r.outcome for r in result.replans if r.trigger == "goal"] == ["replanned"]


def test_after_a_loss_a_plan_short_of_the_ideal_is_kept_if_it_falls_no_further_short():
    # generated-7-4 (--seed 7): its plan before take-off ended 0.06 m^2 short of the ideal (the
    # planner's best); after a loss the keep test asked the rest for the ideal, re-planned 20
    # MAVs from scratch and, late, found no brake keeping rule 4: a split the loss never made
    from swarmpath.missions.events import Event
    from swarmpath.missions.loop import _path
    from swarmpath.missions.reference import Reference, Segment

    open_strip = scenario_from_mapping(OPEN, label="open.yaml")
    q = np.asarray(open_strip.team.start, dtype=float)
    lose = Event(1.0, "lose", mav=0)
    rp = Replanner(Timeline(open_strip, (lose,)), OPTIONS.policy, seed=0)
    plan = rp.timed(straight(q, HALF_IN), open_strip)
    reference = Reference(3, open_strip.motion.altitude)
    reference.splice(Segment(0.0, (0, 1, 2), _path(plan), plan=0))
    short = ideal_value(open_strip) - metrics.coverage_value(open_strip, HALF_IN)
    assert short > 0.5
    assert rp.keep(reference, 1.2, (1, 2), 1.0, change=lose, short=short) is None
    assert "coverage value" in rp.keep(reference, 1.2, (1, 2), 1.0, change=lose, short=0.0)


@pytest.mark.parametrize("why, split", [
    ("its end's coverage value is 1.000 of the ideal 2.000 m^2", False),
    ("the rest of the plan breaks a rule: localization: graph splits into 2 components", True)])
def test_a_failed_brake_after_a_loss_is_a_split_only_where_the_rest_breaks_rule_4(monkeypatch, why, split):
    from swarmpath.missions.loop import initial_plan

    scenario = scenario_from_mapping(STRIP, label="strip.yaml")
    run = MissionRun(scenario, events_from_mapping({"events": [{"t": 0.0, "kind": "lose", "mav": 2}]}, scenario),
                     options=OPTIONS, initial=initial_plan(scenario, OPTIONS))

    def no_brake(self, *args, **kwargs):
        raise SwarmpathError("the team cannot brake")

    monkeypatch.setattr(Replanner, "keep", lambda self, *args, **kwargs: why)
    monkeypatch.setattr(Replanner, "brake", no_brake)
    run.decide(0.0)
    assert bool(run.splits) == split
    assert run.replans[-1].outcome == "failed"
    assert any(c[2] == "retry" for c in run.confirms) != split  # a plan that misses the goal is tried again
