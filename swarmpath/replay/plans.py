"""The replay ``swarmpath view`` draws of a plan file: its trajectory, the violations the
checker finds in it, and a flight of it (the command line and :func:`swarmpath.api.view`
both build it here)."""

from __future__ import annotations

from swarmpath.timing.schedule import plan_trajectory
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.replay.frames import DEFAULT_DT, Replay, make_replay
from swarmpath.replay.marks import flight_marks, plan_marks
from swarmpath.plans import Plan
from swarmpath.scenario.model import Scenario
from swarmpath.simulation.flight import check_flight_of
from swarmpath.simulation.verdict import judge
from swarmpath.timing.parametrise import parametrise


def plan_replay(scenario: Scenario, plan: Plan, *, profile: str | None = None, flight=None,
                dt: float = DEFAULT_DT) -> Replay:
    """The replay of a plan, feasible or not, and of a flight of it.

    Parameters
    ----------
    plan : the plan file; its own pieces are shown, or, with ``profile`` or without pieces,
        its waypoints timed with ``profile`` (default: meta.timing's profile, else snap)
    flight : a Flight of this scenario's team, optional; judged by the checker (its
        episodes become marks)
    dt : s, frame spacing

    The replay's ``marks`` are every violation the checker finds in the waypoint path,
    in the trajectory shown and in the flight; none for a feasible plan and a clean flight.

    Raises
    ------
    SwarmpathError
        for a flight of another team, a bad ``dt`` or profile.
    """
    checker = FeasibilityChecker(scenario)
    if profile is None and plan.pieces:
        path, profile = plan_trajectory(plan, checker)
        times = plan.times
    else:
        timing = parametrise(plan.waypoints, checker, profile=profile or plan.meta.get("timing", {}).get("profile", "snap"))
        path, times, profile = timing.path, timing.times, timing.profile
    marks = plan_marks(checker, plan.waypoints, times, path)
    meta = {"profile": profile}
    if flight is not None:
        check_flight_of(flight, scenario)  # before judging it with this scenario's checker
        marks += flight_marks(judge(flight, checker, scenario))
        if flight.meta.get("vehicle"):
            meta["vehicle"] = flight.meta["vehicle"]
    return make_replay(scenario, path, flight=flight, dt=dt, meta=meta, marks=marks)
