"""Command line: argparse -> config objects -> stages -> output.

Exit codes: 0 success (``verify``: feasible), 1 ``verify`` found the plan infeasible,
2 bad input or an outcome the user must act on (one line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import sys
import time
from pathlib import Path

from swarmpath import __version__
from swarmpath.errors import SwarmpathError
from swarmpath.scenario.io import resolve_scenario
from swarmpath.scenario.model import SAFETY_KEYS


def _scenario(name: str):
    """``api.load_scenario`` of a command's SCENARIO argument; says when a folder of that
    name was passed over for the bundled scenario."""
    from swarmpath import api
    from swarmpath.scenario.io import is_shadowed_name

    if is_shadowed_name(name):
        print(f"swarmpath: {name}: using the bundled scenario '{name}' ({name}/ here is a folder, not a scenario "
              "file; give ./FILE.yaml for a file)", file=sys.stderr)
    return api.load_scenario(name)


def _verify(args: argparse.Namespace) -> int:
    from swarmpath import api

    scenario = _scenario(args.scenario)
    report = api.verify(scenario, api.load_plan(args.plan, scenario), with_margins=args.with_margins)
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report))
    return 0 if report["feasible"] else 1


#: ``run --thesis``: the thesis's own choices (Hobza 2015): its RRT alone (no descent steps,
#: each MAV steering to the sample itself), one route, Nelder-Mead with the planner's end
#: kept, no safety margins, constant speed. Flags given beside it still win.
THESIS = {"profile": "constant", "margins": "none", "fixed_end": True, "planner": "rrt", "routes": 1,
          "optimizer": "nelder-mead", "planner_options": {"guide": 0.0, "targets": "point"}}
#: What ``run`` does with no flags: the plan to fly (README: The pipeline).
RUN_DEFAULTS = {"profile": "snap", "margins": "auto", "fixed_end": False, "planner": "auto", "routes": None,
                "optimizer": "fast", "planner_options": {}}


def _run_choice(args: argparse.Namespace, key: str):
    """A run option: the flag given, else the thesis preset's with --thesis, else the default."""
    given = getattr(args, key, None)
    return given if given is not None else (THESIS if args.thesis else RUN_DEFAULTS)[key]


def _run(args: argparse.Namespace) -> int:
    import io

    import numpy as np

    from swarmpath import api
    from swarmpath.files import check_folder, staged_folder, write_atomic
    from swarmpath.pipeline import SmoothingConfig, summary_table
    from swarmpath.scenario.io import with_safety
    from swarmpath.timing.schedule import RUN_COMPARED

    scenario = with_safety(_scenario(args.scenario),
                           {k: getattr(args, k) for k in SAFETY_KEYS if getattr(args, k) is not None})
    check_folder(args.out)
    profile = _run_choice(args, "profile")
    smoothing = SmoothingConfig(min_points=args.min_points, shortcut_iterations=args.shortcut_iterations,
                                optimizer=_run_choice(args, "optimizer"), fixed_end=_run_choice(args, "fixed_end"))
    planner_options = {**_run_choice(args, "planner_options"),
                       **{k: getattr(args, k) for k in PLANNER_OPTIONS if getattr(args, k) is not None}}
    result = api.run(scenario, seed=args.seed, planner=planner_options, smoothing=smoothing,
                     planner_name=_run_choice(args, "planner"), routes=_run_choice(args, "routes"),
                     level=args.level, margins=_run_choice(args, "margins"), vehicle=args.vehicle,
                     controller=args.controller, check=args.check, progress=_stage_progress)
    timed = api.time(scenario, result, profile=profile, compare=RUN_COMPARED, progress=bool(args.check))
    plan, timing, durations = timed.plan, timed.timing, timed.durations
    plan.meta["tree_file"] = "tree.npz"
    final = result.final.W
    with staged_folder(args.out) as stage:
        api.save_plan(stage / "plan.json", plan)
        nodes, parent = result.tree
        buf = io.BytesIO()
        np.savez_compressed(buf, nodes=nodes, parent=parent)
        write_atomic(stage / "tree.npz", buf.getvalue())
        figure = None
        if not args.no_figure:
            from swarmpath.plots.paths import plan_figure

            figure = plan_figure(scenario, stage / "plan.png", final=final, raw=result.stage("raw").W,
                                 shortcut=result.stage("shortcut").W, tree=result.tree if args.tree else None,
                                 title=f"{scenario.name}: {scenario.n} MAVs, seed {args.seed}")
    out = Path(args.out)
    print(summary_table(result))
    fallback = plan.meta["timing"].get("fallback")
    timed_text = f"{profile} timing" if not fallback else f"{profile} timing refused, {fallback} instead:"
    print(f"coverage {plan.meta['coverage']:.3f}, coverage value {plan.meta['coverage_value']:.3f} m^2; "
          f"{timed_text} {timing.duration:.2f} s (stop {durations['stop']:.2f} s, blend {durations['blend']:.2f} s)")
    print(format_flight(plan.meta["flight"]))
    print(f"wrote {out / 'plan.json'}")
    if figure is not None:
        print(f"wrote {out / Path(figure).name}")
    return 0


def _percent(p: float) -> str:
    """A share in per cent with the digits that matter near 100 % (99.97 %, not 100.0 %; at
    most two decimals: > 99.99 % above that, 100 % only for 1)."""
    if p >= 1.0:
        return "100 %"
    if p > 0.9999:
        return "> 99.99 %"
    digits = min(2, max(1, math.ceil(-math.log10(1 - p)) - 1))
    return f"{100 * p:.{digits}f} %"


