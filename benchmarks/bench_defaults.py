"""Acceptance of the defaults (issue 22): the plain ``run`` flown on maps nobody tuned for.

Each map is drawn by :func:`swarmpath.scenario.generate.random_scenario` from its seed
(seeds from 26000 up: no test or other benchmark uses them; the family cycles with the
seed, 2-12 MAVs, radius, line of sight and the rest as the generator draws them), written
to ``OUT/maps/FAMILY-SEED.yaml`` and then taken as the command line takes it:

1. ``swarmpath run MAP --out DIR``: ``api.run(scenario)`` with no options, then
   ``api.time(..., profile="snap", compare=("stop", "blend"))`` as ``run`` does
   (``blend`` of the same path under the same rules gives the mission-time ratio), and
   the plan saved to ``OUT/plans/FAMILY-SEED.json``;
2. ``swarmpath simulate MAP DIR/plan.json --level calm``: the saved plan loaded back
   and flown once (``api.simulate``, the command's defaults: seed 0, crazyflie, integral,
   engine auto; one worker);
3. a reliability batch at ``--level`` (light, the default plans' level): ``--flights``
   draws in the batched engine, draw j exactly ``swarmpath simulate MAP DIR/plan.json
   --level light --seed j``'s disturbance and start errors.

One JSON line per map goes to ``OUT/results.jsonl`` as it ends, so a restart skips the
maps done. At the end a Markdown table: maps, maps flown clean in calm air (with the
Wilson interval), flights at the level, successes and their Wilson interval, the success
``meta.flight`` predicted against the measured, the mission time snap / blend, the run's
seconds; then every failing map with its seed and what broke (the rule, by how much,
where), with the commands that reproduce it. Run from the project root::

    nice -n 10 .venv/bin/python benchmarks/bench_defaults.py --maps 102 --workers 2 --out out/defaults
    .venv/bin/python benchmarks/bench_defaults.py --out out/defaults --summary   # the table of what is done
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # two worker processes on two cores: one thread each

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from swarmpath.scenario.generate import FAMILIES, random_scenario  # noqa: E402

#: First seed of the acceptance maps (22000-23xxx: the calibration and its validation; the
#: tests and other benchmarks use small seeds).
FIRST_SEED = 26000
#: Rule names of the flight judge and the slack that measures each (metrics.slacks_at).
SLACK_OF = {"obstacles": "clearance", "separation": "separation_slack", "localization": "range_slack"}


def map_mapping(seed: int) -> dict:
    """The scenario mapping of acceptance map ``seed``: its family cycles with the seed."""
    family = FAMILIES[seed % len(FAMILIES)]
    return random_scenario(np.random.default_rng(seed), family=family, mavs=(2, 12), name=f"{family}-{seed}")


class _Timeout(Exception):
    pass


def _alarm(signum, frame):  # pragma: no cover - only when a map overruns
    raise _Timeout()


def _violations(report, limit: int = 5) -> list[dict]:
    """The first episodes of a flight's report: rule, MAVs, time, place, detail."""
    return [{"rule": v.rule, "mavs": list(v.mavs), "t": round(v.time, 2), "until": round(v.until, 2),
             "place": [round(v.place[0], 2), round(v.place[1], 2)], "detail": v.detail}
            for v in report.violations[:limit]]


def _slacks(slacks: dict) -> dict:
    return {k: (None if v is None or not np.isfinite(v) else round(float(v), 5)) for k, v in slacks.items()}


