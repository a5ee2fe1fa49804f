"""Benchmark of the seed planner (swarmpath.planning): time, tree size, coverage.

Run from the project root::

    .venv/bin/python benchmarks/bench_planner.py            # 5 seeds per scenario
    .venv/bin/python benchmarks/bench_planner.py --seeds 10 --scenarios forest fields-50

Prints a Markdown table of medians over the seeds for each bundled scenario: planning
time (s), tree nodes, iterations, segments checked, seeds whose path ends with a
footprint on a goal area, and the final coverage_value over its ideal (n disjoint
footprints inside the goal areas). The time targets of issue 3 (2-core machine): under
2 s for the 3-MAV scenarios, under 30 s for fields-50. Every path is verified again by
a fresh FeasibilityChecker; a seed whose path failed would be counted as infeasible.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

import numpy as np

from swarmpath import __version__
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.planning import PlannerConfig, plan
from swarmpath.scenario.io import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "swarmpath" / "scenarios"
DEFAULT = ("corridor", "forest", "rooms", "forest-10", "plaza-20", "fields-50")
#: median planning time targets, s (issue 3)
TARGET_S = {3: 2.0, 50: 30.0}


def bench(name: str, seeds: range) -> dict:
    """Plan ``name`` once per seed; medians and counts."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    config = PlannerConfig.from_scenario(scenario)
    rows = []
    infeasible = 0
    for seed in seeds:
        checker = FeasibilityChecker(scenario)
        try:
            r = plan(scenario, checker, rng=np.random.default_rng(seed), config=config)
        except SwarmpathError as exc:
            print(f"  {name} seed {seed}: {exc}", file=sys.stderr)
            continue
        if not FeasibilityChecker(scenario).is_valid_path(r.W):
            infeasible += 1
        rows.append((r.time_s, r.nodes, r.iterations, r.checks, len(r.W), r.coverage_ratio if r.reached_goal else 0.0, r.reached_goal))
    a = np.array(rows, dtype=float).reshape(-1, 7)
    n = scenario.n
    med = np.median(a, axis=0) if len(a) else np.full(7, np.nan)
    target = TARGET_S.get(n)
    return {
        "name": name,
        "n": n,
        "seeds": len(seeds),
        "time": med[0],
        "time_max": a[:, 0].max() if len(a) else np.nan,
        "nodes": med[1],
        "iterations": med[2],
        "checks": med[3],
        "r": med[4],
        "coverage": med[5],
        "reached": int(a[:, 6].sum()) if len(a) else 0,
        "infeasible": infeasible,
        "target": "" if target is None else ("yes" if med[0] < target else "NO") + f" (< {target:g} s)",
    }


def table(results: list[dict]) -> str:
    head = (
        "| scenario | MAVs | time s (median) | time s (max) | tree nodes | iterations | segments checked"
        " | path configs | reached goal | coverage / ideal (median) | time target |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in results:
        reached = f"{r['reached']}/{r['seeds']}" + (f", {r['infeasible']} INFEASIBLE" if r["infeasible"] else "")
        lines.append(
            f"| {r['name']} | {r['n']} | {r['time']:.2f} | {r['time_max']:.2f} | {r['nodes']:.0f} | {r['iterations']:.0f}"
            f" | {r['checks']:.0f} | {r['r']:.0f} | {reached} | {r['coverage']:.3f} | {r['target']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds per scenario (0 .. N-1), default 5")
    parser.add_argument("--scenarios", nargs="+", default=list(DEFAULT), help="bundled scenario names")
    args = parser.parse_args(argv)
    results = [bench(name, range(args.seeds)) for name in args.scenarios]
    print(f"swarmpath {__version__} planner benchmark - Python {platform.python_version()}, numpy {np.__version__}, "
          f"{os.cpu_count()} CPUs, {platform.machine()}; default PlannerConfig; medians over seeds 0..{args.seeds - 1}\n")
    print(table(results))
    return 0 if all(r["infeasible"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
