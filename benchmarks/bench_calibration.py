"""Calibration of the tracking envelope (swarmpath.simulation.envelope), and its validation.

Calibrate (the default) flies, per vehicle and controller, one batched mission of
representative references at every level at once, and fits per level the window
deviations (``|e_i|`` per MAV, ``|e_i - e_j|`` per pair, largest in each 1 s window) by
the reference's demand (its largest acceleration in the window) and the start phase:

- ``manoeuvres``: a team of ``--mavs`` MAVs far apart (no rule binds), each a random
  polyline of straight runs (0.3-6 m), turns of 0-180 degrees (180 is a stop) scaled by
  0.15-1, timed together with ``snap`` at 3 m/s and 2 m/s^2, so the MAVs' demands span
  0-2 m/s^2;
- ``plans``: real ``snap`` plans of generated maps (seeds from 22000, every family, 2-12
  MAVs; planned with 3 cm margins, timed keeping 1 cm), for the default vehicle and
  controller (crazyflie, integral), the others from manoeuvres only.

Calm air is one draw (every calm draw is the same flight); the other levels ``--draws``
draws each. Flown windows go to ``--cache`` (one file per mission, so an interrupted run
resumes); the fit writes ``swarmpath/simulation/calibration/envelope.json`` (``--out``)
and prints a table per entry: windows, flights, demand bins, body quantile, tail scale
and its interval, largest deviation.

    .venv/bin/python benchmarks/bench_calibration.py [--vehicles crazyflie,hummingbird]
        [--controllers plain,feedforward,integral] [--levels calm,light,moderate,strong]
        [--draws 12] [--maps 6] [--cache out/calibration] [--out FILE]

Validate plans fresh generated maps (seeds from 23000, every family, 2-12 MAVs) with the
margins :func:`~swarmpath.simulation.envelope.margins_for` chooses at a level, through
``swarmpath.api.run`` with the scenario's safety set, times them with ``snap`` keeping the
margins less the allowance, predicts their success and flies them (calm air once, and
``--draws`` draws at the level), and prints per map and overall: predicted success and
its interval, measured success with its Wilson interval, calm-air violations, and the
mission time against ``blend`` of the same path and of the margin-free plan:

    .venv/bin/python benchmarks/bench_calibration.py --validate --level light --maps 12 --draws 20
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from swarmpath.scenario.generate import FAMILIES, random_scenario
from swarmpath.scenario.io import scenario_from_mapping, with_safety
from swarmpath.simulation import envelope as env
from swarmpath.simulation.disturbance import LEVELS
from swarmpath.simulation.options import CONTROLLERS, VEHICLES

#: Seeds of the maps behind the calibration and of the validation's maps (no test or other
#: benchmark uses them; the lead's acceptance maps should start elsewhere, e.g. 24000).
CALIBRATION_SEEDS = 22000
VALIDATION_SEEDS = 23000
#: Manoeuvres: limits, scales of the MAVs' polylines, legs, leg lengths (m), turns (deg).
LIMITS = (3.0, 2.0)
SCALES = (1.0, 0.8, 0.6, 0.45, 0.3, 0.15)
LEGS = 14
LEG_LENGTHS = (0.3, 1.0, 3.0, 6.0)
TURNS = (0, 30, 60, 90, 120, 150, 180)
#: Margins the calibration's plans are made with (timed keeping them less the allowance), m.
PLAN_MARGIN = 0.03


def manoeuvres(rng: np.random.Generator, mavs: int) -> np.ndarray:
    """Joint path (r, mavs, 2) of independent polylines 200 m apart, m."""
    W = np.zeros((LEGS + 1, mavs, 2))
    for k in range(mavs):
        heading, p = rng.uniform(0, 2 * np.pi), np.array([200.0 * k, 0.0])
        scale = SCALES[k % len(SCALES)]
        W[0, k] = p
        for j in range(1, LEGS + 1):
            heading += rng.choice([-1, 1]) * np.radians(rng.choice(TURNS))
            p = p + scale * rng.choice(LEG_LENGTHS) * np.array([np.cos(heading), np.sin(heading)])
            W[j, k] = p
    return W


def manoeuvre_scenario(W: np.ndarray):
    lo, hi = W.reshape(-1, 2).min(axis=0) - 20, W.reshape(-1, 2).max(axis=0) + 20
    box = [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]
    goal = [[box[0], box[1]], [box[0] + 1, box[1]], [box[0] + 1, box[1] + 1], [box[0], box[1] + 1]]
    return scenario_from_mapping({
        "format": "swarmpath.scenario/1", "name": "manoeuvres", "world": {"bounds": box, "goal_areas": [goal]},
        "team": {"start": W[0].tolist(), "mav_radius": 0.0}, "constraints": {"min_separation": 0.5, "max_range": 1e5},
        "motion": {"max_speed": LIMITS[0], "max_acceleration": LIMITS[1]}})


def map_case(seed: int):
    family = FAMILIES[seed % len(FAMILIES)]
    return scenario_from_mapping(random_scenario(np.random.default_rng(seed), family=family, mavs=(2, 12),
                                                 name=f"{family}-{seed}"))


def plan_snap(scenario, margins: dict, allowance: float, *, seed: int = 0):
    """Plan with the margins (api.run), time with snap keeping them less the allowance;
    (final path W, TimingResult)."""
    from swarmpath import api
    from swarmpath.pipeline import planning_checker
    from swarmpath.timing.parametrise import parametrise

    planned = api.run(with_safety(scenario, margins), seed=seed)
    W = planned.final.W
    timing = parametrise(W, planning_checker(with_safety(scenario, env.timing_margins(margins, allowance))),
                         profile="snap")
    return W, timing


def draws(levels: list[str], n_draws: int, seed: int):
    """(level, Disturbance, rng seed) per run: calm once, the other levels n_draws each."""
    from swarmpath.simulation import Disturbance

    out = []
    for li, level in enumerate(levels):
        for j in range(1 if level == "calm" else n_draws):
            s = int(np.random.SeedSequence([seed, li, j, 29]).generate_state(1)[0])
            out.append((level, Disturbance.draw_level(np.random.default_rng(s), level), s))
    return out


def fly_windows(scenario, path, runs, *, vehicle: str, controller: str) -> dict:
    """Fly ``runs`` (level, disturbance, seed) through the timed path at once; per level the
    MAV and pair window records (A, demand, start) and the flights."""
    from swarmpath.geometry.primitives import pair_indices
    from swarmpath.simulation import simulate_teams

    flights = simulate_teams(scenario, path, [d for _, d, _ in runs], vehicle=vehicle, controller=controller,
                             rngs=[np.random.default_rng(s) for _, _, s in runs])
    t = flights[0].t
    V = path.evaluate(t, 1)  # (m, n, 2) reference velocities
    acc = np.linalg.norm(path.evaluate(t, 2), axis=-1)  # (m, n)
    demand, starts = env.window_peaks(t, acc)
    phase = env.phase_of(starts)
    n = scenario.n
    I, J = pair_indices(n)
    out: dict = {}
    for (level, _, _), flight in zip(runs, flights):
        E = flight.positions[..., :2] - flight.planned[..., :2]
        lost = np.isfinite(flight.lost_at)
        A, _ = env.window_peaks(t, env.deviation(E, V))
        if lost.any():
            A[:, lost] = np.inf
        rec = out.setdefault(level, {"mav": [], "pair": [], "flights": 0})
        rec["flights"] += 1
        rec["mav"].append((A.ravel(), demand.ravel(), np.repeat(phase, n)))
        if n > 1:
            Ap, _ = env.window_peaks(t, env.deviation(E[:, I] - E[:, J], V[:, I] - V[:, J]))
            Ap[:, lost[I] | lost[J]] = np.inf
            rec["pair"].append((Ap.ravel(), np.maximum(demand[:, I], demand[:, J]).ravel(), np.repeat(phase, I.size)))
    for rec in out.values():
        for kind in ("mav", "pair"):
            parts = rec[kind] or [(np.zeros(0),) * 3]
            rec[kind] = {k: np.concatenate([p[i] for p in parts]) for i, k in enumerate(("A", "demand", "phase"))}
    return out


def mission(task: dict, cache: Path) -> Path:
    """Fly one calibration mission (manoeuvres or one map's plan) unless its cache file exists."""
    name = f"{task['vehicle']}-{task['controller']}-{task['source']}.npz"
    file = cache / name
    if file.exists():
        return file
    started = time.perf_counter()
    if task["source"].startswith("manoeuvres"):
        W = manoeuvres(np.random.default_rng(task["seed"]), task["mavs"])
        scenario = manoeuvre_scenario(W)
        from swarmpath.geometry.feasibility import FeasibilityChecker
        from swarmpath.timing.parametrise import parametrise

        path = parametrise(W, FeasibilityChecker(scenario), profile="snap").path
    else:
        scenario = map_case(task["seed"])
        margins = {k: PLAN_MARGIN for k in env.SAFETY_KEYS}
        _, timing = plan_snap(scenario, margins, env.ALLOWANCE)
        path = timing.path
        binding(task["seed"], cache, (scenario, timing))
    runs = draws(task["levels"], task["draws"], task["seed"])
    out = fly_windows(scenario, path, runs, vehicle=task["vehicle"], controller=task["controller"])
    arrays = {}
    for level, rec in out.items():
        arrays[f"{level}/flights"] = np.array(rec["flights"])
        for kind in ("mav", "pair"):
            for k, v in rec[kind].items():
                arrays[f"{level}/{kind}/{k}"] = v.astype(np.float32) if k != "phase" else v.astype(np.int8)
    cache.mkdir(parents=True, exist_ok=True)
    tmp = file.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays, meta=json.dumps({**task, "n": scenario.n, "duration": path.duration,
                                                         "wall_s": time.perf_counter() - started}))
    tmp.replace(file)
    print(f"  {name}: {scenario.n} MAVs, {path.duration:.1f} s, {len(runs)} runs, "
          f"{time.perf_counter() - started:.0f} s wall", flush=True)
    return file


