"""docs/formats.md, the contract shipped with the project: every example it shows loads and
means what the page says, and every key, profile and planner option the code knows is on it."""

import dataclasses
import json
import re

import pytest
import yaml

import swarmpath
from conftest import ROOT
from swarmpath.planning.config import PlannerConfig
from swarmpath.plans import plan_from_mapping
from swarmpath.scenario.io import _SECTIONS
from swarmpath.simulation.flight import FLIGHT_FORMAT
from swarmpath.simulation.verdict import FlightReport
from swarmpath.timing.profiles import PROFILES

DOC = ROOT / "docs" / "formats.md"
TEXT = DOC.read_text(encoding="utf-8")


def examples() -> dict[str, str]:
    """name -> text of each fenced block that follows an ``<!-- example: NAME -->`` line."""
    found = re.findall(r"<!-- example: ([\w-]+) -->\n```\w*\n(.*?)\n```", TEXT, flags=re.S)
    assert len({name for name, _ in found}) == len(found), "example names repeat"
    return dict(found)


def example_scenario():
    return swarmpath.load_scenario(yaml.safe_load(examples()["scenario"]))


def test_the_page_has_its_examples():
    assert {"scenario", "moving-start", "plan", "flight", "events"} <= set(examples())


def test_the_scenario_example_loads_with_the_values_it_shows():
    scenario = example_scenario()
    assert scenario.name == "corridor" and scenario.n == 3
    assert scenario.constraints.max_range == 4.0 and scenario.camera.footprint == (1.0, 1.0)
    assert not scenario.safety.any and scenario.planner["step"] == 1.0


def test_every_scenario_key_the_loader_knows_is_in_the_example_and_no_other():
    data = yaml.safe_load(examples()["scenario"])
    shown = {"": set(data)} | {section: set(data[section]) for section in data if isinstance(data[section], dict)}
    for section, known in _SECTIONS.items():
        assert shown.get(section, set()) == known, (section, known ^ shown.get(section, set()))


def test_the_plan_example_is_a_feasible_plan_of_the_example_scenario():
    scenario = example_scenario()
    plan = plan_from_mapping(json.loads(examples()["plan"]), scenario, label="formats.md")
    assert plan.pieces is not None and plan.times is not None
    report = swarmpath.verify(scenario, plan)
    assert report["feasible"], report["violations"]
    # the samples are the pieces at the sample times, as the page says
    path, _ = swarmpath.trajectory(scenario, plan)
    assert abs(path.evaluate(plan.samples_t) - plan.samples_positions).max() < 1e-9


def test_the_moving_start_example_is_the_state_it_shows():
    data = yaml.safe_load(examples()["scenario"])
    data["team"] = yaml.safe_load(examples()["moving-start"])["team"]
    scenario = swarmpath.load_scenario(data)
    assert scenario.team.is_moving
    p, v, a = scenario.team.state()
    assert v.tolist() == data["team"]["start_velocity"] and a.tolist() == data["team"]["start_acceleration"]
    # the scenario example shows the keys at rest: all zero is rest
    assert not example_scenario().team.is_moving


def test_the_events_example_loads_against_the_example_scenario():
    from swarmpath.missions.events import events_from_mapping

    events = events_from_mapping(yaml.safe_load(examples()["events"]), example_scenario(), label="formats.md")
    assert [e.kind for e in events] == ["wind", "obstacle", "lose", "goal"]  # sorted by time
    obstacle = events[1]
    assert obstacle.solid_from == 8.0 and events[2].mav == 2 and events[0].duration == 5.0


def test_the_flight_example_names_what_a_flight_file_holds():
    doc = json.loads(examples()["flight"])
    assert doc["format"] == FLIGHT_FORMAT
    fields = {f.name for f in dataclasses.fields(FlightReport)}
    assert set(doc["summary"]) <= fields


def test_every_planner_key_and_profile_is_documented():
    for field in dataclasses.fields(PlannerConfig):
        assert f"`{field.name}`" in TEXT, field.name
    table = TEXT.split("### Timing profiles", 1)[1].split("##", 1)[0]
    for profile in PROFILES:
        assert f"| `{profile}` |" in table, profile


@pytest.mark.parametrize("path", ["README.md", "docs/api.md", "docs/architecture.md"])
def test_references_point_to_the_shipped_page(path):
    text = (ROOT / path).read_text(encoding="utf-8")
    assert "formats.md" in text
    assert "FORMATS.md" not in text and "../shared" not in text
