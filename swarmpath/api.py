"""The Python API, the one place the stages are put together (docs/api.md).

The command line, the experiments and the benchmarks are its clients::

    import swarmpath

    scenario = swarmpath.load_scenario("corridor")   # Scenario
    result = swarmpath.run(scenario, seed=0)         # pipeline.RunResult: raw, shortcut, minimised
    timed = swarmpath.time(scenario, result)         # TimedPlan: plan (a plan file), timing (TimingResult)
    report = swarmpath.verify(scenario, timed)       # dict, as ``swarmpath verify --json``
    swarmpath.save_plan("plan.json", timed.plan)

Errors name the API's arguments (``routes``, ``profile``) and the scenario's keys; the
command line maps the arguments to its flags. ``import swarmpath`` imports none of this
until a name is used (``swarmpath.__getattr__``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Callable, Union

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.pipeline import Progress, RunResult, SmoothingConfig, check_start, planning_checker
from swarmpath.plans import MAX_SAMPLE_DT, Plan, load_plan, save_plan
from swarmpath.scenario.model import Scenario
from swarmpath.simulation.disturbance import DEFAULT_LEVEL
from swarmpath.timing.parametrise import TimingResult
from swarmpath.timing.profiles import PROFILES

__all__ = ["load_scenario", "scenario_to_mapping", "load_plan", "save_plan", "run", "flight_margins", "plan", "smooth",
           "time", "verify", "simulate",
           "view", "replay_of", "export_plan", "trajectory", "mission", "mission_replay", "export_mission", "TimedPlan",
           "SimulationResult", "PlanLike"]


@dataclass(frozen=True)
class TimedPlan:
    """What :func:`time` returns: ``plan``, the timed plan (``times``, ``pieces``,
    ``samples``, ``meta.timing``; save it with :func:`save_plan`); ``timing``, the timing
    stage's :class:`~swarmpath.timing.parametrise.TimingResult` (``timing.path`` is the
    :class:`~swarmpath.timing.trajectory.TimedPath`); ``durations``, the mission duration
    of the profile and of those compared, s."""

    plan: Plan
    timing: TimingResult
    durations: Mapping[str, float]


@dataclass(frozen=True)
class SimulationResult:
    """What :func:`simulate` returns: the :class:`~swarmpath.simulation.Flight` and its
    :class:`~swarmpath.simulation.FlightReport`."""

    flight: Any
    report: Any


#: Anything that holds a joint waypoint path.
PlanLike = Union[Plan, TimedPlan, RunResult, np.ndarray]


def load_scenario(source: str | os.PathLike | Mapping) -> Scenario:
    """A scenario from a YAML or JSON file, a bundled scenario's name (``"corridor"``), or a
    mapping with the file's structure (docs/formats.md, :func:`scenario_to_mapping`); its start
    configuration judged feasible by the checker.

    A file of the name wins over a bundled scenario; a folder of the name does not (it is no
    scenario file).

    Raises
    ------
    SwarmpathError
        naming the file (or ``<scenario>``) and the offending key.
    """
    from swarmpath.scenario import io

    if isinstance(source, Mapping):
        scenario = io.scenario_from_mapping(source)
    else:
        scenario = io.load_scenario(io.resolve_scenario(os.fspath(source)))
    return check_start(scenario)


def scenario_to_mapping(scenario: Scenario) -> dict:
    """The mapping of a scenario's file (docs/formats.md), to edit and load again with
    :func:`load_scenario`, which validates it on the way back::

        data = swarmpath.scenario_to_mapping(swarmpath.load_scenario("forest"))
        data["team"]["mav_radius"] = 0.05
        scenario = swarmpath.load_scenario(data)
    """
    from swarmpath.scenario.io import scenario_to_mapping as to_mapping

    return to_mapping(scenario)


def run(scenario: Scenario, *, seed: int = 0, planner: Mapping | None = None,
        smoothing: SmoothingConfig = SmoothingConfig(), planner_name: str = "auto",
        routes: int | None = None, level: str = DEFAULT_LEVEL, margins: str = "auto", vehicle: str = "crazyflie",
        controller: str = "integral", check: int = 0, progress: Progress | None = None) -> RunResult:
    """Plan, shortcut and minimise, as ``swarmpath run``: the plan to fly at ``level``.

    Parameters
    ----------
    scenario : Scenario
    seed : the planner's seed (the shortcut stage draws from ``seed + 1``)
    planner : overrides of the scenario's ``planner:`` section (step, branching, iterations, ...)
    smoothing : :class:`~swarmpath.pipeline.SmoothingConfig` (min_points, shortcut_iterations,
        optimizer, fixed_end)
    planner_name : ``auto``, ``rrt`` or ``deploy``
    routes : candidate routes (``None``: chosen with the planner)
    level : the disturbance level the plan is made to fly in (calm, light, moderate, strong)
    margins : ``auto``: the safety margins the scenario leaves out are chosen from the
        tracking envelope of ``vehicle`` with ``controller`` at ``level``
        (:func:`flight_margins`); ``none``: they are 0. Margins the scenario gives are kept.
    vehicle, controller : what will fly the plan (the calibration's entry)
    check : draws of ``level`` to fly once the plan is timed (0: none, so ``run`` stays fast):
        :func:`time` of the result flies them (:func:`check`, seeded by ``seed``) and puts
        their count in ``meta.flight.check``
    progress : called with each :class:`~swarmpath.pipeline.Stage` as it ends and its route's index

    Returns
    -------
    RunResult
        ``stages`` (raw, shortcut, minimised; each ``W`` (r, n, 2) m, length, time_s),
        ``final``, ``lower_bound`` m, ``lower_bound_ideal_end`` m, ``tree``, ``scenario``
        (the problem solved: its margins are the ones kept), ``options`` (with ``flight``:
        the level, the margins and where each came from).
    """
    from dataclasses import replace

    from swarmpath import pipeline

    from swarmpath.scenario.io import with_safety

    if isinstance(check, bool) or not isinstance(check, (int, np.integer)) or check < 0:
        raise SwarmpathError(f"check must be a whole number of flights >= 0 (got {check!r})", key="check")
    solved, flight = flight_margins(scenario, level=level, margins=margins, vehicle=vehicle, controller=controller)
    checker = planning_checker(solved)
    stop = None
    if solved.team.is_moving:  # brake to rest (timing's certified first piece), plan from the stop
        from swarmpath.timing.continuation import continuation

        stop = continuation(solved, checker).stop
        if not checker.is_valid_motion(np.asarray(solved.team.start, dtype=float), stop):
            W = np.stack([solved.team.start, stop])
            raise SwarmpathError(f"{scenario.source}: team.start_velocity: the straight segment from team.start to "
                                 f"where the team comes to rest is infeasible ({checker.violations(W)[0]})")
        planned = replace(solved, team=solved.team.at_rest(stop))
        checker = planning_checker(planned)
    else:
        planned = solved
    # the margins chosen for the flight carry an allowance the timing may use: the path may too
    trim = planning_checker(with_safety(planned, flight["timing_margins"])) if flight["allowance"] else None
    result = pipeline.run(planned, seed=seed, planner_options=dict(planner or {}), smoothing=smoothing,
                          checker=checker, planner=planner_name, routes=routes, progress=progress, trim=trim)
    if stop is not None:  # every stage's path starts at team.start, then the stop
        result = _from_moving_start(solved, result)
    if check:
        flight = dict(flight, check={"flights": int(check), "seed": seed})  # flown by time(), once timed
    return replace(result, options={**result.options, "flight": flight})


def _from_moving_start(scenario: Scenario, result: RunResult) -> RunResult:
    """A run planned from a moving start's stop, each stage's path from ``team.start`` first."""
    from dataclasses import replace

    from swarmpath import metrics
    from swarmpath.geometry.visibility import ShortestPaths

    p0 = np.asarray(scenario.team.start, dtype=float)[None]
    stages = tuple(replace(s, W=np.concatenate([p0, s.W]), length=metrics.length(np.concatenate([p0, s.W])))
                   for s in result.stages)
    paths = ShortestPaths(scenario)
    return replace(result, stages=stages, scenario=scenario,
                   lower_bound=metrics.lower_bound(scenario, stages[-1].W, paths=paths),
                   lower_bound_ideal_end=metrics.lower_bound_ideal_end(scenario, stages[-1].W, paths=paths))


def flight_margins(scenario: Scenario, *, level: str = DEFAULT_LEVEL, margins: str = "auto",
                   vehicle: str = "crazyflie", controller: str = "integral") -> tuple[Scenario, dict]:
    """The scenario with the safety margins it leaves out chosen for a flight at ``level``
    (docs/formats.md: "a margin left out is chosen by run"), and what was chosen: ``auto``
    from the tracking envelope, at most the start's own slack; ``none``, 0
    (:func:`swarmpath.simulation.envelope.flight_margins`, which missions share)."""
    from swarmpath.simulation.envelope import flight_margins as choose

    return choose(scenario, level=level, margins=margins, vehicle=vehicle, controller=controller)


def plan(scenario: Scenario, *, seed: int = 0, planner: Mapping | None = None, planner_name: str = "rrt"):
    """The plan stage alone, as ``run``'s first: the raw path of ``planner_name`` (``rrt`` or
    ``deploy``, which falls back to the RRT where it finds no path), certified, keeping the
    scenario's safety margins as they are (the experiments' protocol: plan once, smooth many
    times). Returns a :class:`~swarmpath.planning.PlanResult` (``W`` (r, n, 2) m, counters,
    ``message``)."""
    from swarmpath.pipeline import plan_stage

    return plan_stage(scenario, planning_checker(scenario), seed=seed, planner_options=dict(planner or {}),
                      planner=planner_name)


def smooth(scenario: Scenario, W: np.ndarray, *, seed: int = 0, smoothing: SmoothingConfig = SmoothingConfig()):
    """Shortcut then minimise a raw path ``W`` (r, n, 2) m, as ``run``'s later stages, each
    certified, keeping the scenario's safety margins as they are: ``(shortcut, minimised)``
    :class:`~swarmpath.pipeline.Stage` s."""
    from swarmpath.pipeline import smooth_stages

    return smooth_stages(np.asarray(W, dtype=float), planning_checker(scenario), seed=seed, config=smoothing)


def time(scenario: Scenario, plan: PlanLike, *, profile: str = "snap", dt: float = MAX_SAMPLE_DT,
         with_margins: bool | None = None, compare: tuple[str, ...] = PROFILES, progress=False) -> TimedPlan:
    """Time a plan, as ``swarmpath time``: fill ``times``, ``pieces`` and ``samples``.

    Parameters
    ----------
    plan : a Plan, a RunResult (its final path; the plan's ``meta`` records the run), a
        TimedPlan, or waypoints (r, n, 2) m
    profile : one of :data:`swarmpath.timing.profiles.PROFILES` (``snap``, the one to fly)
    dt : sample spacing, s (at most 0.05)
    with_margins : certify with the rules tightened by the safety margins instead of the
        rules as written; ``None``: a RunResult's own (what ``swarmpath run`` times with:
        the margins it kept, less the allowance of those chosen for the flight), else the
        rules as written
    compare : the profiles whose durations are computed beside (``durations``)

    A RunResult planned for a flight level gets ``meta.flight``: the level, the margins and
    where they came from, and the success per flight the tracking envelope predicts for the
    timed plan (``predicted_success``: p, low, high), without flying it. A run asked to
    ``check`` N flights has them flown here, through the timed plan (:func:`check`):
    ``meta.flight.check`` is ``{flights, successes, wilson_low, wilson_high, seed}``;
    ``progress`` as :func:`check`'s (True: a bar; a callable given (flights done, successes)).

    Raises
    ------
    SwarmpathError
        for a bad ``profile`` or ``dt``, or waypoints that are infeasible.
    """
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.scenario.io import with_safety
    from swarmpath.timing.schedule import schedule

    flight = plan.options.get("flight") if isinstance(plan, RunResult) else None
    if with_margins is None:
        with_margins = isinstance(plan, RunResult)
    if isinstance(plan, RunResult) and plan.scenario is not None:
        solved = plan.scenario
        if flight:
            solved = with_safety(solved, flight["timing_margins"])
        checker = planning_checker(solved) if with_margins else FeasibilityChecker(scenario)
    else:
        checker = planning_checker(scenario) if with_margins else FeasibilityChecker(scenario)
    timed, timing, durations = schedule(_plan(scenario, plan), checker, profile=profile, dt=dt, compare=compare)
    if flight:
        timed.meta["flight"] = dict(flight, predicted_success=_predicted(scenario, timed, flight))
        if flight.get("check"):
            timed.meta["flight"]["check"] = _flown(scenario, timing.path, flight, progress)
    return TimedPlan(plan=timed, timing=timing, durations=durations)


def _flown(scenario: Scenario, path, flight: Mapping, progress) -> dict:
    """The count of the check a run asked for: its draws of the run's level flown through ``path``."""
    from swarmpath.simulation import check as fly_and_count

    asked = flight["check"]
    result = fly_and_count(scenario, path, level=flight["level"], flights=asked["flights"], vehicle=flight["vehicle"],
                           controller=flight["controller"], seed=asked["seed"], progress=progress)
    return {"flights": result.flights, "successes": result.successes, "wilson_low": result.wilson_low,
            "wilson_high": result.wilson_high, "seed": asked["seed"]}


