"""Exports read back into the plan; a refused export writes nothing."""

import json
import py_compile

import numpy as np
import pytest

from conftest import ROOT
from firmware_oracle import positions, read_uav_trajectory
from swarmpath.errors import SwarmpathError
from swarmpath.export import export
from swarmpath.export.uploads import MEMORY_PIECES
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing.schedule import plan_trajectory, schedule

CORRIDOR = ROOT / "swarmpath" / "scenarios" / "corridor.yaml"
EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"


@pytest.fixture(scope="module")
def corridor():
    scn = load_scenario(CORRIDOR)
    return scn, FeasibilityChecker(scn), load_plan(EXAMPLE, scn)


@pytest.fixture(scope="module", params=["blend", "smooth", "stop", "snap", "constant"])
def timed(request, corridor):
    scn, checker, plan = corridor
    timed = schedule(plan, checker, profile=request.param)[0]
    return scn, timed, plan_trajectory(timed, checker)[0]


def test_csv_reproduces_positions_velocities_accelerations(tmp_path, timed):
    scn, plan, path = timed
    files = export(plan, "csv", tmp_path / "csv", scenario=scn)
    assert [f.name for f in files] == ["mav0.csv", "mav1.csv", "mav2.csv"]
    for i, f in enumerate(files):
        assert f.read_text().splitlines()[0] == "t,x,y,z,vx,vy,vz,ax,ay,az"
        data = np.loadtxt(f, delimiter=",", skiprows=1)
        t = data[:, 0]
        assert np.allclose(np.diff(t), 0.05) and t[-1] >= path.duration
        assert np.abs(data[:, 1:3] - path.evaluate(t)[:, i]).max() < 1e-3
        assert np.abs(data[:, 4:6] - path.evaluate(t, 1)[:, i]).max() < 1e-3
        assert np.all(data[:, 3] == scn.motion.altitude)


def test_mrs_lines_at_fixed_dt(tmp_path, timed):
    scn, plan, path = timed
    files = export(plan, "mrs", tmp_path / "mrs", scenario=scn, dt=0.2)
    assert files[0].name == "uav1.txt"
    for i, f in enumerate(files):
        data = np.loadtxt(f, delimiter=",", ndmin=2)
        assert data.shape[1] == 4  # x, y, z, heading
        t = 0.2 * np.arange(len(data))
        assert np.abs(data[:, :2] - path.evaluate(t)[:, i]).max() < 1e-3
        assert np.all(data[:, 2] == scn.motion.altitude) and np.all(data[:, 3] == 0)


def read_back(folder):
    """The manifest, and per upload per MAV the table read by the oracle."""
    manifest = json.loads((folder / "trajectories.json").read_text())
    return manifest, [[read_uav_trajectory(folder / name) for name in up["files"]] for up in manifest["uploads"]]


def test_crazyswarm_tables_read_back_into_the_plan_within_the_stated_distance(tmp_path, timed):
    scn, plan, path = timed
    out = tmp_path / "cs"
    exported = export(plan, "crazyswarm", out, scenario=scn)
    manifest, tables = read_back(out)
    assert manifest["scenario"] == scn.name and manifest["mavs"] == scn.n and manifest["certified"]
    assert "absolute" in manifest["frame"] and "relative=False" in manifest["frame"]
    assert {f.name for f in exported} == {"trajectories.json", "fly_crazyswarm.py"} | {
        name for up in manifest["uploads"] for name in up["files"]}
    stated = max(manifest["distance"])
    assert stated <= 1e-3
    for up, per_mav in zip(manifest["uploads"], tables):
        lines = (out / up["files"][0]).read_text().splitlines()
        assert lines[0].split(",") == ["Duration"] + [f"{a}^{k}" for a in ("x", "y", "z", "yaw") for k in range(8)]
        assert any("absolute" in line and "relative=False" in line for line in lines if line.startswith("#"))
        for i, table in enumerate(per_mav):
            assert len(table) == up["pieces"] <= MEMORY_PIECES
            assert table[:, 0].sum() == pytest.approx(up["t1"] - up["t0"], abs=1e-9)
            t = np.linspace(0, table[:, 0].sum(), 3001)
            xyz = positions(table, t)
            assert np.linalg.norm(xyz[:, :2] - path.evaluate(up["t0"] + t)[:, i], axis=1).max() <= stated + 1e-9
            assert np.allclose(xyz[:, 2], scn.motion.altitude) and np.all(table[:, 25:] == 0)  # yaw 0
    assert "distance to the plan" in exported.summary and "relative=False" in exported.summary
    py_compile.compile(str(out / "fly_crazyswarm.py"), doraise=True)


