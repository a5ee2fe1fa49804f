"""Scenario files: load and validate (errors name the file and the key), every default applied.

The rules of docs/formats.md that a file alone decides are checked here; whether the start
configuration itself keeps the feasibility rules is the checker's to say
(:func:`swarmpath.pipeline.check_start`, which :func:`swarmpath.api.load_scenario` calls).
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.files import parse_mapping, read_mapping
from swarmpath.scenario.fields import Fields
from swarmpath.scenario.model import (
    LOCALIZATION_MODES,
    SAFETY_KEYS,
    Camera,
    Constraints,
    Motion,
    Safety,
    Scenario,
    Team,
    World,
    frozen_array,
)

SCENARIO_FORMAT = "swarmpath.scenario/1"

_SECTIONS = {
    "": {"format", "name", "world", "team", "constraints", "camera", "motion", "safety", "planner"},
    "world": {"bounds", "obstacles", "goal_areas"},
    "team": {"start", "mav_radius", "start_velocity", "start_acceleration"},
    "constraints": {"min_separation", "max_range", "localization", "min_neighbors", "line_of_sight"},
    "camera": {"footprint"},
    "motion": {"max_speed", "max_acceleration", "altitude"},
    "safety": {"obstacle_margin", "separation_margin", "range_margin"},
}


def scenario_from_text(text: str, label: str) -> Scenario:
    """A scenario from the text of its file (how worker processes rebuild it)."""
    return scenario_from_mapping(parse_mapping(text, label), label=label, default_name=Path(label).stem)


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Load, validate and return a scenario (docs/formats.md), every default applied.

    Raises
    ------
    SwarmpathError
        naming the file and the offending key, for any rule of docs/formats.md broken,
        (whether the start is feasible is :func:`swarmpath.pipeline.check_start`'s to say).
    """
    data = read_mapping(path)
    default_name = Path(path).stem
    return scenario_from_mapping(data, label=str(path), default_name=default_name)