def _predicted(scenario: Scenario, timed: Plan, flight: Mapping) -> dict | None:
    """What the tracking envelope predicts for a flight of ``timed`` (None where it cannot)."""
    from swarmpath.simulation.envelope import predicted_success

    try:
        p, low, high = predicted_success(scenario, timed, flight["margins"], level=flight["level"],
                                         vehicle=flight["vehicle"], controller=flight["controller"])
    except SwarmpathError as exc:  # e.g. a plan asking more than the calibration covers
        return {"p": None, "why": str(exc)}
    return {"p": p, "low": low, "high": high}


def verify(scenario: Scenario, plan: PlanLike, *, with_margins: bool = False) -> dict:
    """Judge a plan exactly and compute its metrics, as ``swarmpath verify --json``.

    Returns the report of :func:`swarmpath.verification.report`: ``feasible``,
    ``violations``, ``length``, ``lower_bound``, ``clearance``, ``coverage``, ... (docs/formats.md).
    """
    from swarmpath.verification import report

    return report(scenario, _plan(scenario, plan), with_margins=with_margins)


def simulate(scenario: Scenario, plan: PlanLike, *, vehicle: str = "crazyflie", disturbance=None, seed: int = 0,
             profile: str | None = None, **options) -> SimulationResult:
    """Fly a plan with RotorPy's quadrotors and judge the flight, as ``swarmpath simulate``.

    Parameters
    ----------
    plan : a timed plan (its own pieces are flown) or anything :func:`time` takes (timed
        with ``profile``, default snap)
    vehicle : 'crazyflie' | 'hummingbird'
    disturbance : :class:`~swarmpath.simulation.Disturbance` (default calm air, exact hardware)
    seed : seeds the start offsets and mass errors
    options : passed to :func:`swarmpath.simulation.simulate_team` (dt, t_extra, engine,
        workers, controller)

    Raises
    ------
    SwarmpathError
        when RotorPy is missing (``pip install 'swarmpath[simulation]'``), or for bad options.
    """
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.simulation import judge, simulate_team

    checker = FeasibilityChecker(scenario)
    path, _ = trajectory(scenario, plan, profile=profile)
    flight = simulate_team(scenario, path, vehicle=vehicle, disturbance=disturbance,
                           rng=np.random.default_rng(seed), **options)
    return SimulationResult(flight=flight, report=judge(flight, checker, scenario))


