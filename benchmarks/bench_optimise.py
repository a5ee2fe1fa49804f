"""Nelder-Mead (Hobza 2015, section 4.3) against the 'fast' minimiser, side by side.

Run from the project root::

    .venv/bin/python benchmarks/bench_optimise.py [--seed N] [--nm-max-mavs N] [--repeat N]

For each case an input path is made (:func:`input_path`), shortened by interchangeable
shortcutting to the case's number of configurations, and then both minimisers run on
that same shortcut path, each with its own fresh checker. Every result is verified by
another fresh checker. Printed as a Markdown table: the input's source, wall-clock time,
final length and length / lower bound of each method, and the time ratio.

Input paths are the planner's raw output (:func:`swarmpath.pipeline.plan_stage`). Where
shortcutting the planner's path cannot get down to the case's number of configurations,
the case falls back to a simple feasible detour generator (:func:`detour_path`); the
``input`` column says which source each case used.

Times are wall-clock per run, the best of ``--repeat`` repeats (runs longer than 10 s
are not repeated): the machine may be shared, and the minimum is the least disturbed.
Repeats interleave the methods, and a repeat of a method that takes less than 0.2 s
runs it several times in a row and counts the mean (as ``timeit``). The compiled
kernels are loaded before any timing.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.visibility import free_space
from swarmpath.optimisation import optimise_length
from swarmpath.optimisation.fast import warm_up
from swarmpath.pipeline import plan_stage
from swarmpath.scenario.io import load_scenario
from swarmpath.scenario.model import Scenario
from swarmpath.smoothing import shortcut

SCENARIOS = Path(__file__).resolve().parents[1] / "swarmpath" / "scenarios"
#: A repeat of a method lasts at least this long (short methods run several times), s.
_BATCH_S = 0.2
#: Methods slower than this per run are not repeated, s.
_LONG_S = 10.0


@dataclass(frozen=True)
class Case:
    label: str
    scenario: str
    configurations: int  # the shortcut's min_points


CASES = [
    Case("3 MAVs, 3 configurations", "forest", 3),
    Case("3 MAVs, 5 configurations", "rooms", 5),
    Case("3 MAVs, 10 configurations", "corridor", 10),
    Case("10 MAVs", "forest-10", 5),
    Case("50 MAVs", "fields-50", 5),
]


# ---------------------------------------------------------------------------- inputs


def input_path(
    scenario: Scenario, checker: FeasibilityChecker, *, seed: int, configurations: int
) -> tuple[str, np.ndarray, np.ndarray]:
    """``(source, raw, shortcut)``: a raw feasible path and its shortcut to ``configurations``.

    The planner's path (``source`` 'planner') when shortcutting it reaches the case's
    number of configurations, else the detour generator's ('detour').
    """
    raw = plan_stage(scenario, checker, seed=seed).W
    W = shortcut(raw, checker, rng=np.random.default_rng(seed), min_points=configurations).W
    if W.shape[0] == configurations:
        return "planner", raw, W
    rng = np.random.default_rng(seed)
    raw = detour_path(scenario, checker, rng=rng)
    return "detour", raw, shortcut(raw, checker, rng=rng, min_points=configurations).W


def detour_path(
    scenario: Scenario,
    checker: FeasibilityChecker,
    *,
    rng: np.random.Generator,
    step: float = 2.0,
    jitter: float = 1.2,
    wobble: float = 0.25,
    margin: float = 0.2,
) -> np.ndarray:
    """A feasible detour from the start to the goal area, full of zigzags like a raw RRT path.

    1. The start formation moves rigidly (a rigid translation keeps separation and
       localization). Its centre may go where every MAV's offset keeps it in free
       space: the intersection of the free space translated by minus each offset,
       eroded by ``margin``.
    2. The centre takes the shortest way there from its start to the goal area's
       centroid (visibility graph over that region's convex corners).
    3. Each leg is cut every ``step`` m and each cut jittered by ``jitter`` (normal,
       m), kept only where both legs it touches stay inside the region.
    4. Each interior configuration is wobbled per MAV by ``wobble`` (normal, m), kept
       only where the exact checker passes both segments it touches.
    """
    start = np.asarray(scenario.team.start)
    c0 = start.mean(axis=0)
    space = free_space(scenario)
    region = shapely.intersection_all([shapely.affinity.translate(space, *(c0 - p)) for p in start])
    region = shapely.simplify(region.buffer(-margin, join_style="mitre"), margin / 4).buffer(-margin / 2, join_style="mitre")
    shapely.prepare(region)
    goal = shapely.centroid(shapely.union_all([shapely.Polygon(p) for p in scenario.world.goal_areas]))
    if not region.covers(goal):
        goal = shapely.ops.nearest_points(region, goal)[0]
    route = _shortest_route(region, c0, np.asarray(goal.coords[0]))
    centres = [route[0]]
    for a, b in zip(route[:-1], route[1:]):
        m = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        for t in np.linspace(0.0, 1.0, m + 1)[1:]:
            p = a + t * (b - a)
            if t < 1.0:
                for _ in range(10):
                    q = p + rng.normal(scale=jitter, size=2)
                    if region.covers(shapely.LineString([centres[-1], q])) and region.covers(shapely.LineString([q, b])):
                        p = q
                        break
            centres.append(p)
    W = np.stack([start + (p - c0) for p in centres])
    for k in range(1, W.shape[0] - 1):
        for _ in range(5):
            q = W[k] + rng.normal(scale=wobble, size=W[k].shape)
            if checker.is_valid_motions(np.stack([W[k - 1], q]), np.stack([q, W[k + 1]])).all():
                W[k] = q
                break
    if not checker.is_valid_path(W):
        raise RuntimeError(f"{scenario.name}: the detour generator made an infeasible path")
    return W


def _shortest_route(region: shapely.Geometry, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest polyline from a to b inside a polygonal region (visibility graph)."""
    nodes = [a, b]
    for poly in shapely.get_parts(region):
        poly = shapely.geometry.polygon.orient(poly, 1.0)
        for ring in [poly.exterior, *poly.interiors]:
            v = np.asarray(ring.coords)[:-1]
            e1, e2 = v - np.roll(v, 1, axis=0), np.roll(v, -1, axis=0) - v
            nodes += list(v[e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0])  # convex corners of obstacles
    P = np.array(nodes)
    I, J = np.triu_indices(len(P), 1)
    seen = shapely.covers(region, shapely.linestrings(np.stack([P[I], P[J]], axis=1)))
    w = np.linalg.norm(P[I] - P[J], axis=1)
    graph = csr_matrix((np.r_[w[seen], w[seen]], (np.r_[I[seen], J[seen]], np.r_[J[seen], I[seen]])), shape=(len(P),) * 2)
    _, pred = dijkstra(graph, indices=0, return_predecessors=True)
    way = [1]
    while way[-1] != 0:
        if pred[way[-1]] < 0:
            raise RuntimeError("the formation cannot reach the goal area")
        way.append(int(pred[way[-1]]))
    return P[way[::-1]]


# ---------------------------------------------------------------------------- runs


def run_case(case: Case, *, seed: int, nm_max_mavs: int, repeat: int) -> dict:
    scenario = load_scenario(SCENARIOS / f"{case.scenario}.yaml")
    with_nm = scenario.n <= nm_max_mavs
    checker = FeasibilityChecker(scenario)
    source, raw, W = input_path(scenario, checker, seed=seed, configurations=case.configurations)
    bound = metrics.lower_bound(scenario, W)
    row = {"case": case.label, "scenario": case.scenario, "input": source, "n": scenario.n, "r": W.shape[0],
           "raw": metrics.length(raw) / bound, "shortcut": metrics.length(W) / bound}
    methods = ["nelder-mead", "fast"] if with_nm else ["fast"]
    if not with_nm:
        row["nelder-mead"] = None
    # Interleaved: each repeat times every method once, so that a busy spell of the
    # machine touches both. A repeat of a short method runs it `number` times in a row
    # (at least _BATCH_S in all, as timeit's autorange) and counts the mean of those.
    results, best, number = {}, {m: np.inf for m in methods}, {}
    for rep in range(repeat):
        for method in methods:
            if rep and best[method] > _LONG_S:
                continue
            runs = number.get(method, 1)
            t0 = time.perf_counter()
            for _ in range(runs):
                res = optimise_length(W, FeasibilityChecker(scenario), method=method)
            elapsed = (time.perf_counter() - t0) / runs
            number.setdefault(method, max(1, int(np.ceil(_BATCH_S / max(elapsed, 1e-9)))))
            results[method], best[method] = res, min(best[method], elapsed)
    for method, res in results.items():
        if not FeasibilityChecker(scenario).is_valid_path(res.W) or res.length_after > metrics.length(W):
            raise RuntimeError(f"{case.label}: {method} returned an infeasible or longer path")
        row[method] = {"time": best[method], "length": res.length_after, "ratio": res.length_after / bound,
                       "r": res.W.shape[0], "status": res.status.name}
    return row


def table(rows: list[dict]) -> str:
    head = ("| case | scenario | input | r | raw / LB | shortcut / LB | NM time (s) | NM length (m) | NM / LB "
            "| fast time (s) | fast length (m) | fast / LB | fast r | NM time / fast time |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for row in rows:
        nm, fa = row["nelder-mead"], row["fast"]
        nm_cells = [f"{nm['time']:.4f}", f"{nm['length']:.3f}", f"{nm['ratio']:.4f}"] if nm else ["skipped"] * 3
        speed = f"{nm['time'] / fa['time']:.1f}" if nm else "-"
        out.append("| " + " | ".join([
            row["case"], row["scenario"], row["input"], str(row["r"]), f"{row['raw']:.3f}", f"{row['shortcut']:.4f}", *nm_cells,
            f"{fa['time']:.4f}", f"{fa['length']:.3f}", f"{fa['ratio']:.4f}", str(fa["r"]), speed,
        ]) + " |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1, help="seed of the input paths and shortcuts")
    parser.add_argument("--nm-max-mavs", type=int, default=50, help="skip Nelder-Mead for larger teams")
    parser.add_argument("--repeat", type=int, default=3, help="runs per method and case; the best time counts")
    args = parser.parse_args()
    warm_up()  # Numba's cache loads once (about 0.2 s), outside every timed run
    rows = [run_case(case, seed=args.seed, nm_max_mavs=args.nm_max_mavs, repeat=args.repeat) for case in CASES]
    print(table(rows))


if __name__ == "__main__":
    main()
