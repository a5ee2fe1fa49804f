"""A mission plans with the margins the plain run chooses: the tracking envelope's for its
level, vehicle and controller, capped at the start's slack; the choice is in mission.json."""

import json

import numpy as np
import pytest

from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions, mission_margins
from swarmpath.missions.files import write_mission
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.scenario.model import SAFETY_KEYS, Safety
from swarmpath.simulation.envelope import flight_margins
from test_mission import STRIP


@pytest.mark.parametrize("level", ["light", "moderate"])
def test_the_margins_are_the_plain_runs(level):
    scenario = scenario_from_mapping(STRIP, label="strip.yaml")
    options, choice = mission_margins(scenario, MissionOptions(level=level))
    _, flight = flight_margins(scenario, level=level)
    assert options.safety.margins == flight["margins"] == choice["margins"]
    assert choice["source"] == flight["source"] and set(choice["source"].values()) == {"envelope"}
    assert choice["level"] == level and options.level == level


def test_a_tight_start_caps_the_margins_and_says_so():
    # two MAVs 1 cm further apart than min_separation: the separation margin is the start's slack
    tight = dict(STRIP, team={"start": [[1, 3], [1.51, 3], [1.25, 4]]})
    scenario = scenario_from_mapping(tight, label="tight.yaml")
    options, choice = mission_margins(scenario, MissionOptions(level="moderate"))
    slack = metrics.slacks_at(scenario, scenario.team.start[None])[0][1]
    assert choice["source"]["separation_margin"] == "start"
    assert 0 < options.safety.separation_margin <= slack
    # the start keeps the margins, so the mission plans (the fixed margins refused such maps)
    run = MissionRun(scenario, (), options=MissionOptions(level="moderate", latency=0.2, engine="reference"))
    assert run.options.safety == options.safety


def test_margins_given_are_kept_and_a_scenarios_own_are_kept():
    scenario = scenario_from_mapping(STRIP, label="strip.yaml")
    given = Safety(0.2, 0.1, 0.05)
    options, choice = mission_margins(scenario, MissionOptions(margins=given))
    assert options.safety == given and set(choice["source"].values()) == {"options"}
    own = scenario_from_mapping(dict(STRIP, safety={"separation_margin": 0.04}), label="own.yaml")
    options, choice = mission_margins(own, MissionOptions(level="light"))
    assert options.safety.separation_margin == 0.04 and choice["source"]["separation_margin"] == "scenario"
    assert choice["source"]["obstacle_margin"] == "envelope"


def test_options_without_a_scenario_have_no_margins_yet():
    with pytest.raises(SwarmpathError, match="chosen for its scenario"):
        MissionOptions().safety


def test_mission_json_records_the_margins_and_their_source(tmp_path):
    scenario = scenario_from_mapping(STRIP, label="strip.yaml")
    run = MissionRun(scenario, (), options=MissionOptions(level="light", latency=0.2, engine="reference"))
    (result,) = fly_missions([run])
    write_mission(result, tmp_path / "m", figures=False)
    doc = json.loads((tmp_path / "m" / "mission.json").read_text())
    _, flight = flight_margins(scenario, level="light")
    assert doc["margins"] == flight["margins"]
    assert doc["margins_source"] == {key: "envelope" for key in SAFETY_KEYS}
    assert np.isclose(doc["options"]["margins"]["obstacle_margin"], flight["margins"]["obstacle_margin"])
