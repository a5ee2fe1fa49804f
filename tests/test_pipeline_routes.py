"""Route choice in the pipeline: candidates tried, the best certified kept; the deploy planner's fallback."""

import numpy as np

from conftest import ROOT
from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
import pytest

from swarmpath.cli import build_parser, error_text
from swarmpath.errors import SwarmpathError
from swarmpath.pipeline import AUTO_ROUTES, ROUTE_WORTH, candidates, choose_planner, plan_stage, run, summary_table
from swarmpath.scenario.generate import random_scenario, tight_goals
from swarmpath.scenario.io import load_scenario, scenario_from_mapping

import yaml


def test_candidates_start_with_the_planner_and_seed():
    assert candidates("deploy", 5, 1) == [("deploy", 5)]
    more = candidates("rrt", 5, 3)
    assert more[0] == ("rrt", 5) and len({s for _, s in more}) == 3 and all(p == "rrt" for p, _ in more)


def test_auto_plans_deploy_first_at_every_size():
    assert choose_planner("auto", None, 3) == ("deploy", AUTO_ROUTES)
    assert choose_planner("auto", None, 200) == ("deploy", AUTO_ROUTES)
    assert choose_planner("auto", 3, 200) == ("deploy", 3)  # what is given is kept
    assert choose_planner("rrt", None, 200) == ("rrt", 1)
    with pytest.raises(SwarmpathError, match="^planner_name must be auto or one of rrt, deploy") as info:
        choose_planner("prm", None, 3)
    assert error_text(info.value).startswith("--planner must be")  # only the command line names flags
    run_help = build_parser()._subparsers._group_actions[0].choices["run"].format_help()
    assert f"{ROUTE_WORTH:.2f} x the ideal-end bound" in " ".join(run_help.split())  # the help states the rule


def test_best_of_two_routes_is_kept_and_reported():
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    result = run(scn, seed=2, routes=2)
    info = result.stages[0].info
    assert info["routes_tried"] == 2 and len(info["trials"]) == 2
    lengths = [t["length"] for t in info["trials"]]
    assert result.final.length == min(lengths)
    assert info["trials"][info["route_kept"]]["length"] == result.final.length
    assert FeasibilityChecker(scn).is_valid_path(result.final.W)
    assert "routes: 2 tried, kept" in summary_table(result)


def test_deploy_falls_back_to_the_rrt_where_it_finds_no_path(monkeypatch):
    import swarmpath.planning.deploy as deploy_module

    def refuse(scenario, checker, rng=None):
        raise SwarmpathError("deploy planner: the team stalls (monkeypatched)")

    monkeypatch.setattr(deploy_module, "deploy", refuse)
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "forest.yaml")
    result = run(scn, seed=1, planner="deploy", routes=1)
    raw = result.stages[0].info
    assert raw["planner"] == "rrt" and raw["message"].startswith("deploy refused (deploy planner: the team stalls")
    assert "the team stalls" in summary_table(result)
    assert FeasibilityChecker(scn).is_valid_path(result.final.W) and np.isfinite(result.lower_bound)


def test_deploy_plans_the_best_coverage_where_the_goal_is_too_small():
    d = yaml.safe_load((ROOT / "swarmpath" / "scenarios" / "forest.yaml").read_text())
    d["world"]["goal_areas"] = [[[22, 22], [23.5, 22], [23.5, 23.5], [22, 23.5]]]  # room for 1 footprint, not 3
    scn = scenario_from_mapping(d, label="small-goal.yaml")
    result = run(scn, seed=1, planner="deploy", routes=1)
    raw = result.stages[0].info
    assert raw["planner"] == "deploy" and raw["status"] == "BEST_COVERAGE" and "best coverage" in raw["message"]
    formation = result.stages[0].W[-1]
    assert metrics.coverage(scn, formation) >= 0.8  # 3 footprints of 1 m^2 watch most of the 2.25 m^2
    value = metrics.coverage_value(scn, formation)
    assert metrics.coverage_value(scn, result.final.W[-1]) >= value * (1 - 1e-9) > 2.0  # the free end keeps it
    assert result.lower_bound_ideal_end is None
    assert FeasibilityChecker(scn).is_valid_path(result.final.W) and np.isfinite(result.lower_bound)


