"""How each stage grows with the team: 3 to 500 MAVs on fields-like maps, one command.

Run from the project root::

    .venv/bin/python benchmarks/bench_scaling.py [--sizes 3,10,20,50,100,200] [--seed 1]
        [--planner rrt|deploy] [--figure FILE] [--json FILE] [--against DIR]

Every size flies the fields-50 map (80 x 80 m, twelve obstacles, the goal in the far
corner): a start grid 1.2 m apart from (1.5, 1.5) and a square goal area of about
3.24 m^2 per MAV centred at (70, 70) (the 18 x 18 m of fields-100); 50, 100 and 200
MAVs use the scenario files (``swarmpath/scenarios/fields-50.yaml``,
``benchmarks/scenarios/fields-100.yaml``, ``fields-200.yaml``, ``fields-500.yaml``; the
200-MAV goal is 25 x 22 m, the 500-MAV goal 42 x 19.5 m, clear of the obstacles; 500 is
not among the default sizes). Each size runs in its own process, as
``swarmpath run SCENARIO --seed S --profile blend --planner P --routes 1`` does: plan, shortcut, minimise
(every stage certified by the checker), then the blend timing. Printed as a Markdown
table: per-stage time (s), the whole run (wall-clock and CPU), peak memory (the process's maximum resident
set), configurations, length / lower bound, coverage; then the growth exponent of
each stage, the slope of log time against log n fitted over n >= 10 (least squares).
The log-log figure is saved where ``--figure`` says.

``--against DIR`` runs every size a second time, just after the first, with the package
found in DIR (a checkout of another commit: the child process gets ``PYTHONPATH=DIR``),
and prints that table and the ratios (this code / DIR's) beside: old and new code
measured side by side, under the same load, on the same inputs.

Times are wall-clock on a shared machine; each size's stages run one after the other
in one process, so their ratios are side by side.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FILES = {50: ROOT / "swarmpath" / "scenarios" / "fields-50.yaml",
         100: ROOT / "benchmarks" / "scenarios" / "fields-100.yaml",
         200: ROOT / "benchmarks" / "scenarios" / "fields-200.yaml",
         500: ROOT / "benchmarks" / "scenarios" / "fields-500.yaml"}
STAGES = ("plan", "shortcut", "minimise", "timing")
#: Sizes the exponents are fitted over (the smallest teams measure fixed costs).
FIT_FROM = 10


def fields_mapping(n: int) -> dict:
    """The fields-50 map with n MAVs on a grid 1.2 m apart and a goal of 3.24 m^2 per MAV."""
    import yaml

    base = yaml.safe_load(FILES[50].read_text())
    cols = math.ceil(math.sqrt(n))
    start = [[round(1.5 + 1.2 * (k % cols), 3), round(1.5 + 1.2 * (k // cols), 3)] for k in range(n)]
    half = round(0.9 * math.sqrt(n), 3)
    goal = [[70 - half, 70 - half], [70 + half, 70 - half], [70 + half, 70 + half], [70 - half, 70 + half]]
    return base | {"name": f"fields-{n}", "world": base["world"] | {"goal_areas": [goal]},
                   "team": base["team"] | {"start": start}}


def measure(n: int, seed: int, planner: str = "rrt") -> dict:
    """One size, in this process: the stages' times and the final path's figures."""
    from swarmpath import metrics
    from swarmpath import api
    from swarmpath.pipeline import planning_checker
    from swarmpath.plans import Plan
    from swarmpath.scenario.io import load_scenario, scenario_from_mapping
    from swarmpath.timing.schedule import RUN_COMPARED, schedule

    scenario = load_scenario(FILES[n]) if n in FILES else scenario_from_mapping(fields_mapping(n))
    checker = planning_checker(scenario)
    t0 = time.perf_counter()
    result = api.run(scenario, seed=seed, planner_name=planner, margins="none")  # the bare rules
    t1 = time.perf_counter()
    plan, timing, _ = schedule(Plan(scenario=scenario.name, waypoints=result.final.W, meta={}), checker, profile="blend",
                              compare=RUN_COMPARED)
    t2 = time.perf_counter()
    by_name = {s.name: s for s in result.stages}
    final = result.final.W
    return {
        "n": n,
        "planner": result.stages[0].info.get("planner", planner),  # deploy falls back to the RRT where it must
        "plan": by_name["raw"].time_s,
        "shortcut": by_name["shortcut"].time_s,
        # Everything after the shortcut up to the final path (minimise, and a free end
        # where the pipeline runs one).
        "minimise": sum(s.time_s for s in result.stages if s.name not in ("raw", "shortcut")),
        "timing": t2 - t1,
        "total": t2 - t0,
        "peak_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
        # CPU seconds of the whole process: on a shared machine, the figure others' load does not inflate.
        "cpu_s": resource.getrusage(resource.RUSAGE_SELF).ru_utime + resource.getrusage(resource.RUSAGE_SELF).ru_stime,
        "configurations": [s.configurations for s in result.stages],
        # Newton systems of the minimiser, all its calls (None where the code does not count them).
        "newton": by_name["minimised"].info.get("newton"),
        "ratio": float(metrics.length(final) / result.lower_bound),
        "coverage": float(metrics.coverage(scenario, final[-1])),
        "timing_fallback": plan.meta.get("timing", {}).get("fallback"),
        "mission_s": float(timing.duration),
    }


def one_size(n: int, args, path: str | None = None) -> dict:
    """One size in a child process, with the package in ``path`` if given (else this one)."""
    env = dict(os.environ, PYTHONPATH=str(Path(path).resolve())) if path else None
    done = subprocess.run([sys.executable, __file__, "--one", str(n), "--seed", str(args.seed), "--planner", args.planner],
                          capture_output=True, text=True, cwd=ROOT, env=env)
    if done.returncode:
        raise SystemExit(f"{n} MAVs{f' ({path})' if path else ''} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def ratios(rows: list[dict], other: list[dict]) -> str:
    keys = (*STAGES, "total", "cpu_s", "peak_gb")
    out = ["| MAVs | " + " | ".join(keys) + " | length / LB |", "|---:|" + "---:|" * (len(keys) + 1)]
    for r, o in zip(rows, other):
        cells = [f"{r[k] / o[k]:.2f}" if o[k] > 0 else "-" for k in keys]
        out.append(f"| {r['n']} | " + " | ".join(cells) + f" | {r['ratio']:.4f} / {o['ratio']:.4f} |")
    return "\n".join(out)


def exponents(rows: list[dict]) -> dict[str, float]:
    """Slope of log time against log n per stage, over the sizes from FIT_FROM."""
    use = [r for r in rows if r["n"] >= FIT_FROM]
    if len(use) < 2:
        return {}
    x = np.log([r["n"] for r in use])
    return {k: float(np.polyfit(x, np.log([max(r[k], 1e-6) for r in use]), 1)[0]) for k in (*STAGES, "total")}


def table(rows: list[dict], slopes: dict[str, float]) -> str:
    head = ("| MAVs | plan s | shortcut s | minimise s | timing s | total s | CPU s | peak GB | configurations "
            "(raw, shortcut, final) | Newton steps | length / LB | coverage |")
    out = [head, "|" + "---:|" * 7 + "---:|---|---:|---:|---:|"]
    for r in rows:
        newton = "-" if r.get("newton") is None else str(r["newton"])
        out.append(f"| {r['n']} | {r['plan']:.2f} | {r['shortcut']:.2f} | {r['minimise']:.2f} | {r['timing']:.2f} "
                   f"| {r['total']:.1f} | {r['cpu_s']:.1f} | {r['peak_gb']:.2f} | {', '.join(map(str, r['configurations']))} "
                   f"| {newton} | {r['ratio']:.4f} | {r['coverage']:.3f} |")
    if slopes:
        out.append("")
        out.append(f"Growth exponent (time ~ n^k, fitted over n >= {FIT_FROM}): "
                   + ", ".join(f"{k} {v:.2f}" for k, v in slopes.items()))
    return "\n".join(out)


def figure(rows: list[dict], slopes: dict[str, float], path: Path, planner: str = "rrt") -> Path:
    from swarmpath.plots.common import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    n = np.array([r["n"] for r in rows], dtype=float)
    for key, marker in zip((*STAGES, "total"), "os^vD"):
        t = np.array([max(r[key], 1e-3) for r in rows])
        label = f"{key} (n^{slopes[key]:.2f})" if key in slopes else key
        ax.loglog(n, t, marker=marker, lw=2.2 if key == "total" else 1.3, label=label)
    for target, text in ((60, "60 s (200 MAVs target)"), (600, "600 s (500 MAVs target)")):
        ax.axhline(target, color="0.6", ls=":", lw=1)
        ax.text(n[0], target * 1.08, text, fontsize=7, color="0.4")
    ax.set_xlabel("MAVs n")
    ax.set_ylabel("wall-clock time, s")
    ax.set_title(f"swarmpath run --profile blend --planner {planner}, fields maps")
    ax.set_xticks(n, [str(int(v)) for v in n])
    ax.xaxis.set_minor_formatter(plt.NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    return save(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="3,10,20,50,100,200", help="team sizes, comma-separated")
    parser.add_argument("--seed", type=int, default=1, help="seed of every run (as swarmpath run --seed)")
    parser.add_argument("--figure", help="log-log figure (PNG; default docs/figures/scaling.png, "
                                         "scaling-deploy.png with --planner deploy)")
    parser.add_argument("--planner", choices=("rrt", "deploy"), default="rrt", help="as swarmpath run --planner")
    parser.add_argument("--json", help="also write the rows as JSON here")
    parser.add_argument("--against", help="a directory holding another version of the package: each size runs with "
                                          "it too, just after, and the ratios are printed")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)  # a child process: one size, JSON out
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(measure(args.one, args.seed, args.planner)))
        return
    rows, other = [], []
    for n in (int(v) for v in args.sizes.split(",")):
        rows.append(one_size(n, args))
        print(f"{n} MAVs: {rows[-1]['total']:.1f} s", file=sys.stderr, flush=True)
        if args.against:
            other.append(one_size(n, args, path=args.against))
            print(f"{n} MAVs, {args.against}: {other[-1]['total']:.1f} s", file=sys.stderr, flush=True)
    slopes = exponents(rows)
    print(f"planner {args.planner} (used: {', '.join(sorted({r['planner'] for r in rows}))}), seed {args.seed}\n")
    print(table(rows, slopes))
    if args.against:
        print(f"\nThe same sizes with the package in {args.against}, each run just after the one above:\n")
        print(table(other, exponents(other)))
        print("\nRatios, this code / the other (time; length / LB):\n")
        print(ratios(rows, other))
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "against": other} if args.against else rows, indent=1))
    path = Path(args.figure or ROOT / "docs" / "figures" / ("scaling.png" if args.planner == "rrt" else f"scaling-{args.planner}.png"))
    print(f"figure: {figure(rows, slopes, path, args.planner)}")


if __name__ == "__main__":
    main()