def test_a_snap_plan_of_more_pieces_than_the_firmware_holds_is_exported(tmp_path, corridor):
    scn, checker, plan = corridor
    timed = schedule(plan, checker, profile="snap")[0]
    assert len(timed.pieces) > MEMORY_PIECES
    manifest, _ = read_back(export(timed, "crazyswarm", tmp_path / "cs", scenario=scn)[0].parent)
    assert manifest["plan_pieces"] == len(timed.pieces) and manifest["refit"]
    assert all(up["pieces"] <= MEMORY_PIECES for up in manifest["uploads"])


def test_a_plan_of_another_scenario_is_refused_and_nothing_is_written(tmp_path, corridor):
    scn, checker, plan = corridor
    forest = load_scenario(ROOT / "swarmpath" / "scenarios" / "forest.yaml")
    out = tmp_path / "a" / "b" / "out"
    for fmt in ("csv", "crazyswarm", "cflib", "mcap"):
        with pytest.raises(SwarmpathError, match="scenario 'corridor', not 'forest'"):
            export(plan, fmt, out, scenario=forest)
    assert list(tmp_path.iterdir()) == []


def test_a_flight_of_another_team_is_refused(tmp_path, corridor):
    from swarmpath.simulation.flight import Flight

    scn, checker, plan = corridor
    t = np.array([0.0, 0.1])
    planned = np.zeros((2, 3, 3))
    planned[:, :, :2] = scn.team.start + 1.0  # not this team's start
    flight = Flight(t=t, positions=planned, planned=planned, velocities=planned * 0, lost_at=np.full(3, np.inf))
    with pytest.raises(SwarmpathError, match="team.start"):
        export(plan, "mcap", tmp_path / "out", scenario=scn, flight=flight)
    with pytest.raises(SwarmpathError, match="flight goes with format mcap only"):
        export(plan, "csv", tmp_path / "out", scenario=scn, flight=flight)
    assert list(tmp_path.iterdir()) == []


def test_a_refused_export_into_an_existing_folder_leaves_it_as_it_was(tmp_path, corridor, monkeypatch):
    scn, checker, plan = corridor
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    import swarmpath.export.crazyflie as crazyflie

    def broken(*args, **kwargs):
        raise SwarmpathError("boom")

    monkeypatch.setattr(crazyflie, "radio_uris", broken)
    with pytest.raises(SwarmpathError, match="boom"):
        export(schedule(plan, checker, profile="blend")[0], "cflib", out, scenario=scn)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary folder left
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    with pytest.raises(SwarmpathError, match="uris"):
        export(plan, "csv", out, scenario=scn, uris="x")
    with pytest.raises(SwarmpathError, match="dt must be > 0"):
        export(plan, "csv", out, scenario=scn, dt=-1)
    with pytest.raises(SwarmpathError, match="format must be one of"):
        export(plan, "kml", out, scenario=scn)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_a_new_export_replaces_the_files_of_an_old_one(tmp_path, corridor):
    scn, checker, plan = corridor
    out = tmp_path / "out"
    export(schedule(plan, checker, profile="stop")[0], "csv", out, scenario=scn)
    before = (out / "mav0.csv").read_text()
    export(schedule(plan, checker, profile="blend")[0], "csv", out, scenario=scn)
    assert (out / "mav0.csv").read_text() != before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_the_command_exports_for_crazyflies_and_names_its_flags(tmp_path, corridor, capsys):
    from swarmpath.cli import main
    from swarmpath.plans import save_plan

    scn, checker, plan = corridor
    save_plan(tmp_path / "plan.json", schedule(plan, checker, profile="snap")[0])
    assert main(["export", str(CORRIDOR), str(tmp_path / "plan.json"), "--format", "cflib", "--out",
                 str(tmp_path / "cf"), "--uris", "radio://0/80/2M/E7E7E7E7{id:02X}"]) == 0
    out = capsys.readouterr().out
    assert "distance to the plan" in out and "packed by cflib" in out and "relative=False" in out
    assert main(["export", str(CORRIDOR), str(tmp_path / "plan.json"), "--format", "csv", "--out",
                 str(tmp_path / "csv"), "--tolerance", "0.01"]) == 2
    assert "--tolerance goes with --format crazyswarm or cflib only" in capsys.readouterr().err
    assert not (tmp_path / "csv").exists()