def margins_for(scenario: Scenario, *, level: str, vehicle: str = "crazyflie", controller: str = "integral",
                target: float = 0.99, **options) -> dict:
    """Safety margins (m) for flying ``scenario`` at ``level`` with the predicted success
    ``target``, from the shipped tracking envelope (no flights): a dict of
    ``obstacle_margin``, ``separation_margin``, ``range_margin``. Time the plan keeping them
    less the allowance (:func:`swarmpath.simulation.envelope.timing_margins`). ``options``:
    ``allowance``, ``duration``, ``path`` (:func:`swarmpath.simulation.envelope.margins_for`)."""
    from swarmpath.simulation.envelope import margins_for as choose

    return choose(scenario, level=level, vehicle=vehicle, controller=controller, target=target, **options)


def predicted_success(scenario: Scenario, plan, margins: Mapping | None = None, *, level: str,
                      vehicle: str = "crazyflie", controller: str = "integral", **options) -> tuple:
    """The success per flight at ``level`` that the tracking envelope predicts for a timed
    plan (a TimedPlan, a Plan with pieces, a TimingResult), from its own slacks and demands:
    ``(p, low, high)`` (:func:`swarmpath.simulation.envelope.predicted_success`)."""
    from swarmpath.simulation.envelope import predicted_success as predict

    return predict(scenario, plan, margins, level=level, vehicle=vehicle, controller=controller, **options)