def fly_map(seed: int, out: Path, *, level: str = "light", flights: int = 8, timeout_s: float = 0.0,
            calm_engine: str = "batched") -> dict:
    """Plan map ``seed`` as the plain ``swarmpath run``, fly it in calm air once and
    ``flights`` draws at ``level``; one JSON-able record (``status`` ok, error or timeout)."""
    import yaml

    from swarmpath import api
    from swarmpath.errors import SwarmpathError
    from swarmpath.files import write_atomic
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.simulation import Disturbance, judge, simulate_teams
    from swarmpath.timing.schedule import RUN_COMPARED

    mapping = map_mapping(seed)
    name = mapping["name"]
    team, cons = mapping["team"], mapping["constraints"]
    rec = {"seed": seed, "map": name, "family": name.rsplit("-", 1)[0], "mavs": len(team["start"]),
           "radius": team.get("mav_radius", 0.0), "line_of_sight": bool(cons.get("line_of_sight", False)),
           "localization": cons.get("localization", "connected"), "level": level, "status": "ok"}
    file = out / "maps" / f"{name}.yaml"
    file.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(file, yaml.safe_dump(mapping, default_flow_style=None, sort_keys=False, width=120))
    if timeout_s:
        signal.signal(signal.SIGPROF, _alarm)
        signal.setitimer(signal.ITIMER_PROF, timeout_s)  # CPU time: load elsewhere does not time a map out
    stage = "run"
    try:
        scenario = api.load_scenario(str(file))
        started = time.perf_counter()
        result = api.run(scenario)  # swarmpath run MAP --out DIR: no options (cli.RUN_DEFAULTS)
        timed = api.time(scenario, result, profile="snap", compare=RUN_COMPARED)
        rec["run_s"] = round(time.perf_counter() - started, 2)
        flight = timed.plan.meta["flight"]
        predicted = flight.get("predicted_success") or {}
        rec.update(snap_s=round(timed.timing.duration, 3), blend_s=round(timed.durations["blend"], 3),
                   stop_s=round(timed.durations["stop"], 3), profile=timed.plan.meta["timing"]["profile"],
                   fallback=timed.plan.meta["timing"].get("fallback"),
                   margins={k: round(v, 4) for k, v in flight["margins"].items()}, margin_source=flight["source"],
                   flight_level=flight["level"], predicted=predicted.get("p"),
                   predicted_interval=[predicted.get("low"), predicted.get("high")])
        plan_file = out / "plans" / f"{name}.json"
        plan_file.parent.mkdir(parents=True, exist_ok=True)
        api.save_plan(plan_file, timed.plan)
        plan = api.load_plan(plan_file, scenario)

        stage = "flights"
        started = time.perf_counter()
        path, _ = api.trajectory(scenario, plan)  # the plan's own pieces, as simulate flies them
        checker = FeasibilityChecker(scenario)
        calm_draw = Disturbance.draw_level(np.random.default_rng([0, 1]), "calm")
        seeds = list(range(flights))  # draw j: swarmpath simulate MAP DIR/plan.json --level LEVEL --seed j
        draws = [Disturbance.draw_level(np.random.default_rng([j, 1]), level) for j in seeds]
        rngs = [np.random.default_rng(j) for j in seeds]
        if calm_engine == "batched":  # calm air with the batch: one simulation (the engines agree to round-off)
            draws, rngs = [calm_draw] + draws, [np.random.default_rng(0)] + rngs
        flown = simulate_teams(scenario, path, draws, rngs=rngs, engine="batched", threads=1)
        if calm_engine == "batched":
            calm, flown = judge(flown[0], checker, scenario), flown[1:]
        else:  # swarmpath simulate MAP DIR/plan.json --level calm, its engine as the command picks it
            calm = api.simulate(scenario, plan, disturbance=calm_draw, seed=0, engine=calm_engine, workers=1,
                                controller="integral").report
        rec["calm"] = {"feasible": calm.feasible, "violations": len(calm.violations),
                       "rules": sorted({v.rule for v in calm.violations}), "first": _violations(calm),
                       "slacks": _slacks(calm.slacks), "planned_slacks": _slacks(calm.planned_slacks),
                       "engine": calm_engine}
        reports = [judge(f, checker, scenario) for f in flown]
        rec["batch"] = {"flights": flights, "ok": sum(r.feasible for r in reports),
                        "failed": [{"seed": j, "violations": len(r.violations), "rules": sorted({v.rule for v in r.violations}),
                                    "first": _violations(r, 2), "slacks": _slacks(r.slacks)}
                                   for j, r in zip(seeds, reports) if not r.feasible]}
        rec["flights_s"] = round(time.perf_counter() - started, 1)
    except _Timeout:
        rec.update(status="timeout", stage=stage, error=f"over {timeout_s:g} CPU s")
    except Exception as exc:  # noqa: BLE001 - a map that fails is reported, not fatal
        if isinstance(exc.__context__, _Timeout):
            rec.update(status="timeout", stage=stage, error=f"over {timeout_s:g} CPU s")
        else:
            tb = traceback.extract_tb(exc.__traceback__)
            where = "" if isinstance(exc, SwarmpathError) or not tb else f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}"
            rec.update(status="error", stage=stage, error=f"{type(exc).__name__}: {exc}{where}".replace("\n", " "))
    finally:
        if timeout_s:
            signal.setitimer(signal.ITIMER_PROF, 0)
    return rec