def format_flight(flight: dict) -> str:
    """What the plan was made to fly: the level, the margins and where they came from, the
    success the tracking envelope predicts, and that of the flights of ``--check``."""
    names = {"obstacle_margin": "obstacle", "separation_margin": "separation", "range_margin": "range"}
    where = {"scenario": "the scenario's", "envelope": "tracking envelope", "start": "the start's slack",
             "none": "none"}
    margins = ", ".join(f"{names[k]} {100 * v:.1f} cm" for k, v in flight["margins"].items())
    sources = sorted({where[flight["source"][k]] for k in flight["margins"]})
    predicted = flight.get("predicted_success") or {}
    if predicted.get("p") is None:
        chance = f"no prediction ({predicted.get('why', 'no calibration')})"
    else:
        low, high = _percent(predicted["low"]), _percent(predicted["high"])
        chance = (f"predicted success {_percent(predicted['p'])} per flight "
                  f"(95 % interval {low if low == high else f'{low} to {high}'})")
    flown = flight.get("check")
    if flown:
        chance += (f"; checked: {flown['successes']}/{flown['flights']} flights succeeded "
                   f"(95 % Wilson interval {_percent(flown['wilson_low'])} to {_percent(flown['wilson_high'])}, "
                   f"seed {flown['seed']})")
    return (f"flight: {flight['vehicle']}, {flight['controller']} controller, {flight['level']} level; margins "
            f"{margins} ({', '.join(sources)}); {chance}")


def _stage_progress(stage, route: int) -> None:
    """One line on stderr as each stage of ``run`` ends (the summary table follows on stdout)."""
    planner = f" ({stage.info['planner']}, seed {stage.info['seed']})" if stage.name == "raw" else ""
    print(f"  route {route + 1} {stage.name:9s}{planner}: {stage.configurations} configurations, "
          f"{stage.length:.2f} m, {stage.time_s:.2f} s", file=sys.stderr, flush=True)


def _experiment(args: argparse.Namespace) -> int:
    from swarmpath.experiments.runner import Experiment, run_batch
    from swarmpath.pipeline import PLANNERS, SmoothingConfig

    if args.trajectories < 1:
        raise SwarmpathError(f"--trajectories must be >= 1 (got {args.trajectories})")
    if args.repeats < 1:
        raise SwarmpathError(f"--repeats must be >= 1 (got {args.repeats})")
    smoothing = SmoothingConfig(min_points=args.min_points, shortcut_iterations=args.shortcut_iterations,
                                optimizer=args.optimizer, fixed_end=args.fixed_end)
    planner_options = {k: getattr(args, k) for k in PLANNER_OPTIONS if getattr(args, k) is not None}
    planners = [p.strip() for p in args.planner.split(",") if p.strip()]
    unknown = [p for p in planners if p not in PLANNERS]
    if unknown or not planners:
        raise SwarmpathError(f"--planner: unknown planner {(unknown or [args.planner])[0]!r} (known: {', '.join(PLANNERS)})")
    experiments = [Experiment(label=label, scenario_text=text, trajectories=args.trajectories, repeats=args.repeats,
                              seed=args.seed, planner_options=planner_options, smoothing=smoothing, planner=planner)
                   for label, text in _scenario_texts(args.scenarios) for planner in dict.fromkeys(planners)]
    counts = _run_batches(args, run_batch, experiments)
    print(f"{args.db}: {counts['runs']} runs done, {counts['skipped']} already there, {counts['failed']} failed")
    return 0


def _scenario_texts(names: list[str]) -> list[tuple[str, str]]:
    """(label, file text) of each scenario, validated here so errors name the file."""
    out = []
    for name in names:
        _scenario(name)
        path = resolve_scenario(name)
        out.append((str(path), path.read_text(encoding="utf-8")))
    return out


def _run_batches(args: argparse.Namespace, runner, batches) -> dict:
    """Open the database and the executor, run, and close both."""
    from swarmpath.experiments.executors import make_executor
    from swarmpath.experiments.store import open_store

    with open_store(args.db) as store:
        executor = make_executor(workers=args.workers, scheduler=args.scheduler)
        try:
            return runner(batches, store, executor, progress=not args.quiet)
        finally:
            executor.close()


def _reliability(args: argparse.Namespace) -> int:
    from swarmpath.experiments.reliability import Reliability, run_reliability
    from swarmpath.timing.profiles import PROFILES

    for name, value in (("--runs", args.runs), ("--plans", args.plans), ("--chunk", args.chunk)):
        if value < 1:
            raise SwarmpathError(f"{name} must be >= 1 (got {value})")
    if args.level is not None and args.severity is not None:
        raise SwarmpathError("give --level or --severity, not both")
    from swarmpath.simulation.disturbance import DEFAULT_LEVEL

    level = DEFAULT_LEVEL if args.level is None and args.severity is None else args.level  # the default is run's level
    severity = 1.0 if args.severity is None else args.severity
    if not 0 <= severity <= 1:
        raise SwarmpathError(f"--severity must be in [0, 1] (got {severity:g})")
    profiles = tuple(p.strip() for p in args.profiles.split(","))
    unknown = [p for p in profiles if p not in PROFILES]
    if unknown:
        raise SwarmpathError(f"--profiles: unknown profile {unknown[0]!r} (known: {', '.join(PROFILES)})")
    planner_options = {k: getattr(args, k) for k in PLANNER_OPTIONS if getattr(args, k) is not None}
    batches = [Reliability(label=label, scenario_text=text, plans=args.plans, runs=args.runs, profiles=profiles,
                           vehicle=args.vehicle, severity=severity, level=level, controller=args.controller,
                           seed=args.seed, chunk=args.chunk,
                           planner_options=planner_options)
               for label, text in _scenario_texts(args.scenarios)]
    counts = _run_batches(args, run_reliability, batches)
    print(f"{args.db}: {counts['runs']} flights done, {counts['skipped']} already there, {counts['failed']} failed")
    _print_successes(args.db, counts["experiments"])
    return 0