def check(scenario: Scenario, plan: PlanLike, *, level: str = DEFAULT_LEVEL, flights: int = 100,
          vehicle: str = "crazyflie", controller: str = "integral", seed: int = 0, profile: str | None = None,
          progress=False):
    """Fly ``flights`` random draws of a disturbance ``level`` through a plan and count the
    flights that broke no rule, as ``swarmpath run --check N``.

    Parameters
    ----------
    plan : a timed plan (its own pieces are flown) or anything :func:`time` takes (timed
        with ``profile``, default snap)
    level : 'calm' | 'light' (the default, as ``run``'s) | 'moderate' | 'strong'
    flights : draws to fly; draw j's seed derives from ``seed`` and j
    progress : True for a progress bar, or a callable given (flights done, successes) after each flight

    Returns
    -------
    :class:`~swarmpath.simulation.CheckResult`: ``successes``, ``flights``, ``wilson_low``,
    ``wilson_high`` (95 %), ``first_violations`` (rule -> flights), ``least_slacks``
    (per slack, each flight's least, m), ``seeds``.

    Raises
    ------
    SwarmpathError
        when RotorPy is missing, or for a bad level, vehicle, controller or count.
    """
    from swarmpath.simulation import check as fly_and_count

    path, _ = trajectory(scenario, plan, profile=profile)
    return fly_and_count(scenario, path, level=level, flights=flights, vehicle=vehicle, controller=controller,
                         seed=seed, progress=progress)


