"""Simulated seconds per wall second with RotorPy's dynamics, and Monte Carlo runs per minute.

Teams of 3, 10 and 50 crazyflies fly a rigid formation around a lawnmower loop in an open
field (smooth profile, the scenario's 2 m/s and 1 m/s^2), at 100 Hz, with each engine:

- ``per-mav``: RotorPy's Multirotor.step + SE3Control.update per MAV (1 or 2 processes);
- ``batched``: RotorPy's BatchedMultirotor + BatchedSE3Control on torch (CPU threads).

Then Monte Carlo: R disturbance draws of the 3-MAV mission, each flown, judged by the
feasibility checker and summarised (``fly_batch``). Everything runs in this process, one
case after the other, on whatever else the machine is doing (the load average is printed).

    .venv/bin/python benchmarks/bench_simulation.py [--mission 60] [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time

import numpy as np

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.simulation import Disturbance, fly_batch, simulate_teams
from swarmpath.simulation.rotorpy_adapter import has_batched
from swarmpath.timing.parametrise import parametrise

TEAMS = (3, 10, 50)
#: Per-MAV rows for big teams fly a shorter excerpt (the rate per step is constant).
PER_MAV_EXCERPT_S = {3: None, 10: 20.0, 50: 6.0}


def field(n: int):
    """An open field with n MAVs on a grid 1.5 m apart, and a loop lasting about ``mission`` s."""
    cols = int(np.ceil(np.sqrt(n)))
    start = [[2 + 1.5 * (i % cols), 2 + 1.5 * (i // cols)] for i in range(n)]
    scenario = scenario_from_mapping({
        "name": f"field-{n}", "world": {"bounds": [0, 0, 120, 120], "goal_areas": [[[100, 100], [110, 100], [110, 110], [100, 110]]]},
        "team": {"start": start}, "constraints": {"min_separation": 0.5, "max_range": 2.5}}, label=f"field-{n}")
    return scenario


def loop(scenario, mission_s: float) -> np.ndarray:
    """Waypoints: the formation moved 10 m right, up, left, down... until the timing lasts mission_s."""
    start = scenario.team.start
    moves = np.array([[10, 0], [0, 10], [-10, 0], [0, -10]], float)
    W = [start]
    checker = FeasibilityChecker(scenario)
    while True:
        nxt = W[-1] + moves[(len(W) - 1) % 4]
        trial = np.array(W + [nxt])
        duration = parametrise(trial, checker).duration
        if duration > mission_s:
            # shorten the last move so the total is mission_s (quintic: T grows with the length)
            lo, hi = 0.0, 1.0
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                trial[-1] = W[-1] + mid * moves[(len(W) - 1) % 4]
                if parametrise(trial, checker).duration > mission_s:
                    hi = mid
                else:
                    lo = mid
            return trial
        W.append(nxt)


def rate(scenario, W, *, engine: str, workers: int = 1, threads: int | None = None, runs: int = 1):
    checker = FeasibilityChecker(scenario)
    path = parametrise(W, checker).path
    draws = [Disturbance(wind=(3.0, 1.0), gust=(0.5, 0.5), gust_frequency=0.3)] * runs
    cpu0, started = cpu_seconds(), time.perf_counter()
    simulate_teams(scenario, path, draws, rngs=[np.random.default_rng(s) for s in range(runs)], engine=engine,
                   workers=workers, threads=threads, t_extra=0.0)
    return path.duration, time.perf_counter() - started, cpu_seconds() - cpu0


def cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children, s.

    Beside the wall time: on a machine shared with other jobs the wall time grows with
    their load, the CPU time much less so.
    """
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", type=float, default=60.0, help="mission length, s")
    parser.add_argument("--quick", action="store_true", help="10 s missions and small Monte Carlo batches")
    args = parser.parse_args()
    mission = 10.0 if args.quick else args.mission
    batched = has_batched()
    if batched:
        import torch

        torch_info = f"torch {torch.__version__}, {torch.get_num_threads()} threads by default"
    else:
        torch_info = "torch not installed: batched rows skipped"
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} at the start; {torch_info}\n")
    print(f"## Simulated seconds per wall second (crazyflie, 100 Hz, {mission:g} s mission)\n")
    print("| MAVs | engine | processes / torch threads | simulated s | wall s | CPU s | sim s per wall s "
          f"| wall s for a {mission:g} s mission |")
    print("|---:|---|---|---:|---:|---:|---:|---:|")
    warm = field(3)  # imports and first-call costs out of the way
    rate(warm, loop(warm, 2.0), engine="per-mav")
    rate(warm, loop(warm, 2.0), engine="per-mav", workers=2)
    if batched:
        rate(warm, loop(warm, 2.0), engine="batched", threads=1)
    cases = []
    for n in TEAMS:
        cases += [(n, "per-mav", 1, None), (n, "per-mav", 2, None)]
        if batched:
            cases += [(n, "batched", 1, 1)] + ([(n, "batched", 1, 2)] if n == TEAMS[-1] else [])
    for n, engine, workers, threads in cases:
        scenario = field(n)
        excerpt = PER_MAV_EXCERPT_S[n] if engine == "per-mav" else None
        W = loop(scenario, min(mission, excerpt) if excerpt else mission)
        sim, wall, cpu = rate(scenario, W, engine=engine, workers=workers, threads=threads)
        how = f"{workers} process{'es' if workers > 1 else ''}" if engine == "per-mav" else f"{threads} thread{'s' if threads > 1 else ''}"
        note = f" (from a {sim:.0f} s excerpt)" if excerpt and excerpt < mission else ""
        print(f"| {n} | {engine} | {how} | {sim:.1f} | {wall:.1f} | {cpu:.1f} | {sim / wall:.2f} "
              f"| {mission * wall / sim:.1f}{note} |", flush=True)

    print(f"\n## Monte Carlo: 3 crazyflies, {mission:g} s mission, flown + judged + summarised (fly_batch)\n")
    print("| engine | draws in one call | processes / torch threads | wall s | CPU s | runs per minute |")
    print("|---|---:|---|---:|---:|---:|")
    scenario = field(3)
    W = loop(scenario, mission)
    rng = np.random.default_rng(0)
    mc = [("per-mav", 4, 2, None)]
    if batched:
        mc += [("batched", 10, 1, 1)] + ([] if args.quick else [("batched", 50, 1, 1), ("batched", 100, 1, 1)])
    for engine, runs, workers, threads in mc:
        draws = [Disturbance.draw(rng, 0.5) for _ in range(runs)]
        cpu0, started = cpu_seconds(), time.perf_counter()
        out = fly_batch(scenario, W, disturbances=draws, seeds=list(range(runs)), engine=engine, workers=workers,
                        threads=threads, t_extra=0.0)
        wall, cpu = time.perf_counter() - started, cpu_seconds() - cpu0
        assert len(out) == runs
        how = f"{workers} processes" if engine == "per-mav" else f"{threads} thread{'s' if threads > 1 else ''}"
        print(f"| {engine} | {runs} | {how} | {wall:.1f} | {cpu:.1f} | {runs / wall * 60:.1f} |", flush=True)
    print(f"\nload average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end")


if __name__ == "__main__":
    main()