def scenario_from_mapping(data: Mapping[str, Any], *, label: str = "<scenario>", default_name: str = "scenario") -> Scenario:
    """Validate a parsed scenario mapping; see :func:`load_scenario`."""
    f = Fields(label, _SECTIONS)
    if not isinstance(data, Mapping):
        raise f.fail("", "must hold a mapping at the top level")
    f.no_unknown_keys(data, "")
    if "format" in data and data["format"] != SCENARIO_FORMAT:
        raise f.fail("format", f"must be '{SCENARIO_FORMAT}' (got {data['format']!r})")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise f.fail("name", f"must be a non-empty string (got {name!r})")

    world = f.section(data, "world", required=True)
    bounds = world.get("bounds")
    if (
        not isinstance(bounds, (list, tuple))
        or len(bounds) != 4
        or any(isinstance(b, bool) or not isinstance(b, (int, float)) for b in bounds)
    ):
        raise f.fail("world.bounds", f"must be [xmin, ymin, xmax, ymax] (got {bounds!r})")
    if not all(math.isfinite(b) for b in bounds):
        raise f.fail("world.bounds", f"must be finite (got {bounds!r})")
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    if not (xmin < xmax and ymin < ymax):
        raise f.fail("world.bounds", f"must have xmin < xmax and ymin < ymax (got {list(bounds)})")
    obstacles = f.polygons(world, "obstacles", "world.obstacles", required=False)
    goal_areas = f.polygons(world, "goal_areas", "world.goal_areas", required=True)

    team = f.section(data, "team", required=True)
    if "start" not in team:
        raise f.fail("team.start", "is missing")
    start = f.points(team["start"], "team.start", min_count=2)
    mav_radius = f.number(_prefixed(team, "team"), "team.mav_radius", 0.0)
    if mav_radius < 0:
        raise f.fail("team.mav_radius", f"must be >= 0 (got {mav_radius:g})")
    if 2 * mav_radius >= min(xmax - xmin, ymax - ymin):
        raise f.fail("team.mav_radius", f"leaves no room inside world.bounds (got {mav_radius:g})")

    cons = _prefixed(f.section(data, "constraints", required=True), "constraints")
    min_sep = f.positive(cons, "constraints.min_separation")
    max_range = f.positive(cons, "constraints.max_range")
    if max_range <= min_sep:
        raise f.fail("constraints.max_range", f"must be > min_separation (got {max_range:g} <= {min_sep:g})")
    mode = cons.get("constraints.localization", "connected")
    if mode not in LOCALIZATION_MODES:
        raise f.fail("constraints.localization", f"must be one of {', '.join(LOCALIZATION_MODES)} (got {mode!r})")
    min_nb = cons.get("constraints.min_neighbors", 1)
    if isinstance(min_nb, bool) or not isinstance(min_nb, int) or not 1 <= min_nb <= len(start) - 1:
        raise f.fail("constraints.min_neighbors", f"must be a whole number from 1 to {len(start) - 1} (got {min_nb!r})")
    los = cons.get("constraints.line_of_sight", False)
    if not isinstance(los, bool):
        raise f.fail("constraints.line_of_sight", f"must be true or false (got {los!r})")

    cam = _prefixed(f.section(data, "camera", required=False), "camera")
    footprint = cam.get("camera.footprint", [1.0, 1.0])
    if (
        not isinstance(footprint, (list, tuple))
        or len(footprint) != 2
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0 for v in footprint)
    ):
        raise f.fail("camera.footprint", f"must be [w, h] with positive finite numbers (got {footprint!r})")

    mot = _prefixed(f.section(data, "motion", required=False), "motion")
    motion = Motion(
        max_speed=f.positive(mot, "motion.max_speed", 2.0),
        max_acceleration=f.positive(mot, "motion.max_acceleration", 1.0),
        altitude=f.positive(mot, "motion.altitude", 2.0),
    )
    saf = _prefixed(f.section(data, "safety", required=False), "safety")
    margins = {key: f.number(saf, f"safety.{key}", 0.0) for key in SAFETY_KEYS}
    given = frozenset(key for key in SAFETY_KEYS if f"safety.{key}" in saf)
    _check_safety(f, margins, mav_radius, min_sep, max_range, (xmin, ymin, xmax, ymax))
    velocity, acceleration = (_start_state(f, team, key, len(start), limit, unit)
                              for key, limit, unit in (("start_velocity", motion.max_speed, "m/s"),
                                                       ("start_acceleration", motion.max_acceleration, "m/s^2")))
    planner = data.get("planner") or {}
    if not isinstance(planner, Mapping):
        raise f.fail("planner", f"must be a mapping (got {type(planner).__name__})")

    scenario = Scenario(
        name=name,
        world=World(bounds=(xmin, ymin, xmax, ymax), obstacles=obstacles, goal_areas=goal_areas),
        team=Team(start=frozen_array(start), mav_radius=mav_radius, start_velocity=velocity,
                  start_acceleration=acceleration),
        constraints=Constraints(
            min_separation=min_sep,
            max_range=max_range,
            localization=mode,
            min_neighbors=int(min_nb),
            line_of_sight=los,
        ),
        camera=Camera(footprint=(float(footprint[0]), float(footprint[1]))),
        motion=motion,
        safety=Safety(**margins, given=given),
        planner=MappingProxyType(dict(planner)),
        source=label,
    )
    return scenario


def _start_state(f: Fields, team: Mapping, key: str, n: int, limit: float, unit: str) -> np.ndarray | None:
    """``team.start_velocity`` or ``team.start_acceleration`` (FORMATS.md, Moving start): one
    [x, y] per MAV, each within its motion limit; None when absent or all zero (rest)."""
    if team.get(key) is None:
        return None
    full = f"team.{key}"
    value = f.points(team[key], full)
    if len(value) != n:
        raise f.fail(full, f"must hold one [x, y] per MAV of team.start ({n}) (got {len(value)})")
    size = np.linalg.norm(value, axis=1)
    worst = int(np.argmax(size))
    name = "motion.max_speed" if key == "start_velocity" else "motion.max_acceleration"
    if size[worst] > limit * (1 + 1e-9):
        raise f.fail(f"{full}[{worst}]", f"is {size[worst]:g} {unit}, beyond {name} {limit:g} {unit}")
    return frozen_array(value) if np.any(value != 0) else None


def _check_safety(f: Fields, margins: dict[str, float], mav_radius: float, min_sep: float, max_range: float,
                  bounds: tuple, *, in_file: bool = True) -> None:
    """The margins must be >= 0 and leave room: a range above the separation, a team in the bounds.

    Errors name the file's keys (``safety.range_margin``), or with ``in_file=False`` the
    API's (``range_margin``, also as ``SwarmpathError.key``)."""

    def fail(key: str, problem: str) -> SwarmpathError:
        return f.fail(f"safety.{key}", problem) if in_file else f.fail(key, problem, key=key)

    for key, value in margins.items():
        if value < 0:
            raise fail(key, f"must be >= 0 (got {value:g})")
    if max_range - margins["range_margin"] <= min_sep + margins["separation_margin"]:
        raise fail("range_margin", "leaves no room between the separation and the range kept with margins "
                   f"({max_range:g} - {margins['range_margin']:g} <= {min_sep:g} + {margins['separation_margin']:g})")
    xmin, ymin, xmax, ymax = bounds
    if 2 * (mav_radius + margins["obstacle_margin"]) >= min(xmax - xmin, ymax - ymin):
        raise fail("obstacle_margin", f"leaves no room inside world.bounds (got {margins['obstacle_margin']:g})")