def view(scenario: Scenario, plan: PlanLike, out: str | os.PathLike, *, flight=None, dt: float = 0.05,
         profile: str | None = None):
    """Write the replay page of a plan (and a :class:`~swarmpath.simulation.Flight` of it),
    as ``swarmpath view``; returns its path. An infeasible plan is shown with the
    violations the checker finds marked; a flight of another team is refused."""
    from swarmpath.replay.html import write_page

    return write_page(replay_of(scenario, plan, profile=profile, flight=flight, dt=dt), out)


def replay_of(scenario: Scenario, plan: PlanLike, *, flight=None, dt: float = 0.05, profile: str | None = None):
    """What :func:`view` draws: the :class:`~swarmpath.replay.frames.Replay` of a plan (its
    own pieces, or timed with ``profile``) and of a flight of it: positions on a time grid,
    the checker's localization edges, the readouts, and ``marks``, every violation the
    checker finds in the plan and the flight (none for a feasible plan and a clean flight).

    Raises
    ------
    SwarmpathError
        for a flight of another scenario or team, a bad ``dt`` or ``profile``.
    """
    from swarmpath.replay.plans import plan_replay

    return plan_replay(scenario, _plan(scenario, plan), profile=profile, flight=flight, dt=dt)


def export_plan(scenario: Scenario, plan: PlanLike, out: str | os.PathLike, *, format: str, flight=None,
                dt: float | None = None, profile: str | None = None, tolerance: float | None = None,
                uris=None) -> list:
    """Export a plan as ``swarmpath export --format FORMAT`` (csv, mrs, crazyswarm, cflib, mcap)
    into the folder ``out``; returns the files written, a list whose ``summary`` is what the
    command prints (:func:`swarmpath.export.export`: ``tolerance``, m, and ``uris`` for the
    Crazyflie formats). A refused export writes nothing."""
    from pathlib import Path

    from swarmpath.export import export

    return export(_timed(scenario, plan, profile), format, Path(out), scenario=scenario, profile=profile, dt=dt,
                  flight=flight, tolerance=tolerance, uris=uris)


