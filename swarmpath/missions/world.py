"""What is in force during a mission: the MAVs still flying, the obstacles, the goal areas, the wind.

A :class:`Timeline` is the mission's scenario and its events; it answers, for any instant,
which MAVs fly (a lost MAV leaves at its event's time), which obstacles count for the rules
(an event's obstacle from ``t + warning``, FORMATS.md) and which are known (from ``t``: the
plans keep those), the goal areas (replaced at a goal event's time) and the wind added on top
of the disturbance level. :func:`scenario_of` makes the scenario of a sub-team in a world:
the columns of the flying MAVs, the world then in force, a start state; every checker of a
mission is the one :class:`~swarmpath.geometry.feasibility.FeasibilityChecker` of such a
scenario.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from swarmpath.missions.events import Event
from swarmpath.scenario.model import Safety, Scenario, Team, frozen_array


@dataclass(frozen=True)
class Timeline:
    """The mission's scenario (its team of n, the map before any event) and its events."""

    scenario: Scenario
    events: tuple[Event, ...] = ()

    @property
    def n(self) -> int:
        return self.scenario.n

    def lost_at(self, mav: int) -> float:
        """When MAV ``mav`` leaves the flight, s (inf: never)."""
        return next((e.t for e in self.events if e.kind == "lose" and e.mav == mav), np.inf)

    def flying(self, t: float) -> tuple[int, ...]:
        """The MAVs still flying at t (a MAV lost at t no longer flies)."""
        return tuple(i for i in range(self.n) if self.lost_at(i) > t)

    def obstacles(self, t: float, *, known: bool = False) -> tuple[np.ndarray, ...]:
        """The map's obstacles and the events' that are solid at t (``known``: known by t)."""
        extra = tuple(e.polygon for e in self.events
                      if e.kind == "obstacle" and (e.t if known else e.solid_from) <= t)
        return tuple(self.scenario.world.obstacles) + extra

    def goal_areas(self, t: float) -> tuple[np.ndarray, ...]:
        """The goal areas in force at t."""
        areas = self.scenario.world.goal_areas
        for e in self.events:
            if e.kind == "goal" and e.t <= t:
                areas = e.goal_areas
        return tuple(areas)

    def extra_wind(self, t: np.ndarray) -> np.ndarray:
        """The events' wind (..., 2) m/s at times t s (during [t_event, t_event + duration))."""
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape + (2,))
        for e in self.events:
            if e.kind == "wind":
                on = (t >= e.t) & (t < e.t + e.duration)
                out[on] += np.asarray(e.wind)
        return out

    def changes(self, a: float, b: float) -> list[float]:
        """Instants in (a, b) where the MAVs flying or the solid obstacles change, sorted."""
        times = {e.t for e in self.events if e.kind == "lose"} | \
                {e.solid_from for e in self.events if e.kind == "obstacle"}
        return sorted(t for t in times if a < t < b)

    def scenario_at(self, t: float, *, known: bool = True, start=None, velocity=None, acceleration=None,
                    safety: Safety | None = None, mavs: tuple[int, ...] | None = None) -> Scenario:
        """:func:`scenario_of` the MAVs flying at t (or ``mavs``) in the world at t: the
        obstacles known (or, ``known=False``, solid) then and the goal areas then."""
        mavs = self.flying(t) if mavs is None else mavs
        return scenario_of(self.scenario, mavs=mavs, obstacles=self.obstacles(t, known=known),
                           goal_areas=self.goal_areas(t), start=start, velocity=velocity,
                           acceleration=acceleration, safety=safety)


def scenario_of(base: Scenario, *, mavs, obstacles=None, goal_areas=None, start=None, velocity=None,
                acceleration=None, safety: Safety | None = None) -> Scenario:
    """The scenario of the MAVs ``mavs`` (columns of ``base``'s team, in that order) in a world.

    obstacles, goal_areas: polygons (default ``base``'s); start (len(mavs), 2) m, default their
    ``base`` start; velocity m/s and acceleration m/s^2 (len(mavs), 2) or None (rest); safety
    margins (default ``base``'s). The result keeps ``base``'s name and source, so its errors
    name the mission's scenario file.
    """
    mavs = list(mavs)
    start = np.asarray(base.team.start, dtype=float)[mavs] if start is None else np.asarray(start, dtype=float)

    def state(a):
        return None if a is None or not np.any(np.asarray(a) != 0) else frozen_array(a)

    team = Team(start=frozen_array(start), mav_radius=base.team.mav_radius, start_velocity=state(velocity),
                start_acceleration=state(acceleration))
    world = replace(base.world,
                    obstacles=base.world.obstacles if obstacles is None else tuple(frozen_array(p) for p in obstacles),
                    goal_areas=base.world.goal_areas if goal_areas is None else tuple(frozen_array(g) for g in goal_areas))
    return replace(base, world=world, team=team, safety=base.safety if safety is None else safety)
