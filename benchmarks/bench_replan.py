"""Re-plan latency without flight: dry-run missions, every re-plan's wall and CPU time.

Each mission flies its map's plan in the ``reference`` engine (every MAV on its reference
exactly, no simulation), meets one to three random events
(:func:`swarmpath.missions.generate.random_events`, drawn against the map's undisturbed plan:
drawing needs no dry runs) and re-plans as in flight, commit instants following the CPU
time; the benchmark records every re-plan's wall time, its thread's CPU time, its trigger,
outcome and strategy. Maps: the bundled ones and generated ones, in three bands of team
size (3-10, 11-20 and 40-60 MAVs). Each worker process is warmed up first (a mission per
event kind on a small map: Numba's kernels compiled, caches filled), so no compilation is
counted.

The missions (maps, levels, events, the plans before take-off) are drawn once and written
to ``--specs`` (JSON lines); ``--redraw FILE --kinds goal,obstacle`` draws new events on
another file's maps and plans (the kinds that make the team plan new paths).
``--compare OTHER_TREE`` flies the same missions with this tree's code and another
checkout's (e.g. ``git worktree add /tmp/old main``) in two worker processes that take turns
mission by mission, so both see the same load, and prints the two tables.
``--profile`` flies them in this process under cProfile (CPU time) and prints the slowest
re-plans and where the re-plans' time goes.

    .venv/bin/python benchmarks/bench_replan.py [--maps corridor,forest,rooms,forest-10,plaza-20,fields-50]
        [--generated 3,2,1] [--missions 3] [--levels light] [--seed 0] [--kinds K,...] [--redraw FILE]
        [--specs replan-specs.jsonl] [--out replan-rows.jsonl] [--compare OTHER_TREE] [--profile] [--only MAPS]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

BANDS = {"3-10": (3, 10), "11-20": (11, 20), "40-60": (40, 60)}
#: Generated maps' sides per band, m (a larger team needs a larger map).
SIZES = {"3-10": (15.0, 30.0), "11-20": (15.0, 30.0), "40-60": (30.0, 50.0)}


def draw(args) -> list[dict]:
    """The missions: bundled maps and generated maps per band, each with random events drawn
    against the map's undisturbed plan (a fixed forecast: no dry runs to draw them, so
    drawing costs little; a later event may then meet a team that re-planned elsewhere)."""
    from swarmpath.errors import SwarmpathError
    from swarmpath.files import read_mapping
    from swarmpath.missions.campaign import Planned, _h
    from swarmpath.missions.generate import random_events
    from swarmpath.missions.loop import MissionOptions
    from swarmpath.plans import plan_to_mapping
    from swarmpath.scenario.generate import random_scenario
    from swarmpath.scenario.io import load_scenario, resolve_scenario, scenario_from_mapping

    levels = [x for x in args.levels.split(",") if x]
    planned = Planned()
    maps = []  # (label, mapping, scenario)
    for name in (x for x in args.maps.split(",") if x):
        path = resolve_scenario(name)
        maps.append((name, dict(read_mapping(path)), load_scenario(path)))
    for (band, mavs), count in zip(BANDS.items(), (int(x) for x in args.generated.split(","))):
        made = k = 0
        while made < count:
            label = f"generated-{band}-{args.seed}-{k}"
            mapping = random_scenario(np.random.default_rng([args.seed, 7, _band_seed(band), k]), mavs=mavs,
                                      size=SIZES[band], name=label)
            k += 1
            print(f"  planning {label} ({len(mapping['team']['start'])} MAVs)", file=sys.stderr, flush=True)
            scenario = scenario_from_mapping(mapping, label=label)
            try:
                for level in levels:
                    planned.get(label, scenario, MissionOptions(level=level))
            except SwarmpathError as exc:
                print(f"  skipped {label}: {exc}", file=sys.stderr)
                continue
            maps.append((label, mapping, scenario))
            made += 1
    specs = []
    started = time.perf_counter()
    for label, mapping, scenario in maps:
        for level in levels:
            options = MissionOptions(level=level)
            plan = planned.get(label, scenario, options)
            stored = plan_to_mapping(replace(plan, samples_t=None, samples_positions=None))
            margin = min(options.safety.margins.values())
            t = np.linspace(0.0, float(plan.times[-1]), int(np.ceil(plan.times[-1] / 0.1)) + 1)
            trace = (t, _path(plan).evaluate(t))
            for j in range(args.missions):
                rng = np.random.default_rng([args.seed, _h(label), _h(level), j])
                seed = int(rng.integers(2**31))
                events = random_events(rng, mapping, trace, margin=margin, kinds=kinds(args))
                specs.append({"label": label, "scenario": mapping, "level": level, "seed": seed, "events": events,
                              "plan": stored})
                print(f"  {label} ({scenario.n} MAVs) {level}: {', '.join(e['kind'] for e in events['events'])} "
                      f"({time.perf_counter() - started:.0f} s)", flush=True, file=sys.stderr)
    return specs


def with_plans(specs: list[dict]) -> None:
    """Each mission's plan before take-off (its map's at its level, made once), in the mission's ``plan``."""
    from swarmpath.missions.campaign import Planned
    from swarmpath.missions.loop import MissionOptions
    from swarmpath.plans import plan_to_mapping
    from swarmpath.scenario.io import scenario_from_mapping

    planned = Planned()
    for spec in specs:
        if "plan" not in spec:
            scenario = scenario_from_mapping(spec["scenario"], label=spec["label"])
            plan = planned.get(spec["label"], scenario, MissionOptions(level=spec["level"]))
            spec["plan"] = plan_to_mapping(replace(plan, samples_t=None, samples_positions=None))


