"""Missions that adapt: a campaign over bundled and generated maps, random events, each level.

Every mission flies its map's plan (planned once per map and level before take-off, with the
margins the plain run chooses for the level: the tracking envelope's, capped at the start's
slack) in RotorPy (crazyflie, integral controller, a random draw of the level),
meets one to three random events (swarmpath.missions.generate.random_events, each drawn
against a dry run of the mission's own re-planning: obstacles that never appear on a MAV,
losses that leave a team that can still connect, goals the team can reach, winds), re-plans
in flight, and is judged (FORMATS.md: the flying MAVs keep rules 1 to 4 at every sample
and end at rest with the ideal coverage value of the remaining team). Missions fly in
batches, one engine for all their MAVs (``--engine``, the compiled one by default).

Prints: missions, successes, the 95 % Wilson interval, rules broken, re-plans per mission,
the re-plan latency distribution per team size (wall time in this warm process, and the
re-planning thread's CPU time: what it takes with a core of its own; median, 95th
percentile, max; all re-plans, and those that had to plan a new path), extra mission time
against the undisturbed plan, and every failed mission's reasons. The missions' commit
instants follow the CPU time by default (``--clock``): the machine is shared, and a
mission's outcome should not hang on other work's load. Rows go to ``--out`` (JSON lines) as batches finish; started
again with the same arguments, the campaign flies only the missions not there.

    .venv/bin/python benchmarks/bench_mission.py [--maps corridor,forest,rooms,forest-10,plaza-20]
        [--generated 18] [--levels light,moderate] [--missions 10] [--bundled-missions 12] [--batch 24] [--seed 0]
        [--out mission-campaign.jsonl]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from swarmpath.experiments.reliability import wilson
from swarmpath.missions.campaign import Planned, bundled_specs, fly_batch, generated_specs
from swarmpath.missions.loop import MissionOptions


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--maps", default="corridor,forest,rooms,forest-10,plaza-20", help="bundled maps ('' for none)")
    p.add_argument("--generated", type=int, default=18, help="random maps (3 to 20 MAVs), levels taking turns")
    p.add_argument("--levels", default="light,moderate")
    p.add_argument("--missions", type=int, default=10, help="missions per generated map")
    p.add_argument("--bundled-missions", type=int, default=12, help="missions per bundled map and level")
    p.add_argument("--batch", type=int, default=24, help="missions flown together")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--mavs", default="3,20", help="team sizes of the generated maps, inclusive")
    p.add_argument("--out", default="mission-campaign.jsonl")
    p.add_argument("--engine", default="auto")
    p.add_argument("--clock", choices=("wall", "cpu"), default="cpu",
                   help="a re-plan's time in mission time: its wall time, or its thread's CPU time (default: the "
                        "machine is shared, so a mission's outcome does not hang on other work's load)")
    args = p.parse_args(argv)
    levels = [x for x in args.levels.split(",") if x]
    maps = [x for x in args.maps.split(",") if x]
    mavs = tuple(int(x) for x in args.mavs.split(","))
    out = Path(args.out)
    done = {}
    if out.exists():
        for line in out.read_text().splitlines():
            r = json.loads(line)
            done[(r["label"], r["level"], r["seed"])] = r
    planned = Planned()
    started = time.perf_counter()
    print(f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the start")
    options = MissionOptions(clock=args.clock)
    specs = []
    for spec in itertools.chain(
            bundled_specs(maps, levels, args.bundled_missions, seed=args.seed, planned=planned, options=options),
            generated_specs(args.generated, levels, args.missions, seed=args.seed, mavs=mavs, planned=planned,
                            options=options)):
        specs.append(spec)
        print(f"  {spec.label} ({len(spec.scenario['team']['start'])} MAVs) {spec.level}: "
              f"{', '.join(e['kind'] for e in spec.events['events'])} ({time.perf_counter() - started:.0f} s)", flush=True)
    todo = [s for s in specs if (s.label, s.level, s.seed) not in done]
    print(f"{len(specs)} missions drawn ({len(todo)} to fly) in {time.perf_counter() - started:.0f} s "
          f"(plans before take-off {planned.wall:.0f} s); {len(planned.skipped)} generated maps skipped")
    for why in planned.skipped:
        print(f"  skipped {why}")
    rows = [done[(s.label, s.level, s.seed)] for s in specs if (s.label, s.level, s.seed) in done]
    # Missions of like length fly together (a batch lasts as long as its longest mission).
    todo.sort(key=lambda s: planned.duration(s.label, s.level))
    for k in range(0, len(todo), args.batch):
        batch = todo[k:k + args.batch]
        t0 = time.perf_counter()
        new = fly_batch(batch, planned, engine=args.engine, options=MissionOptions(clock=args.clock))
        with out.open("a") as fh:
            for r in new:
                fh.write(json.dumps(r) + "\n")
        rows += new
        bad = sum(not r["success"] for r in new)
        print(f"batch {k // args.batch + 1}: {len(batch)} missions, {sum(r['mavs'] for r in new)} MAVs, "
              f"{bad} failed, {time.perf_counter() - t0:.0f} s (load {os.getloadavg()[0]:.1f})", flush=True)
    print()
    print(table(summary(rows), rows))
    print(f"\nwall time {time.perf_counter() - started:.0f} s, load {os.getloadavg()[0]:.1f} at the end")
    return 0


def summary(rows: list[dict]) -> dict[str, Any]:
    """Missions, successes, Wilson interval, re-plans per mission, latency distributions (per
    team size: 3-10, 11-20, more) and extra mission time."""
    n = len(rows)
    ok = sum(r["success"] for r in rows)
    low, high = wilson(ok, n)
    out: dict[str, Any] = {"missions": n, "successes": ok, "rate": ok / n if n else 0.0, "wilson": (low, high),
                           "best_reported": sum(bool(r.get("best_reported")) and r["success"] for r in rows),
                           "rules_broken": sum(r["rules_broken"] for r in rows),
                           "replans_per_mission": float(np.mean([len(r["replans"]) for r in rows])) if rows else 0.0}
    classes = {"3-10": (3, 10), "11-20": (11, 20), "21+": (21, 10**9)}
    out["latency"] = {}
    for name, (a, b) in classes.items():
        lat = [p["latency"] for r in rows if a <= r["mavs"] <= b for p in r["replans"]]
        planned = [p["latency"] for r in rows if a <= r["mavs"] <= b for p in r["replans"] if p["outcome"] != "kept"]
        if lat:
            out["latency"][name] = {"replans": len(lat), "median": float(np.median(lat)),
                                    "p95": float(np.percentile(lat, 95)), "max": float(np.max(lat)),
                                    "planned": len(planned),
                                    "planned_median": float(np.median(planned)) if planned else None,
                                    "planned_p95": float(np.percentile(planned, 95)) if planned else None}
    extra = [r["extra_time"] for r in rows if r["extra_time"] is not None]
    if extra:
        out["extra_time"] = {"median": float(np.median(extra)), "p95": float(np.percentile(extra, 95)),
                             "max": float(np.max(extra))}
    out["failures"] = [{"label": r["label"], "level": r["level"], "seed": r["seed"], "reasons": r["reasons"]}
                       for r in rows if not r["success"]]
    return out


def table(s: dict, rows: list[dict]) -> str:
    lines = ["| missions | maps | successes | of them at the best reported | rate | 95 % Wilson | rules broken | "
             "re-plans / mission | worst deviation m |",
             "|---|---:|---:|---:|---:|---|---:|---:|---:|"]
    groups = [("all", rows)] + [(lvl, [r for r in rows if r["level"] == lvl]) for lvl in sorted({r["level"] for r in rows})]
    groups += [(kind, [r for r in rows if (r["label"].startswith("generated")) == (kind == "generated")])
               for kind in ("bundled", "generated")]
    for name, part in groups:
        if not part:
            continue
        g = summary(part)
        low, high = g["wilson"]
        lines.append(f"| {name} ({g['missions']}) | {len({r['label'] for r in part})} | {g['successes']} | {g['best_reported']} | "
                     f"{100 * g['rate']:.1f} % | {100 * low:.1f}-{100 * high:.1f} % | {g['rules_broken']} | "
                     f"{g['replans_per_mission']:.2f} | {max(r.get('worst_deviation', 0.0) for r in part):.3f} |")
    lines.append("")
    lines += ["| MAVs | re-plans | wall median s | p95 s | max s | CPU median s | p95 s | max s | new paths | their wall median s | p95 s |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, (a, b) in {"3-10": (3, 10), "11-20": (11, 20), "21+": (21, 10**9)}.items():
        reps = [p for r in rows if a <= r["mavs"] <= b for p in r["replans"]]
        if not reps:
            continue
        wall = np.array([p.get("wall", p["latency"]) for p in reps])
        cpu = np.array([p["cpu"] or 0.0 for p in reps])
        new = np.array([p.get("wall", p["latency"]) for p in reps if p["outcome"] != "kept"])
        q = lambda x, f: f"{f(x):.3f}" if x.size else "-"  # noqa: E731
        lines.append(f"| {name} | {len(reps)} | {q(wall, np.median)} | {q(wall, lambda x: np.percentile(x, 95))} | "
                     f"{q(wall, np.max)} | {q(cpu, np.median)} | {q(cpu, lambda x: np.percentile(x, 95))} | "
                     f"{q(cpu, np.max)} | {new.size} | {q(new, np.median)} | {q(new, lambda x: np.percentile(x, 95))} |")
    if "extra_time" in s:
        e = s["extra_time"]
        lines += ["", f"extra mission time against the undisturbed plan: median {e['median']:.2f} s, "
                      f"95th percentile {e['p95']:.2f} s, max {e['max']:.2f} s"]
    kinds = {}
    for r in rows:
        for p in r["replans"]:
            kinds.setdefault((p["trigger"], p["outcome"], p["strategy"]), 0)
            kinds[(p["trigger"], p["outcome"], p["strategy"])] += 1
    lines += ["", "re-plans by trigger, outcome and strategy: " +
              ", ".join(f"{t}/{o}/{st} {c}" for (t, o, st), c in sorted(kinds.items()))]
    if s["failures"]:
        lines += ["", "failed missions:"]
        lines += [f"- {f['label']} {f['level']} seed {f['seed']}: " + "; ".join(f["reasons"]) for f in s["failures"]]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
