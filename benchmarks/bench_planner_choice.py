"""The planner ``swarmpath run`` chooses, on generated maps: time, certification, quality (issue 24).

Three tables, one command (each case a whole plain ``api.run`` in its own process, as users
get it: ``planner_name="auto"``, snap's safety margins for the light level from the tracking
envelope, the trimmed stage; on maps of :mod:`swarmpath.scenario.generate` with seeds no
test or other benchmark uses)::

    .venv/bin/python benchmarks/bench_planner_choice.py                       # all three tables
    .venv/bin/python benchmarks/bench_planner_choice.py --tables mid --cases 7
    .venv/bin/python benchmarks/bench_planner_choice.py --old ../old          # beside an older checkout
    .venv/bin/python benchmarks/bench_planner_choice.py --margins 0.03        # scenarios giving margins of 3 cm

``mid``
    13-31 MAVs, every family (``--cases`` maps each, seeds from 31000): every run
    certified, median run time, the largest, length / ideal-end bound.
``tight``
    2-12 MAVs, every family, seeds from 32000, each goal area replaced by a rectangle
    about its centre that holds the team's footprints with little room (a grid of cells
    ``max(footprint, min_separation)`` apart, 5 % to spare; kept where it lies in the
    bounds and clear of obstacles). A map counts as holding the team where a witness
    shows it can: n cells of a lattice at one of 64 offsets (footprints inside the goals,
    centres in free space), linked (``FeasibilityChecker.edges_among``) and valid as a
    configuration, under the rules the run plans with (its margins). The share of those
    maps whose run ends at the ideal coverage value.
``large``
    32-60 MAVs, warehouse and passages maps (seeds from 33000): certified runs, the
    largest time, fallbacks to the RRT.

Each row of a table is one code tree: this one, and with ``--old DIR`` the checkout in
DIR (e.g. ``git worktree add ../old c4bcd18``), whose ``api.run`` is called the same
way; ``--old-cases`` limits the old one to the first
cases of each table (it can take minutes a case). Times are CPU seconds of the case's
process (the shared machine's load leaves them steady; wall-clock is printed beside):
the run, its planning stages (plan, shortcut, minimise of every route tried) and the
lower bounds apart. ``--timeout`` CPU seconds end a case (a row ``timeout``). A run is
certified when a checker of the rules as written and one of the rules the run kept (its
margins, less the timing's allowance where the trimmed stage used it) accept its final path.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TABLES = {
    "mid": {"families": ("polygons", "warehouse", "passages"), "mavs": (13, 31), "first": 31_000},
    "tight": {"families": ("polygons", "warehouse", "passages"), "mavs": (2, 12), "first": 32_000},
    "large": {"families": ("warehouse", "passages"), "mavs": (32, 60), "first": 33_000},
}
#: Done-when targets (issue 24), printed beside each table.
TARGETS = {
    "mid": "every run certified, median <= 30 s, none > 90 s, median length / ideal-end bound <= 1.10",
    "tight": ">= 99 % of the maps that hold the team end at the ideal coverage value",
    "large": ">= 95 % certified, each <= 120 s",
}
#: Offsets per lattice axis the witness tries (8 x 8 = 64).
WITNESS_OFFSETS = 8


# ---------------------------------------------------------------- maps


def limit_cpu(timeout_s: float | None) -> None:
    """Raise TimeoutError in this process once it has used ``timeout_s`` more CPU seconds
    (SIGXCPU at the soft CPU limit; None or 0: no limit)."""
    import resource
    import signal

    def overrun(signum, frame):
        raise TimeoutError

    signal.signal(signal.SIGXCPU, overrun)
    used = resource.getrusage(resource.RUSAGE_SELF).ru_utime
    if timeout_s:
        resource.setrlimit(resource.RLIMIT_CPU, (int(used + timeout_s) + 1, resource.RLIM_INFINITY))


def case_mapping(table: str, family: str, seed: int, margins: float) -> dict:
    """The scenario mapping of one case (the tight table's goals replaced, see the module)."""
    from swarmpath.scenario.generate import random_scenario, tight_goals

    spec = TABLES[table]
    m = random_scenario(np.random.default_rng(seed), family=family, mavs=spec["mavs"], name=f"{family}-{seed}")
    if table == "tight":
        m = tight_goals(m)
    if margins:
        m["safety"] = {"obstacle_margin": margins, "separation_margin": margins, "range_margin": margins}
    return m


def holds_team(scenario, checker) -> bool:
    """Whether a witness shows the goals can hold the team (see the module): n lattice
    cells at one of the offsets, footprints inside the goals, centres in free space,
    linked and a valid configuration."""
    import shapely

    from swarmpath import metrics

    n = scenario.n
    w, h = scenario.camera.footprint
    sx, sy = max(w, checker.min_separation), max(h, checker.min_separation)
    goal = metrics.goal_region(scenario)
    x0, y0, x1, y1 = goal.bounds
    e = 1e-9
    for ox in np.arange(WITNESS_OFFSETS) / WITNESS_OFFSETS * sx:
        for oy in np.arange(WITNESS_OFFSETS) / WITNESS_OFFSETS * sy:
            xs = np.arange(x0 + w / 2 + ox, x1 - w / 2 + e, sx)
            ys = np.arange(y0 + h / 2 + oy, y1 - h / 2 + e, sy)
            if xs.size * ys.size < n:
                continue
            P = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
            boxes = shapely.box(P[:, 0] - w / 2 + e, P[:, 1] - h / 2 + e, P[:, 0] + w / 2 - e, P[:, 1] + h / 2 - e)
            P = P[shapely.covers(goal, boxes)]
            P = P[checker.mav_motions_valid(P, P)] if len(P) else P
            if len(P) < n:
                continue
            A = checker.edges_among(P)
            taken, linked = [0], A[0].copy()
            while len(taken) < n:  # a connected set, nearest the first cell first
                options = np.flatnonzero(linked & ~np.isin(np.arange(len(P)), taken))
                if options.size == 0:
                    break
                k = int(options[np.argmin(np.linalg.norm(P[options] - P[0], axis=1))])
                taken.append(k)
                linked |= A[k]
            if len(taken) == n and checker.is_valid_config(P[taken]):
                return True
    return False


# ---------------------------------------------------------------- one case


def run_case(table: str, family: str, seed: int, margins: float, timeout_s: float) -> dict:
    """One whole run in this process; a row of figures (the worker's side)."""
    from swarmpath import metrics
    from swarmpath.errors import SwarmpathError
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.optimisation.fast import warm_up
    from swarmpath.api import run
    from swarmpath.pipeline import planning_checker
    from swarmpath.scenario.io import scenario_from_mapping, with_safety

    row = {"table": table, "family": family, "seed": seed}
    try:
        mapping = case_mapping(table, family, seed, margins)
    except ValueError as exc:  # the generator found no room for the team
        return {**row, "outcome": "no map", "message": str(exc)}
    try:
        scenario = scenario_from_mapping(mapping, label=f"{family}-{seed}.yaml")
    except SwarmpathError as exc:  # a start that does not keep the margins
        return {**row, "outcome": "no map", "message": str(exc)}
    w, h = scenario.camera.footprint
    row.update(n=scenario.n, ideal_value=scenario.n * w * h)
    warm_up()  # the kernels' loading is no part of the run
    spent = {"bounds": 0.0}
    for name in ("lower_bound", "lower_bound_ideal_end"):
        real = getattr(metrics, name)

        def timed(*args, _real=real, **kwargs):
            c0 = time.process_time()
            try:
                return _real(*args, **kwargs)
            finally:
                spent["bounds"] += time.process_time() - c0

        setattr(metrics, name, timed)
    # The graph both bounds share is built in the run (pipeline._IdealBound.paths): its time is the bounds'.
    from swarmpath import pipeline

    built = pipeline._IdealBound.paths.fget

    def graph(self, _built=built):
        c0 = time.process_time()
        try:
            return _built(self)
        finally:
            spent["bounds"] += time.process_time() - c0

    pipeline._IdealBound.paths = property(graph)

    limit_cpu(timeout_s)
    c0, t0 = time.process_time(), time.perf_counter()
    try:
        # The first route's raw stage says whether deploy refused and the RRT planned it.
        first = []
        result = run(scenario, seed=seed, progress=lambda stage, k: first.append(stage.info) if k == 0 and
                     stage.name == "raw" else None)
    except Exception as exc:  # noqa: BLE001 - every failure is a row
        # The limit's signal may land in compiled code (Numba returns a SystemError whose context it is).
        kind = "timeout" if isinstance(exc, TimeoutError) or isinstance(exc.__context__, TimeoutError) else \
            "error" if isinstance(exc, SwarmpathError) else "traceback"
        return {**row, "outcome": kind, "message": f"{type(exc).__name__}: {exc}"[:200], "cpu_s": time.process_time() - c0}
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    W = result.final.W
    # The trimmed stage keeps the margins less the allowance the timing may use (api.run).
    flight = result.options.get("flight", {})
    rules = with_safety(result.scenario, flight["timing_margins"]) if flight.get("allowance") else result.scenario
    certified = FeasibilityChecker(scenario).is_valid_path(W) and planning_checker(rules).is_valid_path(W)
    value = metrics.coverage_value(scenario, W[-1])
    info = result.stages[0].info
    trials = info.get("trials", [])
    kept = trials[info["route_kept"]] if trials else {"planner": info.get("planner")}
    ideal = result.lower_bound_ideal_end
    return {**row, "outcome": "certified" if certified else "INFEASIBLE", "cpu_s": cpu, "wall_s": wall,
            "bounds_s": spent["bounds"], "stages_s": sum(t["time_s"] for t in trials),
            "planner": kept["planner"], "routes": len(trials) or 1,
            "fallback": bool(first) and first[0].get("message", "").startswith("deploy refused"),
            "coverage": value / row["ideal_value"], "at_ideal": bool(metrics.is_ideal_end(scenario, W[-1])),
            "ratio": result.final.length / ideal if ideal else None}


def _spawn(tree: Path, args: tuple, timeout_s: float) -> dict:
    """``run_case(*args)`` in a fresh process whose ``swarmpath`` is the one in ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    code = (f"import sys, json; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_planner_choice as b; "
            f"print(json.dumps(b.run_case(*{args!r})))")
    try:
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             timeout=max(600.0, 20 * timeout_s) if timeout_s else None)
    except subprocess.TimeoutExpired:
        return {"table": args[0], "family": args[1], "seed": args[2], "outcome": "timeout", "message": "wall clock"}
    try:
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        tail = (out.stderr.strip().splitlines() or ["no output"])[-1]
        return {"table": args[0], "family": args[1], "seed": args[2], "outcome": "traceback", "message": tail[:200]}


# ---------------------------------------------------------------- tables


def summary(rows: list[dict], table: str) -> dict:
    """The figures of one table's rows (one code tree)."""
    ran = [r for r in rows if r.get("outcome") != "no map"]
    done = [r for r in ran if r["outcome"] == "certified"]
    cpu = np.array([r.get("cpu_s", np.nan) for r in ran], dtype=float)
    wall = np.array([r.get("wall_s", np.nan) for r in ran], dtype=float)
    stages = np.array([r["stages_s"] for r in done], dtype=float)
    bounds = np.array([r["bounds_s"] for r in done], dtype=float)
    ratios = np.array([r["ratio"] for r in done if r.get("ratio")], dtype=float)
    sizes = [r["n"] for r in ran if "n" in r]  # a case cut short before its map was read has none
    out = {"maps": len(ran), "certified": len(done), "n": (min(sizes, default=0), max(sizes, default=0)),
           "cpu_median": float(np.nanmedian(cpu)) if cpu.size else np.nan,
           "cpu_max": float(np.nanmax(cpu)) if cpu.size else np.nan,
           "wall_median": float(np.nanmedian(wall)) if np.isfinite(wall).any() else np.nan,
           "wall_max": float(np.nanmax(wall)) if np.isfinite(wall).any() else np.nan,
           "stages_median": float(np.median(stages)) if stages.size else np.nan,
           "stages_max": float(stages.max()) if stages.size else np.nan,
           "bounds_median": float(np.median(bounds)) if bounds.size else np.nan,
           "ratio_median": float(np.median(ratios)) if ratios.size else np.nan,
           "ratio_max": float(ratios.max()) if ratios.size else np.nan,
           "at_ideal": sum(r.get("at_ideal", False) for r in done),
           "fallbacks": sum(r.get("fallback", False) for r in done),
           "deploy_kept": sum(r.get("planner") == "deploy" for r in done)}
    if table == "tight":
        hold = [r for r in ran if r.get("holds")]
        out["hold"] = len(hold)
        out["hold_ideal"] = sum(r.get("at_ideal", False) and r["outcome"] == "certified" for r in hold)
    return out


def print_table(table: str, results: dict[str, list[dict]]) -> None:
    spec = TABLES[table]
    print(f"\n### {table}: {spec['mavs'][0]}-{spec['mavs'][1]} MAVs, {', '.join(spec['families'])} "
          f"(seeds from {spec['first']})\n\nTarget: {TARGETS[table]}.\n")
    head = ["code", "maps", "MAVs", "certified", "run CPU s: median", "max", "wall s: median", "max",
            "stages s: median", "max",
            "bounds s: median", "length / ideal-end bound: median", "max", "at ideal", "deploy kept", "RRT fallbacks"]
    if table == "tight":
        head += ["hold the team", "of those at ideal"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for label, rows in results.items():
        s = summary(rows, table)
        cells = [label, s["maps"], f"{s['n'][0]}-{s['n'][1]}", f"{s['certified']}/{s['maps']}",
                 f"{s['cpu_median']:.1f}", f"{s['cpu_max']:.1f}", f"{s['wall_median']:.1f}", f"{s['wall_max']:.1f}",
                 f"{s['stages_median']:.1f}", f"{s['stages_max']:.1f}",
                 f"{s['bounds_median']:.1f}", f"{s['ratio_median']:.3f}", f"{s['ratio_max']:.3f}",
                 f"{s['at_ideal']}/{s['certified']}", s["deploy_kept"], s["fallbacks"]]
        if table == "tight":
            share = s["hold_ideal"] / s["hold"] if s["hold"] else float("nan")
            cells += [f"{s['hold']}/{s['maps']}", f"{s['hold_ideal']}/{s['hold']} ({share:.0%})"]
        print("| " + " | ".join(str(c) for c in cells) + " |")
    for label, rows in results.items():
        bad = [r for r in rows if r.get("outcome") not in ("certified", "no map")]
        for r in bad:
            print(f"- {label} {r['family']}-{r['seed']}: {r['outcome']}: {r.get('message', '')}")


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tables", nargs="+", choices=tuple(TABLES), default=list(TABLES))
    ap.add_argument("--cases", type=int, nargs="+", default=[7, 12, 5],
                    help="maps per family, per table in the order given (mid 7, tight 12, large 5)")
    ap.add_argument("--margins", type=float, default=0.0, help="safety margins the scenarios give, m (obstacle, separation, range; default: run chooses them)")
    ap.add_argument("--old", type=Path, help="an older checkout to run beside this one (its root folder)")
    ap.add_argument("--old-cases", type=int, help="the old checkout only on this many maps per family")
    ap.add_argument("--workers", type=int, default=1, help="cases at once (each its own process)")
    ap.add_argument("--timeout", type=float, default=600.0, help="CPU seconds per case (0: none)")
    ap.add_argument("--skip-new", action="store_true", help="with --old: the old checkout alone")
    ap.add_argument("--json", type=Path, help="write every row here")
    ap.add_argument("--from-json", type=Path, nargs="+", help="print the tables of rows written before, run nothing")
    args = ap.parse_args(argv)
    if args.from_json:
        rows = [r for f in args.from_json for r in json.loads(f.read_text())]
        for table in args.tables:
            labels = dict.fromkeys(r["code"] for r in rows if r["table"] == table)
            print_table(table, {label: [r for r in rows if r["table"] == table and r["code"] == label] for label in labels})
        return 0
    counts = dict(zip(args.tables, args.cases + args.cases[-1:] * len(args.tables)))
    trees = ({} if args.skip_new and args.old else {"new": ROOT}) | \
        ({f"old ({args.old.name})": args.old.resolve()} if args.old else {})
    jobs = []
    for table in args.tables:
        spec = TABLES[table]
        for label, tree in trees.items():
            count = counts[table] if label == "new" or not args.old_cases else min(args.old_cases, counts[table])
            for k in range(count):
                for family in spec["families"]:
                    jobs.append((label, tree, (table, family, spec["first"] + k, args.margins, args.timeout)))
    holds = {}  # the witness, judged here (this tree's checker) once per map
    if "tight" in args.tables:
        from swarmpath.api import flight_margins
        from swarmpath.errors import SwarmpathError
        from swarmpath.pipeline import planning_checker
        from swarmpath.scenario.io import scenario_from_mapping

        for _, _, (table, family, seed, margins, _) in jobs:
            if table == "tight" and (family, seed) not in holds:
                try:
                    scenario = scenario_from_mapping(case_mapping(table, family, seed, margins), label="tight.yaml")
                except (ValueError, SwarmpathError):  # no room for the team; a start short of the margins
                    continue
                solved, _ = flight_margins(scenario)  # the margins the plain run plans with
                holds[(family, seed)] = holds_team(solved, planning_checker(solved))
    rows: dict[tuple[str, str], list[dict]] = {}
    t0 = time.perf_counter()
    with ThreadPoolExecutor(args.workers) as pool, tqdm(total=len(jobs), unit="case", file=sys.stderr) as bar:
        futures = [(label, pool.submit(_spawn, tree, case, args.timeout)) for label, tree, case in jobs]
        for label, future in futures:
            row = future.result()
            row["code"] = label
            if row["table"] == "tight" and "n" in row:
                row["holds"] = holds[(row["family"], row["seed"])]
            rows.setdefault((row["table"], label), []).append(row)
            bar.update()
            if args.json:  # every row so far: a run cut short keeps what it measured
                args.json.write_text(json.dumps([r for rs in rows.values() for r in rs], indent=1))
    print(f"bench_planner_choice: Python {platform.python_version()}, {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.1f}; margins {args.margins:g} m; {time.perf_counter() - t0:.0f} s wall")
    for table in args.tables:
        print_table(table, {label: rows.get((table, label), []) for label in trees})
    return 0


if __name__ == "__main__":
    sys.exit(main())
