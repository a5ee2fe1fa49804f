"""The command line, in-process (conftest ``cli``): exit codes, JSON report, one-line errors
with no traceback. tests/test_cli_process.py runs the real process."""

import json

import numpy as np
import pytest
import yaml

from conftest import ROOT, scenario_dict

EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"
CORRIDOR = ROOT / "swarmpath" / "scenarios" / "corridor.yaml"


def test_verify_bundled_example_json(cli):
    out = cli("verify", CORRIDOR, EXAMPLE, "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["feasible"] is True and report["violations"] == []
    for key in ("length", "lower_bound", "coverage", "coverage_value"):
        assert isinstance(report[key], float)
    assert report["length"] >= report["lower_bound"] > 0


def test_verify_by_bundled_name_plain_output(cli):
    out = cli("verify", "corridor", EXAMPLE)
    assert out.returncode == 0
    assert "feasible" in out.stdout and "lower bound" in out.stdout


def test_verify_infeasible_exit_1(tmp_path, cli):
    plan = json.loads(EXAMPLE.read_text())
    W = np.array(plan["waypoints"])
    W[2, 1] = W[2, 0] + [0.1, 0.0]  # MAV 1 onto MAV 0
    plan["waypoints"] = W.tolist()
    (tmp_path / "bad.json").write_text(json.dumps(plan))
    out = cli("verify", CORRIDOR, tmp_path / "bad.json", "--json")
    assert out.returncode == 1
    report = json.loads(out.stdout)
    assert report["feasible"] is False
    assert any(v.startswith("separation: MAVs 0, 1 on segment 1") for v in report["violations"])


def write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


BAD_SCENARIOS = {
    "range": (scenario_dict(constraints={"max_range": 0.4}), "constraints.max_range must be > min_separation (got 0.4 <= 0.5)"),
    "nan": ("world:\n  bounds: [0, 0, .nan, 10]\n", "world.bounds must be finite"),
    "vertices": (scenario_dict(world={"obstacles": [[[0, 0], [1, 1]]]}), "world.obstacles[0] must have at least 3 points"),
    "selfcross": (scenario_dict(world={"goal_areas": [[[0, 0], [2, 2], [2, 0], [0, 2]]]}), "world.goal_areas[0] is self-intersecting"),
    "outside": (scenario_dict(team={"start": [[1, 1], [11, 1]]}), "team.start is infeasible: bounds"),
    "inobstacle": (scenario_dict(team={"start": [[5, 5], [5, 6.5]]}), "team.start is infeasible: obstacles"),
    "mode": (scenario_dict(constraints={"localization": "ring"}), "constraints.localization must be one of"),
    "missing": ({"world": {"bounds": [0, 0, 1, 1]}}, "world.goal_areas is missing"),
    "type": (scenario_dict(team={"start": "here"}), "team.start must be a list of [x, y] points"),
    "yaml": ("world: [", "not valid YAML"),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENARIOS))
def test_bad_scenarios_one_line_error(tmp_path, case, cli):
    data, text = BAD_SCENARIOS[case]
    path = write(tmp_path, f"{case}.yaml", data)
    out = cli("verify", path, EXAMPLE)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith(f"swarmpath: error: {path}: ") and text in lines[0], lines[0]


def plan_with(**changes):
    plan = json.loads(EXAMPLE.read_text())
    plan.update(changes)
    return json.dumps(plan)


BAD_PLANS = {
    "notjson": ("{", "not valid JSON"),
    "shape": (plan_with(waypoints=[[[1, 1], [2, 2]]]), "waypoints must have shape (r, n, 2) for 3 MAVs"),
    "nan": (plan_with(waypoints=[[[1.5, 1.5], [3.0, 1.5], [2.25, float("nan")]]]).replace("NaN", "NaN"), "finite numbers only"),
    "start": (plan_with(waypoints=[[[1.6, 1.5], [3.0, 1.5], [2.25, 2.8]]]), "waypoints[0] must equal team.start"),
    "times": (plan_with(times=[0, 2, 1, 3, 4, 5]), "times[2] must be strictly increasing"),
    "ragged": (plan_with(waypoints=[[[1.5, 1.5], [3.0]]]), "ragged or non-numeric"),
}


@pytest.mark.parametrize("case", sorted(BAD_PLANS))
def test_bad_plans_one_line_error(tmp_path, case, cli):
    data, text = BAD_PLANS[case]
    path = write(tmp_path, f"{case}.json", data)
    out = cli("verify", CORRIDOR, path, "--json")
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith(f"swarmpath: error: {path}: ") and text in lines[0], lines[0]


def test_missing_files_and_unknown_scenario(tmp_path, cli):
    out = cli("verify", CORRIDOR, tmp_path / "none.json")
    assert out.returncode == 2 and "none.json: no such file" in out.stderr
    out = cli("verify", "atlantis", EXAMPLE)
    assert out.returncode == 2 and "bundled: corridor" in out.stderr and "Traceback" not in out.stderr


def test_usage_errors_exit_2(cli):
    out = cli("verify")
    assert out.returncode == 2 and "usage" in out.stderr


def test_time_fills_times_and_samples_then_verifies(tmp_path, cli):
    plan = tmp_path / "plan.json"
    plan.write_text(EXAMPLE.read_text())
    out = cli("time", "corridor", plan, "--profile", "blend", "--figures", tmp_path / "fig")
    assert out.returncode == 0, out.stderr
    assert "blend" in out.stdout and "stop" in out.stdout and "<- written" in out.stdout
    data = json.loads(plan.read_text())
    assert len(data["times"]) == len(data["waypoints"]) and data["times"][0] == 0
    assert data["meta"]["timing"]["profile"] == "blend"
    assert np.diff(data["samples"]["t"]).max() <= 0.05 + 1e-9
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == ["timing-distances.png", "timing-speed.png"]
    report = json.loads(cli("verify", "corridor", plan, "--json").stdout)
    assert report["feasible"] and report["samples"] == len(data["samples"]["t"])
    out = cli("export", "corridor", plan, "--format", "csv", "--out", tmp_path / "csv")
    assert out.returncode == 0 and "blend profile" in out.stdout
    assert len(list((tmp_path / "csv").glob("mav*.csv"))) == 3


def test_time_refuses_infeasible_plan_and_bad_dt(tmp_path, cli):
    plan = json.loads(EXAMPLE.read_text())
    W = np.array(plan["waypoints"])
    W[2, 1] = W[2, 0]
    plan["waypoints"] = W.tolist()
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(plan))
    out = cli("time", "corridor", path)
    assert out.returncode == 2 and "infeasible" in out.stderr and "Traceback" not in out.stderr
    good = tmp_path / "good.json"
    good.write_text(EXAMPLE.read_text())
    out = cli("time", "corridor", good, "--dt", "0.5")
    assert out.returncode == 2 and "--dt must be in" in out.stderr


def test_a_folder_named_like_a_bundled_scenario_is_passed_over_and_said(tmp_path, monkeypatch, cli):
    (tmp_path / "corridor").mkdir()
    monkeypatch.chdir(tmp_path)
    out = cli("verify", "corridor", EXAMPLE)
    assert out.returncode == 0, out.stderr
    assert "using the bundled scenario 'corridor'" in out.stderr and "Traceback" not in out.stderr