def _print_successes(db, experiment_ids: list[int], *, by_round: bool = False) -> None:
    """The success table of these experiments (report.success_table), as Markdown."""
    from swarmpath.experiments.report import markdown, success_table
    from swarmpath.experiments.store import open_store

    with open_store(db, must_exist=True) as store:
        header, rows = success_table(store, experiment_ids, by_round=by_round)
    print(markdown(header, rows))


def _robust(args: argparse.Namespace) -> int:
    from swarmpath.experiments.executors import make_executor
    from swarmpath.experiments.robust import Robust, run_robust, write_outputs
    from swarmpath.experiments.store import open_store

    (label, text), = _scenario_texts([args.scenario])
    planner_options = {k: getattr(args, k) for k in PLANNER_OPTIONS if getattr(args, k) is not None}
    b = Robust(label=label, scenario_text=text, level=args.level, target=args.target, vehicle=args.vehicle,
               controller=args.controller, profile=args.profile, seed=args.seed, calibration=args.calibration,
               max_flights=args.max_flights, alpha=args.alpha, rounds=args.rounds, factor=args.factor,
               allowance=args.allowance,
               max_length_cost=args.max_length_cost, chunk=args.chunk, planner_options=planner_options)
    from swarmpath.files import make_folder

    out = make_folder(args.out)
    db = args.db or out / "robust.sqlite"
    with open_store(db) as store:
        executor = make_executor(workers=args.workers, scheduler=args.scheduler)
        try:
            result = run_robust(b, store, executor, progress=not args.quiet)
        finally:
            executor.close()
        eid = store.experiment(key=b.key, kind="robust", scenario=Path(b.label).stem, scenario_text=b.scenario_text,
                               config=b.config)
    files = write_outputs(b, result, out, figures=not args.no_figure)
    m = result["margins"]
    print(f"{result['scenario']}: {result['level']} level, {result['vehicle']}, round {result['round']} margins "
          f"obstacle {m['obstacle_margin']:.3f} m, separation {m['separation_margin']:.3f} m, range {m['range_margin']:.3f} m")
    print(f"  {result['successes']}/{result['flights']} confirming flights succeeded ({100 * result['success']:.1f} %, "
          f"95 % Wilson interval {100 * result['wilson_low']:.1f}-{100 * result['wilson_high']:.1f} %); "
          f"length cost {100 * result['length_cost']:+.1f} %, duration cost {100 * result['duration_cost']:+.1f} % "
          f"({100 * result['duration_cost_blend']:+.1f} % against blend); {result['total_flights']} flights in "
          f"{len(result['rounds'])} rounds, {result['wall_time_s']:.0f} s")
    print(f"  target {args.target}: " + ("reached" if result["reached"] else f"NOT reached: {result['reason']}"))
    _print_successes(db, [eid], by_round=True)
    for f in files:
        print(f"wrote {f}")
    return 0 if result["reached"] else 1


def _report(args: argparse.Namespace) -> int:
    from swarmpath.experiments.report import reliability_summary, summary, write_report
    from swarmpath.experiments.store import open_store
    from swarmpath.files import make_folder

    with open_store(args.db, must_exist=True) as store:
        out = make_folder(args.out)
        files = write_report(store, out, trajectory=args.trajectory)
        tables = [summary(store), reliability_summary(store)]
        if args.html:
            from swarmpath.replay.report_page import write_html_report

            files.append(write_html_report(store, out, files, trajectory=args.trajectory))
    for header, rows in tables:
        if rows:
            print(" | ".join(header))
            for row in rows:
                print(" | ".join(str(c) for c in row))
    print(f"wrote {len(files)} files to {out}")
    return 0


