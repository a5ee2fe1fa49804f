"""`robust` on a tiny map: margins derived from the measured deviations, confirmation by fresh
draws, robust.json consistent with the store, resumed runs fly nothing new."""

from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import TINY
from swarmpath.experiments.executors import InlineExecutor
from swarmpath.experiments.robust import Robust, decide, run_robust, write_outputs
from swarmpath.experiments.store import open_store
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import scenario_from_text
from swarmpath.stats import wilson

pytest.importorskip("rotorpy")
pytest.importorskip("torch")
pytestmark = pytest.mark.slow  # RotorPy flights: about a CPU minute in all (the stopping rule alone is quick)


RULES = (("clearance", "obstacle_margin"), ("separation_slack", "separation_margin"), ("range_slack", "range_margin"))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("robust")
    b = Robust(label="tiny.yaml", scenario_text=TINY, level="moderate", target=0.6, profile="blend", seed=3,
               calibration=8, max_flights=16, rounds=3, chunk=16)
    with open_store(out / "robust.sqlite") as store:
        result = run_robust(b, store, InlineExecutor(), progress=False)
        flights = [dict(r) for r in store.rows("SELECT * FROM flights ORDER BY trajectory, repeat")]
        plans = [dict(r) for r in store.rows("SELECT trajectory, margins FROM trajectories ORDER BY trajectory")]
    kept = dict(result)
    files = write_outputs(b, result, out)
    assert [f.name for f in files] == ["plan.json", "robust.json", "robust-success.png", "robust-length.png"]
    return b, kept, flights, plans, out


def test_margins_are_derived_from_the_measured_deviations(tiny_run):
    b, result, flights, plans, out = tiny_run
    rounds = result["rounds"]
    assert len(rounds) >= 2 and rounds[0]["decision"] == "grow", "the unmargined plan should fail in moderate wind"
    assert rounds[0]["margins"] == {"obstacle_margin": 0.0, "separation_margin": 0.0, "range_margin": 0.0}
    for before, after in zip(rounds, rounds[1:]):
        mine = [f for f in flights if f["trajectory"] == before["round"]]
        assert len(mine) == before["flights"]
        for slack, key in RULES:
            dev = np.array([f[f"planned_{slack}"] - f[slack] for f in mine])
            want = max(before["margins"][key], b.factor * np.quantile(dev, 1 - (1 - b.target) / 3) + b.allowance)
            assert after["margins"][key] >= want - 1e-12
            assert after["margins"][key] <= max(math.ceil(want * 1000) / 1000, before["margins"][key] + b.allowance) + 1e-12
    stored = [json.loads(p["margins"]) for p in plans]
    assert stored == [r["margins"] for r in rounds]
    plan = load_plan(out / "plan.json", scenario_from_text(TINY, "tiny.yaml"))
    assert plan.meta["safety"] == result["margins"] == rounds[-1]["margins"]
    assert plan.meta["timing_margins"] == {k: round(max(0.0, v - b.allowance), 9) for k, v in result["margins"].items()}


def test_confirmation_flights_are_fresh_draws_and_match_the_store(tiny_run):
    b, result, flights, plans, out = tiny_run
    assert result["reached"] and result["reason"] is None
    last = result["round"]
    confirming = [f for f in flights if f["trajectory"] == last]
    earlier = [f for f in flights if f["trajectory"] < last]
    assert {f["sim_seed"] for f in confirming}.isdisjoint(f["sim_seed"] for f in earlier)
    assert {f["disturbance"] for f in confirming}.isdisjoint(f["disturbance"] for f in earlier)
    assert [f["repeat"] for f in confirming] == list(range(result["flights"]))
    successes = sum(f["success"] for f in confirming)
    assert result["successes"] == successes and result["success"] == successes / len(confirming)
    assert (result["wilson_low"], result["wilson_high"]) == wilson(successes, len(confirming))
    assert result["wilson_low"] >= b.target
    assert result["total_flights"] == len(flights)
    report = json.loads((out / "robust.json").read_text())
    assert report["margins"] == result["margins"] and report["flights"] == result["flights"]
    assert set(report) >= {"success", "flights", "wilson_low", "wilson_high", "margins", "length_cost",
                           "duration_cost", "rounds"}
    assert report["flight_wall_time_s"] == pytest.approx(sum(f["wall_time"] for f in flights))
    assert sorted(report["rounds"][-1]["deviations"]["obstacle_margin"]) == pytest.approx(
        sorted(f["planned_clearance"] - f["clearance"] for f in confirming), abs=1e-5)
    assert report["length_cost"] == pytest.approx(report["length"] / report["baseline"]["length"] - 1)


def test_slacks_agree_with_the_judge(tiny_run):
    _, _, flights, _, _ = tiny_run
    for f in flights:
        least = min(f["clearance"], f["separation_slack"], f["range_slack"])
        if f["success"]:
            assert least >= -1e-6
        elif not str(f["first_violation"]).startswith("control"):
            assert least < 1e-6, f["first_violation"]
    assert any(not f["success"] for f in flights) and any(f["success"] for f in flights)