def binding(seed: int, cache: Path, planned=None) -> dict:
    """Binding windows of the calibration plan of map ``seed`` (cached as JSON beside the
    missions; ``planned``, its (scenario, timing) when at hand)."""
    file = cache / f"binding-map-{seed}.json"
    if file.exists():
        return json.loads(file.read_text())
    scenario, timing = planned or (map_case(seed), plan_snap(map_case(seed), {k: PLAN_MARGIN for k in env.SAFETY_KEYS},
                                                              env.ALLOWANCE)[1])
    out = {"source": f"map-{seed}", "mavs": scenario.n, "duration_s": timing.duration,
           **env.binding_windows(scenario, timing)}
    cache.mkdir(parents=True, exist_ok=True)
    file.write_text(json.dumps(out))
    return out


def binding_rates(cache: Path, seeds: list[int]) -> dict:
    """Per rule the largest rate of binding windows per MAV-second over the calibration's plans."""
    plans = [binding(s, cache) for s in seeds]
    rates = {k: max(p[k] / p["mav_seconds"] for p in plans) for k in env.SAFETY_KEYS}
    return {**{k: round(v, 6) for k, v in rates.items()}, "within_m": env.BINDING_WITHIN,
            "plans": [{k: p[k] for k in ("source", "mavs", "duration_s", *env.SAFETY_KEYS)} for p in plans]}


