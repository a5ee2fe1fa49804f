"""The scenario's ``safety:`` margins: validated, and kept by every planning stage."""

import numpy as np
import pytest

from conftest import make_scenario, scenario_dict
from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.pipeline import planning_checker, run
from swarmpath.scenario.io import scenario_from_mapping

MARGINS = {"obstacle_margin": 0.2, "separation_margin": 0.3, "range_margin": 0.5}


def test_margins_tighten_every_rule_and_default_to_none():
    plain = make_scenario()
    assert not plain.safety.any and plain.with_margins() is plain
    tight = make_scenario(safety=MARGINS).with_margins()
    assert tight.team.mav_radius == pytest.approx(0.2)
    assert tight.constraints.min_separation == pytest.approx(0.8)
    assert tight.constraints.max_range == pytest.approx(3.5)
    assert not tight.safety.any


@pytest.mark.parametrize(
    "safety, key",
    [
        ({"obstacle_margin": -0.1}, "safety.obstacle_margin"),
        ({"separation_margin": "wide"}, "safety.separation_margin"),
        ({"range_margin": 3.6}, "safety.range_margin"),
        ({"obstacle_margin": 5.0}, "safety.obstacle_margin"),
        ({"clearance": 1.0}, "safety"),
    ],
)
def test_bad_margins_name_their_key(safety, key):
    with pytest.raises(SwarmpathError, match=key.replace(".", r"\.")):
        scenario_from_mapping(scenario_dict(safety=safety), label="m.yaml")


def test_a_start_that_breaks_the_margins_is_an_input_error():
    scn = make_scenario(team={"start": [[1, 1], [1.6, 1]]}, safety={"separation_margin": 0.3})
    with pytest.raises(SwarmpathError, match="team.start does not keep the safety margins"):
        planning_checker(scn)


def test_every_stage_keeps_the_margins():
    scn = make_scenario(team={"start": [[1, 1], [2.2, 1]]}, safety=MARGINS)
    result = run(scn, seed=3)
    tight = FeasibilityChecker(scn.with_margins())
    for stage in result.stages:
        assert tight.is_valid_path(stage.W), stage.name
    W = result.final.W
    assert metrics.clearance(scn, W) >= 0.2 - 1e-6
    assert metrics.separation_slack(scn, W) >= 0.3 - 1e-6
    assert np.isfinite(result.lower_bound)


def test_run_overrides_and_verify_with_margins(tmp_path, cli):
    import json

    import yaml

    scn = tmp_path / "box.yaml"
    scn.write_text(yaml.safe_dump(scenario_dict(team={"start": [[1, 1], [2.2, 1]]}, safety={"obstacle_margin": 0.1})))
    out = tmp_path / "out"
    done = cli("run", scn, "--out", out, "--separation-margin", "0.3", "--no-figure", "--seed", "2")
    assert done.returncode == 0, done.stderr
    plan = json.loads((out / "plan.json").read_text())
    safety, flight = plan["meta"]["safety"], plan["meta"]["flight"]
    assert safety["obstacle_margin"] == 0.1 and safety["separation_margin"] == 0.3  # the file's and the flag's
    assert flight["source"] == {"obstacle_margin": "scenario", "separation_margin": "scenario",
                                "range_margin": "envelope"}  # the one left out is chosen for the flight
    assert 0 < safety["range_margin"] == flight["margins"]["range_margin"] < 0.3
    report = json.loads(cli("verify", scn, out / "plan.json", "--json", "--with-margins").stdout)
    assert report["feasible"] and report["with_margins"]
    assert report["clearance"] >= 0.1 - 1e-6 and report["separation_slack"] >= 0.3 - 1e-6
    bad = cli("run", scn, "--out", out, "--range-margin", "-1")
    assert bad.returncode == 2 and "--range-margin must be >= 0" in bad.stderr and "Traceback" not in bad.stderr
