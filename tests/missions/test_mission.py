"""Missions that re-plan in flight: each event kind, switches, splits, the files, every plan certified."""

import json

import numpy as np
import pytest

from swarmpath.missions.events import events_from_mapping
from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions, initial_plan
from swarmpath.missions.files import load_mission, write_mission
from swarmpath.plans import load_plan
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.scenario.model import Safety
from swarmpath.verification import report

#: A strip 16 x 8 m: a wall stub half-way, the goal at the far end; three MAVs.
STRIP = {
    "name": "strip",
    "world": {"bounds": [0, 0, 16, 8], "obstacles": [[[7, 0], [8, 0], [8, 3.5], [7, 3.5]]],
              "goal_areas": [[[12.5, 2], [15.5, 2], [15.5, 6], [12.5, 6]]]},
    "team": {"start": [[1, 3], [2, 3], [1.5, 4]]},
    "constraints": {"min_separation": 0.5, "max_range": 3.0},
}
#: Deterministic: calm air (but the light level's margins, for the wind event), every re-plan
#: taking 0.2 s of mission time.
OPTIONS = MissionOptions(level="calm", margins=Safety(0.1, 0.1, 0.1), latency=0.2)


@pytest.fixture(scope="module")
def strip():
    scenario = scenario_from_mapping(STRIP, label="strip.yaml")
    return scenario, initial_plan(scenario, OPTIONS)


def at(plan, t):
    """The team's middle (2,) on a plan's pieces at time t."""
    from swarmpath.timing.pieces import Piece, pieces_to_path

    path = pieces_to_path([Piece(T, np.asarray(C)) for T, C in plan.pieces])
    return path.evaluate(t).mean(axis=0)


def events_of(strip, kind):
    scenario, plan = strip
    if kind == "obstacle":  # across the route, 4 m ahead of where the team is when it is solid
        x, y = at(plan, 6.5)
        poly = [[x - 0.6, y - 1.5], [x + 0.6, y - 1.5], [x + 0.6, y + 1.5], [x - 0.6, y + 1.5]]
        return [{"t": 2.0, "kind": "obstacle", "polygon": poly, "warning": 1.5}]
    if kind == "lose":
        return [{"t": 2.5, "kind": "lose", "mav": 2}]
    if kind == "goal":
        return [{"t": 3.0, "kind": "goal", "goal_areas": [[[10, 5], [13, 5], [13, 7.5], [10, 7.5]]]}]
    return [{"t": 2.0, "kind": "wind", "wind": [0.0, 1.5], "duration": 3.0}]


def mission(strip, events, **options):
    scenario, plan = strip
    opts = OPTIONS if not options else MissionOptions(**{**OPTIONS.__dict__, **options})
    return MissionRun(scenario, events_from_mapping({"events": events}, scenario), options=opts, initial=plan)


def switches_are_continuous(result):
    """The reference keeps position, velocity and acceleration across every switch."""
    runs = [p.meta["mission"] for p in result.plans]
    for k, (plan, meta) in enumerate(zip(result.plans[1:], runs[1:]), 1):
        C = np.asarray(plan.pieces[0][1])
        scenario = result.plan_scenarios[k]
        p, v, a = scenario.team.state()
        assert np.abs(C[0] - p).max() < 1e-6
        assert np.abs(C[1] - v).max() < 1e-6
        assert np.abs(2 * C[2] - a).max() < 1e-6 if C.shape[0] > 2 else True


def every_plan_certified(result):
    for plan, scenario in zip(result.plans, result.plan_scenarios):
        out = report(scenario, plan, with_margins=True)
        assert out["feasible"], out["violations"][:3]


@pytest.mark.slow
def test_each_event_kind_in_a_small_mission(strip):
    pytest.importorskip("rotorpy")
    kinds = ("obstacle", "lose", "goal", "wind")
    runs = [mission(strip, events_of(strip, kind)) for kind in kinds]
    results = dict(zip(kinds, fly_missions(runs)))
    for kind, result in results.items():
        assert result.success, (kind, result.verdict.reasons)
        assert not result.verdict.rules_broken
        assert [r.trigger for r in result.replans][:1] == [kind]
        switches_are_continuous(result)
        every_plan_certified(result)
    obstacle = results["obstacle"].replans[0]
    assert obstacle.outcome == "replanned" and obstacle.strategy in ("detour", "full")
    assert results["goal"].replans[0].strategy == "full"
    assert results["goal"].verdict.coverage_value == pytest.approx(3.0)  # three footprints in the new goal
    assert results["lose"].verdict.coverage_value == pytest.approx(2.0)  # the two left
    assert results["wind"].replans[0].outcome == "kept"
    assert results["lose"].flight.meta["left_at"] == [None, None, 2.5]


