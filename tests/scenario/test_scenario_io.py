"""Scenario and plan files: every rule of docs/formats.md enforced, errors naming file and key."""

import json
from pathlib import Path

import numpy as np
import pytest

import swarmpath
from conftest import BUNDLED, bundled_dict, scenario_dict
from swarmpath.errors import SwarmpathError
from swarmpath.pipeline import check_start
from swarmpath.plans import Plan, load_plan, plan_from_mapping, save_plan
from swarmpath.scenario.io import load_scenario, scenario_from_mapping


def error_of(data) -> str:
    # what load_scenario does: the file's keys, then the start judged by the checker
    with pytest.raises(SwarmpathError) as info:
        check_start(scenario_from_mapping(data, label="forest.yaml"))
    message = str(info.value)
    assert "\n" not in message and message.startswith("forest.yaml: ")
    return message


@pytest.mark.parametrize("path", BUNDLED, ids=[p.stem for p in BUNDLED])
def test_bundled_scenarios_load_with_defaults(path):
    scn = load_scenario(path)
    raw = bundled_dict(path)
    assert scn.name == raw["name"]
    assert scn.n == len(raw["team"]["start"]) >= 2
    assert not scn.team.start.flags.writeable
    with pytest.raises(ValueError):
        scn.team.start[0, 0] = 99.0


def test_defaults_applied():
    scn = scenario_from_mapping(scenario_dict(), label="x.yaml")
    assert scn.team.mav_radius == 0.0
    assert scn.constraints.localization == "connected" and scn.constraints.min_neighbors == 1
    assert scn.constraints.line_of_sight is False
    assert scn.camera.footprint == (1.0, 1.0)
    assert (scn.motion.max_speed, scn.motion.max_acceleration, scn.motion.altitude) == (2.0, 1.0, 2.0)


def test_json_and_yaml_load_the_same(tmp_path):
    data = scenario_dict()
    (tmp_path / "s.json").write_text(json.dumps(data))
    import yaml

    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    a, b = load_scenario(tmp_path / "s.json"), load_scenario(tmp_path / "s.yaml")
    assert np.array_equal(a.team.start, b.team.start) and a.constraints == b.constraints


@pytest.mark.parametrize(
    "sections, key, text",
    [
        ({"constraints": {"min_separation": 0.5, "max_range": 0.4}}, "constraints.max_range", "must be > min_separation (got 0.4 <= 0.5)"),
        ({"constraints": {"min_separation": -1, "max_range": 4}}, "constraints.min_separation", "must be > 0"),
        ({"constraints": {"localization": "mesh"}}, "constraints.localization", "must be one of"),
        ({"constraints": {"min_neighbors": 5}}, "constraints.min_neighbors", "from 1 to 1"),
        ({"constraints": {"line_of_sight": "yes"}}, "constraints.line_of_sight", "true or false"),
        ({"world": {"bounds": [0, 0, 10]}}, "world.bounds", "xmin, ymin, xmax, ymax"),
        ({"world": {"bounds": [10, 0, 0, 10]}}, "world.bounds", "xmin < xmax"),
        ({"world": {"obstacles": [[[0, 0], [1, 1]]]}}, "world.obstacles[0]", "at least 3"),
        ({"world": {"obstacles": [[[0, 0], [2, 2], [2, 0], [0, 2]]]}}, "world.obstacles[0]", "self-intersecting"),
        ({"world": {"goal_areas": []}}, "world.goal_areas", "at least one"),
        ({"world": {"obstacles": [[[0, 0], [float("nan"), 1], [1, 0]]]}}, "world.obstacles[0][1]", "finite"),
        ({"team": {"start": [[1, 1]]}}, "team.start", "at least 2"),
        ({"team": {"start": [[1, 1], [2]]}}, "team.start[1]", "pair of numbers"),
        ({"team": {"start": [[1, 1], [20, 1]]}}, "team.start", "bounds"),
        ({"team": {"start": [[1, 1], [5, 5]]}}, "team.start", "obstacle"),
        ({"team": {"start": [[1, 1], [1.2, 1]]}}, "team.start", "separation"),
        ({"team": {"start": [[1, 1], [2, 1]], "mav_radius": -0.1}}, "team.mav_radius", ">= 0"),
        ({"camera": {"footprint": [1, 0]}}, "camera.footprint", "positive"),
        ({"motion": {"max_speed": 0}}, "motion.max_speed", "must be > 0"),
        ({"motion": {"max_acceleration": "fast"}}, "motion.max_acceleration", "must be a number"),
        ({"constraints": {"max_rang": 4}}, "constraints.max_rang", "did you mean 'max_range'"),
        ({"format": "swarmpath.scenario/2"}, "format", "swarmpath.scenario/1"),
    ],
)
def test_every_rule_names_its_key(sections, key, text):
    message = error_of(scenario_dict(**sections))
    assert f"forest.yaml: {key} " in message and text in message, message


