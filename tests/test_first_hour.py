"""A newcomer's first hour with the Python API (docs/api.md), scripted: edit a bundled
scenario in code, run, time, verify, view, export; and every mistake made on the way is
told in one line that names the API's argument or the scenario's key, never a flag."""

import json

import numpy as np
import pytest

import swarmpath
from swarmpath import SwarmpathError


@pytest.fixture(scope="module")
def edited():
    data = swarmpath.scenario_to_mapping(swarmpath.load_scenario("corridor"))
    data["name"] = "my-corridor"
    data["team"]["mav_radius"] = 0.05
    data["constraints"]["min_separation"] = 0.6
    return swarmpath.load_scenario(data)


def refused(call, *args, **kwargs) -> str:
    with pytest.raises(SwarmpathError) as info:
        call(*args, **kwargs)
    text = str(info.value)
    assert "\n" not in text and "--" not in text, text  # one line, no command-line flag
    return text


def test_the_edited_scenario_is_planned_timed_verified_viewed_and_exported(edited, tmp_path):
    assert edited.name == "my-corridor" and edited.team.mav_radius == 0.05
    assert edited.constraints.min_separation == 0.6
    result = swarmpath.run(edited, seed=1)
    timed = swarmpath.time(edited, result, profile="snap")
    assert timed.plan.meta["stages"]["raw"]["configurations"] >= 2  # the run's meta came along
    report = swarmpath.verify(edited, timed)
    assert report["feasible"] and report["clearance"] >= -1e-6
    swarmpath.save_plan(tmp_path / "plan.json", timed.plan)
    again = swarmpath.load_plan(tmp_path / "plan.json", edited)
    assert swarmpath.verify(edited, again) == json.loads(json.dumps(report))
    page = swarmpath.view(edited, again, tmp_path / "page.html")
    assert page.exists() and "my-corridor" in page.read_text()
    files = swarmpath.export_plan(edited, again, tmp_path / "csv", format="csv")
    assert len(files) == edited.n


def test_every_mistake_names_an_argument_or_a_key(edited, tmp_path):
    data = swarmpath.scenario_to_mapping(edited)
    data["constraints"]["max_rang"] = 4
    assert "constraints.max_rang is not a known key; did you mean 'max_range'?" in refused(swarmpath.load_scenario, data)
    data = swarmpath.scenario_to_mapping(edited)
    data["team"]["start"][1] = data["team"]["start"][0]
    assert "team.start is infeasible: separation" in refused(swarmpath.load_scenario, data)

    assert refused(swarmpath.run, edited, routes=0).startswith("routes must be >= 1")
    assert refused(swarmpath.run, edited, planner_name="prm").startswith("planner_name must be")
    assert refused(swarmpath.SmoothingConfig, min_points=1).startswith("min_points must be >= 2")
    start = edited.team.start
    W = np.stack([start, start + [1.0, 0.0]])  # one straight step of the team
    assert refused(swarmpath.time, edited, W, profile="fast").startswith("profile must be one of")
    assert refused(swarmpath.time, edited, W, dt=0.5).startswith("dt must be in")
    timed = swarmpath.time(edited, W, profile="stop")
    assert refused(swarmpath.export_plan, edited, timed, tmp_path / "x", format="pdf").startswith("format must be one of")
    other = swarmpath.load_scenario("forest")
    assert "not 'forest'" in refused(swarmpath.verify, other, timed)
    assert "shape (r, 3, 2)" in refused(swarmpath.verify, edited, W[:, :2])
