"""Exact segment checks per second against a sampled check at the thesis's resolution.

Both run in this one process, interleaved, on the same segments: the exact
`FeasibilityChecker.is_valid_motions` and the prototype's way, every segment sampled at
20 configurations each checked by `is_valid_samples`; with line of sight forced on for
some maps (exact event analysis against the same sampled check). Segments are the team's start
formation moved by planner-sized steps (0.5 m, with jitter) around the bundled maps.

    .venv/bin/python benchmarks/bench_checker.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.scenario.io import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "swarmpath" / "scenarios"
# (scenario, MAVs, segments, line of sight forced on)
CASES = [("forest", 3, 4000, False), ("forest", 3, 4000, True), ("rooms", 3, 4000, True),
         ("forest-10", 10, 1000, False), ("forest-10", 10, 1000, True), ("fields-50", 50, 200, False)]
SAMPLES = 20  # per segment, as the thesis's prototype


def segments(scenario, count, rng):
    """Formation moves of 0.5 m in random directions from random places in the map."""
    start = scenario.team.start
    xmin, ymin, xmax, ymax = scenario.world.bounds
    span = start.max(axis=0) - start.min(axis=0)
    shift = rng.uniform([xmin, ymin], np.array([xmax, ymax]) - span, (count, 1, 2)) - start.min(axis=0)
    Q0 = start[None] + shift
    heading = rng.uniform(0, 2 * np.pi, (count, 1))
    step = 0.5 * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    Q1 = Q0 + step + rng.normal(0, 0.1, Q0.shape)
    return Q0, Q1


def sampled_valid(checker, Q0, Q1):
    s = np.linspace(0.0, 1.0, SAMPLES)
    P = Q0[:, None] + s[None, :, None, None] * (Q1 - Q0)[:, None]
    ok = checker.is_valid_configs(P.reshape(-1, *Q0.shape[1:])).reshape(len(Q0), SAMPLES)
    return ok.all(axis=1)


def rate(fn, count, repeats):
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return count / best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print("| MAVs | scenario | segments | feasible | exact seg/s | exact single-call seg/s "
          "| sampled (20) seg/s | exact / sampled | sampled misses |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, n, count, sight in CASES:
        scenario = load_scenario(SCENARIOS / f"{name}.yaml")
        if sight:
            scenario = dataclasses.replace(scenario, constraints=dataclasses.replace(scenario.constraints, line_of_sight=True))
            name += " + line of sight"
        checker = FeasibilityChecker(scenario)
        Q0, Q1 = segments(scenario, count, rng)
        exact = checker.is_valid_motions(Q0, Q1)
        sampled = sampled_valid(checker, Q0, Q1)
        single = min(count, 300)
        exact_rate = sampled_rate = single_rate = 0.0
        for _ in range(args.repeats):  # interleaved: both see the same machine load
            exact_rate = max(exact_rate, rate(lambda: checker.is_valid_motions(Q0, Q1), count, 1))
            sampled_rate = max(sampled_rate, rate(lambda: sampled_valid(checker, Q0, Q1), count, 1))
            single_rate = max(single_rate, rate(lambda: [checker.is_valid_motion(Q0[k], Q1[k]) for k in range(single)], single, 1))
        misses = int(np.sum(sampled & ~exact))
        print(f"| {n} | {name} | {count} | {exact.mean():.0%} | {exact_rate:,.0f} | {single_rate:,.0f} "
              f"| {sampled_rate:,.0f} | {exact_rate / sampled_rate:.1f}x | {misses} |")
    print("\n'sampled misses': segments the 20-sample check calls feasible that the exact check"
          " proves infeasible.")


if __name__ == "__main__":
    main()
