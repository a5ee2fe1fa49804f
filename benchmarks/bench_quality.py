"""Plan quality per map and planner: both length ratios, coverage, time (issue 13).

Run from the project root::

    .venv/bin/python benchmarks/bench_quality.py                      # 10 seeds, rrt and deploy
    .venv/bin/python benchmarks/bench_quality.py --seeds 3 --scenarios corridor forest --planners deploy
    .venv/bin/python benchmarks/bench_quality.py --scenarios fields-100 --planners deploy --seeds 1

Each seed is one whole ``swarmpath run`` pipeline (plan, shortcut, minimise; ``--routes``
candidates, default 1 so that each row is one planner's). Prints a Markdown table per map
and planner: median and largest ``length / lower_bound_ideal_end`` (the bound of every plan
that ends with the ideal coverage value, docs/formats.md), median ``length / lower_bound`` (the
plan's own end), coverage value over its ideal (median, least), seeds whose end is ideal,
and the median wall-clock and CPU time of the whole run, s (on a shared machine the CPU
time is the steadier figure). The issue's targets are printed beside:
median ideal-end ratio <= 1.05 (corridor, forest, rooms) or <= 1.10 (forest-10, plaza-20),
none above 1.15; coverage >= 95 % of ideal for 100 MAVs on the fields map, ideal on
fields-50 and plaza-20. ``fields-100`` is the fields-50 map with a 10 x 10 start grid 1.2 m
apart and an 18 x 18 m goal, built here. Every final path is certified afresh by a checker
of the rules as written.
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from swarmpath import __version__, metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath import api
from swarmpath.pipeline import SmoothingConfig
from swarmpath.scenario.io import load_scenario, scenario_from_mapping

SCENARIOS = Path(__file__).resolve().parents[1] / "swarmpath" / "scenarios"
DEFAULT = ("corridor", "forest", "rooms", "forest-10", "plaza-20")
#: median length / lower_bound_ideal_end targets (issue 13); no run above MAX_RATIO
TARGET_MEDIAN = {"corridor": 1.05, "forest": 1.05, "rooms": 1.05, "forest-10": 1.10, "plaza-20": 1.10}
MAX_RATIO = 1.15
#: least coverage value over ideal (issue 13)
TARGET_COVERAGE = {"fields-100": 0.95, "fields-50": 1.0, "plaza-20": 1.0}


def fields_100():
    """The fields-50 map with 100 MAVs (10 x 10 grid, 1.2 m apart) and an 18 x 18 m goal."""
    d = copy.deepcopy(yaml.safe_load((SCENARIOS / "fields-50.yaml").read_text()))
    d["name"] = "fields-100"
    d["team"]["start"] = [[1.5 + 1.2 * i, 1.5 + 1.2 * j] for j in range(10) for i in range(10)]
    d["world"]["goal_areas"] = [[[61, 61], [79, 61], [79, 79], [61, 79]]]
    return scenario_from_mapping(d, label="fields-100 (bench_quality)")


def scenario(name: str):
    return fields_100() if name == "fields-100" else load_scenario(SCENARIOS / f"{name}.yaml")


def bench(name: str, planner: str, seeds: range, routes: int) -> dict:
    """One pipeline run per seed; medians, extremes and counts."""
    scn = scenario(name)
    judge = FeasibilityChecker(scn)
    w, h = scn.camera.footprint
    ideal_value = scn.n * w * h
    rows, failed, infeasible, fallbacks = [], 0, 0, 0
    for seed in seeds:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            result = api.run(scn, seed=seed, planner_name=planner, routes=routes, smoothing=SmoothingConfig(),
                                 margins="none")  # the bare rules, as the earlier tables
        except SwarmpathError as exc:
            print(f"  {name} {planner} seed {seed}: {exc}", file=sys.stderr)
            failed += 1
            continue
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        W = result.final.W
        infeasible += not judge.is_valid_path(W)
        fallbacks += result.stages[0].info.get("message", "").startswith("deploy refused")
        ideal = result.lower_bound_ideal_end
        length = result.final.length
        rows.append((length / ideal if ideal else np.nan, length / result.lower_bound,
                     metrics.coverage_value(scn, W[-1]) / ideal_value, wall, cpu))
    a = np.array(rows, dtype=float).reshape(-1, 5)
    finite = a[np.isfinite(a[:, 0]), 0]
    return {
        "name": name, "planner": planner, "n": scn.n, "runs": len(rows), "failed": failed,
        "infeasible": infeasible, "fallbacks": fallbacks,
        "ideal_median": float(np.median(finite)) if finite.size else np.nan,
        "ideal_max": float(finite.max()) if finite.size else np.nan,
        "own_median": float(np.median(a[:, 1])) if len(a) else np.nan,
        "coverage_median": float(np.median(a[:, 2])) if len(a) else np.nan,
        "coverage_min": float(a[:, 2].min()) if len(a) else np.nan,
        "ideal_ends": int(finite.size),
        "time_median": float(np.median(a[:, 3])) if len(a) else np.nan,
        "cpu_median": float(np.median(a[:, 4])) if len(a) else np.nan,
    }


def verdict(r: dict) -> str:
    notes = []
    if r["name"] in TARGET_MEDIAN:
        ok = r["ideal_median"] <= TARGET_MEDIAN[r["name"]] and r["ideal_max"] <= MAX_RATIO and r["ideal_ends"] == r["runs"]
        notes.append(f"{'ok' if ok else 'MISSED'} (median <= {TARGET_MEDIAN[r['name']]:.2f}, max <= {MAX_RATIO})")
    if r["name"] in TARGET_COVERAGE:
        t = TARGET_COVERAGE[r["name"]]
        ok = r["coverage_min"] >= t - 1e-9
        notes.append(f"{'ok' if ok else 'MISSED'} (coverage >= {t:.0%})")
    return "; ".join(notes) or "-"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--scenarios", nargs="+", default=list(DEFAULT))
    ap.add_argument("--planners", default="rrt,deploy")
    ap.add_argument("--routes", type=int, default=1, help="candidate routes per run (1: the planner's own)")
    args = ap.parse_args(argv)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(f"swarmpath {__version__}, {platform.python_version()}, {os.cpu_count()} cores, seeds "
          f"{seeds.start}-{seeds.stop - 1}, routes {args.routes}\n")
    header = ["map", "planner", "n", "runs", "length / ideal-end bound: median", "max", "length / own bound: median",
              "coverage / ideal: median", "least", "ideal ends", "run time s: median", "cpu s: median", "fallbacks",
              "target"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for name in args.scenarios:
        for planner in args.planners.split(","):
            r = bench(name, planner, seeds, args.routes)
            print(f"| {name} | {planner} | {r['n']} | {r['runs']}" + (f" ({r['failed']} failed)" if r["failed"] else "")
                  + (f" ({r['infeasible']} INFEASIBLE)" if r["infeasible"] else "")
                  + f" | {r['ideal_median']:.3f} | {r['ideal_max']:.3f} | {r['own_median']:.3f}"
                  f" | {r['coverage_median']:.3f} | {r['coverage_min']:.3f} | {r['ideal_ends']}/{r['runs']}"
                  f" | {r['time_median']:.2f} | {r['cpu_median']:.2f} | {r['fallbacks']} | {verdict(r)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
