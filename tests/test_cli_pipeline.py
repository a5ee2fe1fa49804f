"""The command line end to end, in-process (conftest ``cli``): run, plot, simulate, reliability."""

import json
import sqlite3

import numpy as np
import pytest

from conftest import ROOT, TINY, tiny_files
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.simulation.disturbance import DEFAULT_LEVEL

EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"


def test_run_writes_a_certified_plan_figure_and_summary(tmp_path, cli):
    out = cli("run", "forest", "--out", tmp_path, "--seed", "3", "--profile", "blend", "--tree")
    assert out.returncode == 0, out.stderr
    for stage in ("raw", "shortcut", "minimised", "bound"):
        assert stage in out.stdout
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "forest.yaml")
    plan = load_plan(tmp_path / "plan.json", scn)
    assert FeasibilityChecker(scn).is_valid_path(plan.waypoints)
    assert plan.times is not None and plan.samples_t is not None
    meta = plan.meta
    stages = meta["stages"]
    assert stages["minimised"]["length"] <= stages["shortcut"]["length"] <= stages["raw"]["length"] + 1e-9
    assert np.asarray(meta["raw_path"]).shape[1:] == (3, 2) and meta["timing"]["profile"] == "blend"
    assert (tmp_path / "plan.png").stat().st_size > 10_000 and (tmp_path / "tree.npz").exists()
    report = json.loads(cli("verify", "forest", tmp_path / "plan.json", "--json").stdout)
    assert report["feasible"] and report["length"] / report["lower_bound"] < 1.2
    # same seed, same plan
    again = cli("run", "forest", "--out", tmp_path / "again", "--seed", "3", "--profile", "blend", "--no-figure")
    assert again.returncode == 0, again.stderr
    assert json.loads((tmp_path / "again" / "plan.json").read_text())["waypoints"] == json.loads(
        (tmp_path / "plan.json").read_text())["waypoints"]
    assert not (tmp_path / "again" / "plan.png").exists()
    plot = cli("plot", "forest", tmp_path / "plan.json", "--tree", "--out", tmp_path / "tree.png")
    assert plot.returncode == 0 and (tmp_path / "tree.png").exists()


@pytest.mark.parametrize("args, text", [
    (["run", "forest", "--out", "{tmp}", "--step", "-1"], "planner.step must be > 0"),
    (["run", "forest", "--out", "{tmp}", "--min-points", "1"], "--min-points must be >= 2"),
    (["run", "forest", "--out", "{tmp}", "--planner", "rrt", "--iterations", "3"], "no goal area reached within planner.iterations=3"),
    (["run", "forest", "--out", "{tmp}/plan.json/x"], "cannot create the output folder"),
])
def test_run_bad_input(tmp_path, args, text, cli):
    (tmp_path / "plan.json").write_text("{}")
    out = cli(*[a.format(tmp=tmp_path) for a in args])
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and text in out.stderr, out.stderr


def test_simulate_in_calm_air(tmp_path, cli):
    pytest.importorskip("rotorpy")
    scenario, plan = tiny_files(tmp_path)  # the corridor example's calm flight: tests/simulation
    out = cli("simulate", scenario, plan, "--out", tmp_path / "flight", "--no-animation")
    assert out.returncode == 0, out.stderr
    assert "no violation" in out.stdout and "tracking error" in out.stdout
    assert "simulate: flying 2 MAVs" in out.stderr and "s of flight in" in out.stderr  # it says what it does
    assert {"flight.npz", "flight.json", "flight-distances.png", "flight-paths.png"} <= {
        p.name for p in (tmp_path / "flight").iterdir()}
    bad = cli("simulate", "corridor", EXAMPLE, "--out", tmp_path / "flight", "--mass-error", "0.9")
    assert bad.returncode == 2 and "mass_error must be in" in bad.stderr


@pytest.mark.slow
def test_reliability_batch_and_report(tmp_path, cli):
    pytest.importorskip("rotorpy")
    db = tmp_path / "rel.sqlite"
    tiny = tmp_path / "tiny.yaml"  # a batch of a bundled map flies the same code, only longer
    tiny.write_text(TINY)
    batch = ("reliability", tiny, "--runs", "2", "--chunk", "2", "--profiles", "stop,blend", "--db", db, "--workers", "0",
             "--quiet")
    out = cli(*batch)
    assert out.returncode == 0, out.stderr
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT profile, repeat, sim_seed FROM flights ORDER BY profile, repeat").fetchall()
    assert [r[:2] for r in rows] == [("blend", 0), ("blend", 1), ("stop", 0), ("stop", 1)]
    assert rows[0][2] == rows[2][2]  # the same disturbance draw for every profile
    table = [line for line in out.stdout.splitlines() if line.startswith("| tiny |")]  # it ends with the successes
    assert "| scenario | profile | flights | successes | success | 95 % Wilson interval |" in out.stdout
    assert [line.split(" | ")[1:3] for line in table] == [["stop", "2"], ["blend", "2"]]
    with sqlite3.connect(db) as con:
        ok = dict(con.execute("SELECT profile, SUM(success) FROM flights GROUP BY profile").fetchall())
        (config,), = con.execute("SELECT config FROM experiments").fetchall()
    assert [int(line.split(" | ")[3]) for line in table] == [ok["stop"], ok["blend"]]
    assert json.loads(config)["level"] == DEFAULT_LEVEL  # run's level, by default
    again = cli(*batch)
    assert "0 flights done, 4 already there" in again.stdout
    rep = cli("report", db, "--out", tmp_path / "rep")
    assert rep.returncode == 0 and "blend" in rep.stdout
    assert (tmp_path / "rep" / "reliability.md").exists() and (tmp_path / "rep" / "reliability-separation.png").exists()
    bad = cli("reliability", "forest", "--runs", "0", "--db", db)
    assert bad.returncode == 2 and "--runs must be >= 1" in bad.stderr


def test_level_is_exclusive_of_the_expert_options(tmp_path, cli):
    out = cli("simulate", "corridor", EXAMPLE, "--out", tmp_path, "--level", "light", "--wind", "1,0")
    assert out.returncode == 2 and "give --level or the disturbance fields" in out.stderr
    out = cli("reliability", "forest", "--level", "moderate", "--severity", "0.5", "--db", tmp_path / "r.sqlite")
    assert out.returncode == 2 and "give --level or --severity, not both" in out.stderr
    out = cli("simulate", "corridor", EXAMPLE, "--out", tmp_path, "--level", "breezy")
    assert out.returncode == 2 and "invalid choice" in out.stderr


def test_robust_and_reliability_fly_run_s_level_by_default(cli):
    from swarmpath.cli import build_parser

    robust = build_parser().parse_args(["robust", "corridor", "--out", "x"])
    assert robust.level == DEFAULT_LEVEL and robust.chunk == 1  # one flight per task: the bar moves per flight
    for command in ("robust", "reliability"):
        out = cli(command, "--help")
        assert out.returncode == 0 and f"(default {DEFAULT_LEVEL}, the level run plans for" in " ".join(out.stdout.split())
