"""The lower bounds with MAVs of some size: the visibility graph of b6242d5 against today's.

Run from the project root::

    .venv/bin/python benchmarks/bench_bounds.py [--all] [--repeat N] [--no-processes]

Part 1, in this one process, old and new side by side. For each case the graph is built
and both bounds computed: ``lower_bound`` to n final positions drawn in the ideal centres
(or the goal areas), and the ideal-end sum, the starts' distances to the ideal centres as
``lower_bound_ideal_end`` adds them. Old is ``tests/geometry/visibility_reference.py``
(every pair of nodes tested with ``covers``), loaded from its file; new is
``swarmpath.geometry.visibility`` (tangent segments only), built afresh (not from its
cache). Times are CPU seconds of this process (the machine may be shared; the code is
single-threaded), the best of ``--repeat`` runs, old and new in turn (an old run over
10 s is not repeated). Printed: nodes, node pairs tested with ``covers``, seconds, the
ratio, the largest difference between old and new bounds (to stay below 1e-6), and new's
time over its time on the same map at radius 0 (the cost of a radius).
Cases: forest at its radius 0 and at 0.05 m, other bundled maps at one radius each, one
generated map of each family at 0.15-0.3 m (line of sight, which rules 1 and 2 ignore,
on in some). ``--all``: every bundled map at its radius and at 0.05, 0.15 and 0.3 m, and
generated maps with line of sight on and off (the old code takes half an hour).

Part 2, whole processes: ``swarmpath run benchmarks/scenarios/forest-r005.yaml`` against
the same for ``forest-r0.yaml`` (they differ in ``mav_radius`` alone), then ``swarmpath
verify`` of each plan; A and B in turn ``--repeat`` times, the median wall seconds and
the median of the pairwise ratios.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely

import swarmpath
from swarmpath import metrics
from swarmpath.geometry import visibility
from swarmpath.scenario.generate import random_scenario
from swarmpath.scenario.io import load_scenario, scenario_from_mapping

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "swarmpath" / "scenarios"
HERE = Path(__file__).resolve().parent / "scenarios"
#: An old run slower than this is not repeated, s.
LONG_S = 10.0

# (bundled map, radius or None for its own)
BUNDLED = [("forest", None), ("forest", 0.05), ("corridor", 0.05), ("rooms", 0.15), ("fields-50", 0.3),
           ("plaza-20", 0.15)]
# (family, seed, radius, line of sight); maps of 10-14 m, so the old code takes seconds
GENERATED = [("polygons", 1, 0.2, True), ("warehouse", 2, 0.25, True), ("passages", 4, 0.15, True)]
GENERATED_ALL = GENERATED + [("polygons", 4, 0.3, False), ("warehouse", 5, 0.15, False), ("passages", 6, 0.25, False)]


def reference():
    """b6242d5's visibility module, kept for the tests."""
    path = ROOT / "tests" / "geometry" / "visibility_reference.py"
    spec = importlib.util.spec_from_file_location("visibility_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def cases(everything: bool):
    """(label, scenario) of every case."""
    names = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    bundled = [(n, r) for n in names for r in (None, 0.05, 0.15, 0.3)] if everything else BUNDLED
    for name, r in bundled:
        scn = load_scenario(SCENARIOS / f"{name}.yaml")
        if r is not None:
            scn = dataclasses.replace(scn, team=dataclasses.replace(scn.team, mav_radius=r))
        yield f"{name} r={scn.team.mav_radius:g}", scn
    for family, seed, r, sight in GENERATED_ALL if everything else GENERATED:
        m = random_scenario(np.random.default_rng(seed), family=family, size=(10.0, 14.0), mavs=(3, 6))
        m["team"]["mav_radius"] = r
        m["constraints"]["line_of_sight"] = sight
        scn = scenario_from_mapping(m)
        yield f"{family} #{seed} r={r:g}{' sight' if sight else ''}", scn


def ends(scn, rng) -> np.ndarray:
    """n final positions in the ideal centres (else the goal areas, else anywhere free)."""
    space = visibility.free_space(scn)
    for region in (metrics.ideal_centres(scn, space), shapely.intersection(metrics.goal_region(scn), space), space):
        if region.area > 0:
            break
    x0, y0, x1, y1 = region.bounds
    shapely.prepare(region)
    out = np.zeros((0, 2))
    while len(out) < scn.n:
        p = rng.uniform([x0, y0], [x1, y1], (64, 2))
        out = np.vstack([out, p[shapely.covers(region, shapely.points(p))]])
    return out[:scn.n]


def bounds(module, scn, W):
    """Build the graph, then both bounds: (CPU seconds, lower bound, ideal-end sum, graph)."""
    t = time.process_time()
    paths = module.ShortestPaths(scn)
    lb = metrics.lower_bound(scn, W, paths=paths)
    ideal = float(paths.region_distances(scn.team.start, metrics.ideal_centres(scn, paths.space)).sum())
    return time.process_time() - t, lb, ideal, paths


def tested(module, paths) -> int:
    """Node pairs tested with covers when the graph is built (new: tangent ones off the rings)."""
    k = len(paths.nodes)
    if module is not visibility:
        return k * k
    i, j = visibility._candidates(paths.nodes, paths.nodes, paths._wedges, paths._wedges, upper=True)
    sides = visibility._reflex_vertices(paths.space)[2]
    return int(np.count_nonzero(~np.isin(i * k + j, sides.min(axis=1) * k + sides.max(axis=1))))


def part_bounds(everything: bool, repeat: int) -> None:
    old = reference()
    print("| case | nodes | node pairs tested old | new | old s | new s | old / new | largest difference m "
          "| new / new at r=0 |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for label, scn in cases(everything):
        W = np.stack([scn.team.start, ends(scn, np.random.default_rng(0))])
        point = dataclasses.replace(scn, team=dataclasses.replace(scn.team, mav_radius=0.0))
        W0 = np.stack([point.team.start, ends(point, np.random.default_rng(0))])
        best = {"r=0": min(bounds(visibility, point, W0)[0] for _ in range(repeat))}
        values = {}
        for k in range(repeat):
            for name, module in (("old", old), ("new", visibility)):
                if name == "old" and k and best["old"] > LONG_S:
                    continue
                s, lb, ideal, paths = bounds(module, scn, W)
                best[name] = min(best.get(name, np.inf), s)
                values[name] = (lb, ideal, tested(module, paths), len(paths.nodes))
        (lb0, id0, c0, k0), (lb1, id1, c1, _) = values["old"], values["new"]
        diff = max(_gap(lb0, lb1), _gap(id0, id1))
        print(f"| {label} | {k0} | {c0} | {c1} | {best['old']:.3f} | {best['new']:.3f} | "
              f"{best['old'] / best['new']:.1f} | {diff:.1e} | {best['new'] / best['r=0']:.1f} |", flush=True)


def _gap(a: float, b: float) -> float:
    if np.isinf(a) and np.isinf(b):
        return 0.0
    return abs(a - b)


def part_processes(repeat: int) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(swarmpath.__file__).resolve().parents[1]),
                                                        os.environ.get("PYTHONPATH", "")])}
    cli = [sys.executable, "-m", "swarmpath"]
    with tempfile.TemporaryDirectory() as tmp:
        def run(tag):
            return cli + ["run", str(HERE / f"forest-{tag}.yaml"), "--out", f"{tmp}/{tag}", "--no-figure"]

        def verify(tag):
            return cli + ["verify", str(HERE / f"forest-{tag}.yaml"), f"{tmp}/{tag}/plan.json"]

        print("\n| command (forest-r005 against forest-r0) | r=0.05 s | r=0 s | pairwise ratio |")
        print("|---|---:|---:|---:|")
        for label, make in (("swarmpath run", run), ("swarmpath verify", verify)):
            a, b = [], []
            for _ in range(repeat):
                a.append(_wall(make("r005"), env))
                b.append(_wall(make("r0"), env))
            ratio = statistics.median(x / y for x, y in zip(a, b))
            print(f"| {label} | {statistics.median(a):.2f} | {statistics.median(b):.2f} | {ratio:.2f} |", flush=True)


def _wall(command: list[str], env: dict) -> float:
    t = time.perf_counter()
    done = subprocess.run(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode:
        sys.exit(f"{' '.join(command)} failed:\n{done.stderr}")
    return time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--all", action="store_true", help="every bundled map at every radius (slow)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-processes", action="store_true", help="skip the whole-process part")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores\n")
    part_bounds(args.all, args.repeat)
    if not args.no_processes:
        part_processes(args.repeat)


if __name__ == "__main__":
    main()
