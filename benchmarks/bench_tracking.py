"""Tracking: timing profiles and RotorPy's MinSnap, plain and integral controller, calm and moderate air.

Per map (bundled scenarios), one plan (seed 1) with safety margins (``--margin`` m for
obstacles and separation), then these references through its waypoints:

- ``blend``: corners flown through, acceleration jumps (swarmpath.timing.blend);
- ``snap``: blend mollified, continuous snap (swarmpath.timing.snap);
- ``minsnap``: RotorPy's ``MinSnap`` through each MAV's waypoints (its own time allocation,
  ``v_avg`` per MAV chosen so that every MAV ends when blend does; MAVs are not
  synchronized at the waypoints, MinSnap does not know the obstacles or each other).

Each reference is certified as a joint trajectory at every instant (the checker with the
rules as written; ``checker.piece_violations``), and its speed and acceleration peaks are
given against the scenario's limits. Each is flown by the crazyflie with RotorPy's
``SE3Control`` as it is (``plain``) and with swarmpath's ``integral`` controller (fed drag,
jerk and snap, plus integral action), once in calm air and ``--draws`` times at the
``moderate`` level (batched engine when torch is there). Columns: mission duration (and
ratio to blend), certified, peaks, worst calm-air tracking error of any MAV, calm-air
rule violations, and at moderate: the median over draws of the worst tracking error and
the flights without violation.

    .venv/bin/python benchmarks/bench_tracking.py [--maps corridor,forest,rooms] [--draws 3] [--margin 0.03]
        [--refs blend,snap,minsnap] [--controllers plain,integral]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import time

import numpy as np
from scipy.interpolate import PPoly

from swarmpath.scenario.io import resolve_scenario
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath import api
from swarmpath.scenario.io import load_scenario, with_safety
from swarmpath.simulation import Disturbance, judge, simulate_teams
from swarmpath.simulation.rotorpy_adapter import has_batched
from swarmpath.timing.parametrise import parametrise
from swarmpath.timing.snap import _taylor_shift
from swarmpath.timing.trajectory import TimedPath


#: MinSnap's QP is singular with waypoints closer than this (the minimiser leaves some a few
#: mm apart where a path wraps a corner); such waypoints are dropped for MinSnap, m.
MIN_GAP = 0.05


def _spaced(pts: np.ndarray, gap: float) -> np.ndarray:
    """Mask of waypoints at least ``gap`` from the previous kept one (the last always kept)."""
    keep = np.zeros(len(pts), dtype=bool)
    keep[0] = True
    last = pts[0]
    for k in range(1, len(pts)):
        if np.linalg.norm(pts[k] - last) >= gap:
            keep[k], last = True, pts[k]
    if not keep[-1]:  # the end replaces the last kept waypoint (not the start)
        last_kept = np.flatnonzero(keep)[-1]
        keep[last_kept] = last_kept == 0
        keep[-1] = True
    return keep


def minsnap_path(W: np.ndarray, duration: float, altitude: float, v_max: float) -> TimedPath:
    """RotorPy's MinSnap per MAV through its waypoints, joined into one team trajectory."""
    from rotorpy.trajectories.minsnap import MinSnap

    n = W.shape[1]
    trajs = []
    for i in range(n):
        pts = np.concatenate([W[:, i], np.full((W.shape[0], 1), altitude)], axis=1)
        keep = _spaced(pts, MIN_GAP)
        length = np.linalg.norm(np.diff(pts[keep], axis=0), axis=1).sum()
        with contextlib.redirect_stdout(io.StringIO()):  # cvxopt's iteration log
            trajs.append(MinSnap(pts[keep], v_max=v_max, v_avg=length / duration, v_start=[0, 0, 0], v_end=[0, 0, 0]))
    breaks = np.unique(np.concatenate([t.t_keyframes for t in trajs]))
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > 1e-9])]
    mid = (breaks[:-1] + breaks[1:]) / 2
    coef = np.zeros((mid.size, 8, n, 2))  # ascending powers of local time
    for i, t in enumerate(trajs):
        j = np.clip(np.searchsorted(t.t_keyframes, mid, side="right") - 1, 0, t.delta_t.size - 1)
        own = t.x_poly[j, :2, ::-1].transpose(0, 2, 1)  # (J, 8, 2), ascending
        coef[:, :, i] = _taylor_shift(own, breaks[:-1] - t.t_keyframes[j])
    return TimedPath(PPoly(np.moveaxis(coef[:, ::-1], 0, 1), breaks - breaks[0], extrapolate=True))


