"""The plain ``run`` writes the plan to fly: snap, with safety margins for the default level
chosen from the tracking envelope, and says so (meta.flight and the summary); margins the
scenario gives are kept, ``--margins none`` and ``--thesis`` give the expert's and the
thesis's plans; a sight segment keeps the obstacle margin from the obstacles."""

import json

import numpy as np
import pytest
import shapely
import yaml

import swarmpath
from conftest import scenario_dict
from swarmpath.cli import main
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import plan_from_mapping
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.scenario.model import SAFETY_KEYS
from swarmpath.simulation.disturbance import DEFAULT_LEVEL
from swarmpath.simulation.envelope import margins_for


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    out = tmp_path_factory.mktemp("plain")
    assert main(["run", "corridor", "--out", str(out), "--no-figure"]) == 0
    return json.loads((out / "plan.json").read_text())


def test_the_plain_run_is_snap_with_the_envelope_s_margins_for_the_default_level(plain):
    scenario = swarmpath.load_scenario("corridor")
    flight = plain["meta"]["flight"]
    assert plain["meta"]["timing"]["profile"] == "snap" and "fallback" not in plain["meta"]["timing"]
    assert flight["level"] == DEFAULT_LEVEL == "light" and flight["vehicle"] == "crazyflie"
    assert flight["margins"] == margins_for(scenario, level="light") == plain["meta"]["safety"]
    assert set(flight["source"].values()) == {"envelope"}
    # the timing keeps the margins less the envelope's allowance; both keep the rules as written
    assert all(abs(flight["timing_margins"][k] - (flight["margins"][k] - flight["allowance"])) < 1e-9
               for k in SAFETY_KEYS)
    predicted = flight["predicted_success"]
    assert 0.9 <= predicted["low"] <= predicted["p"] <= predicted["high"] <= 1
    report = swarmpath.verify(scenario, plan_from_mapping(plain, scenario))
    assert report["feasible"]
    assert report["clearance"] >= flight["timing_margins"]["obstacle_margin"] - 1e-6
    # the trimmed stage: the minimised path shortcut under the timing's rules, never longer
    stages = plain["meta"]["stages"]
    assert stages["trimmed"]["length"] <= stages["minimised"]["length"] + 1e-9
    assert stages["trimmed"]["configurations"] <= stages["minimised"]["configurations"]
    assert stages["trimmed"]["configurations"] == len(plain["waypoints"])


def test_the_summary_says_what_the_plan_was_made_for(tmp_path, capsys):
    assert main(["run", "rooms", "--out", str(tmp_path), "--no-figure", "--level", "calm"]) == 0
    out = capsys.readouterr().out
    line = next(row for row in out.splitlines() if row.startswith("flight:"))
    assert "calm level" in line and "tracking envelope" in line and "predicted success" in line
    flight = json.loads((tmp_path / "plan.json").read_text())["meta"]["flight"]
    assert flight["level"] == "calm"
    light = margins_for(swarmpath.load_scenario("rooms"), level="light")
    assert all(flight["margins"][k] <= light[k] for k in SAFETY_KEYS)  # calmer air, smaller margins


def test_margins_none_and_given_margins(tmp_path):
    assert main(["run", "corridor", "--out", str(tmp_path / "none"), "--no-figure", "--margins", "none"]) == 0
    meta = json.loads((tmp_path / "none" / "plan.json").read_text())["meta"]
    assert meta["safety"] == {k: 0.0 for k in SAFETY_KEYS} and set(meta["flight"]["source"].values()) == {"none"}
    assert main(["run", "corridor", "--out", str(tmp_path / "given"), "--no-figure", "--obstacle-margin", "0.01"]) == 0
    meta = json.loads((tmp_path / "given" / "plan.json").read_text())["meta"]
    assert meta["safety"]["obstacle_margin"] == 0.01 and meta["flight"]["source"]["obstacle_margin"] == "scenario"
    assert meta["flight"]["timing_margins"]["obstacle_margin"] == 0.01  # a given margin is kept whole
    assert meta["flight"]["source"]["separation_margin"] == "envelope"