def kinds(args) -> tuple[str, ...]:
    from swarmpath.missions.generate import EVENT_KINDS

    return tuple(x for x in args.kinds.split(",") if x) or EVENT_KINDS


def redraw(args) -> list[dict]:
    """New events (``--kinds``, ``--missions`` per map and level) on the maps and plans of
    the missions in ``args.redraw`` (their plans made already)."""
    from swarmpath.missions.campaign import _h
    from swarmpath.missions.generate import random_events
    from swarmpath.missions.loop import MissionOptions
    from swarmpath.plans import plan_from_mapping
    from swarmpath.scenario.io import scenario_from_mapping

    maps = {}
    for line in Path(args.redraw).read_text().splitlines():
        spec = json.loads(line)
        maps.setdefault((spec["label"], spec["level"]), spec)
    specs = []
    for (label, level), spec in maps.items():
        scenario = scenario_from_mapping(spec["scenario"], label=label)
        plan = plan_from_mapping(spec["plan"], scenario)
        margin = min(MissionOptions(level=level).safety.margins.values())
        t = np.linspace(0.0, float(plan.times[-1]), int(np.ceil(plan.times[-1] / 0.1)) + 1)
        trace = (t, _path(plan).evaluate(t))
        for j in range(args.missions):
            rng = np.random.default_rng([args.seed, _h(label), _h(level), j, 1])
            seed = int(rng.integers(2**31))
            events = random_events(rng, spec["scenario"], trace, margin=margin, kinds=kinds(args))
            specs.append({**spec, "seed": seed, "events": events})
            print(f"  {label} ({scenario.n} MAVs) {level}: {', '.join(e['kind'] for e in events['events'])}",
                  flush=True, file=sys.stderr)
    return specs


def _path(plan):
    from swarmpath.timing.pieces import Piece, pieces_to_path

    return pieces_to_path([Piece(float(T), np.asarray(C, dtype=float)) for T, C in plan.pieces])


def _band_seed(band: str) -> int:
    return 1000 * list(BANDS).index(band)


def warm_up() -> None:
    """A small mission per event kind, dry: compiles the kernels and fills the caches."""
    from swarmpath.missions.events import events_from_mapping
    from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions, initial_plan
    from swarmpath.scenario.io import scenario_from_mapping
    from swarmpath.scenario.model import Safety

    strip = {"name": "strip", "world": {"bounds": [0, 0, 16, 8], "obstacles": [[[7, 0], [8, 0], [8, 3.5], [7, 3.5]]],
                                        "goal_areas": [[[12.5, 2], [15.5, 2], [15.5, 6], [12.5, 6]]]},
             "team": {"start": [[1, 3], [2, 3], [1.5, 4]]}, "constraints": {"min_separation": 0.5, "max_range": 3.0}}
    scenario = scenario_from_mapping(strip, label="strip")
    options = MissionOptions(level="calm", margins=Safety(0.1, 0.1, 0.1), latency=0.2, engine="reference")
    plan = initial_plan(scenario, options)
    events = [[{"t": 2.0, "kind": "obstacle", "polygon": [[5.4, 2.5], [6.6, 2.5], [6.6, 5.5], [5.4, 5.5]],
                "warning": 1.5}],
              [{"t": 2.5, "kind": "lose", "mav": 2}],
              [{"t": 3.0, "kind": "goal", "goal_areas": [[[10, 5], [13, 5], [13, 7.5], [10, 7.5]]]}],
              [{"t": 2.0, "kind": "wind", "wind": [0.0, 1.5], "duration": 3.0}]]
    for e in events:
        run = MissionRun(scenario, events_from_mapping({"events": e}, scenario), options=options, initial=plan)
        fly_missions([run], engine="reference", judged=False)


