"""robust at --level moderate --target 0.99: today's code against an earlier commit, side by side.

One command, two parts, each code in its own processes (``PYTHONPATH`` at its tree; the
earlier commit is unpacked with ``git archive`` into a temporary folder):

1. **Whole runs**: ``swarmpath robust MAP --out DIR --level moderate --target 0.99`` for
   each map of ``--maps`` (default corridor, 3 MAVs, and forest-10, 10 MAVs), new code and
   old, one after the other, on ``--workers`` processes (default 2, the CPU count).
   Wall time of the whole command (process start, planning every round, flights, judging,
   the store, the files), its CPU seconds (the command's and its workers': its session's
   processes read from /proc every 0.5 s, so up to 0.5 s of each process's last work is missed), rounds, flights, the confirming flights' successes and Wilson
   interval, as robust.json says. The old run of a map in ``--old-cap`` (default
   forest-10, which took 82 min) is stopped after ``--old-timeout`` s (default 900) and its
   flights stored by then are counted (each task of 100 flights commits when it ends).
2. **Per flight**: both codes fly the same ``--batch`` draws (default 100) of the same
   margined plan of each map (planned by each with the margins of ``MARGINS``) in one
   process: the old code as its robust worker did (one task of all the draws: RotorPy's
   batched torch engine, then judging), the new one flight per task as its robust worker
   does. Seconds per flight, and the successes (the same draws: they should agree).

Each row gives the load average when it started (``os.getloadavg``): the machine is
shared, so the ratios measured in one run are the figures to read.

    .venv/bin/python benchmarks/bench_robust.py [--maps corridor,forest-10] [--old b6242d5] [--workers 2]
        [--old-cap forest-10] [--old-timeout 900] [--batch 100] [--skip-whole] [--skip-flights] [--keep]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the margins robust found for these maps (README, Robust plans), for the per-flight part
MARGINS = {"corridor": {"obstacle_margin": 0.075, "separation_margin": 0.076, "range_margin": 0.063},
           "forest-10": {"obstacle_margin": 0.054, "separation_margin": 0.088, "range_margin": 0.070}}

#: warms a tree's compiled kernels (the minimiser's, the compiled engine's where there is one)
WARM = """
import swarmpath, swarmpath.simulation as sim
s = swarmpath.load_scenario("corridor")
timed = swarmpath.time(s, swarmpath.run(s, seed=0), profile="smooth")
if "check" in dir(sim):
    sim.check(s, timed.timing.path, level="calm", flights=1)
"""

#: flies --batch draws of a margined plan as the tree's robust worker does; prints JSON
PER_FLIGHT = """
import json, sys, time
from pathlib import Path
from swarmpath.experiments.reliability import final_path_task, flight_task
from swarmpath.experiments.robust import Robust
name, margins, batch, per_task = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1"
path = Path("swarmpath/scenarios") / f"{name}.yaml"
text = path.read_text()
b = Robust(label=str(path), scenario_text=text)
plan = final_path_task(text, str(path), 0, {}, margins)
seeds = [b.sim_seed(1, j) for j in range(batch)]
from swarmpath.simulation import rotorpy_adapter
rotorpy_adapter.require_rotorpy()  # one-time imports before the clock, as a worker has them after its first task
if not per_task and rotorpy_adapter.has_batched():
    import torch, torchdiffeq, roma  # noqa: F401  (the old engine's)
started = time.perf_counter()
if per_task:
    rows = [row for s in seeds for row in flight_task(text, str(path), plan["final_path"], "snap", "crazyflie", "moderate",
                                                      [s], "integral", b.timing_margins(margins))]
else:
    rows = flight_task(text, str(path), plan["final_path"], "snap", "crazyflie", "moderate", seeds, "integral",
                       b.timing_margins(margins))
print(json.dumps({"seconds": time.perf_counter() - started, "flights": len(rows),
                  "successes": sum(r["success"] for r in rows), "duration": rows[0]["duration"]}))
"""


def load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def session_cpu(session: int, seen: dict) -> None:
    """Record in ``seen`` (pid -> CPU seconds, user + system) each live process of ``session``:
    a run's command, its Dask nannies and workers (none of them calls setsid)."""
    tick = os.sysconf("SC_CLK_TCK")
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            rest = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
        if int(rest[3]) == session:
            seen[stat.parent.name] = max(seen.get(stat.parent.name, 0.0), (int(rest[11]) + int(rest[12])) / tick)


def unpack(commit: str) -> Path:
    """The tree of ``commit`` in a temporary folder (git archive: nothing registered in the repository)."""
    tree = Path(tempfile.mkdtemp(prefix=f"swarmpath-{commit}-"))
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


def python(tree: Path, *args, timeout: float | None = None, **kw) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([sys.executable, *args], cwd=tree, env=env, capture_output=True, text=True,
                          timeout=timeout, **kw)


