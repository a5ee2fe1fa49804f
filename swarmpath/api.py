"""The Python API: the command line's stages as functions (docs/api.md).

Each wraps the stage the command calls and returns its result type::

    import swarmpath

    scenario = swarmpath.load_scenario("corridor")   # Scenario
    result = swarmpath.run(scenario, seed=0)         # pipeline.RunResult: raw, shortcut, minimised
    timed = swarmpath.time(scenario, result)         # TimedPlan: plan (a plan file), timing (TimingResult)
    report = swarmpath.verify(scenario, timed)       # dict, as ``swarmpath verify --json``
    swarmpath.save_plan("plan.json", timed.plan)

``import swarmpath`` imports none of this until a name is used (``swarmpath.__getattr__``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.pipeline import RunResult, SmoothingConfig, planning_checker
from swarmpath.scenario.io import MAX_SAMPLE_DT, Plan
from swarmpath.scenario.model import Scenario
from swarmpath.timing.parametrise import TimingResult


@dataclass(frozen=True)
class TimedPlan:
    """What :func:`time` returns: ``plan``, the timed plan (``times``, ``pieces``,
    ``samples``, ``meta.timing``; save it with :func:`save_plan`); ``timing``, the timing
    stage's :class:`~swarmpath.timing.parametrise.TimingResult` (``timing.path`` is the
    :class:`~swarmpath.timing.trajectory.TimedPath`); ``durations``, every profile's
    mission duration, s."""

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
    mapping with the file's structure (FORMATS.md).

    Raises
    ------
    SwarmpathError
        naming the file (or ``<scenario>``) and the offending key.
    """
    from swarmpath.scenario import io

    if isinstance(source, Mapping):
        return io.scenario_from_mapping(source)
    return io.load_scenario(io.resolve_scenario(os.fspath(source)))


def run(scenario: Scenario, *, seed: int = 0, planner: Mapping | None = None,
        smoothing: SmoothingConfig = SmoothingConfig(), planner_name: str = "auto",
        routes: int | None = None) -> RunResult:
    """Plan, shortcut and minimise, as ``swarmpath run`` (keeping the safety margins).

    Parameters
    ----------
    scenario : Scenario
    seed : the planner's seed (the shortcut stage draws from ``seed + 1``)
    planner : overrides of the scenario's ``planner:`` section (step, branching, iterations, ...)
    smoothing : :class:`~swarmpath.pipeline.SmoothingConfig` (min_points, shortcut_iterations, optimizer)
    planner_name : ``auto``, ``rrt`` or ``deploy`` (``--planner``)
    routes : candidate routes (``--routes``; ``None``: by the team's size)

    Returns
    -------
    RunResult
        ``stages`` (raw, shortcut, minimised; each ``W`` (r, n, 2) m, length, time_s),
        ``final``, ``lower_bound`` m, ``tree``.
    """
    from swarmpath import pipeline

    return pipeline.run(scenario, seed=seed, planner_options=dict(planner or {}), smoothing=smoothing,
                        checker=planning_checker(scenario), planner=planner_name, routes=routes)


def time(scenario: Scenario, plan: PlanLike, *, profile: str = "smooth", dt: float = MAX_SAMPLE_DT,
         with_margins: bool = False) -> TimedPlan:
    """Time a plan, as ``swarmpath time``: fill ``times``, ``pieces`` and ``samples``.

    Parameters
    ----------
    plan : a Plan, a RunResult (its final path), a TimedPlan, or waypoints (r, n, 2) m
    profile : 'constant' | 'stop' | 'smooth' | 'blend' (:mod:`swarmpath.timing.parametrise`)
    dt : sample spacing, s (at most 0.05)
    with_margins : certify with the rules tightened by the safety margins (what ``swarmpath
        run`` times with) instead of the rules as written

    Raises
    ------
    SwarmpathError
        for a bad ``dt``, or waypoints that are infeasible.
    """
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.timing.schedule import schedule

    checker = planning_checker(scenario) if with_margins else FeasibilityChecker(scenario)
    timed, timing, durations = schedule(_plan(scenario, plan), checker, profile=profile, dt=dt)
    return TimedPlan(plan=timed, timing=timing, durations=durations)