def peaks(path: TimedPath) -> tuple[float, float]:
    t = np.linspace(0, path.duration, 20001)
    return (float(np.linalg.norm(path.evaluate(t, 1), axis=-1).max()),
            float(np.linalg.norm(path.evaluate(t, 2), axis=-1).max()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="corridor,forest,rooms")
    ap.add_argument("--draws", type=int, default=3, help="moderate-level flights per reference and controller")
    ap.add_argument("--margin", type=float, default=0.03, help="obstacle and separation margins of the plans, m")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--refs", default="blend,snap,minsnap", help="references to fly (default all)")
    ap.add_argument("--controllers", default="plain,integral", help="controllers (default both)")
    args = ap.parse_args()
    header = ("map", "reference", "duration s", "/ blend", "certified", "v max", "a max", "controller",
              "calm err cm", "calm viol.", "moderate err cm (median)", "moderate ok")
    rows = []
    started = time.perf_counter()
    for name in args.maps.split(","):
        scenario = with_safety(load_scenario(resolve_scenario(name)),
                               {"obstacle_margin": args.margin, "separation_margin": args.margin})
        W = api.run(scenario, seed=args.seed, margins="none").final.W  # keeps the margins given above
        checker = FeasibilityChecker(scenario)  # the rules as written
        motion = scenario.motion
        refs = {p: parametrise(W, checker, profile=p).path for p in ("blend", "snap")}
        refs["minsnap"] = minsnap_path(W, refs["blend"].duration, motion.altitude, motion.max_speed)
        draws = [Disturbance()] + [Disturbance.draw_level(np.random.default_rng([args.seed, j]), "moderate")
                                   for j in range(args.draws)]
        for ref, path in refs.items():
            if ref not in args.refs.split(","):
                continue
            found = checker.piece_violations(*path.pieces())
            v, a = peaks(path)
            for controller in args.controllers.split(","):
                flights = simulate_teams(scenario, path, draws, rngs=[np.random.default_rng([args.seed, 7, j])
                                                                       for j in range(len(draws))],
                                         controller=controller, engine="batched" if has_batched() else "auto")
                reports = [judge(f, checker) for f in flights]
                worst = [float(f.tracking_error.max()) for f in flights]
                rows.append((name, ref, f"{path.duration:.2f}", f"{path.duration / refs['blend'].duration:.3f}",
                             "yes" if not found else f"no ({found[0].rule})", f"{v:.2f}", f"{a:.2f}", controller,
                             f"{100 * worst[0]:.2f}", str(len(reports[0].violations)),
                             f"{100 * np.median(worst[1:]):.2f}" if args.draws else "-",
                             f"{sum(r.feasible for r in reports[1:])}/{args.draws}"))
                print(" | ".join(rows[-1]), flush=True)
    print()
    print(f"crazyflie, plans with {args.margin:g} m obstacle and separation margins, limits "
          f"{motion.max_speed:g} m/s and {motion.max_acceleration:g} m/s^2; {time.perf_counter() - started:.0f} s")
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(header)]
    print(" | ".join(h.ljust(w) for h, w in zip(header, widths)))
    print("-|-".join("-" * w for w in widths))
    for r in rows:
        print(" | ".join(c.ljust(w) for c, w in zip(r, widths)))


if __name__ == "__main__":
    main()