def test_the_reference_engine_flies_the_plan_exactly_and_judges_it(strip):
    (result,) = fly_missions([mission(strip, events_of(strip, "obstacle"))], engine="reference")
    assert result.success, result.verdict.reasons
    assert np.abs(result.flight.positions - result.flight.planned).max() < 1e-9
    switches_are_continuous(result)
    every_plan_certified(result)
    r = result.replans[0]
    # first meant for t + estimate (0.05 s) + allowance (0.1 s); the re-plan's 0.2 s missed that,
    # so it was committed again at t + 0.2 s + allowance
    assert r.missed == 1 and r.commit == pytest.approx(2.0 + 0.2 + 0.1, abs=1e-9)
    assert r.start >= r.commit


def test_a_commit_missed_is_made_again_later(strip):
    # every re-plan takes 0.6 s, longer than the 0.05 s estimate and 0.1 s allowance
    (result,) = fly_missions([mission(strip, events_of(strip, "goal"), latency=0.6)], engine="reference")
    r = result.replans[0]
    assert r.missed >= 1 and r.commit == pytest.approx(r.t + 0.6 + 0.1, abs=1e-9)
    assert result.success, result.verdict.reasons
    switches_are_continuous(result)


def test_a_loss_that_splits_the_team_is_the_events_and_the_team_joins_again(strip):
    # MAV 1 in the middle of a line; the ends 3.6 m apart, beyond the 3 m range
    scenario = scenario_from_mapping({**STRIP, "team": {"start": [[1, 4], [2.8, 4], [4.6, 4]]}}, label="line.yaml")
    plan = initial_plan(scenario, OPTIONS)
    run = MissionRun(scenario, events_from_mapping({"events": [{"t": 0.5, "kind": "lose", "mav": 1}]}, scenario),
                     options=OPTIONS, initial=plan)
    (result,) = fly_missions([run], engine="reference")
    v = result.verdict
    assert not v.success
    assert v.splits and v.splits[0]["mav"] == 1 and v.splits[0]["instant"]
    assert v.splits[0]["until"] is not None  # joined again
    assert any(r.startswith("split by the event: the loss of MAV 1") and "joined again" in r for r in v.reasons)
    # the split is the only reason: while the team joins, rule 4 is not a drift to hold for
    assert len(v.reasons) == 1 and not [r for r in result.replans if r.outcome == "failed"], v.reasons
    assert all(x.rule == "localization" for x in v.violations)  # only the split's rule, only till joined
    assert all(x.until <= v.splits[0]["until"] for x in v.violations)
    assert result.replans[0].strategy == "reconnect"
    assert v.coverage_value == pytest.approx(2.0)  # the two left reach the goal after joining


def test_the_files_are_written_and_read_back(strip, tmp_path):
    (result,) = fly_missions([mission(strip, events_of(strip, "obstacle") + events_of(strip, "lose"))],
                             engine="reference")
    files = write_mission(result, tmp_path)
    names = {f.relative_to(tmp_path).as_posix() for f in files}
    assert {"mission.json", "events.yaml", "flight.npz", "flight.json", "mission-paths.png",
            "mission-timeline.png", "plans/plan-00.json", "plans/plan-00.scenario.json"} <= names
    doc = json.loads((tmp_path / "mission.json").read_text())
    assert doc["format"] == "swarmpath.missions/1" and doc["verdict"]["success"] is True
    assert [e["kind"] for e in doc["events"]] == ["obstacle", "lose"]
    assert doc["replans"][0]["trigger"] == "obstacle" and doc["replans"][0]["latency"] == 0.2
    for k, entry in enumerate(doc["plans"]):
        scenario = scenario_from_mapping(json.loads((tmp_path / entry["file"].replace(".json", ".scenario.json")).read_text()))
        plan = load_plan(tmp_path / entry["file"], scenario)
        assert report(scenario, plan, with_margins=True)["feasible"]
    again = load_mission(tmp_path, strip[0])
    assert [e.kind for e in again["events"]] == ["obstacle", "lose"]