def fly(spec: dict) -> dict:
    """One mission dry; its re-plans (trigger, outcome, strategy, wall s, cpu s) and whether it held."""
    from swarmpath.missions.events import events_from_mapping
    from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions
    from swarmpath.plans import plan_from_mapping
    from swarmpath.scenario.io import scenario_from_mapping

    scenario = scenario_from_mapping(spec["scenario"], label=spec["label"])
    options = MissionOptions(level=spec["level"], clock="cpu", engine="reference")
    plan = plan_from_mapping(spec["plan"], scenario)
    run = MissionRun(scenario, events_from_mapping(spec["events"], scenario), options=options, seed=spec["seed"],
                     initial=plan)
    fly_missions([run], engine="reference", judged=False)
    return {"label": spec["label"], "mavs": scenario.n, "level": spec["level"], "seed": spec["seed"],
            "events": [e["kind"] for e in spec["events"]["events"]], "held": run.holding is not None,
            "replans": [{"trigger": r.trigger, "t": r.t, "outcome": r.outcome, "strategy": r.strategy, "wall": r.wall,
                         "cpu": r.cpu, "steps": r.steps, "detail": r.detail} for r in run.replans]}


def worker() -> int:
    """Read missions (JSON lines) on stdin, one at a time; write each one's row on stdout."""
    warm_up()
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        print(json.dumps(fly(json.loads(line))), flush=True)
    return 0