def mission(scenario: Scenario, events, *, level: str = DEFAULT_LEVEL, seed: int = 0,
            out: str | os.PathLike | None = None, figures: bool = True, progress: Callable[[str], None] | None = None,
            **options):
    """Fly a mission that re-plans in flight, as ``swarmpath mission``: the scenario's plan (made
    with the margins ``run`` chooses for the level, :func:`flight_margins`) in RotorPy, the events met as they happen, re-plans spliced in.

    Parameters
    ----------
    events : an events file's path, its mapping (docs/formats.md, swarmpath.events/1), or Events
    level : the disturbance level drawn for the flight (calm, light, moderate, strong)
    seed : seeds the draw and the planners
    out : a folder to write mission.json, the plans, the flight and the figures into (staged
        beside it and moved in whole; checked before the flight)
    figures : also the mission's figures (with ``out``)
    progress : called with one line of text per event, re-plan, 5 s flown and file kind written
    options : :class:`~swarmpath.missions.loop.MissionOptions` fields (margins, latency, engine, ...)

    Returns
    -------
    MissionResult
        ``success``, ``verdict`` (reasons, violations, coverage value), ``replans`` (trigger,
        outcome, strategy, commit, latency), ``plans``, ``flight``, ``extra_time``.

    Raises
    ------
    SwarmpathError
        for bad events (naming the file and key) or options (naming the option), an ``out``
        that cannot be written, or a scenario the margins do not fit.
    """
    from dataclasses import fields

    from swarmpath.files import check_folder
    from swarmpath.missions.events import Event, events_from_mapping, load_events
    from swarmpath.missions.files import write_mission
    from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions

    known = {f.name for f in fields(MissionOptions)} - {"level"}
    for key in options:
        if key not in known:
            raise SwarmpathError(f"{key} is not an option of a mission (known: {', '.join(sorted(known))})", key=key)
    if isinstance(events, Mapping):
        events = events_from_mapping(events, scenario)
    elif isinstance(events, (str, os.PathLike)):
        events = load_events(events, scenario)
    elif not all(isinstance(e, Event) for e in events):
        raise SwarmpathError("events must be an events file, its mapping or a sequence of Event", key="events")
    if out is not None:
        check_folder(out)
    run = MissionRun(scenario, tuple(events), options=MissionOptions(level=level, **options), seed=seed,
                     report=progress)
    (result,) = fly_missions([run])
    if out is not None:
        write_mission(result, out, figures=figures, progress=progress)
    return result


