"""Large teams in clutter (issue 24, Deliver 3): deploy's route mode on warehouse and passages maps.

Maps of :mod:`swarmpath.scenario.generate` (families warehouse and passages, 32-60 MAVs,
seeds from 33000, which no test or other benchmark uses), each case in its own process,
one row per code tree (this one; with ``--old DIR`` the checkout in DIR beside it)::

    .venv/bin/python benchmarks/bench_clutter.py                      # 10 maps a family, plain run, deploy
    .venv/bin/python benchmarks/bench_clutter.py --stage plan         # deploy's plan alone (where it gives up)
    .venv/bin/python benchmarks/bench_clutter.py --planner auto --old ../old --workers 2

``--stage run`` (default) is the plain ``api.run(scenario, planner_name=...)`` (snap's
margins for the light level, the trimmed stage); a run is certified when a checker of the
rules as written and one of the rules the run kept (its margins, less the timing's
allowance where the trimmed stage used it) accept its final path, and a fallback when
deploy refused and the RRT planned. ``--stage plan`` runs deploy alone under the run's
planning rules (``api.flight_margins``, ``pipeline.planning_checker``) and prints where it
gave up. Times are the case's process CPU seconds (steady on a shared machine) with the
wall-clock beside; ``--timeout`` CPU seconds end a case.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = ("warehouse", "passages")
MAVS = (32, 60)
FIRST_SEED = 33_000
#: Done-when target (issue 24).
TARGET = ">= 95 % certified, each <= 120 s"


def run_case(stage: str, planner: str, family: str, seed: int, timeout_s: float) -> dict:
    """One case in this process; a row of figures."""
    from bench_planner_choice import limit_cpu

    from swarmpath import api, metrics
    from swarmpath.errors import SwarmpathError
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.pipeline import planning_checker
    from swarmpath.scenario.generate import random_scenario
    from swarmpath.scenario.io import scenario_from_mapping, with_safety

    row = {"family": family, "seed": seed}
    try:
        mapping = random_scenario(np.random.default_rng(seed), family=family, mavs=MAVS, name=f"{family}-{seed}")
        scenario = scenario_from_mapping(mapping, label=f"{family}-{seed}.yaml")
    except (ValueError, SwarmpathError) as exc:
        return {**row, "outcome": "no map", "message": str(exc)}
    row["n"] = scenario.n
    if stage == "run":
        from swarmpath.optimisation.fast import warm_up

        warm_up()  # the kernels' loading is no part of the run

    limit_cpu(timeout_s)
    c0, t0 = time.process_time(), time.perf_counter()
    try:
        if stage == "plan":
            from swarmpath.planning.deploy import deploy

            solved, _ = api.flight_margins(scenario)
            checker = planning_checker(solved)
            result = deploy(solved, checker, rng=np.random.default_rng(seed))
            cpu, wall = time.process_time() - c0, time.perf_counter() - t0
            ok = checker.is_valid_path(result.W)
            return {**row, "outcome": "certified" if ok else "INFEASIBLE", "cpu_s": cpu, "wall_s": wall,
                    "message": result.message, "at_ideal": bool(metrics.is_ideal_end(solved, result.W[-1]))}
        result = api.run(scenario, seed=seed, planner_name=planner)
    except Exception as exc:  # noqa: BLE001 - every failure is a row
        kind = "timeout" if isinstance(exc, TimeoutError) or isinstance(exc.__context__, TimeoutError) else \
            "error" if isinstance(exc, SwarmpathError) else "traceback"
        return {**row, "outcome": kind, "message": f"{type(exc).__name__}: {exc}"[:300],
                "cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - t0}
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    W = result.final.W
    flight = result.options.get("flight", {})
    rules = with_safety(result.scenario, flight["timing_margins"]) if flight.get("allowance") else result.scenario
    certified = FeasibilityChecker(scenario).is_valid_path(W) and planning_checker(rules).is_valid_path(W)
    info = result.stages[0].info
    message = info.get("message", "")
    ideal = result.lower_bound_ideal_end
    return {**row, "outcome": "certified" if certified else "INFEASIBLE", "cpu_s": cpu, "wall_s": wall,
            "fallback": "deploy refused" in message, "message": message[:300],
            "at_ideal": bool(metrics.is_ideal_end(scenario, W[-1])),
            "ratio": result.final.length / ideal if ideal else None}


def _spawn(tree: Path, args: tuple, timeout_s: float) -> dict:
    """``run_case(*args)`` in a fresh process whose ``swarmpath`` is the one in ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    code = (f"import sys, json; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_clutter as b; "
            f"print(json.dumps(b.run_case(*{args!r})))")
    head = {"family": args[2], "seed": args[3]}
    try:
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             timeout=max(600.0, 10 * timeout_s) if timeout_s else None)
    except subprocess.TimeoutExpired:
        return {**head, "outcome": "timeout", "message": "wall clock"}
    try:
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        tail = (out.stderr.strip().splitlines() or ["no output"])[-1]
        return {**head, "outcome": "traceback", "message": tail[:300]}