def table(rows: list[dict], title: str = "") -> list[str]:
    out = [f"| {title or 'MAVs'} | re-plans | new paths | wall median s | p95 s | max s | CPU median s | p95 s | max s |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, (a, b) in BANDS.items():
        reps = [p for r in rows if a <= r["mavs"] <= b for p in r["replans"]]
        if not reps:
            continue
        wall = np.array([p["wall"] for p in reps])
        cpu = np.array([p["cpu"] for p in reps])
        new = sum(p["outcome"] == "replanned" for p in reps)
        out.append(f"| {name} | {len(reps)} | {new} | {np.median(wall):.3f} | {np.percentile(wall, 95):.3f} | "
                   f"{wall.max():.3f} | {np.median(cpu):.3f} | {np.percentile(cpu, 95):.3f} | {cpu.max():.3f} |")
    return out


def by_strategy(rows: list[dict]) -> list[str]:
    groups: dict = {}
    for r in rows:
        for p in r["replans"]:
            groups.setdefault((p["trigger"], p["outcome"], p["strategy"]), []).append(p["cpu"])
    out = ["| trigger | outcome | strategy | re-plans | CPU median s | p95 s | max s |", "|---|---|---|---:|---:|---:|---:|"]
    for (t, o, s), c in sorted(groups.items()):
        c = np.array(c)
        out.append(f"| {t} | {o} | {s} | {c.size} | {np.median(c):.3f} | {np.percentile(c, 95):.3f} | {c.max():.3f} |")
    steps: dict = {}
    for r in rows:
        for p in r["replans"]:
            for k, v in (p["steps"] or {}).items():
                steps.setdefault(k, []).append(v)
    if steps:
        out += ["", "the new paths' wall s per step (total; median, max): " + ", ".join(
            f"{k} {np.sum(v):.2f} ({np.median(v):.3f}, {np.max(v):.3f})" for k, v in steps.items())]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--maps", default="corridor,forest,rooms,forest-10,plaza-20,fields-50", help="bundled maps")
    p.add_argument("--generated", default="3,2,1", help="generated maps per band (3-10, 11-20, 40-60 MAVs)")
    p.add_argument("--missions", type=int, default=3, help="missions per map and level")
    p.add_argument("--levels", default="light")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--specs", default="replan-specs.jsonl", help="the missions, drawn once (JSON lines)")
    p.add_argument("--out", default="replan-rows.jsonl", help="each mission's re-plans (JSON lines)")
    p.add_argument("--compare", default=None, help="another checkout whose code flies the same missions")
    p.add_argument("--profile", action="store_true", help="fly in this process under cProfile, print the re-plans' profile")
    p.add_argument("--kinds", default="", help="event kinds drawn (default all: obstacle, lose, goal, wind)")
    p.add_argument("--redraw", default=None, help="draw new events on the maps and plans of this missions file")
    p.add_argument("--only", default="", help="fly only the missions of these maps (comma-separated labels)")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        return worker()
    specs_path = Path(args.specs)
    if not specs_path.exists():
        specs = redraw(args) if args.redraw else draw(args)
        tmp = specs_path.with_suffix(".tmp")
        tmp.write_text("".join(json.dumps(s) + "\n" for s in specs))
        tmp.replace(specs_path)
    specs = [json.loads(x) for x in specs_path.read_text().splitlines()]
    if not all("plan" in s for s in specs):  # the plans before take-off, made once, flown by both trees
        with_plans(specs)
        tmp = specs_path.with_suffix(".tmp")
        tmp.write_text("".join(json.dumps(s) + "\n" for s in specs))
        tmp.replace(specs_path)
    if args.only:
        specs = [s for s in specs if s["label"] in args.only.split(",")]
    print(f"{len(specs)} missions; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the start", flush=True)
    if args.profile:
        return profile(specs)
    here = str(Path(__file__).resolve().parents[1])
    trees = {"this": here} if args.compare is None else {"old": str(Path(args.compare).resolve()), "new": here}
    rows = fly_side_by_side(specs, trees)
    with Path(args.out).open("w") as fh:
        for name, part in rows.items():
            for r in part:
                fh.write(json.dumps({"tree": name, **r}) + "\n")
    for name, part in rows.items():
        print(f"\n{name} ({trees[name]}):")
        print("\n".join(table(part)))
        print()
        print("\n".join(by_strategy(part)))
    print(f"\nload {os.getloadavg()[0]:.1f} at the end")
    return 0


def fly_side_by_side(specs: list[dict], trees: dict[str, str]) -> dict[str, list[dict]]:
    """Each tree's worker flies every mission, the workers taking turns mission by mission."""
    workers = {}
    for name, tree in trees.items():
        env = {**os.environ, "PYTHONPATH": tree}
        workers[name] = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--worker"], cwd=tree, env=env,
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for w in workers.values():
        json.loads(w.stdout.readline())  # warmed up
    rows: dict = {name: [] for name in trees}
    started = time.perf_counter()
    for k, spec in enumerate(specs):
        for name, w in workers.items():
            w.stdin.write(json.dumps(spec) + "\n")
            w.stdin.flush()
            rows[name].append(json.loads(w.stdout.readline()))
        worst = {n: max((p["cpu"] for p in r[-1]["replans"]), default=0.0) for n, r in rows.items()}
        print(f"  {k + 1}/{len(specs)} {spec['label']} ({rows[name][-1]['mavs']} MAVs): slowest re-plan CPU "
              + ", ".join(f"{n} {v:.3f} s" for n, v in worst.items())
              + f" ({time.perf_counter() - started:.0f} s, load {os.getloadavg()[0]:.1f})", flush=True)
    for w in workers.values():
        w.stdin.close()
        w.wait()
    return rows


def profile(specs: list[dict]) -> int:
    import cProfile
    import pstats

    from swarmpath.missions.loop import MissionRun

    warm_up()
    prof = cProfile.Profile(time.process_time)  # CPU time: the machine is shared
    original = MissionRun._replan

    def profiled(self, *a, **k):
        prof.enable()
        try:
            return original(self, *a, **k)
        finally:
            prof.disable()

    MissionRun._replan = profiled
    rows = [fly(spec) for spec in specs]
    slowest = sorted(((p["cpu"], r["label"], r["seed"], p) for r in rows for p in r["replans"]), key=lambda x: -x[0])
    for cpu, label, seed, p in slowest[:8]:
        print(f"{cpu:.3f} s CPU: {label} seed {seed}, {p['trigger']} at t={p['t']:.2f} s, {p['outcome']} "
              f"{p['strategy']}: {p['detail'][:160]}")
    print("\n".join(table(rows)))
    print()
    print("\n".join(by_strategy(rows)))
    if not any(r["replans"] for r in rows):
        return 0
    stats = pstats.Stats(prof)
    stats.sort_stats("cumulative").print_stats(45)
    stats.sort_stats("tottime").print_stats(25)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
