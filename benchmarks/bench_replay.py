"""Size and write time of the replays of one timed plan: the MCAP file and the HTML page.

The plan is timed along its own pieces (as ``export`` and ``view`` do); the replay frames
(positions, the checker's edges, distances) are built once and then written both ways.
For a 50-MAV plan, make it once with ``swarmpath run fields-50 --out out/fields-50``.

    .venv/bin/python benchmarks/bench_replay.py [SCENARIO PLAN] [--dt 0.05] [--repeats 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from swarmpath.scenario.io import resolve_scenario
from swarmpath.timing.schedule import plan_trajectory
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.replay.frames import make_replay
from swarmpath.replay.html import write_page
from swarmpath.replay.mcap import write_mcap
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def best_of(repeats: int, fn) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        started = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - started)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="corridor")
    ap.add_argument("plan", nargs="?", default=str(ROOT / "swarmpath" / "examples" / "corridor-plan.json"))
    ap.add_argument("--dt", type=float, default=0.05)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    scenario = load_scenario(resolve_scenario(args.scenario))
    plan = load_plan(args.plan, scenario)
    path, profile = plan_trajectory(plan, FeasibilityChecker(scenario))
    build, replay = best_of(args.repeats, lambda: make_replay(scenario, path, dt=args.dt))
    frames = len(replay.plan.t)
    with tempfile.TemporaryDirectory() as d:
        mcap_s, mcap_file = best_of(args.repeats, lambda: write_mcap(replay, Path(d) / "plan.mcap"))
        html_s, html_file = best_of(args.repeats, lambda: write_page(replay, Path(d) / "page.html"))
        sizes = mcap_file.stat().st_size, html_file.stat().st_size
    print(f"{scenario.name}: {scenario.n} MAVs, {profile} profile, {path.duration:.1f} s, {frames} frames "
          f"{args.dt:g} s apart, {int(replay.plan.edges.sum() / frames)} edges per frame on average")
    print(f"{'step':22s} {'time s':>8s} {'size MB':>8s} {'ms/frame':>9s}")
    print(f"{'frames (checker)':22s} {build:8.2f} {'':>8s} {1e3 * build / frames:9.2f}")
    print(f"{'MCAP (foxglove-sdk)':22s} {mcap_s:8.2f} {sizes[0] / 1e6:8.2f} {1e3 * mcap_s / frames:9.2f}")
    print(f"{'HTML page':22s} {html_s:8.2f} {sizes[1] / 1e6:8.2f} {1e3 * html_s / frames:9.2f}")


if __name__ == "__main__":
    main()