def test_the_thesis_preset(tmp_path):
    assert main(["run", "corridor", "--out", str(tmp_path), "--no-figure", "--thesis"]) == 0
    meta = json.loads((tmp_path / "plan.json").read_text())
    stages = meta["meta"]["stages"]
    assert meta["meta"]["timing"]["profile"] == "constant" and meta["meta"]["safety"] == {k: 0.0 for k in SAFETY_KEYS}
    assert stages["minimised"]["optimizer"] == "nelder-mead" and stages["minimised"]["end_moves"] == 0
    assert stages["raw"]["planner"] == "rrt" and stages["raw"]["routes_tried"] == 1
    assert meta["meta"]["planner"] == {"guide": 0.0, "targets": "point"}
    assert np.allclose(meta["waypoints"][-1], meta["meta"]["raw_path"][-1])  # the planner's end kept
    # a flag given beside the preset wins
    assert main(["run", "corridor", "--out", str(tmp_path / "blend"), "--no-figure", "--thesis", "--profile",
                 "blend"]) == 0
    assert json.loads((tmp_path / "blend" / "plan.json").read_text())["meta"]["timing"]["profile"] == "blend"


def test_a_margin_the_start_cannot_keep_is_capped_at_the_start_s_slack():
    # two MAVs 4 cm over min_separation: the envelope asks more than the start keeps
    scenario = swarmpath.load_scenario(scenario_dict(team={"start": [[1, 1], [1.54, 1]]}))
    solved, flight = swarmpath.flight_margins(scenario, level="light")
    assert flight["source"]["separation_margin"] == "start"
    assert 0.039 <= solved.safety.separation_margin < 0.04
    assert swarmpath.api.planning_checker(solved).is_valid_config(scenario.team.start)
    with pytest.raises(swarmpath.SwarmpathError, match="^level must be one of"):
        swarmpath.flight_margins(scenario, level="breezy")


def test_a_left_out_margin_survives_the_round_trip_of_a_mapping():
    data = scenario_dict(safety={"obstacle_margin": 0.02})
    scenario = swarmpath.load_scenario(data)
    assert scenario.safety.given == {"obstacle_margin"}
    back = swarmpath.scenario_to_mapping(scenario)
    assert back["safety"] == {"obstacle_margin": 0.02}
    assert yaml.safe_load(yaml.safe_dump(back)) == back


def test_a_sight_segment_keeps_the_obstacle_margin_from_the_obstacles():
    # MAV 0 below a box, MAV 1 beside it: their sight segment passes 5 mm from its corner
    data = scenario_dict(world={"obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]]]},
                         team={"start": [[3.0, 3.995], [6.0, 3.995]]},
                         constraints={"line_of_sight": True, "max_range": 4.0})
    scenario = scenario_from_mapping(data)
    q = scenario.team.start
    assert FeasibilityChecker(scenario).is_valid_config(q)
    for margin, sees in ((0.004, True), (0.006, False)):
        tight = scenario_from_mapping({**data, "safety": {"obstacle_margin": margin}}).with_margins()
        # the centres keep 0.995 m from the box; only the sight margin decides
        assert FeasibilityChecker(tight).is_valid_config(q) is sees, margin
    # conservative: whatever a margined checker lets see keeps the margin at every sampled instant
    rng = np.random.default_rng(5)
    tight = FeasibilityChecker(scenario_from_mapping({**data, "safety": {"obstacle_margin": 0.05}}).with_margins())
    box = shapely.Polygon([[4, 4], [6, 4], [6, 6], [4, 6]])
    for _ in range(200):
        q0 = np.array([[3.0, 3.9], [6.2, 3.9]]) + rng.normal(0, 0.08, (2, 2))
        q1 = q0 + rng.normal(0, 0.3, (2, 2))
        if tight.is_valid_motion(q0, q1):
            for s in np.linspace(0, 1, 41):
                p = (1 - s) * q0 + s * q1
                assert shapely.LineString(p).distance(box) >= 0.05 - 1e-6


def test_shares_near_one_are_printed_with_the_digits_that_matter():
    from swarmpath.cli import _percent

    assert [_percent(p) for p in (0.5, 0.987, 0.999, 0.9997, 0.99995, 1.0)] == \
        ["50.0 %", "98.7 %", "99.90 %", "99.97 %", "> 99.99 %", "100 %"]