# ------------------------------------------------------------------ results file and summary


def load_results(file: Path) -> dict[int, dict]:
    """The records of ``file`` by seed (the last one of a seed wins); a torn last line is skipped."""
    done: dict[int, dict] = {}
    if file.exists():
        for line in file.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            done[int(rec["seed"])] = rec
    return done


def append_result(file: Path, rec: dict) -> None:
    """One line per map, flushed, so an interrupted run loses at most the map it was on (a
    line torn by a kill is ended first, so the next record stays whole)."""
    torn = file.exists() and file.stat().st_size and not file.read_bytes().endswith(b"\n")
    with open(file, "a", encoding="utf-8") as f:
        f.write(("\n" if torn else "") + json.dumps(rec, separators=(",", ":")) + "\n")
        f.flush()
        os.fsync(f.fileno())


def todo(first: int, maps: int, done) -> list[int]:
    """Seeds first .. first + maps - 1 not in ``done``."""
    return [s for s in range(first, first + maps) if s not in done]


def wilson(successes: int, n: int) -> tuple[float, float]:
    from swarmpath.experiments.reliability import wilson as interval

    return interval(successes, n)


def summarise(records: list[dict]) -> dict:
    """The acceptance figures of the records. A map whose run failed counts as a map not
    flown clean in calm air, and its batch as ``flights`` failed flights (the default plan
    did not exist to fly)."""
    maps = len(records)
    ok = [r for r in records if r["status"] == "ok" and "batch" in r]
    calm_clean = sum(r["calm"]["feasible"] for r in ok)
    per_map = max((r["batch"]["flights"] for r in ok), default=0)
    flights = sum(r["batch"]["flights"] for r in ok) + per_map * (maps - len(ok))
    successes = sum(r["batch"]["ok"] for r in ok)
    ratios = [r["snap_s"] / r["blend_s"] for r in ok if r.get("blend_s")]
    predicted = [r["predicted"] for r in ok if r.get("predicted") is not None]
    run_s = [r["run_s"] for r in records if r.get("run_s") is not None]
    failed = [f for r in ok for f in r["batch"]["failed"]]
    at_start = sum(f["violations"] == 1 and f["first"][0]["t"] == 0 for f in failed)
    out = {
        "maps": maps, "planned": len(ok), "calm_clean": calm_clean, "failed_flights": len(failed),
        "failed_at_start": at_start, "failed_maps": sum(bool(r["batch"]["failed"]) for r in ok),
        "calm_share": calm_clean / maps if maps else math.nan, "calm_interval": wilson(calm_clean, maps),
        "flights": flights, "successes": successes, "success": successes / flights if flights else math.nan,
        "interval": wilson(successes, flights),
        "predicted_mean": float(np.mean(predicted)) if predicted else math.nan, "predicted_maps": len(predicted),
        "measured_on_predicted": (sum(r["batch"]["ok"] for r in ok if r.get("predicted") is not None)
                                  / max(1, sum(r["batch"]["flights"] for r in ok if r.get("predicted") is not None))),
        "ratio_median": float(np.median(ratios)) if ratios else math.nan,
        "ratio_max": float(np.max(ratios)) if ratios else math.nan,
        "run_s_median": float(np.median(run_s)) if run_s else math.nan,
        "run_s_max": float(np.max(run_s)) if run_s else math.nan,
        "families": {f: sum(r["family"] == f for r in records) for f in FAMILIES},
        "mavs": [min((r["mavs"] for r in records), default=0), max((r["mavs"] for r in records), default=0)],
        "radius": [min((r["radius"] for r in records), default=0.0), max((r["radius"] for r in records), default=0.0)],
        "radius_zero": sum(r["radius"] == 0 for r in records),
        "line_of_sight": [sum(r["line_of_sight"] for r in records), sum(not r["line_of_sight"] for r in records)],
    }
    return out


