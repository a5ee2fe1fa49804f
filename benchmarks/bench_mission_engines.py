"""Missions in each engine, side by side: the same missions flown by RotorPy's per-MAV and
batched steppers and by the compiled one.

For each map of ``--maps`` (default corridor, 3 MAVs, and forest-10, 10 MAVs), ``--missions``
missions at ``--level`` with random events (swarmpath.missions.campaign.bundled_specs, as
bench_mission.py draws them) are flown together, one batch per map, in each engine of
``--engines``. Every re-plan takes ``--latency`` s of mission time (default 0.2), so the
missions take the same decisions in every engine and the engines do the same work. Prints
per engine and map: the stepping alone (``advance`` calls: wall and CPU seconds per mission,
CPU microseconds per MAV-step), the whole mission loop (wall and CPU s per mission: stepping,
re-plans, the drift watch, the verdict), both as ratios to the compiled engine, successes,
and whether every mission ended as in the first engine (its verdict and re-plans) and how far
its flight is from the first engine's. CPU s are the process's (``time.process_time``: the
batched engine's torch threads too). The load average is printed beside every row: the
machine is shared, so the ratios within one run are the figures to read.

    .venv/bin/python benchmarks/bench_mission_engines.py [--maps corridor,forest-10] [--level light]
        [--missions 4] [--engines per-mav,batched,compiled] [--latency 0.2] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from swarmpath.missions import loop
from swarmpath.missions.campaign import Planned, bundled_specs, mission_runs
from swarmpath.missions.loop import MissionOptions, fly_missions


class Timed:
    """A stepper whose ``advance`` calls are timed (wall, CPU s) and counted (MAV-steps)."""

    def __init__(self, stepper):
        self.stepper, self.wall, self.cpu, self.steps = stepper, 0.0, 0.0, 0

    @property
    def lost_at(self):
        return self.stepper.lost_at

    def advance(self, t, flat, wind):
        wall, cpu = time.perf_counter(), time.process_time()
        out = self.stepper.advance(t, flat, wind)
        self.wall += time.perf_counter() - wall
        self.cpu += time.process_time() - cpu
        self.steps += (len(t) - 1) * len(self.stepper.lost_at)
        return out


def fly(specs, planned, options, engine):
    """The missions of specs flown together in engine: results, the timed stepper, wall and CPU s."""
    made = []
    original = loop.stepper_for

    def timed(*args, **kwargs):
        made.append(Timed(original(*args, **kwargs)))
        return made[-1]

    runs = mission_runs(specs, planned, options=options)
    loop.stepper_for = timed
    try:
        wall, cpu = time.perf_counter(), time.process_time()
        results = fly_missions(runs, engine=engine)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    finally:
        loop.stepper_for = original
    return results, made[0], wall, cpu


def warm_up(engines, options):
    """Import and compile every engine once (torch, Numba's cache) outside the timings."""
    t = np.arange(3) * options.dt
    flat = {key: np.zeros((3, 1, 3)) for key in ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")}
    for engine in engines:
        loop.stepper_for(engine, options, np.zeros((1, 3)), np.ones(1)).advance(t, flat, np.zeros((2, 1, 3)))


def same(a, b) -> bool:
    key = lambda r: [(p.trigger, p.t, p.outcome, p.strategy, p.commit) for p in r.replans]  # noqa: E731
    return a.verdict.success == b.verdict.success and a.verdict.reasons == b.verdict.reasons and key(a) == key(b)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--maps", default="corridor,forest-10")
    p.add_argument("--level", default="light")
    p.add_argument("--missions", type=int, default=4, help="missions per map, flown together")
    p.add_argument("--engines", default="per-mav,batched,compiled")
    p.add_argument("--latency", type=float, default=0.2, help="mission time every re-plan takes, s")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    engines = [e for e in args.engines.split(",") if e]
    options = MissionOptions(latency=args.latency)
    warm_up(engines, options)
    planned = Planned()
    print(f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the start")
    header = ("| map | engine | missions | MAV-steps | stepping wall s / mission | CPU s / mission | CPU us / MAV-step "
              "| x compiled | mission wall s / mission | CPU s / mission | x compiled (wall, CPU) | successes "
              "| as the first engine | max flight difference m | load |")
    rows = []
    for name in [m for m in args.maps.split(",") if m]:
        started = time.perf_counter()
        specs = list(bundled_specs([name], [args.level], args.missions, seed=args.seed, planned=planned,
                                   options=options))
        print(f"{name}: {args.missions} missions drawn in {time.perf_counter() - started:.0f} s", flush=True)
        flown = {}
        for engine in engines:
            load = os.getloadavg()[0]
            results, stepper, wall, cpu = fly(specs, planned, options, engine)
            flown[engine] = (results, stepper, wall, cpu, load)
            print(f"  {engine}: {wall:.1f} s wall, {cpu:.1f} CPU s, stepping {stepper.cpu:.1f} CPU s "
                  f"(load {load:.1f})", flush=True)
        first = flown[engines[0]][0]
        base = flown.get("compiled")
        for engine, (results, stepper, wall, cpu, load) in flown.items():
            k = len(results)
            diff = max(float(np.abs(a.flight.positions - b.flight.positions).max())
                       if a.flight.positions.shape == b.flight.positions.shape else np.inf
                       for a, b in zip(results, first))
            ratio = (f"{stepper.cpu / base[1].cpu:.1f}", f"{wall / base[2]:.1f}, {cpu / base[3]:.1f}") if base else ("-", "-")
            rows.append(f"| {name} | {engine} | {k} | {stepper.steps} | {stepper.wall / k:.2f} | {stepper.cpu / k:.2f} | "
                        f"{1e6 * stepper.cpu / stepper.steps:.1f} | {ratio[0]} | {wall / k:.2f} | {cpu / k:.2f} | "
                        f"{ratio[1]} | {sum(r.success for r in results)} | "
                        f"{sum(same(a, b) for a, b in zip(results, first))} | {diff:.1e} | {load:.1f} |")
    print()
    print(header)
    print("|---|---|" + "---:|" * (header.count("|") - 3))
    print("\n".join(rows))
    print(f"\nload {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