def print_table(results: dict[str, list[dict]], stage: str, planner: str) -> None:
    print(f"\n### {stage} ({planner}): {MAVS[0]}-{MAVS[1]} MAVs, {', '.join(FAMILIES)} (seeds from {FIRST_SEED})\n")
    print(f"Target: {TARGET}.\n")
    head = ["code", "family", "maps", "MAVs", "certified", "<= 120 s", "CPU s: median", "max", "wall s: median",
            "max", "at ideal", "RRT fallbacks", "length / ideal-end bound: median"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for label, rows in results.items():
        for family in (*FAMILIES, "all"):
            ran = [r for r in rows if r.get("outcome") != "no map" and family in (r["family"], "all")]
            done = [r for r in ran if r["outcome"] == "certified"]
            cpu = np.array([r.get("cpu_s", np.nan) for r in ran], dtype=float)
            wall = np.array([r.get("wall_s", np.nan) for r in ran], dtype=float)
            ratios = [r["ratio"] for r in done if r.get("ratio")]
            fast = sum(r.get("cpu_s", np.inf) <= 120 for r in done)
            ns = [r["n"] for r in ran if "n" in r]
            f = (lambda a, g: f"{g(a):.1f}" if np.isfinite(a).any() else "-")
            print("| " + " | ".join(str(c) for c in [
                label, family, len(ran), f"{min(ns, default=0)}-{max(ns, default=0)}", f"{len(done)}/{len(ran)}",
                f"{fast}/{len(ran)}", f(cpu, np.nanmedian), f(cpu, np.nanmax), f(wall, np.nanmedian),
                f(wall, np.nanmax), sum(r.get("at_ideal", False) for r in done),
                sum(r.get("fallback", False) for r in done),
                f"{np.median(ratios):.3f}" if ratios else "-"]) + " |")
    for label, rows in results.items():
        for r in rows:
            print(f"- {label} {r['family']}-{r['seed']} (n {r.get('n', '?')}): {r['outcome']}, "
                  f"{r.get('cpu_s', float('nan')):.1f} CPU s: {r.get('message', '')}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stage", choices=("run", "plan"), default="run")
    ap.add_argument("--planner", choices=("deploy", "auto"), default="deploy", help="run's planner_name")
    ap.add_argument("--cases", type=int, default=10, help="maps per family")
    ap.add_argument("--first", type=int, default=FIRST_SEED, help="first seed")
    ap.add_argument("--family", choices=FAMILIES, nargs="+", default=list(FAMILIES))
    ap.add_argument("--old", type=Path, help="an older checkout to run beside this one (its root folder)")
    ap.add_argument("--old-cases", type=int, help="the old checkout only on this many maps per family")
    ap.add_argument("--workers", type=int, default=1, help="cases at once (each its own process)")
    ap.add_argument("--timeout", type=float, default=300.0, help="CPU seconds per case (0: none)")
    ap.add_argument("--json", type=Path, help="write every row here")
    ap.add_argument("--from-json", type=Path, nargs="+", help="print the tables of rows written before")
    args = ap.parse_args(argv)
    if args.from_json:
        rows = [r for f in args.from_json for r in json.loads(f.read_text())]
        labels = dict.fromkeys(r["code"] for r in rows)
        print_table({label: [r for r in rows if r["code"] == label] for label in labels}, args.stage, args.planner)
        return 0
    trees = {"new": ROOT} | ({f"old ({args.old.name})": args.old.resolve()} if args.old else {})
    jobs = [(label, tree, (args.stage, args.planner, family, args.first + k, args.timeout))
            for k in range(args.cases) for family in args.family for label, tree in trees.items()
            if label == "new" or args.old_cases is None or k < args.old_cases]
    print(f"{len(jobs)} cases, {args.workers} at once; {platform.node()}, load {os.getloadavg()[0]:.2f}",
          file=sys.stderr)
    results: dict[str, list[dict]] = {label: [] for label in trees}
    with ThreadPoolExecutor(args.workers) as pool:
        futures = {pool.submit(_spawn, tree, a, args.timeout): label for label, tree, a in jobs}
        for fut in as_completed(futures):
            label = futures[fut]
            r = {**fut.result(), "code": label}
            results[label].append(r)
            print(f"{label} {r['family']}-{r['seed']} n {r.get('n', '?')}: {r['outcome']} "
                  f"{r.get('cpu_s', float('nan')):.1f} CPU s, {r.get('wall_s', float('nan')):.1f} s; "
                  f"{r.get('message', '')[:160]}", file=sys.stderr, flush=True)
    for rows in results.values():
        rows.sort(key=lambda r: (r["seed"], r["family"]))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([r for rows in results.values() for r in rows], indent=1))
    print_table(results, args.stage, args.planner)
    print(f"\nload after: {os.getloadavg()}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