def mission_replay(scenario: Scenario, mission: str | os.PathLike, *, dt: float = 0.05):
    """The :class:`~swarmpath.replay.frames.Replay` of a mission written by :func:`mission`
    (its ``out`` folder or its ``mission.json``): the reference rebuilt from its plans, the
    flight, edges and rule 4 of the MAVs flying in the world then in force, and the mission's
    ``events`` and ``switches`` (when each new plan took over) to mark on the timeline.
    ``view`` writes it as a page (:func:`swarmpath.replay.html.write_page`).

    Raises
    ------
    SwarmpathError
        naming the file: not a mission, a mission of another scenario, a plan or flight missing.
    """
    from pathlib import Path

    from swarmpath.missions.replay import replay_of_folder

    if not dt > 0:
        raise SwarmpathError(f"dt must be > 0 s (got {dt:g})", key="dt")
    return replay_of_folder(scenario, Path(mission), dt=dt)


def export_mission(scenario: Scenario, mission: str | os.PathLike, out: str | os.PathLike, *,
                   format: str = "mcap", dt: float | None = None) -> list:
    """Export a mission (as :func:`mission_replay` reads it) as ``swarmpath export --format
    mcap``: one ``SCENARIO.mcap`` with the team, the plan and the flight, and the mission's
    events and switches as Foxglove log messages at their times (``/mission/events``) and its
    obstacles and goals as they come (``/mission/world``). Returns the file written, a list
    whose ``summary`` is what the command prints. Written whole or not at all."""
    from pathlib import Path

    from swarmpath.export import DEFAULT_DT, Exported
    from swarmpath.files import check_folder, staged_folder
    from swarmpath.replay.mcap import write_mcap

    if format != "mcap":
        raise SwarmpathError(f"format {format}: a mission exports as mcap only", key="format")
    out = check_folder(out)
    replay = mission_replay(scenario, mission, dt=dt or DEFAULT_DT["mcap"])
    with staged_folder(out) as stage:
        write_mcap(replay, stage / f"{scenario.name}.mcap")
    file = Path(out) / f"{scenario.name}.mcap"
    return Exported([file], f"{scenario.name}: mission, {len(replay.events)} events, "
                            f"{len(replay.switches)} switches; wrote {file}")


def trajectory(scenario: Scenario, plan: PlanLike, *, profile: str | None = None):
    """``(path, profile)``: the :class:`~swarmpath.timing.trajectory.TimedPath` a plan flies
    (its own pieces, what ``verify`` certified; or the waypoints timed with ``profile``, by
    default the plan's ``meta.timing`` profile, else snap) and that profile's name."""
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.timing.schedule import plan_trajectory

    return plan_trajectory(_timed(scenario, plan, profile), FeasibilityChecker(scenario), profile=profile)


def _timed(scenario: Scenario, plan: PlanLike, profile: str | None) -> Plan:
    """The Plan of ``plan``, timed with snap (as :func:`time`: certified) when it has no
    pieces and no ``profile`` is asked."""
    timed = _plan(scenario, plan)
    if timed.pieces is None and profile is None:
        timed = time(scenario, plan).plan
    return timed


def _plan(scenario: Scenario, plan: PlanLike) -> Plan:
    """A Plan of the scenario's team from any :data:`PlanLike`."""
    if isinstance(plan, TimedPlan):
        plan = plan.plan
    if isinstance(plan, Plan):
        if plan.scenario != scenario.name:
            raise SwarmpathError(f"plan is of scenario '{plan.scenario}', not '{scenario.name}'", key="plan")
        return plan
    if isinstance(plan, RunResult):
        return Plan(scenario=scenario.name, waypoints=plan.final.W, meta=plan.meta())
    W = np.asarray(plan, dtype=float)
    if W.ndim != 3 or W.shape[1:] != (scenario.n, 2):
        raise SwarmpathError(f"plan: waypoints must have shape (r, {scenario.n}, 2) for {scenario.name} "
                             f"(got {W.shape})", key="plan")
    return Plan(scenario=scenario.name, waypoints=W)