def _pct(p: float) -> str:
    return f"{100 * p:.1f} %"


def table(s: dict, level: str) -> str:
    """The acceptance table (Markdown) of :func:`summarise`'s figures."""
    cl, ch = s["calm_interval"]
    lo, hi = s["interval"]
    rows = [
        "| maps | calm air: clean maps | Wilson 95 % | " f"{level}: flights | successes | Wilson 95 % "
        "| predicted (meta.flight, mean) | mission time snap / blend: median | max | run s: median | max |",
        "|" + "---:|" * 11,
        f"| {s['maps']} | {s['calm_clean']} ({_pct(s['calm_share'])}) | {_pct(cl)}-{_pct(ch)} | {s['flights']} "
        f"| {s['successes']} ({_pct(s['success'])}) | {_pct(lo)}-{_pct(hi)} | {_pct(s['predicted_mean'])} "
        f"(measured {_pct(s['measured_on_predicted'])}) | {s['ratio_median']:.3f} | {s['ratio_max']:.3f} "
        f"| {s['run_s_median']:.1f} | {s['run_s_max']:.1f} |",
    ]
    fam = ", ".join(f"{f} {k}" for f, k in s["families"].items())
    rows.append(f"\nmaps: {fam}; {s['mavs'][0]}-{s['mavs'][1]} MAVs; radius {s['radius'][0]:g}-{s['radius'][1]:g} m "
                f"({s['radius_zero']} at 0); line of sight on {s['line_of_sight'][0]}, off {s['line_of_sight'][1]}; "
                f"planned {s['planned']} of {s['maps']}; failed flights {s['failed_flights']} on "
                f"{s['failed_maps']} maps, {s['failed_at_start']} of them broke one rule once, from t = 0 (the start "
                f"errors)")
    return "\n".join(rows)


def _broke(v: dict, slacks: dict) -> str:
    key = SLACK_OF.get(v["rule"])
    by = f", least {key} {1000 * slacks[key]:.1f} mm" if key and slacks.get(key) is not None else ""
    return f"{v['rule']} MAVs {v['mavs']} t={v['t']}-{v['until']} s at ({v['place'][0]}, {v['place'][1]}): {v['detail']}{by}"


def start_slacks(seed: int) -> dict:
    """The slacks of map ``seed``'s start formation (metrics.slacks_at), m: a flight that
    breaks a rule at t = 0 began closer to it than the level's start errors."""
    from swarmpath import metrics
    from swarmpath.scenario.io import scenario_from_mapping

    scenario = scenario_from_mapping(map_mapping(seed))
    return dict(zip(metrics.SLACK_NAMES, map(float, metrics.slacks_at(scenario, scenario.team.start[None])[0])))


def failures(records: list[dict], out: Path, start=start_slacks) -> list[str]:
    """One line per failing map: its seed, what broke (the rule, the least slack flown, the
    start's slack of that rule) and the commands that reproduce it."""
    lines = []
    for r in sorted(records, key=lambda r: r["seed"]):
        file = out / "maps" / f"{r['map']}.yaml"
        head = f"- {r['map']} (seed {r['seed']}, {r['mavs']} MAVs, radius {r['radius']:g} m, line of sight " \
               f"{'on' if r['line_of_sight'] else 'off'})"
        if r["status"] != "ok":
            lines.append(f"{head}: {r['status']} in {r['stage']}: {r['error']}; reproduce: swarmpath run {file} --out DIR")
            continue
        calm, batch = r["calm"], r["batch"]
        if not calm["feasible"]:
            what = "; ".join(_broke(v, calm["slacks"]) for v in calm["first"][:3])
            lines.append(f"{head}: calm air {calm['violations']} violations ({', '.join(calm['rules'])}): {what}; "
                         f"reproduce: swarmpath run {file} --out DIR && swarmpath simulate {file} DIR/plan.json "
                         f"--out SIM --level calm")
        for f in batch["failed"]:
            what = "; ".join(_broke(v, f["slacks"]) for v in f["first"][:1])
            key = SLACK_OF.get(f["first"][0]["rule"]) if f["first"] else None
            if key:
                what += f" (the start's least {key} {1000 * start(r['seed'])[key]:.1f} mm)"
            lines.append(f"{head}: {r['level']} flight seed {f['seed']}: {f['violations']} violations "
                         f"({', '.join(f['rules'])}): {what} (predicted {r['predicted'] if r['predicted'] is None else round(r['predicted'], 4)}); "
                         f"reproduce: swarmpath run {file} --out DIR && swarmpath simulate {file} DIR/plan.json --out SIM "
                         f"--level {r['level']} --seed {f['seed']}")
    return lines


