"""The Python API (docs/api.md): the example script runs, each function returns its stage's
result type and agrees with the command it wraps, and ``import swarmpath`` stays light."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

import swarmpath
from conftest import ROOT, TINY, TINY_WAYPOINTS, scenario_dict
from swarmpath.pipeline import RunResult
from swarmpath.plans import load_plan
from swarmpath.timing.parametrise import TimingResult

CORRIDOR = ROOT / "swarmpath" / "scenarios" / "corridor.yaml"
EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"


def test_import_is_light():
    code = ("import sys, swarmpath; heavy = ('numpy', 'scipy', 'shapely', 'yaml', 'swarmpath.api', 'swarmpath.pipeline');"
            " print([m for m in heavy if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_example_script_runs(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "plan_corridor.py"), str(tmp_path)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "feasible: True" in out.stdout and "minimised" in out.stdout
    scenario = swarmpath.load_scenario("corridor")
    plan = load_plan(tmp_path / "plan.json", scenario)
    assert plan.pieces and plan.meta["timing"]["profile"] == "blend"
    assert swarmpath.verify(scenario, plan)["feasible"]
    assert (tmp_path / "page.html").stat().st_size > 10_000
    assert (tmp_path / "corridor.mcap").exists() or "foxglove-sdk" in out.stdout


def test_load_scenario_from_name_path_and_mapping():
    assert swarmpath.load_scenario("corridor").name == "corridor"
    assert swarmpath.load_scenario(CORRIDOR).n == 3
    assert swarmpath.load_scenario(scenario_dict()).name == "box"
    with pytest.raises(swarmpath.SwarmpathError, match="no such scenario"):
        swarmpath.load_scenario("atlantis")
    with pytest.raises(swarmpath.SwarmpathError, match="constraints.max_range"):
        swarmpath.load_scenario(scenario_dict(constraints={"max_range": 0.1}))


def test_verify_and_time_agree_with_the_commands(tmp_path, cli):
    scenario = swarmpath.load_scenario(CORRIDOR)
    plan = load_plan(EXAMPLE, scenario)
    out = cli("verify", CORRIDOR, EXAMPLE, "--json")
    report = swarmpath.verify(scenario, plan)
    assert json.loads(out.stdout) == json.loads(json.dumps(report))
    assert not isinstance(swarmpath.verify, type(swarmpath))  # the function, never a module

    timed = swarmpath.time(scenario, plan.waypoints, profile="stop")
    assert isinstance(timed, swarmpath.TimedPlan) and isinstance(timed.timing, TimingResult)
    assert cli("time", CORRIDOR, EXAMPLE, "--profile", "stop", "--out", tmp_path / "timed.json").returncode == 0
    by_cli = load_plan(tmp_path / "timed.json", scenario)
    assert np.allclose(timed.plan.times, by_cli.times) and np.allclose(timed.plan.samples_positions, by_cli.samples_positions)
    assert timed.durations["stop"] == pytest.approx(timed.timing.duration)
    assert swarmpath.verify(scenario, timed)["feasible"]
    with pytest.raises(swarmpath.SwarmpathError, match=r"shape \(r, 3, 2\)"):
        swarmpath.time(scenario, np.zeros((4, 2, 2)))


def test_run_returns_the_pipeline_result():
    scenario = swarmpath.load_scenario(scenario_dict())
    result = swarmpath.run(scenario, seed=3, smoothing=swarmpath.SmoothingConfig(shortcut_iterations=50))
    assert isinstance(result, RunResult) and [s.name for s in result.stages] == ["raw", "shortcut", "minimised", "trimmed"]
    assert np.array_equal(result.final.W[0], scenario.team.start)
    assert swarmpath.verify(scenario, result)["feasible"]


@pytest.mark.slow
def test_simulate_returns_flight_and_report():
    pytest.importorskip("rotorpy")
    scenario = swarmpath.load_scenario(yaml.safe_load(TINY))  # a short flight: the corridor's is tests/simulation's
    timed = swarmpath.time(scenario, np.array(TINY_WAYPOINTS), profile="blend")
    sim = swarmpath.simulate(scenario, timed, seed=2, t_extra=0.5)
    assert sim.flight.positions.shape[1:] == (scenario.n, 3) and sim.report.feasible
    planned = timed.timing.path.evaluate(sim.flight.t)
    assert np.abs(sim.flight.planned[..., :2] - planned).max() < 1e-9  # the plan's own pieces were flown


@pytest.mark.slow
def test_check_counts_the_flights_of_a_level():
    pytest.importorskip("rotorpy")
    scenario = swarmpath.load_scenario(CORRIDOR)
    timed = swarmpath.time(scenario, load_plan(EXAMPLE, scenario), profile="blend")
    seen = []
    result = swarmpath.check(scenario, timed, level="calm", flights=2, progress=lambda done, ok: seen.append(done))
    assert (result.successes, result.flights, seen) == (2, 2, [1, 2])
    assert result.wilson_low < 1.0 == result.wilson_high and result.first_violations == {}
    assert swarmpath.check(scenario, timed, level="light", flights=2, seed=1).seeds != result.seeds