def _pair(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers as X,Y (got {text!r})") from None
    return x, y


def _simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from swarmpath import api
    from swarmpath.files import check_folder, staged_folder
    from swarmpath.plots.flight import flight_figures
    from swarmpath.simulation import Disturbance, save_flight, summarise

    scenario, plan = _load_feasible(args)
    check_folder(args.out)
    disturbance = Disturbance(wind=args.wind, gust=args.gust, gust_frequency=args.gust_frequency,
                              gust_spread=args.gust_spread, start_offset=args.start_offset,
                              mass_error=args.mass_error, mass_spread=args.mass_spread)
    if args.level is not None:
        if disturbance != Disturbance():
            raise SwarmpathError("give --level or the disturbance fields (--wind, --gust, ...), not both")
        disturbance = Disturbance.draw_level(np.random.default_rng([args.seed, 1]), args.level)
    # Per-MAV stepping splits the team over processes: a 3-MAV minute flies in about 7 s on 2 cores.
    workers = args.workers or min(os.cpu_count() or 1, scenario.n)
    started = time.perf_counter()
    say = (lambda text: None) if args.quiet else (lambda text: print(f"simulate: {text}", file=sys.stderr, flush=True))
    say(f"flying {scenario.n} MAVs ({args.vehicle}, {args.engine} engine) ...")
    sim = api.simulate(scenario, plan, vehicle=args.vehicle, disturbance=disturbance, seed=args.seed,
                       profile=args.profile, engine=args.engine, workers=workers, controller=args.controller)
    flight, report = sim.flight, sim.report
    say(f"flown and judged {flight.t[-1]:.1f} s of flight in {time.perf_counter() - started:.1f} s")
    profile = flight.meta.get("profile") or args.profile or plan.meta.get("timing", {}).get("profile", "pieces")
    result = summarise(report, flight, scenario, profile=profile, seed=args.seed)
    with staged_folder(args.out) as stage:
        save_flight(stage, flight, result)
        say("figures" + ("" if args.no_animation else " and the animation"))
        with _frames_bar(not args.quiet and not args.no_animation) as frame:
            figures = flight_figures(flight, scenario, stage, report=report, animate=not args.no_animation,
                                     progress=frame)
    state = "no violation" if result["feasible"] else f"{result['n_violations']} violations"
    air = f"{args.level} level" if args.level else ("calm air" if disturbance.is_calm else "wind")
    print(f"{scenario.name}: {args.vehicle}, {profile} profile, {args.controller} controller, {air}, "
          f"{result['duration']:.1f} s flown: {state}")
    sep_t = result["min_separation_time"]
    print(f"  min separation  {result['min_separation']:.3f} m (planned {result['planned_min_separation']:.3f} m, "
          f"limit {scenario.constraints.min_separation:g} m) at t={sep_t:.2f} s, MAVs {result['min_separation_pair']}")
    print(f"  localized       {100 * result['localized_share']:.1f} % of the time")
    if result.get("min_clearance") is not None:
        print(f"  min clearance   {result['min_clearance']:.3f} m to obstacles")
    errors = ", ".join(f"{e:.3f}" for e in result["max_tracking_error"])
    print(f"  tracking error  max per MAV [m]: {errors}")
    for v in result["violations"][:10]:
        print(f"  - {v['text']}")
    for f in ["flight.npz", "flight.json", *(Path(f).name for f in figures)]:
        print(f"wrote {Path(args.out) / f}")
    return 0 if result["feasible"] else 1


def _mission(args: argparse.Namespace) -> int:
    from swarmpath import api

    scenario = _scenario(args.scenario)
    options = {"engine": args.engine} | ({"latency": args.latency} if args.latency is not None else {})
    result = api.mission(scenario, args.events, level=args.level, seed=args.seed, out=args.out,
                         figures=not args.no_figure, progress=_line_progress, **options)
    v = result.verdict
    m = result.options.safety
    print(f"{scenario.name}: {scenario.n} MAVs, {args.level} level, margins {m.obstacle_margin:g} / "
          f"{m.separation_margin:g} / {m.range_margin:g} m; plan {result.undisturbed_duration:.1f} s, "
          f"{_count(len(result.events), 'event')}, {_count(len(result.replans), 're-plan')}")
    extra = f", {result.extra_time:+.1f} s against the plan" if result.extra_time is not None else ""
    print(f"  {'success' if v.success else 'FAILED'}: coverage value {v.coverage_value:.3f} of the ideal "
          f"{v.ideal_value:.3f} m^2, flown {result.flight.t[-1]:.1f} s{extra}")
    for reason in v.reasons:
        print(f"  - {reason}")
    print(f"wrote {Path(args.out) / 'mission.json'} and the plans, the flight and the figures beside it")
    return 0 if v.success else 1


def _count(k: int, what: str) -> str:
    return f"{k} {what}{'' if k == 1 else 's'}"


def _line_progress(text: str) -> None:
    """One line on stderr as a long command goes (the summary follows on stdout)."""
    print(f"  {text}", file=sys.stderr, flush=True)


def _plot(args: argparse.Namespace) -> int:
    import numpy as np

    from swarmpath import api
    from swarmpath.plots.paths import plan_figure

    scenario = _scenario(args.scenario)
    plan = api.load_plan(args.plan, scenario)
    tree = None
    if args.tree:
        tree_file = Path(args.plan).parent / plan.meta.get("tree_file", "tree.npz")
        if not tree_file.exists():
            raise SwarmpathError(f"{tree_file}: no such file (written by swarmpath run beside plan.json)")
        with np.load(tree_file) as data:
            tree = (data["nodes"], data["parent"])
    meta = plan.meta
    raw = np.asarray(meta["raw_path"]) if "raw_path" in meta else None
    short = np.asarray(meta["shortcut_path"]) if "shortcut_path" in meta else None
    out = Path(args.out) if args.out else Path(args.plan).with_suffix(".png")
    print(f"wrote {plan_figure(scenario, out, final=plan.waypoints, raw=raw, shortcut=short, tree=tree)}")
    return 0


PLANNER_OPTIONS = ("step", "branching", "heading_spread", "iterations", "coverage_start", "goal_bias")


def _time(args: argparse.Namespace) -> int:
    from swarmpath import api

    scenario, plan = _load_feasible(args)
    timed = api.time(scenario, plan, profile=args.profile, dt=args.dt)
    out = Path(args.out or args.plan)
    api.save_plan(out, timed.plan)
    print(format_durations(scenario.name, timed.durations, args.profile))
    print(f"wrote {out} ({len(timed.plan.samples_t)} samples, {args.dt:g} s apart)")
    if args.figures:
        from swarmpath.files import make_folder
        from swarmpath.plots.timing import timing_figures

        for f in timing_figures(timed.timing.path, scenario, make_folder(args.figures), label=args.profile):
            print(f"wrote {f}")
    return 0


def _is_mission(args: argparse.Namespace) -> bool:
    """Whether ``args.plan`` is a mission (its folder or mission.json) rather than a plan file."""
    from swarmpath.missions.files import is_mission_file

    if not is_mission_file(args.plan):
        return False
    if getattr(args, "flight", None):
        raise SwarmpathError("--flight: a mission replays its own flight")
    return True


def _export(args: argparse.Namespace) -> int:
    from swarmpath import api

    if _is_mission(args):
        print(api.export_mission(_scenario(args.scenario), args.plan, args.out, format=args.format, dt=args.dt).summary)
        return 0
    scenario, plan = _load_feasible(args)
    flight = _load_flight_arg(args, scenario)
    files = api.export_plan(scenario, plan, args.out, format=args.format, flight=flight, dt=args.dt,
                            profile=args.profile, tolerance=args.tolerance, uris=args.uris)
    print(files.summary)
    return 0


def _view(args: argparse.Namespace) -> int:
    from swarmpath import api
    from swarmpath.replay.html import write_page

    if _is_mission(args):
        replay = api.mission_replay(_scenario(args.scenario), args.plan, dt=args.dt)
        print(f"wrote {write_page(replay, Path(args.out))}")
        return 0
    scenario, plan = _load_plan(args)  # an infeasible plan is shown, its violations marked
    flight = _load_flight_arg(args, scenario)
    replay = api.replay_of(scenario, plan, profile=args.profile, flight=flight, dt=args.dt)
    print(f"wrote {write_page(replay, Path(args.out))}")
    for source, what in (("waypoints", "the waypoint path is infeasible"), ("trajectory", "the timed trajectory is infeasible"),
                         ("flight", "the flight broke the rules")):
        found = [m for m in replay.marks if m.source == source]
        if found:
            print(f"{args.flight if source == 'flight' else args.plan}: {what} ({len(found)} violation"
                  f"{'s' if len(found) > 1 else ''}, first: {found[0].text}); the page marks them", file=sys.stderr)
    return 0


@contextlib.contextmanager
def _frames_bar(shown: bool):
    """A progress bar over an animation's frames (on stderr), as a ``progress(frame, frames)``."""
    from tqdm import tqdm

    bar = tqdm(total=0, unit="frame", desc="animation", disable=not shown, dynamic_ncols=True, leave=False)

    def frame(i: int, frames: int) -> None:
        bar.total = frames
        bar.update(i - bar.n)

    try:
        yield frame
    finally:
        bar.close()


def _load_flight_arg(args: argparse.Namespace, scenario=None):
    """The flight of ``--flight DIR`` (flight.npz and flight.json of ``swarmpath simulate``), or None;
    with ``scenario``, refused unless it is a flight of that scenario's team."""
    if not getattr(args, "flight", None):
        return None
    from swarmpath.simulation.flight import load_flight

    return load_flight(args.flight, scenario)


def _load_plan(args: argparse.Namespace):
    """Scenario and plan from ``args.scenario`` and ``args.plan``."""
    from swarmpath import api

    scenario = _scenario(args.scenario)
    return scenario, api.load_plan(args.plan, scenario)


def _load_feasible(args: argparse.Namespace):
    """Scenario and plan from ``args.scenario`` and ``args.plan``; the plan's waypoints must be feasible."""
    from swarmpath.geometry.feasibility import FeasibilityChecker

    scenario, plan = _load_plan(args)
    found = FeasibilityChecker(scenario).violations(plan.waypoints)
    if found:
        raise SwarmpathError(f"{args.plan}: the waypoint path is infeasible ({found[0]}); nothing timed")
    return scenario, plan


def format_durations(name: str, durations: dict, chosen: str) -> str:
    """Mission duration per profile, with the ratio to ``stop``."""
    stop = durations["stop"]
    lines = [f"{name}: mission duration by profile (ratio to stop)"]
    for p, d in durations.items():
        mark = "  <- written" if p == chosen else ""
        lines.append(f"  {p:9s} {d:9.2f} s  {d / stop:6.3f}{mark}")
    return "\n".join(lines)


def _metres(value: float | None, missing: str = "undefined") -> str:
    return f"{missing:>10}" if value is None else f"{value:10.3f} m"


def format_report(report: dict) -> str:
    """A short human-readable verification summary."""
    bound = report["lower_bound"]
    bound_text = "unreachable" if bound is None else f"{bound:10.3f} m"
    ratio = report["length"] / bound if bound else float("nan")
    state = "feasible" if report["feasible"] else f"INFEASIBLE ({len(report['violations'])} violations)"
    lines = [
        f"{report['scenario']}: {state} - {report['mavs']} MAVs, {report['configurations']} configurations"
        + (f", {report['samples']} samples" if report.get("samples") else ""),
        f"  length          {report['length']:10.3f} m",
        f"  lower bound     {bound_text}   (length / lower bound {ratio:.3f})",
        f"  ideal-end bound {_metres(report.get('lower_bound_ideal_end'), 'none')}"
        + (f"   (length / ideal-end bound {report['length'] / report['lower_bound_ideal_end']:.3f})"
           if report.get("lower_bound_ideal_end") else ""),
        f"  clearance       {_metres(report.get('clearance'))}",
        f"  separation slack{_metres(report.get('separation_slack'))}",
        f"  range slack     {_metres(report.get('range_slack'))}",
        f"  coverage        {report['coverage']:10.3f}",
        f"  coverage value  {report['coverage_value']:10.3f} m^2",
    ]
    if report.get("duration") is not None:
        lines.append(f"  duration        {report['duration']:10.3f} s")
    shown = report["violations"][:20]
    lines += [f"  - {v}" for v in shown]
    if len(report["violations"]) > len(shown):
        lines.append(f"  ... and {len(report['violations']) - len(shown)} more")
    return "\n".join(lines)


def _batch_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--db", required=True, help="SQLite results database (created if missing)")
    p.add_argument("--seed", type=int, default=0, help="base seed")
    p.add_argument("--workers", type=int, help="local worker processes (default: CPU count; 0 runs inline)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _planner_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("planner (override the scenario's planner: section)")
    g.add_argument("--step", type=float, help="step length d of every MAV, m (default 1.0)")
    g.add_argument("--branching", type=int, help="candidate steps per MAV, the thesis's BF (default 5)")
    g.add_argument("--heading-spread", dest="heading_spread", type=float,
                   help="half fan of candidate headings, rad (default pi/4)")
    g.add_argument("--iterations", type=int, help="iteration budget (default 6000)")
    g.add_argument("--coverage-start", dest="coverage_start", type=int,
                   help="first iteration of the coverage phase (default 0)")
    g.add_argument("--goal-bias", dest="goal_bias", type=float, help="share of samples drawn in goal areas (default 0)")


def _smoothing_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("smoothing")
    g.add_argument("--min-points", type=int, default=3, help="stop shortcutting at this many configurations (3)")
    g.add_argument("--shortcut-iterations", type=int, default=1000, help="shortcut attempts (1000)")
    g.add_argument("--optimizer", choices=("fast", "nelder-mead"), default="fast",
                   help="length minimiser: fast (constrained, certified) or the thesis's nelder-mead")
    g.add_argument("--fixed-end", action="store_true",
                   help="keep the planner's final configuration (the thesis); by default the end moves back "
                        "as far as its coverage value and the rules allow")


def _smoothing_choices_from_presets(p: argparse.ArgumentParser) -> None:
    """``run``'s --optimizer and --fixed-end default to None: the default or --thesis decides."""
    p.set_defaults(optimizer=None, fixed_end=None)


def _scenario_and_plan(p: argparse.ArgumentParser, plan_help: str) -> None:
    p.add_argument("scenario", help="scenario file (YAML or JSON) or bundled scenario name")
    p.add_argument("plan", help=plan_help)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarmpath",
        description="Feasible, synchronized trajectories for teams of cooperating MAVs.",
    )
    parser.add_argument("--version", action="version", version=f"swarmpath {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from swarmpath.scenario.model import MARGIN_CHOICES
    from swarmpath.simulation.disturbance import DEFAULT_LEVEL, LEVELS
    from swarmpath.simulation.options import CONTROLLERS, ENGINES, VEHICLES
    from swarmpath.timing.profiles import PROFILES, profiles_help

    LEVEL_NAMES = tuple(LEVELS)
    LEVEL_HELP = ("named disturbances: calm; light (wind up to 1.5 m/s, gusts 0.5 m/s, start errors 3 cm, mass "
                  "+-5 %%); moderate (3 m/s, 1 m/s, 5 cm, +-10 %%); strong (6 m/s, 2 m/s, 20 cm, +-20 %%)")

    p = sub.add_parser("run", help="plan, shortcut and minimise; write DIR/plan.json and DIR/plan.png")
    p.add_argument("scenario", help="scenario file (YAML or JSON) or bundled scenario name")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same plan)")
    p.add_argument("--planner", choices=("auto", "rrt", "deploy"),
                   help="rrt (the thesis's) or deploy (a formation of ideal coverage reached along shortest "
                        "paths; falls back to rrt where it finds no path); auto (default): deploy first, then an "
                        "RRT route only where deploy's plan ends short of the ideal coverage value or is longer "
                        "than 1.10 x the ideal-end bound")
    p.add_argument("--routes", type=int,
                   help="candidate routes: the planner's, then RRT paths of derived seeds, each shortcut and "
                        "minimised; the best certified one is kept (default: at most 2 with auto, else 1)")
    _planner_options(p)
    _smoothing_options(p)
    g = p.add_argument_group("the flight the plan is made for")
    g.add_argument("--level", choices=LEVEL_NAMES, default=DEFAULT_LEVEL,
                   help=LEVEL_HELP + f" (default {DEFAULT_LEVEL})")
    g.add_argument("--margins", choices=MARGIN_CHOICES,
                   help="auto (default): the safety margins the scenario leaves out come from the vehicle's "
                        "tracking envelope at --level; none: they are 0")
    g.add_argument("--vehicle", choices=VEHICLES, default="crazyflie", help="the vehicle's envelope (crazyflie)")
    g.add_argument("--controller", choices=CONTROLLERS, default="integral", help="its controller's (integral)")
    g.add_argument("--check", type=int, default=0, metavar="N",
                   help="fly N draws of --level through the timed plan and print the successes with their 95 %% "
                        "Wilson interval (default 0: no flights; needs RotorPy)")
    g.add_argument("--thesis", action="store_true",
                   help="the thesis's own choices: its RRT alone, one route, Nelder-Mead with the planner's end, "
                        "no margins, constant speed (flags given beside it win)")
    g = p.add_argument_group("safety (override the scenario's safety: section), m")
    for key in SAFETY_KEYS:
        g.add_argument(f"--{key.replace('_', '-')}", dest=key, type=float, help=f"safety.{key}")
    g = p.add_argument_group("timing and output")
    g.add_argument("--profile", choices=PROFILES, help="speed profile: " + profiles_help("snap"))
    g.add_argument("--tree", action="store_true", help="draw the RRT tree in plan.png")
    g.add_argument("--no-figure", action="store_true", help="do not draw plan.png")
    _smoothing_choices_from_presets(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("simulate", help="fly a plan with RotorPy quadrotor dynamics and judge the flight")
    _scenario_and_plan(p, "plan file (its waypoints are timed with --profile)")
    p.add_argument("--out", required=True, metavar="DIR", help="flight.npz, flight.json and figures go here")
    p.add_argument("--vehicle", choices=("crazyflie", "hummingbird"), default="crazyflie")
    p.add_argument("--profile", choices=PROFILES,
                   help="re-time the plan with a profile: " + profiles_help() + "; default: fly the plan's own pieces")
    p.add_argument("--seed", type=int, default=0, help="seed of start offsets and mass errors (and of the --level draw)")
    p.add_argument("--controller", choices=CONTROLLERS, default="integral",
                   help="RotorPy's SE3Control as it is (plain), fed drag, jerk and snap (feedforward), "
                        "and with integral action (integral, default)")
    p.add_argument("--level", choices=LEVEL_NAMES, help=LEVEL_HELP + "; one draw, seeded by --seed")
    g = p.add_argument_group("disturbances, expert (instead of --level; defaults: calm air, exact hardware)")
    g.add_argument("--wind", type=_pair, default=(0.0, 0.0), metavar="WX,WY", help="constant wind, m/s (speed <= 10)")
    g.add_argument("--gust", type=_pair, default=(0.0, 0.0), metavar="AX,AY", help="sinusoidal gust amplitudes, m/s (<= 5)")
    g.add_argument("--gust-frequency", type=float, default=0.2, help="gust frequency, Hz (0.01 to 2; 0.2)")
    g.add_argument("--gust-spread", type=float, default=0.0, help="per-MAV gust phase spread, share of a period (0 to 1)")
    g.add_argument("--start-offset", type=float, default=0.0, help="std of each MAV's start error, m (0 to 0.5)")
    g.add_argument("--mass-error", type=float, default=0.0, help="mass error of every MAV, fraction (-0.3 to 0.3)")
    g.add_argument("--mass-spread", type=float, default=0.0, help="per-MAV uniform mass error, fraction (0 to 0.3)")
    g = p.add_argument_group("engine")
    g.add_argument("--engine", choices=ENGINES, default="auto",
                   help="compiled (RotorPy's model and controller in Numba; auto), RotorPy per-MAV stepping, or batched (torch)")
    g.add_argument("--workers", type=int, help="processes splitting the MAVs (default: CPU count, at most one per MAV)")
    g.add_argument("--no-animation", action="store_true", help="skip flight.gif")
    g.add_argument("--quiet", action="store_true", help="no progress lines or bar")
    p.set_defaults(func=_simulate)

    p = sub.add_parser("mission", help="fly a plan in the simulator, meet the events of a file and re-plan in "
                                       "flight; write DIR/mission.json, the plans, the flight and figures")
    p.add_argument("scenario", help="scenario file (YAML or JSON) or bundled scenario name")
    p.add_argument("--events", required=True, metavar="FILE", help="events file (swarmpath.events/1)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--level", choices=LEVEL_NAMES, default=DEFAULT_LEVEL, help=LEVEL_HELP + f" ({DEFAULT_LEVEL})")
    p.add_argument("--seed", type=int, default=0, help="seed of the disturbance draw and the planners")
    p.add_argument("--engine", choices=ENGINES, default="auto",
                   help="compiled (RotorPy's model and controller in Numba, stepped chunk by chunk; auto), RotorPy "
                        "per-MAV stepping, or batched (torch)")
    p.add_argument("--latency", type=float, help="expert: every re-plan takes this many seconds of mission time "
                                                 "(reproducible runs) instead of its measured wall time")
    p.add_argument("--no-figure", action="store_true", help="do not draw the figures")
    p.set_defaults(func=_mission)

    p = sub.add_parser("experiment", help="batch runs of the thesis's protocol, stored in SQLite (resumable)")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files or bundled names")
    p.add_argument("--trajectories", type=int, default=20, help="planner seeds per map (20)")
    p.add_argument("--repeats", type=int, default=10, help="shortcut + minimise repeats per trajectory (10)")
    p.add_argument("--planner", default="rrt", metavar="NAMES",
                   help="planners to compare, comma-separated: rrt (default), deploy; one experiment each")
    _batch_options(p)
    _smoothing_options(p)
    _planner_options(p)
    p.set_defaults(func=_experiment)

    p = sub.add_parser("reliability", help="fly planned missions under random disturbances; success statistics in SQLite")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files or bundled names")
    p.add_argument("--runs", type=int, default=200, help="flights per plan and profile (200)")
    p.add_argument("--plans", type=int, default=1, help="planner seeds per map (1)")
    p.add_argument("--profiles", default="constant,stop,blend", help="timing profiles, comma-separated")
    p.add_argument("--vehicle", choices=("crazyflie", "hummingbird"), default="crazyflie")
    p.add_argument("--level", choices=LEVEL_NAMES,
                   help=LEVEL_HELP + f" (default {DEFAULT_LEVEL}, the level run plans for, unless --severity is given)")
    p.add_argument("--controller", choices=CONTROLLERS, default="integral",
                   help="flight controller (see simulate --help; integral)")
    p.add_argument("--severity", type=float,
                   help="expert: disturbance severity in [0, 1] instead of a level: at 1 wind up to 6 m/s, gusts up to 2 m/s, 0.2 m start "
                        "errors, +-20 %% mass error")
    p.add_argument("--chunk", type=int, default=1, help="flights simulated together per task (1)")
    _batch_options(p)
    _planner_options(p)
    p.set_defaults(func=_reliability)

    p = sub.add_parser("robust", help="safety margins from flown deviations, re-planned until fresh flights "
                                      "confirm a success rate (Wilson lower bound) in wind")
    p.add_argument("scenario", help="scenario file (YAML or JSON) or bundled scenario name")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="plan.json, robust.json, figures and the flights database (robust.sqlite) go here")
    p.add_argument("--level", choices=LEVEL_NAMES, default=DEFAULT_LEVEL,
                   help=LEVEL_HELP + f" (default {DEFAULT_LEVEL}, the level run plans for)")
    p.add_argument("--target", type=float, default=0.99,
                   help="the Wilson lower bound (95 %%) of the success rate to confirm (0.99)")
    p.add_argument("--vehicle", choices=("crazyflie", "hummingbird"), default="crazyflie")
    p.add_argument("--controller", choices=CONTROLLERS, default="integral", help="flight controller (integral)")
    p.add_argument("--profile", choices=PROFILES, default="snap", help="timing profile flown: " + profiles_help("snap"))
    p.add_argument("--db", help="results database (default DIR/robust.sqlite); a re-run skips the flights stored")
    p.add_argument("--seed", type=int, default=0, help="planner seed and base of the disturbance draws")
    p.add_argument("--workers", type=int, help="local worker processes (default: CPU count; 0 runs inline)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--no-figure", action="store_true", help="do not draw the figures")
    g = p.add_argument_group("stopping rule (README: robust)")
    g.add_argument("--calibration", type=int, default=60,
                   help="flights a round measures the deviations on before its margins may grow (60)")
    g.add_argument("--max-flights", type=int, default=600, help="flights per round at most (600)")
    g.add_argument("--alpha", type=float, default=0.05,
                   help="the largest chance of confirming a plan whose success rate is only the target (0.05)")
    g.add_argument("--rounds", type=int, default=5, help="rounds (plans) at most (5)")
    g.add_argument("--factor", type=float, default=1.25, help="margins = factor x the deviations' quantile + allowance (1.25)")
    g.add_argument("--allowance", type=float, default=0.02,
                   help="m the timing may use of each margin, so snap flies corners instead of stopping (0.02)")
    g.add_argument("--max-length-cost", type=float, default=0.25, help="give up beyond this length cost (0.25)")
    g.add_argument("--chunk", type=int, default=1, help="flights simulated together per task (1)")
    _planner_options(p)
    p.set_defaults(func=_robust)

    p = sub.add_parser("report", help="tables (Markdown, CSV) and figures from a results database")
    p.add_argument("db", help="SQLite results database")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--trajectory", type=int, default=0, help="trajectory shown in the Table 5.1 layout (0)")
    p.add_argument("--html", action="store_true",
                   help="also DIR/report.html: tables, figures and a replay of that trajectory, self-contained")
    p.set_defaults(func=_report)

    p = sub.add_parser("plot", help="draw a plan over its map (PNG)")
    _scenario_and_plan(p, "plan file")
    p.add_argument("--tree", action="store_true", help="also draw the RRT tree (tree.npz beside the plan)")
    p.add_argument("--out", help="PNG file (default: the plan's name with .png)")
    p.set_defaults(func=_plot)

    p = sub.add_parser("verify", help="check a plan exactly against its scenario and print its metrics")
    _scenario_and_plan(p, "plan file (JSON, swarmpath.plan/1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--with-margins", action="store_true",
                   help="judge the rules tightened by the scenario's safety margins (what run plans with)")
    p.set_defaults(func=_verify)

    p = sub.add_parser("time", help="time a plan: fill its times and samples (docs/formats.md)")
    _scenario_and_plan(p, "plan file; rewritten in place unless --out is given")
    p.add_argument("--profile", choices=PROFILES, default="snap", help=profiles_help("snap"))
    p.add_argument("--dt", type=float, default=0.05, help="sample spacing, s (at most 0.05)")
    p.add_argument("--out", help="write the timed plan here instead")
    p.add_argument("--figures", metavar="DIR", help="also draw speed/acceleration and pair distances")
    p.set_defaults(func=_time)

    from swarmpath.export import FORMATS

    p = sub.add_parser("export", help="export a timed plan for real fleets (csv, mrs, crazyswarm, cflib) or Foxglove (mcap)")
    _scenario_and_plan(p, "plan file, or a mission's folder or mission.json (--format mcap)")
    p.add_argument("--format", required=True, choices=FORMATS)
    p.add_argument("--out", required=True, metavar="DIR", help="folder for one file per MAV (mcap: SCENARIO.mcap)")
    p.add_argument("--profile", choices=PROFILES, help="re-time the plan with a profile: " + profiles_help()
                   + "; default: the plan's own pieces, else meta.timing's profile, else snap")
    p.add_argument("--dt", type=float, help="sample spacing for csv (0.05 s), mrs (0.2 s) and mcap (0.05 s)")
    p.add_argument("--flight", metavar="FLIGHT_DIR", help="mcap: also the flown team (a swarmpath simulate --out folder)")
    p.add_argument("--tolerance", type=float, metavar="M",
                   help="crazyswarm, cflib: the largest distance of a re-fit to the plan, m (0.001)")
    p.add_argument("--uris", metavar="TEMPLATE|FILE",
                   help="cflib: radio URIs, a template with {id} (1 to n) or a file of one URI a line "
                        "(radio://0/80/2M/E7E7E7E7{id:02X})")
    p.set_defaults(func=_export)

    p = sub.add_parser("view", help="one self-contained HTML page replaying a plan (and a flight of it)")
    _scenario_and_plan(p, "plan file, or a mission (the folder of swarmpath mission --out, or its mission.json)")
    p.add_argument("--out", required=True, metavar="PAGE", help="the HTML file to write")
    p.add_argument("--flight", metavar="FLIGHT_DIR", help="also the flown team (a swarmpath simulate --out folder)")
    p.add_argument("--profile", choices=PROFILES, help="re-time the plan with a profile: " + profiles_help()
                   + "; default: the plan's own pieces, else meta.timing's profile, else snap")
    p.add_argument("--dt", type=float, default=0.05, help="frame spacing, s (0.05)")
    p.set_defaults(func=_view)
    return parser


#: API arguments whose flag is not ``--`` and the name with dashes for underscores.
FLAGS = {"planner_name": "--planner"}


def error_text(exc: SwarmpathError) -> str:
    """The message of an error, the API argument it names (``exc.key``) put as its flag:
    stage code names keys, only the command line knows flags."""
    text = str(exc)
    for key in exc.keys:
        flag = FLAGS.get(key, "--" + key.replace("_", "-"))
        text = re.sub(rf"(?<![\w.-]){re.escape(key)}(?![\w-])", flag, text, count=1)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SwarmpathError as exc:
        print(f"swarmpath: error: {error_text(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("swarmpath: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``swarmpath verify ... | head``): quiet, as Unix tools are.
        # Point stdout at /dev/null so the interpreter's final flush cannot raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