def test_keep_judges_what_a_change_can_break_as_the_whole_check_does(strip):
    # oracle: the keep test judging every piece with every rule (certified=False)
    from swarmpath.missions.events import Event

    # the RRT's plans (deploy's keep the links so well that no loss here breaks them): both
    # outcomes are met
    scenario, _ = strip
    rrt = MissionOptions(**{**OPTIONS.__dict__, "planner": "rrt"})
    plan = initial_plan(scenario, rrt)
    run = MissionRun(scenario, (), options=OPTIONS, initial=plan)
    line = scenario_from_mapping({**STRIP, "team": {"start": [[1, 4], [2.4, 4], [3.8, 4]]}}, label="line.yaml")
    line_plan = initial_plan(line, rrt)
    line_run = MissionRun(line, (), options=OPTIONS, initial=line_plan)
    rng = np.random.default_rng(0)
    agree = {"lose": [0, 0], "obstacle": [0, 0]}
    for k in range(12):
        t = float(rng.uniform(0.5, 10.0))
        mav = int(rng.integers(3))
        lose = Event(t, "lose", mav=mav)
        for where, flown in ((scenario, run), (line, line_run)):
            runner = MissionRun(where, (lose,), options=OPTIONS, initial=flown.initial)
            rest = tuple(i for i in range(3) if i != mav)
            fast = runner.replanner.keep(flown.reference, t + 0.15, rest, t, change=lose, certified=True)
            whole = runner.replanner.keep(flown.reference, t + 0.15, rest, t, change=lose, certified=False)
            assert (fast is None) == (whole is None), (t, mav, fast, whole)
            agree["lose"][fast is None] += 1
        x, y = at(plan, float(rng.uniform(t, 13.0))) + rng.uniform(-1.5, 1.5, 2)
        w = float(rng.uniform(0.3, 1.5))
        box = np.array([[x - w, y - w], [x + w, y - w], [x + w, y + w], [x - w, y + w]])
        box = np.clip(box, 0.1, [15.9, 7.9])
        obstacle = Event(t, "obstacle", polygon=box, warning=0.5)
        runner = MissionRun(scenario, (obstacle,), options=OPTIONS, initial=plan)
        fast = runner.replanner.keep(run.reference, t + 0.15, (0, 1, 2), t, change=obstacle, certified=True)
        whole = runner.replanner.keep(run.reference, t + 0.15, (0, 1, 2), t, change=obstacle, certified=False)
        assert (fast is None) == (whole is None), (t, box, fast, whole)
        agree["obstacle"][fast is None] += 1
    assert all(a > 0 and b > 0 for a, b in agree.values()), agree  # both outcomes were met


def test_an_end_short_of_the_ideal_succeeds_only_as_the_best_the_plan_reported(strip):
    # the plan before take-off ends 2 m short of the goal area (planned for one shifted so):
    # its end is what it reported, so the mission succeeds, flagged; judged as if the plan
    # had claimed the ideal, the same end fails and says why
    from swarmpath.missions.verdict import judge_mission

    scenario, _ = strip
    shifted = {**STRIP, "world": {**STRIP["world"], "goal_areas": [[[10.5, 2], [13.5, 2], [13.5, 6], [10.5, 6]]]}}
    plan = initial_plan(scenario_from_mapping(shifted, label="shifted.yaml"), OPTIONS)
    run = MissionRun(scenario, (), options=OPTIONS, initial=plan)
    assert 0 < run.short
    (result,) = fly_missions([run], engine="reference")
    assert result.success and result.verdict.best_reported, result.verdict.reasons
    assert result.verdict.coverage_value < result.verdict.ideal_value
    run.short = 0.0
    verdict = judge_mission(run, result.flight)
    assert not verdict.success and not verdict.best_reported
    assert any("coverage value" in r for r in verdict.reasons)



def test_joining_cells_are_assigned_where_paths_exist_and_refused_where_none_do():
    from swarmpath.errors import SwarmpathError
    from swarmpath.missions.replan import joining_cells

    inf = np.inf
    # the cheaper diagonal needs an unreachable pair: the only finite assignment is taken
    assert joining_cells(np.array([[1.0, inf], [2.0, 9.0]])).tolist() == [0, 1]
    assert joining_cells(np.array([[inf, 1.0], [1.0, inf]])).tolist() == [1, 0]
    for cost in (np.array([[inf, inf], [1.0, 2.0]]),   # MAV 0 reaches no cell
                 np.array([[1.0, inf], [2.0, inf]]),   # no MAV reaches cell 1
                 np.array([[1.0, inf], [1.0, inf]])):
        with pytest.raises(SwarmpathError, match="no free path to join the team"):
            joining_cells(cost)
