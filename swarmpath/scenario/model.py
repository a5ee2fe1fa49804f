"""Immutable scenario objects, every default of docs/formats.md applied.

Arrays held here are read-only float64 copies, so a scenario can be shared by every
stage (and sent to worker processes) without anyone changing it underneath the others.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

LOCALIZATION_MODES = ("connected", "nearest", "all")
SAFETY_KEYS = ("obstacle_margin", "separation_margin", "range_margin")
#: How ``run`` treats the margins a scenario leaves out: chosen for the flight from the
#: tracking envelope (``auto``), or 0 (``none``).
MARGIN_CHOICES = ("auto", "none")


def frozen_array(a: Any) -> np.ndarray:
    """A read-only float64 copy of ``a``."""
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class World:
    """The map.

    bounds, (xmin, ymin, xmax, ymax), m
    obstacles, simple polygons, each a (v, 2) array of vertices, m
    goal_areas, simple polygons the cameras must watch, each (v, 2), m
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[np.ndarray, ...] = ()
    goal_areas: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True)
class Team:
    """start, (n, 2) array, m; mav_radius, m (obstacles and bounds are inflated by it);
    start_velocity m/s and start_acceleration m/s^2, (n, 2) arrays of a moving start
    (FORMATS.md, Moving start), or None for rest."""

    start: np.ndarray
    mav_radius: float = 0.0
    start_velocity: np.ndarray | None = None
    start_acceleration: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.start.shape[0])

    @property
    def is_moving(self) -> bool:
        """Whether the team starts with a velocity or an acceleration (not at rest)."""
        return any(a is not None and np.any(a != 0) for a in (self.start_velocity, self.start_acceleration))

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), velocity (m/s) and acceleration (m/s^2) at the start, each (n, 2)."""
        zero = np.zeros_like(self.start)
        return (self.start, zero if self.start_velocity is None else self.start_velocity,
                zero if self.start_acceleration is None else self.start_acceleration)

    def at_rest(self, start: np.ndarray | None = None) -> "Team":
        """The same team at rest, at ``start`` (default its own start)."""
        return replace(self, start=self.start if start is None else frozen_array(start),
                       start_velocity=None, start_acceleration=None)


@dataclass(frozen=True)
class Constraints:
    """Mutual rules: min_separation and max_range in m, centre to centre.

    ``sight_margin`` m, how far a sight segment keeps from the obstacles for line of sight:
    0 in the rules as written; the obstacle margin in the rules the planning stages keep
    (:meth:`Scenario.with_margins`), since a sight segment between two MAVs that each
    stray less than that from their plan stays within that of the planned one.
    """

    min_separation: float
    max_range: float
    localization: str = "connected"
    min_neighbors: int = 1
    line_of_sight: bool = False
    sight_margin: float = 0.0


@dataclass(frozen=True)
class Camera:
    """footprint, (w, h) of the ground rectangle centred on each MAV, m."""

    footprint: tuple[float, float] = (1.0, 1.0)


@dataclass(frozen=True)
class Motion:
    """max_speed m/s, max_acceleration m/s^2 (magnitudes, per MAV), altitude m."""

    max_speed: float = 2.0
    max_acceleration: float = 1.0
    altitude: float = 2.0


@dataclass(frozen=True)
class Safety:
    """Margins the planning stages keep beyond the rules (docs/formats.md ``safety:``), m.

    ``given`` names the margins the scenario (or the caller) set; the others are 0 here and
    ``swarmpath run`` chooses them for the flight it plans (docs/formats.md).
    """

    obstacle_margin: float = 0.0
    separation_margin: float = 0.0
    range_margin: float = 0.0
    given: frozenset = frozenset(SAFETY_KEYS)

    @property
    def any(self) -> bool:
        return bool(self.obstacle_margin or self.separation_margin or self.range_margin)

    @property
    def margins(self) -> dict[str, float]:
        """``{obstacle_margin, separation_margin, range_margin}``, m."""
        return {key: getattr(self, key) for key in SAFETY_KEYS}


@dataclass(frozen=True)
class Scenario:
    """One planning problem (docs/formats.md, section Scenario).

    ``source`` is the file it came from (for messages), ``planner`` the raw
    implementation-specific options, validated by the planning stage.
    """

    name: str
    world: World
    team: Team
    constraints: Constraints
    camera: Camera = Camera()
    motion: Motion = Motion()
    safety: Safety = Safety()
    planner: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    source: str = "<scenario>"

    @property
    def n(self) -> int:
        """Number of MAVs."""
        return self.team.n

    def with_margins(self) -> "Scenario":
        """The rules the planning stages keep: obstacles and bounds inflated by
        ``obstacle_margin`` (sight segments keep it from the obstacles too), separation
        raised and range lowered by theirs. A plan that keeps these keeps the rules as
        written (each rule is monotone in its limit)."""
        if not self.safety.any:
            return self
        m = self.safety
        return replace(
            self,
            team=replace(self.team, mav_radius=self.team.mav_radius + m.obstacle_margin),
            constraints=replace(self.constraints, min_separation=self.constraints.min_separation + m.separation_margin,
                                max_range=self.constraints.max_range - m.range_margin,
                                sight_margin=self.constraints.sight_margin + m.obstacle_margin),
            safety=Safety(),
        )