def test_a_route_ending_short_of_the_ideal_is_not_smoothed_once_one_at_the_ideal_is_kept(monkeypatch):
    import dataclasses

    import swarmpath.pipeline as P

    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    real_plan, real_smooth, smoothed = P.plan_stage, P.smooth_stages, []

    def plan_stage(scenario, checker, *, seed, planner_options=None, planner="rrt"):
        result = real_plan(scenario, checker, seed=1, planner_options=planner_options, planner="deploy")
        if seed == 1:
            return result
        W = result.W[: max(2, len(result.W) // 2)]  # half-way: the end is short of the goal
        return dataclasses.replace(result, W=W, coverage_value=P.metrics.coverage_value(scenario, W[-1]))

    def smooth_stages(W, checker, **kw):
        smoothed.append(len(W))
        return real_smooth(W, checker, **kw)

    monkeypatch.setattr(P, "plan_stage", plan_stage)
    monkeypatch.setattr(P, "smooth_stages", smooth_stages)
    result = P.run(scn, seed=1, planner="deploy", routes=2)
    trials = result.stages[0].info["trials"]
    assert len(trials) == 2 and len(smoothed) == 1
    assert trials[1]["smoothed"] is False and trials[1]["coverage_value"] < trials[0]["coverage_value"]
    assert result.stages[0].info["route_kept"] == 0
    assert "1 not smoothed" in summary_table(result)


def test_auto_ends_at_the_ideal_value_on_a_tight_goal_the_rrt_misses():
    # Three MAVs, a goal that holds their footprints with 5 % to spare at the end of a
    # generated polygon map: the RRT alone stops short of the ideal coverage value.
    scn = scenario_from_mapping(tight_goals(random_scenario(np.random.default_rng(41002), family="polygons",
                                                            mavs=(3, 5), size=(10, 14))), label="tight.yaml")
    rrt = plan_stage(scn, FeasibilityChecker(scn), seed=41002, planner="rrt")
    assert rrt.planner == "rrt" and rrt.coverage_value < 0.99 * rrt.ideal_value
    result = run(scn, seed=41002, planner="auto", routes=None)
    raw = result.stages[0].info
    assert raw["trials"][raw["route_kept"]]["planner"] == "deploy"
    assert metrics.is_ideal_end(scn, result.final.W[-1]) and FeasibilityChecker(scn).is_valid_path(result.final.W)


def test_auto_plans_no_other_route_where_deploy_is_within_the_target():
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    result = run(scn, seed=1, planner="auto", routes=None)
    raw = result.stages[0].info
    assert raw["routes_tried"] == 1 and raw["planner"] == "deploy"
    assert result.final.length <= ROUTE_WORTH * result.lower_bound_ideal_end
    assert "no other planned" in summary_table(result)


def test_auto_plans_the_rrt_where_deploy_leaves_room(monkeypatch):
    # With no room allowed above the bound, deploy's plan (1.02 x on forest) leaves some:
    # the RRT's route is planned and smoothed too, and the better of the two kept.
    import swarmpath.pipeline as P

    monkeypatch.setattr(P, "ROUTE_WORTH", 1.0)
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "forest.yaml")
    result = P.run(scn, seed=1, planner="auto", routes=None)
    raw = result.stages[0].info
    assert [t["planner"] for t in raw["trials"]] == ["deploy", "rrt"] and "routes_settled" not in raw
    assert all("smoothed" not in t for t in raw["trials"])
    assert result.final.length == min(t["length"] for t in raw["trials"])


def test_auto_takes_the_rrt_where_deploy_fails(monkeypatch):
    import swarmpath.planning.deploy as deploy_module

    def refuse(scenario, checker, rng=None):
        raise SwarmpathError("deploy planner: the team stalls (monkeypatched)")

    monkeypatch.setattr(deploy_module, "deploy", refuse)
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "forest.yaml")
    result = run(scn, seed=1, planner="auto", routes=None)
    raw = result.stages[0].info
    assert raw["planner"] == "rrt" and raw["message"].startswith("deploy refused")
    assert metrics.is_ideal_end(scn, result.final.W[-1]) and FeasibilityChecker(scn).is_valid_path(result.final.W)


def test_auto_ends_at_the_ideal_value_where_only_the_rrt_reaches_it():
    # An open map, a diamond goal (a square turned 45 degrees, 2.6 m a side) that holds two
    # footprints: deploy's lattices, square with the goal's box, end at 99.4 % of the ideal
    # value; the RRT's route, planned next, reaches it and is kept.
    c, h = 15.0, 2.6 / np.sqrt(2)
    scn = scenario_from_mapping({
        "world": {"bounds": [0, 0, 20, 20], "obstacles": [],
                  "goal_areas": [[[c, c - h], [c + h, c], [c, c + h], [c - h, c]]]},
        "team": {"start": [[2.0, 2.0], [3.2, 2.0]]}, "constraints": {"min_separation": 0.5, "max_range": 4.0},
        "camera": {"footprint": [1.0, 1.0]}}, label="diamond.yaml")
    result = run(scn, seed=1, planner="auto", routes=None)
    raw = result.stages[0].info
    assert [t["planner"] for t in raw["trials"]] == ["deploy", "rrt"]
    assert raw["trials"][0]["coverage_value"] < 0.995 * 2.0
    assert raw["trials"][raw["route_kept"]]["planner"] == "rrt"
    assert metrics.is_ideal_end(scn, result.final.W[-1]) and FeasibilityChecker(scn).is_valid_path(result.final.W)
