"""Route choice in the pipeline: candidates tried, the best certified kept; the deploy planner's fallback."""

import numpy as np

from conftest import ROOT
from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
import pytest

from swarmpath.cli import build_parser, error_text
from swarmpath.errors import SwarmpathError
from swarmpath.pipeline import LARGE_TEAM, candidates, choose_planner, run, summary_table
from swarmpath.scenario.io import load_scenario, scenario_from_mapping

import yaml


def test_candidates_start_with_the_planner_and_seed():
    assert candidates("deploy", 5, 1) == [("deploy", 5)]
    more = candidates("rrt", 5, 3)
    assert more[0] == ("rrt", 5) and len({s for _, s in more}) == 3 and all(p == "rrt" for p, _ in more)


def test_auto_plans_large_teams_with_deploy_and_one_route():
    assert choose_planner("auto", None, 3) == ("rrt", 2)
    assert choose_planner("auto", None, LARGE_TEAM - 1) == ("rrt", 2)
    assert choose_planner("auto", None, LARGE_TEAM) == ("deploy", 1)
    assert choose_planner("auto", 3, 200) == ("deploy", 3)  # what is given is kept
    assert choose_planner("rrt", None, 200) == ("rrt", 1)
    with pytest.raises(SwarmpathError, match="^planner_name must be auto or one of rrt, deploy") as info:
        choose_planner("prm", None, 3)
    assert error_text(info.value).startswith("--planner must be")  # only the command line names flags
    run_help = build_parser()._subparsers._group_actions[0].choices["run"].format_help()
    assert f"teams of {LARGE_TEAM} MAVs" in " ".join(run_help.split())  # the help states the constant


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