def progress_line(rec: dict, done: int, total: int) -> str:
    head = f"[{done}/{total}] {rec['map']}: {rec['mavs']} MAVs, r {rec['radius']:g}, los {'on' if rec['line_of_sight'] else 'off'}"
    if rec["status"] != "ok":
        return f"{head}: {rec['status']} ({rec['stage']}): {rec['error'][:160]}"
    calm = "clean" if rec["calm"]["feasible"] else f"{rec['calm']['violations']} violations ({', '.join(rec['calm']['rules'])})"
    p = rec.get("predicted")
    return (f"{head}: run {rec['run_s']:.0f} s, snap/blend {rec['snap_s'] / rec['blend_s']:.3f}; calm {calm}; "
            f"{rec['level']} {rec['batch']['ok']}/{rec['batch']['flights']} (predicted {'-' if p is None else f'{p:.3f}'}); "
            f"flights {rec['flights_s']:.0f} s")


def report(records: list[dict], out: Path, level: str, start=start_slacks) -> str:
    text = table(summarise(records), level)
    broke = failures(records, out, start)
    return text + ("\n\nfailing maps:\n" + "\n".join(broke) if broke else "\n\nno failing map")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=102, help="maps (seeds FIRST .. FIRST + MAPS - 1)")
    ap.add_argument("--first", type=int, default=FIRST_SEED, help=f"first seed ({FIRST_SEED})")
    ap.add_argument("--flights", type=int, default=8, help="flights per map at --level (8)")
    ap.add_argument("--level", default="light", help="the reliability batch's level (light, the default plans')")
    ap.add_argument("--calm-engine", choices=("batched", "auto", "per-mav"), default="batched",
                    help="calm air flown with the batch (batched, one simulation) or as simulate picks (auto)")
    ap.add_argument("--workers", type=int, default=2, help="processes, one map each (2)")
    ap.add_argument("--timeout", type=float, default=1800.0, help="CPU seconds per map (0: none)")
    ap.add_argument("--out", type=Path, default=Path("out/defaults"), help="maps, plans and results.jsonl")
    ap.add_argument("--summary", action="store_true", help="only the table of the results so far")
    args = ap.parse_args(argv)
    results = args.out / "results.jsonl"
    done = load_results(results)
    if not args.summary:
        args.out.mkdir(parents=True, exist_ok=True)
        seeds = todo(args.first, args.maps, done)
        total = args.maps
        print(f"{total} maps from seed {args.first}: {total - len(seeds)} done before, {len(seeds)} to go on "
              f"{args.workers} worker(s)", flush=True)
        options = {"level": args.level, "flights": args.flights, "timeout_s": args.timeout,
                   "calm_engine": args.calm_engine}
        count = total - len(seeds)
        started = time.perf_counter()

        def record(rec):
            nonlocal count
            count += 1
            append_result(results, rec)
            done[rec["seed"]] = rec
            print(progress_line(rec, count, total) + f" [{time.perf_counter() - started:.0f} s]", flush=True)

        if args.workers > 1:
            with ProcessPoolExecutor(args.workers) as pool:
                futures = [pool.submit(fly_map, s, args.out, **options) for s in seeds]
                for future in as_completed(futures):
                    record(future.result())
        else:
            for s in seeds:
                record(fly_map(s, args.out, **options))
    chosen = [done[s] for s in range(args.first, args.first + args.maps) if s in done]
    if not chosen:
        print("no results yet")
        return 0
    print()
    print(report(chosen, args.out, args.level))
    return 0


if __name__ == "__main__":
    sys.exit(main())