def test_missing_sections_and_keys():
    data = scenario_dict()
    del data["team"]
    assert "team is missing" in error_of(data)
    data = scenario_dict()
    del data["constraints"]["max_range"]
    assert "constraints.max_range is missing" in error_of(data)
    data = scenario_dict()
    del data["world"]["goal_areas"]
    assert "world.goal_areas is missing" in error_of(data)


def test_start_with_disconnected_team_is_rejected():
    # the file's keys are the loader's to judge; the start's feasibility is the checker's
    data = scenario_dict(world={"obstacles": []}, team={"start": [[1, 1], [9, 9]]})
    scenario_from_mapping(data, label="forest.yaml")
    with pytest.raises(SwarmpathError) as info:
        check_start(scenario_from_mapping(data, label="forest.yaml"))
    assert str(info.value).startswith("forest.yaml: team.start is infeasible: localization")
    with pytest.raises(SwarmpathError, match="team.start is infeasible: localization"):
        swarmpath.load_scenario(data)


def test_unreadable_files(tmp_path):
    with pytest.raises(SwarmpathError, match="no such file"):
        load_scenario(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: [unclosed")
    with pytest.raises(SwarmpathError, match="bad.yaml: not valid YAML"):
        load_scenario(bad)
    bad.write_text("- a list\n- at top\n")
    with pytest.raises(SwarmpathError, match="mapping at the top level"):
        load_scenario(bad)


# --------------------------------------------------------------------------- plans


@pytest.fixture
def scn():
    return scenario_from_mapping(scenario_dict(world={"obstacles": []}), label="box.yaml")


def plan_error(data, scn) -> str:
    with pytest.raises(SwarmpathError) as info:
        plan_from_mapping(data, scn, label="plan.json")
    return str(info.value)


def test_plan_round_trip(tmp_path, scn):
    W = np.array([[[1, 1], [2, 1]], [[1.5, 1.5], [2.5, 1.2]]])
    plan = Plan(scenario=scn.name, waypoints=W, times=np.array([0, 1.0]),
                samples_t=np.array([0.0, 0.05]), samples_positions=W, meta={"stage": np.float64(1.5)})
    save_plan(tmp_path / "p.json", plan)
    back = load_plan(tmp_path / "p.json", scn)
    assert np.array_equal(back.waypoints, W) and np.array_equal(back.times, plan.times)
    assert back.meta == {"stage": 1.5}
    assert [p.name for p in tmp_path.iterdir()] == ["p.json"]  # no temporary left behind


@pytest.mark.parametrize(
    "data, text",
    [
        ({}, "waypoints is missing"),
        ({"waypoints": [[[1, 1], [2, 1], [3, 1]]]}, "waypoints must have shape (r, n, 2) for 2 MAVs"),
        ({"waypoints": [[[1, 1], [2, "x"]]]}, "waypoints must be a numeric array"),
        ({"waypoints": [[[1, 1], [2, float("nan")]]]}, "finite numbers only"),
        ({"waypoints": [[[1.5, 1], [2, 1]]]}, "waypoints[0] must equal team.start"),
        ({"waypoints": [[[1, 1], [2, 1]]], "times": [0, 1]}, "times must have shape"),
        ({"waypoints": [[[1, 1], [2, 1]], [[1, 1], [2, 1]]], "times": [1, 2]}, "times[0] must be 0"),
        ({"waypoints": [[[1, 1], [2, 1]], [[1, 1], [2, 1]]], "times": [0, 0]}, "times[1] must be strictly increasing"),
        ({"waypoints": [[[1, 1], [2, 1]]], "samples": {"t": [0, 0.5], "positions": [[[1, 1], [2, 1]]] * 2}}, "samples.t[1] is 0.5 s"),
        ({"waypoints": [[[1, 1], [2, 1]]], "samples": {"t": [0]}}, "samples must be an object"),
        ({"waypoints": [[[1, 1], [2, 1]]], "scenario": "forest"}, "scenario names 'forest'"),
        ({"waypoints": [[[1, 1], [2, 1]]], "format": "other"}, "format must be"),
        ([1, 2], "JSON object"),
    ],
)
def test_bad_plans_name_the_key(data, text, scn):
    message = plan_error(data, scn)
    assert message.startswith("plan.json: ") and text in message, message


def test_a_folder_named_like_a_bundled_scenario_does_not_hide_it(tmp_path, monkeypatch):
    from swarmpath import api
    from swarmpath.scenario.io import BUNDLED, is_shadowed_name, resolve_scenario

    monkeypatch.chdir(tmp_path)
    (tmp_path / "forest").mkdir()  # as `run forest --out forest` leaves it
    assert resolve_scenario("forest") == BUNDLED / "forest.yaml" and is_shadowed_name("forest")
    assert api.load_scenario("forest").name == "forest"
    (tmp_path / "corridor").write_text((BUNDLED / "forest.yaml").read_text())  # a file of the name wins
    assert resolve_scenario("corridor") == Path("corridor") and not is_shadowed_name("corridor")
    assert api.load_scenario("corridor").name == "forest"  # the file's content, not the bundled corridor
    (tmp_path / "mine").mkdir()
    with pytest.raises(SwarmpathError, match="mine: is a folder"):
        api.load_scenario("mine")
