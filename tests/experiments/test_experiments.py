"""Batch experiments: executors agree, kill -9 and resume loses nothing, reports read the store."""

import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from conftest import ROOT
from swarmpath.experiments.executors import InlineExecutor, LocalExecutor
from swarmpath.experiments.report import summary, write_report
from swarmpath.experiments.runner import Experiment, run_batch
from swarmpath.experiments.store import open_store

FOREST = ROOT / "swarmpath" / "scenarios" / "forest.yaml"
ROOMS = ROOT / "swarmpath" / "scenarios" / "rooms.yaml"
COMPARED = ("trajectory", "repeat", "plan_seed", "smooth_seed", "status", "original_length", "shortcut_configurations",
            "shortcut_length", "minimised_length", "lower_bound", "coverage", "coverage_value", "feasible", "final_path")


def experiments(trajectories=2, repeats=2):
    return [Experiment(label=str(p), scenario_text=p.read_text(), trajectories=trajectories, repeats=repeats)
            for p in (FOREST, ROOMS)]


def rows(db):
    with sqlite3.connect(db) as con:
        cols = ", ".join(COMPARED)
        return con.execute(f"SELECT e.scenario, {cols} FROM runs r JOIN experiments e ON e.id = r.experiment_id "
                           "ORDER BY e.scenario, trajectory, repeat").fetchall()


def test_inline_and_local_processes_give_the_same_rows(tmp_path):
    with open_store(tmp_path / "a.sqlite") as store:
        counts = run_batch(experiments(), store, InlineExecutor(), progress=False)
    assert counts["runs"] == 8 and counts["failed"] == 0
    pool = LocalExecutor(2)
    try:
        with open_store(tmp_path / "b.sqlite") as store:
            run_batch(experiments(), store, pool, progress=False)
    finally:
        pool.close()
    a, b = rows(tmp_path / "a.sqlite"), rows(tmp_path / "b.sqlite")
    assert len(a) == 8 and a == b
    assert all(r[COMPARED.index("feasible") + 1] == 1 for r in a)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    from swarmpath.experiments.executors import DaskExecutor

    with open_store(tmp_path / "inline.sqlite") as store:
        run_batch(experiments(1, 2), store, InlineExecutor(), progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        executor = DaskExecutor(cluster.scheduler_address)
        try:
            with open_store(tmp_path / "dask.sqlite") as store:
                run_batch(experiments(1, 2), store, executor, progress=False)
        finally:
            executor.close()
    assert rows(tmp_path / "dask.sqlite") == rows(tmp_path / "inline.sqlite") != []


def experiment_command(db, trajectories=3, repeats=3):
    return [sys.executable, "-m", "swarmpath", "experiment", str(FOREST), "--trajectories", str(trajectories),
            "--repeats", str(repeats), "--db", str(db), "--workers", "1", "--quiet"]


def count_runs(db):
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=5) as con:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_killed_batch_resumes_without_loss_or_duplicates(tmp_path):
    db = tmp_path / "r.sqlite"
    proc = subprocess.Popen(experiment_command(db), start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while count_runs(db) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = count_runs(db)
    assert 0 < before < 9, "kill should land mid-batch"
    done = subprocess.run(experiment_command(db), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"{9 - before} runs done, {before} already there" in done.stdout
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 9
        assert con.execute("SELECT COUNT(DISTINCT trajectory || '/' || repeat) FROM runs").fetchone()[0] == 9
        assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 1
    again = subprocess.run(experiment_command(db), capture_output=True, text=True)
    assert "0 runs done, 9 already there" in again.stdout


def test_two_batches_on_one_database(tmp_path):
    db = tmp_path / "shared.sqlite"
    procs = [subprocess.Popen(experiment_command(db, 2, 3), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err.decode()
    with sqlite3.connect(db) as con:
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 6


def test_report_on_a_small_database(tmp_path):
    with open_store(tmp_path / "r.sqlite") as store:
        run_batch(experiments(2, 3), store, InlineExecutor(), progress=False)
        header, table = summary(store)
        files = write_report(store, tmp_path / "report", trajectory=1)
    assert [r[0] for r in table] == ["forest", "rooms"]
    col = {name: header.index(name) for name in ("trajectories", "runs", "feasible", "planner")}
    assert all(r[col["trajectories"]] == 2 and r[col["runs"]] == 6 and r[col["feasible"]] == "6/6" for r in table)
    assert all(r[col["planner"]] == "rrt" for r in table)
    names = sorted(f.name for f in files)
    assert "summary.md" in names and "fig51-forest-" in " ".join(names) and "length-over-bound.png" in names
    md = (tmp_path / "report" / names[[n.startswith("table51-forest") and n.endswith(".md") for n in names].index(True)]).read_text()
    assert md.count("\n| ") == 4  # header + 3 repeats of trajectory 1


@pytest.mark.parametrize("args, text", [
    (["atlantis", "--db", "{tmp}/r.sqlite"], "no such scenario file or bundled scenario"),
    (["forest", "--repeats", "0", "--db", "{tmp}/r.sqlite"], "--repeats must be >= 1"),
    (["forest", "--trajectories", "0", "--db", "{tmp}/r.sqlite"], "--trajectories must be >= 1"),
    (["forest", "--db", "{tmp}/missing/r.sqlite"], "does not exist"),
    (["forest", "--db", "{tmp}"], "is a folder"),
    (["forest", "--db", "{tmp}/junk.sqlite"], "not a usable SQLite database"),
    (["forest", "--db", "/proc/results.sqlite"], "cannot open the results database"),  # unwritable, even for root
])
def test_bad_arguments_one_line_errors(tmp_path, args, text, cli):
    (tmp_path / "junk.sqlite").write_text("not a database at all" * 100)
    out = cli("experiment", *[a.format(tmp=tmp_path) for a in args], "--quiet")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], out.stderr


def test_report_errors(tmp_path, cli):
    out = cli("report", tmp_path / "none.sqlite", "--out", tmp_path / "rep")
    assert out.returncode == 2 and "no such results database" in out.stderr