def whole_run(tree: Path, name: str, out: Path, workers: int, timeout: float | None) -> dict:
    """One ``swarmpath robust`` command; its figures (robust.json), or those of the flights
    stored when it was stopped at ``timeout``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    command = [sys.executable, "-m", "swarmpath", "robust", name, "--out", str(out), "--level", "moderate",
               "--target", "0.99", "--workers", str(workers), "--quiet", "--no-figure"]
    started, at, cpu = time.perf_counter(), load(), {}
    out.mkdir(parents=True, exist_ok=True)
    with open(out.with_suffix(".log"), "w+") as log:
        proc = subprocess.Popen(command, cwd=tree, env=env, start_new_session=True, stdout=log, stderr=log)
        stopped = False
        while proc.poll() is None:
            session_cpu(proc.pid, cpu)
            if timeout is not None and time.perf_counter() - started > timeout:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                stopped = True
                break
            time.sleep(0.5)
        log.seek(0)
        err = log.read()
    wall = time.perf_counter() - started
    row = {"wall": wall, "load": at, "stopped": stopped, "cpu": sum(cpu.values())}
    if not stopped:
        if not (out / "robust.json").exists():
            raise RuntimeError(f"{name}: robust failed: {err.strip()[-500:]}")
        r = json.loads((out / "robust.json").read_text())
        row.update(rounds=len(r["rounds"]), flights=r["total_flights"], confirming=r["flights"],
                   successes=r["successes"], low=r["wilson_low"], high=r["wilson_high"], reached=r["reached"],
                   margins=r["margins"])
    else:
        with sqlite3.connect(out / "robust.sqlite") as con:
            per_round = con.execute("SELECT trajectory, COUNT(*), SUM(success) FROM flights GROUP BY trajectory").fetchall()
        row.update(rounds=len(per_round), flights=sum(c for _, c, _ in per_round), per_round=per_round)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", default="corridor,forest-10")
    parser.add_argument("--old", default="b6242d5", help="the earlier commit (b6242d5: before the compiled engine)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--old-cap", default="forest-10", help="maps whose old whole run is stopped at --old-timeout")
    parser.add_argument("--old-timeout", type=float, default=900.0)
    parser.add_argument("--batch", type=int, default=100, help="draws per map in the per-flight part (100: the old robust's task)")
    parser.add_argument("--skip-whole", action="store_true")
    parser.add_argument("--skip-flights", action="store_true")
    parser.add_argument("--keep", action="store_true", help="keep the old tree and the runs' folders (printed)")
    args = parser.parse_args()
    maps = [m for m in args.maps.split(",") if m]
    capped = set(args.old_cap.split(","))
    old = unpack(args.old)
    trees = {"new": ROOT, args.old: old}
    print(f"old code: {args.old} unpacked in {old}; warming both trees' compiled kernels", flush=True)
    for label, tree in trees.items():
        warm = python(tree, "-c", WARM)
        if warm.returncode:
            raise SystemExit(f"{label}: warming failed: {warm.stderr[-800:]}")
    out = Path(tempfile.mkdtemp(prefix="bench-robust-"))
    if args.keep:
        print(f"runs in {out}")

    if not args.skip_whole:
        print("\n## Whole runs: swarmpath robust MAP --level moderate --target 0.99", flush=True)
        print(f"({args.workers} workers; old runs of {', '.join(sorted(capped & set(maps))) or 'no map'} stopped at "
              f"{args.old_timeout:.0f} s)\n")
        print("| map | code | load (1/5/15 min) | wall s | rounds | flights | confirming flights | success "
              "| 95 % Wilson interval | margins o/s/r m | CPU s | new / old wall |")
        print("|---|---|---|---:|---:|---:|---:|---|---|---|---:|---:|")
        for name in maps:
            rows = {}
            for label, tree in trees.items():
                timeout = args.old_timeout if label != "new" and name in capped else None
                rows[label] = r = whole_run(tree, name, out / f"{name}-{label}", args.workers, timeout)
                if r["stopped"]:
                    cells = [f"stopped at {r['wall']:.0f}", str(r["rounds"]), str(r["flights"]), "-",
                             "; ".join(f"round {t}: {ok}/{c}" for t, c, ok in r["per_round"]), "-", "-",
                             f"{r['cpu']:.0f}"]
                else:
                    m = r["margins"]
                    cells = [f"{r['wall']:.0f}", str(r["rounds"]), str(r["flights"]), str(r["confirming"]),
                             f"{r['successes']}/{r['confirming']}", f"{100 * r['low']:.1f}-{100 * r['high']:.1f} %",
                             " / ".join(f"{m[k]:.3f}" for k in ("obstacle_margin", "separation_margin", "range_margin")),
                             f"{r['cpu']:.0f}"]
                ratio = ""
                if label != "new":
                    ratio = (f"{rows['new']['wall'] / r['wall']:.3f}" if not r["stopped"]
                             else f"< {rows['new']['wall'] / r['wall']:.3f}")
                print(f"| {name} | {label} | {r['load']} | " + " | ".join(cells) + f" | {ratio} |", flush=True)

    if not args.skip_flights:
        print(f"\n## Per flight: {args.batch} moderate draws of one margined plan, one process\n")
        print("| map | code | load (1/5/15 min) | mission s | s per flight | successes | old / new per flight |")
        print("|---|---|---|---:|---:|---|---:|")
        for name in maps:
            per = {}
            for label, tree in trees.items():
                at = load()
                done = python(tree, "-c", PER_FLIGHT, name, json.dumps(MARGINS[name]), str(args.batch),
                              "1" if label == "new" else "0")
                if done.returncode:
                    raise SystemExit(f"{label} {name}: {done.stderr[-800:]}")
                per[label] = r = json.loads(done.stdout.strip().splitlines()[-1])
                each = r["seconds"] / r["flights"]
                ratio = f"{each / (per['new']['seconds'] / per['new']['flights']):.1f}" if label != "new" else ""
                print(f"| {name} | {label} | {at} | {r['duration']:.1f} | {each:.3f} | {r['successes']}/{r['flights']} "
                      f"| {ratio} |", flush=True)
    if not args.keep:
        shutil.rmtree(old, ignore_errors=True)
        shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