def test_a_resumed_run_flies_nothing_new(tiny_run):
    b, result, flights, _, out = tiny_run
    with open_store(out / "robust.sqlite") as store:
        again = run_robust(b, store, InlineExecutor(), progress=False)
        assert len(store.rows("SELECT id FROM flights")) == len(flights)
    for key in ("margins", "flights", "successes", "wilson_low", "round", "length"):
        assert again[key] == result[key]


def _flights(db) -> list[tuple]:
    try:
        with sqlite3.connect(db, timeout=5) as con:
            return con.execute("SELECT trajectory, repeat, sim_seed, success, clearance, separation_slack, range_slack"
                               " FROM flights ORDER BY trajectory, repeat").fetchall()
    except sqlite3.OperationalError:  # not made yet
        return []


def test_a_killed_run_resumes_to_the_same_result(tiny_run, tmp_path):
    b, result, flights, _, out = tiny_run
    (tmp_path / "tiny.yaml").write_text(TINY)
    command = [sys.executable, "-m", "swarmpath", "robust", str(tmp_path / "tiny.yaml"), "--out", str(tmp_path / "r"),
               "--level", b.level, "--target", str(b.target), "--profile", b.profile, "--seed", str(b.seed),
               "--calibration", str(b.calibration), "--max-flights", str(b.max_flights), "--rounds", str(b.rounds),
               "--workers", "2", "--quiet", "--no-figure"]
    db = tmp_path / "r" / "robust.sqlite"
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while len(_flights(db)) < b.calibration + 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _flights(db)
    assert b.calibration < len(before) < len(flights), "the kill should land in round 1"
    for t in {f[0] for f in before}:  # what is stored is a prefix of each round's draws
        assert [f[1] for f in before if f[0] == t] == list(range(sum(f[0] == t for f in before)))
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    after = _flights(db)
    assert after[:len(before)] == before
    want = [(f["trajectory"], f["repeat"], f["sim_seed"], f["success"], f["clearance"], f["separation_slack"],
             f["range_slack"]) for f in flights]
    assert after == want  # the same flights as the run never killed, each once
    # it ends with the success table: per round, its flights and successes as stored
    assert "| scenario | profile | round | margins obstacle / separation / range m | flights | successes |" in done.stdout
    table = [line.split(" | ") for line in done.stdout.splitlines() if line.startswith("| tiny |")]
    rounds = sorted({f[0] for f in after})
    assert [(int(r[2]), int(r[4]), int(r[5])) for r in table] == [
        (t, sum(f[0] == t for f in after), sum(f[3] for f in after if f[0] == t)) for t in rounds]
    again = json.loads((tmp_path / "r" / "robust.json").read_text())
    for key in ("margins", "flights", "successes", "wilson_low", "round", "total_flights"):
        assert again[key] == result[key]


def test_written_plan_keeps_the_rules(tiny_run):
    _, result, _, _, out = tiny_run
    scenario = scenario_from_text(TINY, "tiny.yaml")
    plan = load_plan(out / "plan.json", scenario)
    checker = FeasibilityChecker(scenario)
    assert checker.is_valid_path(plan.waypoints)
    assert plan.meta["robust"]["flights"] == result["flights"]


def test_stopping_rule():
    b = Robust(label="x", scenario_text=TINY, target=0.99, calibration=60, max_flights=600)
    assert b.rule.boundary == (381, 563) and b.rule.error <= b.alpha == 0.05  # the 95 % bound keeps alpha here
    ok, bad = {"success": 1}, {"success": 0}
    assert decide(b, [ok] * 10) == ("fly", 381)
    assert decide(b, [ok] * 380) == ("fly", 381)
    assert decide(b, [ok] * 381) == ("confirmed", 381)
    assert decide(b, [ok] * 390) == ("confirmed", 381)  # decided on the prefix
    assert decide(b, [bad] + [ok] * 400) == ("fly", 563)
    assert decide(b, [bad, bad] + [ok] * 10) == ("fly", 60)  # out of reach: the deviations' sample first
    assert decide(b, [bad, bad] + [ok] * 58) == ("grow", 60)
    assert decide(b, [ok] * 100 + [bad] + [ok] * 100 + [bad]) == ("grow", 202)  # past the sample: at once
    strict = Robust(label="x", scenario_text=TINY, target=0.99, alpha=0.025)
    assert strict.rule.boundary == (417,) and decide(strict, [ok] * 100 + [bad]) == ("grow", 101)
    loose = Robust(label="x", scenario_text=TINY, target=0.97, calibration=60, max_flights=600)
    first, second = loose.rule.boundary[:2]
    assert decide(loose, [ok] * first) == ("confirmed", first)
    assert decide(loose, [bad] + [ok] * (first - 1)) == ("fly", second)
    assert decide(loose, [bad] + [ok] * (second - 1)) == ("confirmed", second)


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    from swarmpath.cli import main

    assert main(["robust", "corridor", "--out", str(tmp_path), "--target", "1.5", "--quiet"]) == 2
    assert capsys.readouterr().err.strip() == "swarmpath: error: --target must be in (0, 1) (got 1.5)"
    assert main(["robust", "corridor", "--out", str(tmp_path), "--calibration", "100", "--max-flights", "50"]) == 2
    assert "--max-flights must be >= --calibration (got 50)" in capsys.readouterr().err
