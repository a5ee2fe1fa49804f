"""Mission duration per timing profile on every bundled scenario, and the stage's run time.

Each scenario is planned, shortcut and minimised (seeds 0..S-1); the final path is timed
with every profile. Durations are reported as ratios to ``stop`` (time-optimal
rest-to-rest); the run time of the timing stage itself is the median per profile.

    .venv/bin/python benchmarks/bench_timing.py [--seeds 3]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath import api
from swarmpath.scenario.io import load_scenario
from swarmpath.timing.parametrise import PROFILES, parametrise

SCENARIOS = Path(__file__).resolve().parents[1] / "swarmpath" / "scenarios"
NAMES = ["corridor", "forest", "rooms", "forest-10", "plaza-20", "fields-50"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--scenarios", nargs="*", default=NAMES)
    args = parser.parse_args()
    print("| scenario | MAVs | configs | " + " | ".join(f"{p} s" for p in PROFILES)
          + " | constant/stop | smooth/stop | blend/stop | blend corners cut/through/stop | timing ms (blend) |")
    print("|---|---:|---:|" + "---:|" * len(PROFILES) + "---:|---:|---:|---:|---:|")
    blend_ratios = []
    for name in args.scenarios:
        scenario = load_scenario(SCENARIOS / f"{name}.yaml")
        checker = FeasibilityChecker(scenario)
        rows = []
        for seed in range(args.seeds):
            W = api.run(scenario, seed=seed, margins="none").final.W  # the bare rules' path
            res = {p: parametrise(W, checker, profile=p) for p in PROFILES}
            rows.append((W.shape[0], res))
        med = {p: float(np.median([r[p].duration for _, r in rows])) for p in PROFILES}
        ratio = {p: float(np.median([r[p].duration / r["stop"].duration for _, r in rows])) for p in PROFILES}
        blend_ratios += [r["blend"].duration / r["stop"].duration for _, r in rows]
        through = sum(r["blend"].n_through for _, r in rows)
        stopped = sum(r["blend"].n_stops for _, r in rows)
        corners = sum(max(c - 2, 0) for c, _ in rows)
        cut = corners - through - stopped
        ms = 1000 * float(np.median([r["blend"].time_s for _, r in rows]))
        configs = int(np.median([c for c, _ in rows]))
        print(f"| {name} | {scenario.n} | {configs} | " + " | ".join(f"{med[p]:.1f}" for p in PROFILES)
              + f" | {ratio['constant']:.3f} | {ratio['smooth']:.3f} | {ratio['blend']:.3f} | {cut}/{through}/{stopped} | {ms:.1f} |")
    print(f"\nmedian blend / stop over all runs: {np.median(blend_ratios):.3f} "
          f"(blend {100 * (1 - np.median(blend_ratios)):.1f} % shorter)")


if __name__ == "__main__":
    main()
