"""Flights with RotorPy's dynamics: tracking, certified plans, tight plans, engines agreeing."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import make_scenario
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.simulation import Disturbance, fly, judge, simulate_team, simulate_teams
from swarmpath.simulation.run import flat_outputs
from swarmpath.timing.parametrise import parametrise

pytest.importorskip("rotorpy")

ROOT = Path(__file__).resolve().parents[2]
#: Calm-air tracking of an 8 m smooth segment (2 m/s, 1 m/s^2 limits): worst horizontal
#: error by vehicle, and the error left after the 2 s hover at the end. RotorPy's SE(3)
#: controller as it is (``controller="plain"``) does not know the rotor drag, which at
#: cruise speed shows as a lag (measured 4.4 cm for the crazyflie, 13.3 cm for the
#: hummingbird, < 1 mm at the end); the default controller is fed it (bounds kept loose).
STRAIGHT_MAX_ERROR = {"crazyflie": 0.06, "hummingbird": 0.15}
STRAIGHT_FINAL_ERROR = 0.005


def straight():
    scenario = make_scenario(world={"bounds": [0, 0, 12, 6], "obstacles": []}, team={"start": [[1, 2], [1, 4]]},
                             constraints={"min_separation": 0.5, "max_range": 4.0})
    W = np.array([[[1, 2], [1, 4]], [[9, 2], [9, 4]]], float)
    return scenario, W


def tight():
    """MAVs 0 and 1 converge to 0.56 m (0.06 m over min_separation) at the middle waypoint."""
    scenario = make_scenario(world={"bounds": [0, 0, 14, 10], "obstacles": [],
                                    "goal_areas": [[[11, 3], [13, 3], [13, 9], [11, 9]]]},
                             team={"start": [[2, 3], [2, 6], [2, 8]]},
                             constraints={"min_separation": 0.5, "max_range": 4.0})
    W = np.array([[[2, 3], [2, 6], [2, 8]], [[6, 4.72], [6, 5.28], [6, 8]], [[11, 4], [11, 6], [11, 8]]], float)
    return scenario, W


def test_importing_the_package_does_not_import_rotorpy():
    code = "import sys, swarmpath.simulation, swarmpath.plots.flight; assert 'rotorpy' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_missing_rotorpy_is_a_clear_error(monkeypatch):
    from swarmpath.simulation import rotorpy_adapter

    # Earlier tests may have imported RotorPy's submodules, which ``import`` finds by their
    # full names before it looks at the package: hide all of them, not only the package.
    for name in [m for m in sys.modules if m == "rotorpy" or m.startswith("rotorpy.")] + ["rotorpy"]:
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(SwarmpathError, match="simulation needs RotorPy.*pip install"):
        rotorpy_adapter.require_rotorpy()


def test_flat_outputs_are_the_rotorpy_trajectory_interface():
    scenario, W = straight()
    path = parametrise(W, FeasibilityChecker(scenario)).path
    t = np.array([0.0, 1.3, 4.0, path.duration, path.duration + 1])
    flat = flat_outputs(path, t, 2.5)
    for i in range(2):
        traj = path.for_mav(i, 2.5)
        for k, tk in enumerate(t):
            out = traj.update(tk)
            for key in flat:
                assert np.allclose(flat[key][k, i], out[key], atol=1e-12), (key, tk)


@pytest.mark.parametrize("vehicle", ["crazyflie", "hummingbird"])
def test_straight_flight_tracks_within_the_stated_error(vehicle):
    scenario, W = straight()
    path = parametrise(W, FeasibilityChecker(scenario)).path
    flight = simulate_team(scenario, path, vehicle=vehicle, engine="per-mav")
    err = flight.tracking_error
    assert err.max() < STRAIGHT_MAX_ERROR[vehicle]
    assert err[-1].max() < STRAIGHT_FINAL_ERROR
    assert np.abs(flight.positions[..., 2] - 2.0).max() < 0.01  # scenario altitude
    assert np.all(np.isinf(flight.lost_at))


@pytest.mark.parametrize("vehicle", ["crazyflie", "hummingbird"])
def test_vehicles_stay_in_control_at_the_ends_of_the_disturbance_ranges(vehicle):
    scenario, W = straight()
    path = parametrise(W, FeasibilityChecker(scenario)).path
    worst = Disturbance(wind=(7.07, -7.07), gust=(5.0, 5.0), gust_frequency=2.0, gust_spread=1.0, start_offset=0.5,
                        mass_error=0.3, mass_spread=0.3)
    flight = simulate_team(scenario, path, vehicle=vehicle, disturbance=worst, rng=np.random.default_rng(0),
                           engine="per-mav", t_extra=0.5)
    assert np.all(np.isinf(flight.lost_at))
    assert flight.tracking_error.max() < 1.5


def test_certified_corridor_plan_flies_without_violation_in_calm_air():
    scenario = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    plan = load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scenario)
    result = fly(scenario, plan.waypoints, profile="smooth", engine="per-mav")
    assert result["feasible"], result["violations"]
    assert result["n_violations"] == 0 and result["localized_share"] == 1.0
    assert result["min_separation"] > scenario.constraints.min_separation
    assert result["min_clearance"] > 0.5
    assert result["worst_tracking_error"] < 0.1
    json.dumps(result, allow_nan=False)


def test_tight_plan_breaks_separation_in_gusty_wind_at_the_right_time_and_pair():
    scenario, W = tight()
    checker = FeasibilityChecker(scenario)
    timing = parametrise(W, checker)
    calm = judge(simulate_team(scenario, timing.path, engine="per-mav"), checker)
    assert calm.feasible  # certified, and in calm air the lag only widens the gap
    gusty = Disturbance(wind=(0.0, 6.0), gust=(0.0, 3.0), gust_frequency=0.5, gust_spread=1.0)
    flight = simulate_team(scenario, timing.path, disturbance=gusty, rng=np.random.default_rng(1), engine="per-mav")
    report = judge(flight, checker)
    assert not report.feasible
    sep = [v for v in report.violations if v.rule == "separation"]
    assert sep and all(v.mavs == (0, 1) for v in sep)
    assert {v.rule for v in report.violations} == {"separation"}
    # only where the plan brings them within 0.25 m of the limit, around the middle waypoint
    I = np.linalg.norm(flight.planned[:, 0, :2] - flight.planned[:, 1, :2], axis=-1)
    window = flight.t[I < scenario.constraints.min_separation + 0.25]
    assert all(window[0] <= v.time <= v.until <= window[-1] for v in sep)
    assert window[0] < timing.times[1] < window[-1]
    assert report.min_separation_pair == (0, 1) and report.min_separation < 0.5


def test_monte_carlo_batch_equals_single_flights():
    scenario, W = straight()
    path = parametrise(W, FeasibilityChecker(scenario)).path
    draws = [Disturbance(wind=(2.0, 1.0), start_offset=0.05), Disturbance(gust=(1.0, 0.0), gust_spread=1.0, mass_spread=0.1)]
    together = simulate_teams(scenario, path, draws, rngs=[np.random.default_rng(s) for s in (3, 4)],
                              engine="per-mav", t_extra=0.5, workers=2)  # 4 MAV-flights over 2 processes
    for d, seed, flight in zip(draws, (3, 4), together):
        alone = simulate_team(scenario, path, disturbance=d, rng=np.random.default_rng(seed), engine="per-mav", t_extra=0.5)
        assert np.array_equal(alone.positions, flight.positions)


def test_fly_returns_a_plain_dict_and_writes_the_flight(tmp_path):
    scenario, W = straight()
    result = fly(scenario, W, disturbance=Disturbance(wind=(3.0, 0.0)), seed=5, engine="per-mav", t_extra=0.5,
                 out=tmp_path)
    for key in ("feasible", "violations", "min_separation", "min_separation_time", "min_separation_pair",
                "localized_share", "min_clearance", "max_tracking_error", "vehicle", "engine", "seed", "disturbance"):
        assert key in result
    assert result["min_clearance"] is None  # no obstacles
    assert result["disturbance"]["wind"] == [3.0, 0.0] and result["engine"] == "per-mav"
    json.dumps(result, allow_nan=False)
    assert (tmp_path / "flight.npz").exists() and json.loads((tmp_path / "flight.json").read_text())["summary"]["seed"] == 5


def test_bad_options_are_rejected():
    scenario, W = straight()
    path = parametrise(W, FeasibilityChecker(scenario)).path
    with pytest.raises(SwarmpathError, match="vehicle must be one of"):
        simulate_team(scenario, path, vehicle="blimp")
    with pytest.raises(SwarmpathError, match="engine must be one of"):
        simulate_team(scenario, path, engine="gpu")
    with pytest.raises(SwarmpathError, match="dt must be"):
        simulate_team(scenario, path, dt=0.1)


def test_batched_and_per_mav_engines_agree():
    pytest.importorskip("torch")
    pytest.importorskip("torchdiffeq")
    pytest.importorskip("roma")
    scenario, W = straight()
    checker = FeasibilityChecker(scenario)
    path = parametrise(W, checker).path
    draw = Disturbance(wind=(4.0, -2.0), gust=(1.0, 1.0), gust_frequency=0.5, gust_spread=0.5, start_offset=0.05,
                       mass_error=0.1, mass_spread=0.05)
    fa = simulate_team(scenario, path, disturbance=draw, rng=np.random.default_rng(2), engine="batched", t_extra=0.5)
    fb = simulate_team(scenario, path, disturbance=draw, rng=np.random.default_rng(2), engine="per-mav", t_extra=0.5)
    assert fa.meta["engine"] == "batched" and fb.meta["engine"] == "per-mav"
    # the same RK4 step of RotorPy's dynamics in both: they differ by round-off only
    assert np.abs(fa.positions - fb.positions).max() < 1e-6
    a, b = judge(fa, checker), judge(fb, checker)
    assert a.min_separation == pytest.approx(b.min_separation, abs=1e-6)
    assert np.allclose(a.max_tracking_error, b.max_tracking_error, atol=1e-6)