def verify(scenario: Scenario, plan: PlanLike, *, with_margins: bool = False) -> dict:
    """Judge a plan exactly and compute its metrics, as ``swarmpath verify --json``.

    Returns the report of :func:`swarmpath.verify.report`: ``feasible``, ``violations``,
    ``length``, ``lower_bound``, ``clearance``, ``coverage``, ... (FORMATS.md).
    """
    from swarmpath.verify import report

    return report(scenario, _plan(scenario, plan), with_margins=with_margins)


def simulate(scenario: Scenario, plan: PlanLike, *, vehicle: str = "crazyflie", disturbance=None, seed: int = 0,
             profile: str | None = None, **options) -> SimulationResult:
    """Fly a plan with RotorPy's quadrotors and judge the flight, as ``swarmpath simulate``.

    Parameters
    ----------
    plan : a timed plan (its own pieces are flown) or anything :func:`time` takes (timed
        with ``profile``, default smooth)
    vehicle : 'crazyflie' | 'hummingbird'
    disturbance : :class:`~swarmpath.simulation.Disturbance` (default calm air, exact hardware)
    seed : seeds the start offsets and mass errors
    options : passed to :func:`swarmpath.simulation.simulate_team` (dt, t_extra, engine, workers)

    Raises
    ------
    SwarmpathError
        when RotorPy is missing (``pip install 'swarmpath[simulation]'``), or for bad options.
    """
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.simulation import judge, simulate_team

    checker = FeasibilityChecker(scenario)
    if profile is not None:
        plan = time(scenario, plan, profile=profile)
    path, _ = _trajectory(scenario, plan)
    flight = simulate_team(scenario, path, vehicle=vehicle, disturbance=disturbance,
                           rng=np.random.default_rng(seed), **options)
    return SimulationResult(flight=flight, report=judge(flight, checker, scenario))


def view(scenario: Scenario, plan: PlanLike, out: str | os.PathLike, *, flight=None, dt: float = 0.05,
         profile: str | None = None):
    """Write the replay page of a plan (and a :class:`~swarmpath.simulation.Flight` of it),
    as ``swarmpath view``; returns its path. An infeasible plan is shown with the
    violations the checker finds marked; a flight of another team is refused."""
    from swarmpath.replay.html import write_page
    from swarmpath.replay.plans import plan_replay

    return write_page(plan_replay(scenario, _plan(scenario, plan), profile=profile, flight=flight, dt=dt), out)


def export_plan(scenario: Scenario, plan: PlanLike, out: str | os.PathLike, *, format: str, flight=None,
                dt: float | None = None) -> list:
    """Export a plan as ``swarmpath export --format FORMAT`` (csv, mrs, crazyswarm, mcap)
    into the folder ``out``; returns the files written."""
    from pathlib import Path

    from swarmpath.export import export as export_files

    path, _ = _trajectory(scenario, plan)
    return export_files(path, format, Path(out), altitude=scenario.motion.altitude, dt=dt, scenario=scenario,
                        flight=flight)


def _trajectory(scenario: Scenario, plan: PlanLike):
    """The TimedPath of a plan (its pieces, else timed with smooth) and its profile."""
    from swarmpath.export import plan_trajectory
    from swarmpath.geometry.feasibility import FeasibilityChecker

    timed = _plan(scenario, plan)
    if timed.pieces is None:
        timed = time(scenario, timed).plan
    return plan_trajectory(timed, FeasibilityChecker(scenario))


def _plan(scenario: Scenario, plan: PlanLike) -> Plan:
    """A Plan of the scenario's team from any :data:`PlanLike`."""
    if isinstance(plan, TimedPlan):
        return plan.plan
    if isinstance(plan, Plan):
        return plan
    if isinstance(plan, RunResult):
        W = plan.final.W
    else:
        W = np.asarray(plan, dtype=float)
    if W.ndim != 3 or W.shape[1:] != (scenario.n, 2):
        raise SwarmpathError(f"waypoints must have shape (r, {scenario.n}, 2) for {scenario.name} (got {W.shape})")
    return Plan(scenario=scenario.name, waypoints=W)
