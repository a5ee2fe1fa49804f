"""Random mission events that can happen on a map (FORMATS.md, swarmpath.events/1), for campaigns.

:func:`random_events` draws each event against a forecast of where the team will be (a dry
run of the mission's own re-planning, :func:`swarmpath.missions.loop.forecast`), and checks
what the event promises with the one feasibility checker: obstacles never appear on a MAV,
losses leave a team that keeps rule 4, goals the team can reach. It lives with the missions,
not beside the map generators of :mod:`swarmpath.scenario.generate`, because it needs the
checker (the scenario layer sits below geometry).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import shapely
import shapely.affinity

from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.scenario.generate import DECIMALS, SPARE, _ring, _rounded, is_passable, required_width
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.missions.replan import guarded
from swarmpath.scenario.model import Safety, Team, frozen_array

EVENT_KINDS = ("obstacle", "lose", "goal", "wind")
#: Events of one mission are at least this far apart, s.
EVENT_GAP = 1.5
#: A new obstacle keeps this far (m, beyond the MAVs' radius and margin) from every flying
#: MAV's forecast position from SHIFT_S before it is known until BRAKE_S after it is solid.
OBSTACLE_CLEARANCE = 0.3
#: ... over this long after it is solid, s (the brake of a MAV at full speed takes 3 s, 3 m).
BRAKE_S = 2.0
#: A mission runs late or early on its forecast by up to this much (a hold, a re-plan's latency
#: other than the forecast's), s: what an event promises, it keeps over that shift: an obstacle's
#: clearance from SHIFT_S earlier, a loss's rest keeping rule 4 from SHIFT_S before to SHIFT_S after.
SHIFT_S = 3.0


def random_events(
    rng: np.random.Generator,
    scenario: dict[str, Any],
    trace,
    *,
    count: tuple[int, int] = (1, 3),
    kinds: tuple[str, ...] = EVENT_KINDS,
    margin: float = 0.0,
    window: tuple[float, float] = (0.15, 0.7),
    warning: tuple[float, float] = (1.0, 3.0),
    wind: tuple[float, float] = (0.5, 2.0),
    duration: tuple[float, float] = (2.0, 8.0),
    size: tuple[float, float] = (0.6, 2.5),
    ahead: float = 0.6,
    attempts: int = 40,
) -> dict[str, Any]:
    """A ``swarmpath.events/1`` mapping of random events that can happen on a map, for campaigns.

    Parameters
    ----------
    rng : the only source of randomness
    scenario : the scenario mapping (FORMATS.md) the mission flies
    trace : where the team will be: ``(t (m,) s, positions (m, n, 2) m)`` of its plan, or a
        function of the events drawn so far (a list of event mappings) that returns that
        forecast with them, or None where the mission cannot go on (a dry run of the
        mission's own re-planning: each event is then drawn against where the team will
        really be, and an event the re-planning cannot take is drawn again)
    count : events per mission, inclusive range; kinds, the kinds drawn from (uniformly)
    margin : m, the safety margin the mission plans with: new obstacles and losses keep it
    window : shares of the plan's duration the events happen in
    warning, wind, duration, size : ranges of an obstacle's warning s, a wind's speed m/s
        and duration s, an obstacle's size m
    ahead : share of the obstacles put on the team's way (the team's middle a few seconds
        after the obstacle is solid), the others anywhere

    What every event keeps (each checked against the forecast, not left to chance):

    - ``obstacle``: never appears on a MAV: every flying MAV's forecast keeps
      ``mav_radius + margin + OBSTACLE_CLEARANCE`` from it from ``SHIFT_S`` before it is
      known until ``BRAKE_S`` after it is solid; it misses the goal areas; the flying MAVs
      can still reach a goal area (:func:`is_passable` from where they are, at the width that
      was passable before);
    - ``lose``: leaves at least two MAVs (and enough for ``min_neighbors``) whose forecast
      positions keep rule 4 from ``SHIFT_S`` before to ``SHIFT_S`` after that instant with
      every link holding with the margin (the range shortened by it, lines of sight kept it
      off the obstacles' corners: :func:`~swarmpath.missions.replan.guarded`; the one checker
      decides), so a mission that runs late or early on its forecast, its MAVs within their
      tracking error of it, still keeps it at the instant;
    - ``goal``: one or two rectangles that hold the flying team's footprints apart, inside
      the bounds, clear of every obstacle known by then, reachable from where the team is;
    - ``wind``: a direction, a speed and a duration.
    """
    base = scenario_from_mapping(scenario)
    n = base.n
    radius = base.team.mav_radius
    forecast = trace if callable(trace) else (lambda events, fixed=trace: fixed)
    t, P = forecast([])
    total = int(rng.integers(count[0], count[1] + 1))
    lo, hi = window[0] * float(t[-1]), window[1] * float(t[-1])
    times = np.sort(rng.uniform(lo, max(lo + EVENT_GAP * total, hi), total))
    for k in range(1, total):
        times[k] = max(times[k], times[k - 1] + EVENT_GAP)
    events: list[dict[str, Any]] = []
    lost: set[int] = set()
    obstacles = [shapely.Polygon(p) for p in base.world.obstacles]
    goals = [shapely.Polygon(g) for g in base.world.goal_areas]
    box = shapely.box(*base.world.bounds)
    fw, fh = base.camera.footprint
    width = _passable_width(scenario, obstacles, goals, P[0], radius, margin, base.constraints.min_separation)
    for te in times:
        # The kind first (uniform), tried ``attempts`` times, then the others in a random
        # order: a kind that is hard to place (an obstacle on a crowded map) is not
        # crowded out by one that always fits (a wind).
        first = kinds[int(rng.integers(len(kinds)))]
        order = [first] * attempts + [k for k in rng.permutation(kinds) if k != first for _ in range(attempts // 4)]
        for kind in order:
            flying = [i for i in range(n) if i not in lost]
            here = _at(t, P, te)[flying]
            event: dict[str, Any] | None = None
            if kind == "wind":
                a = float(rng.uniform(0, 2 * np.pi))
                s = float(rng.uniform(*wind))
                event = {"t": _r(te), "kind": "wind", "wind": [_r(s * np.cos(a)), _r(s * np.sin(a))],
                         "duration": _r(rng.uniform(*duration))}
            elif kind == "lose":
                need = 2 + (base.constraints.min_neighbors if base.constraints.localization == "nearest" else 0)
                if len(flying) - 1 < need:
                    continue
                mav = flying[int(rng.integers(len(flying)))]
                rest = [i for i in flying if i != mav]
                sub = replace(base, team=Team(start=frozen_array(_at(t, P, te)[rest]), mav_radius=radius),
                              world=replace(base.world, obstacles=tuple(frozen_array(_ring(o)) for o in obstacles)))
                # every link kept with the margin (range, and sight the margin off the corners): the
                # flown team is within its tracking error of these positions, not on them
                checker = FeasibilityChecker(guarded(sub, Safety(margin, 0.0, margin)))
                span = np.linspace(te - SHIFT_S, te + SHIFT_S, 61)
                Q = np.stack([_at(t, P, s)[rest] for s in span])
                if checker.localization_valid(Q, Q).all():
                    event = {"t": _r(te), "kind": "lose", "mav": int(mav)}
            elif kind == "obstacle":
                w = float(rng.uniform(*warning))
                centre = (_at(t, P, te + w + float(rng.uniform(BRAKE_S + 0.5, 8.0)))[flying].mean(axis=0)
                          + rng.uniform(-1.0, 1.0, 2)) if rng.random() < ahead else \
                    rng.uniform(base.world.bounds[:2], base.world.bounds[2:])
                poly = _rounded(_event_obstacle(rng, centre, size).intersection(box))
                if poly is None or poly.intersects(shapely.union_all(goals)):
                    continue
                clear = radius + margin + OBSTACLE_CLEARANCE
                span = t[(t >= te - SHIFT_S) & (t <= te + w + BRAKE_S)]
                near = np.concatenate([_at(t, P, s)[flying] for s in span]) if span.size else here
                if shapely.distance(poly, shapely.points(near)).min() < clear:
                    continue
                if not _reachable(scenario, obstacles + [poly], goals, here, width):
                    continue
                event = {"t": _r(te), "kind": "obstacle", "polygon": _ring(poly), "warning": _r(w)}
            else:  # goal
                cols = math.ceil(math.sqrt(len(flying)))
                rows = math.ceil(len(flying) / cols)
                sx, sy = cols * fw * float(rng.uniform(1.15, 1.6)), rows * fh * float(rng.uniform(1.15, 1.6))
                if rng.random() < 0.5:
                    sx, sy = sy, sx
                xmin, ymin, xmax, ymax = base.world.bounds
                room = width / 2 + SPARE
                if xmax - xmin - 2 * room < sx or ymax - ymin - 2 * room < sy:
                    continue
                gx, gy = float(rng.uniform(xmin + room, xmax - room - sx)), float(rng.uniform(ymin + room, ymax - room - sy))
                g = _rounded(shapely.box(gx, gy, gx + sx, gy + sy))
                if g is None or (obstacles and g.intersects(shapely.union_all(obstacles).buffer(room))):
                    continue
                if not _reachable(scenario, obstacles, [g], here, width):
                    continue
                event = {"t": _r(te), "kind": "goal", "goal_areas": [_ring(g)]}
            if event is None:
                continue
            again = forecast(events + [event])
            if again is None:
                continue
            events.append(event)
            t, P = again
            if kind == "lose":
                lost.add(event["mav"])
            elif kind == "obstacle":
                obstacles.append(shapely.Polygon(event["polygon"]))
            elif kind == "goal":
                goals = [shapely.Polygon(g) for g in event["goal_areas"]]
            break
    return {"format": "swarmpath.events/1", "events": events}


def _r(x: float) -> float:
    return round(float(x), DECIMALS)


def _at(t: np.ndarray, P: np.ndarray, s: float) -> np.ndarray:
    """The forecast positions (n, 2) at time s, linear between samples, held after the end."""
    k = int(np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 1))
    if k >= len(t) - 1:
        return P[-1]
    u = (s - t[k]) / (t[k + 1] - t[k])
    return (1 - u) * P[k] + u * P[k + 1]


def _event_obstacle(rng: np.random.Generator, centre: np.ndarray, size: tuple[float, float]) -> shapely.Polygon:
    """A rectangle (maybe rotated) or a convex polygon about ``centre``, ``size`` m across."""
    s = float(rng.uniform(*size))
    if rng.random() < 0.6:
        w, h = s, s * float(rng.uniform(0.3, 1.0))
        poly = shapely.box(centre[0] - w / 2, centre[1] - h / 2, centre[0] + w / 2, centre[1] + h / 2)
        return shapely.affinity.rotate(poly, float(rng.uniform(0, 180))) if rng.random() < 0.5 else poly
    return shapely.MultiPoint(centre + rng.uniform(-s / 2, s / 2, (int(rng.integers(4, 8)), 2))).convex_hull


def _reachable(scenario, obstacles, goals, here: np.ndarray, width: float) -> bool:
    """Whether a disk ``width`` across slides from every position in ``here`` to a goal area."""
    mapping = {"world": {"bounds": scenario["world"]["bounds"], "obstacles": [_ring(o) for o in obstacles if o.area > 0],
                         "goal_areas": [_ring(g) for g in goals]},
               "team": {"start": np.asarray(here).tolist(), "mav_radius": scenario["team"].get("mav_radius", 0.0)},
               "constraints": scenario["constraints"]}
    return is_passable(mapping, width)


def _passable_width(scenario, obstacles, goals, start, radius, margin, separation) -> float:
    """The passage width the map promises (:func:`required_width` with the margin), or where
    the map does not keep it (a bundled map), a single file's: ``2 (mav_radius + margin)`` and 5 cm."""
    promised = required_width(separation, radius + margin)
    return promised if _reachable(scenario, obstacles, goals, start, promised) else 2 * (radius + margin) + 0.05