def with_safety(scenario: Scenario, overrides: Mapping[str, float]) -> Scenario:
    """The scenario with some safety margins replaced (``obstacle_margin``, ... in m), checked
    as the file's would be; errors name the key (``SwarmpathError.key``)."""
    if not overrides:
        return scenario
    margins = {key: getattr(scenario.safety, key) for key in SAFETY_KEYS} | {k: float(v) for k, v in overrides.items()}
    c = scenario.constraints
    _check_safety(Fields(scenario.source), margins, scenario.team.mav_radius, c.min_separation, c.max_range,
                  scenario.world.bounds, in_file=False)
    return replace(scenario, safety=Safety(**margins, given=scenario.safety.given | frozenset(overrides)))


#: The scenarios shipped with the package (``swarmpath run corridor``).
BUNDLED = Path(__file__).resolve().parents[1] / "scenarios"


def resolve_scenario(arg: str) -> Path:
    """A scenario file path, or the name of a bundled scenario (``corridor``, ``forest``...).
    A file of the name wins over the bundled scenario; a folder of the name does not (it is
    no scenario: ``run forest --out forest`` then ``run forest`` plans the bundled one)."""
    path = Path(arg)
    if path.is_file() or (not path.exists() and path.suffix in (".yaml", ".yml", ".json")):
        return path
    bundled = _bundled(arg)
    if bundled is not None:
        return bundled
    if path.exists():
        return path  # a folder: read_text says so
    names = ", ".join(sorted(p.stem for p in BUNDLED.glob("*.yaml")))
    raise SwarmpathError(f"{arg}: no such scenario file or bundled scenario (bundled: {names})")


def is_shadowed_name(arg: str) -> bool:
    """Whether ``arg`` names both a folder here and a bundled scenario (the bundled one is used)."""
    return Path(arg).is_dir() and _bundled(arg) is not None


def _bundled(name: str) -> Path | None:
    path = BUNDLED / f"{name}.yaml"
    return path if "/" not in name and path.is_file() else None


def _prefixed(section: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    return {f"{prefix}.{k}": v for k, v in section.items()}


def scenario_to_mapping(scenario: Scenario) -> dict[str, Any]:
    """The file's mapping of a scenario (docs/formats.md), every default written out but the
    safety margins left out (which ``run`` chooses): edit it and give it back to
    :func:`scenario_from_mapping`, which validates it again.

    >>> from swarmpath.scenario.io import load_scenario
    >>> s = load_scenario(BUNDLED / "corridor.yaml")
    >>> data = scenario_to_mapping(s)
    >>> data["team"]["mav_radius"] = 0.05
    >>> scenario_from_mapping(data, label=s.source).team.mav_radius
    0.05
    >>> scenario_to_mapping(scenario_from_mapping(scenario_to_mapping(s))) == scenario_to_mapping(s)
    True
    """
    w, t, c, m = scenario.world, scenario.team, scenario.constraints, scenario.motion
    return {
        "format": SCENARIO_FORMAT,
        "name": scenario.name,
        "world": {"bounds": list(w.bounds), "obstacles": [p.tolist() for p in w.obstacles],
                  "goal_areas": [p.tolist() for p in w.goal_areas]},
        "team": {"start": t.start.tolist(), "mav_radius": t.mav_radius,
                 **{key: getattr(t, key).tolist() for key in ("start_velocity", "start_acceleration")
                    if getattr(t, key) is not None}},
        "constraints": {"min_separation": c.min_separation, "max_range": c.max_range, "localization": c.localization,
                        "min_neighbors": c.min_neighbors, "line_of_sight": c.line_of_sight},
        "camera": {"footprint": list(scenario.camera.footprint)},
        "motion": {"max_speed": m.max_speed, "max_acceleration": m.max_acceleration, "altitude": m.altitude},
        "safety": {key: getattr(scenario.safety, key) for key in SAFETY_KEYS if key in scenario.safety.given},
        "planner": dict(scenario.planner),
    }