def tasks(args) -> list[dict]:
    out = []
    for vehicle in args.vehicles:
        for controller in args.controllers:
            base = {"vehicle": vehicle, "controller": controller, "levels": args.levels, "draws": args.draws}
            if "manoeuvres" in args.sources:
                out.append({**base, "source": "manoeuvres", "seed": 0, "mavs": args.mavs})
            if (vehicle, controller) == ("crazyflie", "integral") and "plans" in args.sources:
                out += [{**base, "source": f"map-{CALIBRATION_SEEDS + j}", "seed": CALIBRATION_SEEDS + j}
                        for j in range(args.maps)]
    return out


def fit(files: list[Path]) -> dict:
    """The calibration file's entries from the cached missions."""
    pooled: dict = {}
    for file in files:
        data = np.load(file)
        meta = json.loads(str(data["meta"]))
        for level in meta["levels"]:
            if f"{level}/flights" not in data:
                continue
            key = env.entry_key(meta["vehicle"], meta["controller"], level)
            e = pooled.setdefault(key, {"vehicle": meta["vehicle"], "controller": meta["controller"], "level": level,
                                        "mav": [], "pair": [], "flights": {}, "missions": []})
            e["flights"][meta["source"]] = int(data[f"{level}/flights"])
            e["missions"].append({"source": meta["source"], "mavs": meta["n"], "duration_s": round(meta["duration"], 2)})
            flights, n = int(data[f"{level}/flights"]), meta["n"]
            for kind, units in (("mav", n), ("pair", n * (n - 1) // 2)):
                rec = {k: data[f"{level}/{kind}/{k}"] for k in ("A", "demand")}
                if rec["A"].size:  # records run flight by flight, window by window, MAV (pair) by MAV (pair)
                    w = rec["A"].size // (flights * units)
                    rec["phase"] = env.phase_of(np.tile(np.repeat(np.arange(w), units), flights) * env.WINDOW_S)
                    e[kind].append(rec)
    entries = {}
    for key, e in sorted(pooled.items()):
        recs = {kind: {k: np.concatenate([r[k] for r in e[kind]]).astype(float if k != "phase" else int)
                       for k in ("A", "demand", "phase")} for kind in ("mav", "pair")}
        entries[key] = env.fit_entry(recs["mav"], recs["pair"], vehicle=e["vehicle"], controller=e["controller"],
                                     level=e["level"], flights=e["flights"], missions=e["missions"],
                                     windows={k: int(v["A"].size) for k, v in recs.items()})
    return entries


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def table(entries: dict) -> str:
    """One row per entry and kind: the running windows at the default demand (1 m/s^2 bin) and the start."""
    b = int(env.demand_bin(1.0))
    rows = ["| vehicle | controller | level | kind | flights | windows | q50 mm | q90 mm | tail scale mm (95 %) "
            "| max mm | first window q90 mm | first max mm | P(A > 2 cm) |", "|" + "---|" * 13]
    for key, e in entries.items():
        for kind in ("mav", "pair"):
            fr, fs = e[kind]["running"][b], e[kind][env.PHASES[-1]][b]
            ok = "body" in fr
            p2 = float(env.Envelope(e).exceedance(kind, 0.02, 1.0, 0)) if ok else math.nan
            mm = lambda v: f"{1000 * v:.1f}"  # noqa: E731
            rows.append(f"| {e['vehicle']} | {e['controller']} | {e['level']} | {kind} | {sum(e['flights'].values())} "
                        f"| {e['windows'][kind]} | "
                        + (f"{mm(fr['body'][0])} | {mm(fr['u'])} | {mm(fr['sigma'])} ({mm(fr['sigma_low'])}-"
                           f"{mm(fr['sigma_high'])}) | {mm(fr['max'])}" if ok else "- | - | - | -")
                        + (f" | {mm(fs['u'])} | {mm(fs['max'])}" if "body" in fs else " | - | -")
                        + f" | {p2:.2e} |")
    return "\n".join(rows)


def _rounded(value):
    """Floats to 7 significant digits (the file stays small; the fits are not that precise)."""
    if isinstance(value, float):
        return float(f"{value:.7g}")
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value


def calibrate(args) -> None:
    todo = tasks(args)
    print(f"{len(todo)} missions ({', '.join(args.vehicles)} x {', '.join(args.controllers)}; levels "
          f"{', '.join(args.levels)}; {args.draws} draws)", flush=True)
    files = [mission(t, args.cache) for t in todo]
    if args.fly_only:
        for t in todo:
            if t["source"].startswith("map-"):
                binding(t["seed"], args.cache)
        return
    files = sorted(args.cache.glob("*.npz"))  # every mission cached so far (other processes' too)
    entries = fit(files)
    seeds = sorted(int(f.stem.split("-")[-1]) for f in files if "-map-" in f.stem)
    rates = binding_rates(args.cache, sorted(set(seeds)))
    from swarmpath import __version__

    data = {"format": env.FORMAT, "created": datetime.date.today().isoformat(), "commit": _commit(),
            "swarmpath": __version__, "window_s": env.WINDOW_S, "start_s": env.START_S,
            "demand_edges": list(env.DEMAND_EDGES), "body_quantiles": list(env.BODY_QUANTILES),
            "confidence": env.CONFIDENCE, "profile": "snap",
            "how": "benchmarks/bench_calibration.py", "binding": rates, "entries": entries}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(_rounded(data), indent=None, separators=(",", ":"), allow_nan=False) + "\n")
    print(table(entries))
    print(f"wrote {args.out}")


# ------------------------------------------------------------------ validation


def validate(args) -> None:
    from swarmpath.experiments.reliability import wilson
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.pipeline import planning_checker
    from swarmpath.simulation import judge, simulate_teams
    from swarmpath.timing.parametrise import parametrise

    rows, total = [], {"flights": 0, "ok": 0, "calm_ok": 0, "maps": 0, "pred": []}
    print("| map | MAVs | radius | sight | margins mm (obst/sep/range) | snap s | / blend | / blend no margins "
          "| predicted (low-high) | flown ok | Wilson 95 % | calm violations |")
    print("|" + "---|" * 12, flush=True)
    for j in range(args.maps):
        seed = args.first + j
        scenario = map_case(seed)
        try:
            margins = env.margins_for(scenario, level=args.level, target=args.target)
            W, timing = plan_snap(scenario, margins, env.ALLOWANCE)
        except Exception as exc:  # noqa: BLE001 - a map that cannot be planned is reported, not fatal
            print(f"| {scenario.name} | {scenario.n} | - | - | - | failed: {str(exc)[:80]} |", flush=True)
            continue
        rules = FeasibilityChecker(scenario)
        blend = parametrise(W, planning_checker(with_safety(scenario, env.timing_margins(margins))), profile="blend")
        free = None
        if args.baseline:
            zero = {k: 0.0 for k in env.SAFETY_KEYS}
            W0 = __import__("swarmpath").api.run(with_safety(scenario, zero), seed=0).final.W
            free = parametrise(W0, rules, profile="blend").duration
        p, low, high = env.predicted_success(scenario, timing, margins, level=args.level)
        runs = draws(["calm", args.level], args.draws, seed)
        flights = simulate_teams(scenario, timing.path, [d for _, d, _ in runs],
                                 rngs=[np.random.default_rng(s) for _, _, s in runs])
        reports = [judge(f, rules, scenario) for f in flights]
        calm_v = len(reports[0].violations)
        ok = sum(r.feasible for r in reports[1:])
        n = len(reports) - 1
        wl, wh = wilson(ok, n)
        total["flights"] += n
        total["ok"] += ok
        total["calm_ok"] += calm_v == 0
        total["maps"] += 1
        total["pred"].append(p)
        m = "/".join(f"{1000 * margins[k]:.0f}" for k in env.SAFETY_KEYS)
        print(f"| {scenario.name} | {scenario.n} | {scenario.team.mav_radius:g} | "
              f"{'on' if scenario.constraints.line_of_sight else 'off'} | {m} | {timing.duration:.1f} | "
              f"{timing.duration / blend.duration:.3f} | {timing.duration / free:.3f} | " if free else
              f"| {scenario.name} | {scenario.n} | {scenario.team.mav_radius:g} | "
              f"{'on' if scenario.constraints.line_of_sight else 'off'} | {m} | {timing.duration:.1f} | "
              f"{timing.duration / blend.duration:.3f} | - | ", end="")
        print(f"{p:.3f} ({low:.3f}-{high:.3f}) | {ok}/{n} | {wl:.3f}-{wh:.3f} | {calm_v} |", flush=True)
    if total["maps"]:
        wl, wh = wilson(total["ok"], total["flights"])
        print(f"\nmaps {total['maps']}: calm air without violation on {total['calm_ok']}/{total['maps']}; at "
              f"{args.level}: predicted mean {np.mean(total['pred']):.3f}, flown {total['ok']}/{total['flights']} = "
              f"{total['ok'] / total['flights']:.3f} (Wilson {wl:.3f}-{wh:.3f})")


def cost(args) -> None:
    """Mission time of margined snap plans against blend of the margin-free plan, bundled maps."""
    from swarmpath import api
    from swarmpath.pipeline import planning_checker
    from swarmpath.scenario.io import load_scenario, resolve_scenario
    from swarmpath.smoothing.shortcut import shortcut
    from swarmpath.timing.parametrise import parametrise

    print("| map | MAVs | margin m | allowance m | configs | snap s | snap / blend (same path) | snap / blend (no margins) "
          "| shortcut under timing rules: configs | snap s | / blend (no margins) |")
    print("|" + "---|" * 11, flush=True)
    for name in args.bundled:
        scenario = load_scenario(resolve_scenario(name))
        W0 = api.run(scenario, seed=1).final.W
        base = parametrise(W0, planning_checker(scenario), profile="blend").duration
        print(f"| {name} | {scenario.n} | 0 | - | {len(W0)} | "
              f"{parametrise(W0, planning_checker(scenario), profile='snap').duration:.2f} | - | blend {base:.2f} s | - | - | - |",
              flush=True)
        chosen = [env.margins_for(scenario, level=level) for level in args.cost_levels]
        for margin in args.margins + chosen:
            margins = margin if isinstance(margin, dict) else {k: margin for k in env.SAFETY_KEYS}
            W = api.run(with_safety(scenario, margins), seed=1).final.W
            for allowance in (args.allowances if not isinstance(margin, dict) else [env.ALLOWANCE]):
                label = "/".join(f"{1000 * margins[k]:.0f}" for k in env.SAFETY_KEYS) + " mm" if isinstance(
                    margin, dict) else f"{margin:g}"
                timing_rules = planning_checker(with_safety(scenario, env.timing_margins(margins, allowance)))
                snap = parametrise(W, timing_rules, profile="snap").duration
                blend = parametrise(W, timing_rules, profile="blend").duration
                Ws = shortcut(W, timing_rules, rng=np.random.default_rng(2)).W
                snap_s = parametrise(Ws, timing_rules, profile="snap").duration
                print(f"| {name} | {scenario.n} | {label} | {allowance:g} | {len(W)} | {snap:.2f} | {snap / blend:.3f} "
                      f"| {snap / base:.3f} | {len(Ws)} | {snap_s:.2f} | {snap_s / base:.3f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    csv = lambda s: [x for x in s.split(",") if x]  # noqa: E731
    ap.add_argument("--vehicles", type=csv, default=list(VEHICLES))
    ap.add_argument("--controllers", type=csv, default=list(CONTROLLERS))
    ap.add_argument("--levels", type=csv, default=list(LEVELS))
    ap.add_argument("--draws", type=int, default=12, help="draws per level (calm: one)")
    ap.add_argument("--maps", type=int, default=6, help="generated maps (calibration) or maps to validate")
    ap.add_argument("--mavs", type=int, default=48, help="MAVs of the manoeuvres mission")
    ap.add_argument("--sources", type=csv, default=["manoeuvres", "plans"], help="manoeuvres, plans")
    ap.add_argument("--cache", type=Path, default=Path("out/calibration"))
    ap.add_argument("--out", type=Path, default=env.CALIBRATION)
    ap.add_argument("--binding-only", type=int, nargs=2, metavar=("FIRST", "COUNT"),
                    help="only the binding windows of these calibration maps' plans")
    ap.add_argument("--fly-only", action="store_true", help="fly and cache the missions, do not fit")
    ap.add_argument("--validate", action="store_true")
    ap.add_argument("--level", default="light", help="validation level")
    ap.add_argument("--target", type=float, default=env.DEFAULT_TARGET)
    ap.add_argument("--first", type=int, default=VALIDATION_SEEDS, help="first validation seed")
    ap.add_argument("--cost", action="store_true", help="mission time against blend on bundled maps")
    ap.add_argument("--bundled", type=csv, default=["corridor", "forest", "rooms", "forest-10"])
    ap.add_argument("--margins", type=lambda s: [float(x) for x in s.split(",") if x], default=[0.02, 0.04])
    ap.add_argument("--cost-levels", type=csv, default=[], help="also the margins margins_for chooses at these levels")
    ap.add_argument("--allowances", type=lambda s: [float(x) for x in s.split(",")], default=[0.01, 0.02])
    ap.add_argument("--baseline", action="store_true", help="also plan without margins for blend's time")
    args = ap.parse_args()
    for name, values, known in (("--vehicles", args.vehicles, VEHICLES), ("--controllers", args.controllers, CONTROLLERS),
                                ("--levels", args.levels + [args.level], tuple(LEVELS))):
        bad = [v for v in values if v not in known]
        if bad:
            sys.exit(f"bench_calibration: {name} {', '.join(bad)} unknown (known: {', '.join(known)})")
    if args.binding_only:
        first, count = args.binding_only
        for j in range(first, first + count):
            print(binding(CALIBRATION_SEEDS + j, args.cache), flush=True)
        return
    cost(args) if args.cost else validate(args) if args.validate else calibrate(args)


if __name__ == "__main__":
    main()
