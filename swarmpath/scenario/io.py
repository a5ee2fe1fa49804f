"""Scenario and plan files: load, validate (errors name the file and key), save atomically."""

from __future__ import annotations

import difflib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np
import shapely
import yaml

from swarmpath.errors import SwarmpathError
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
PLAN_FORMAT = "swarmpath.plan/1"
#: FORMATS.md: samples are at most this far apart in time, s.
MAX_SAMPLE_DT = 0.05

_SECTIONS = {
    "": {"format", "name", "world", "team", "constraints", "camera", "motion", "safety", "planner"},
    "world": {"bounds", "obstacles", "goal_areas"},
    "team": {"start", "mav_radius"},
    "constraints": {"min_separation", "max_range", "localization", "min_neighbors", "line_of_sight"},
    "camera": {"footprint"},
    "motion": {"max_speed", "max_acceleration", "altitude"},
    "safety": {"obstacle_margin", "separation_margin", "range_margin"},
}


class _Fields:
    """Reads typed values out of nested mappings; every failure names file and key."""

    def __init__(self, label: str):
        self.label = label

    def fail(self, key: str, problem: str) -> SwarmpathError:
        where = f"{key} " if key else ""
        return SwarmpathError(f"{self.label}: {where}{problem}")

    def section(self, data: Any, key: str, *, required: bool) -> Mapping[str, Any]:
        value = _get(data, key)
        if value is None:
            if required:
                raise self.fail(key, "is missing")
            return {}
        if not isinstance(value, Mapping):
            raise self.fail(key, f"must be a mapping (got {type(value).__name__})")
        self.no_unknown_keys(value, key)
        return value

    def no_unknown_keys(self, mapping: Mapping[str, Any], key: str) -> None:
        known = _SECTIONS[key]
        for name in mapping:
            if name not in known:
                hint = difflib.get_close_matches(str(name), sorted(known), n=1)
                suggestion = f"; did you mean '{hint[0]}'?" if hint else f"; known keys: {', '.join(sorted(known))}"
                raise self.fail(_join(key, str(name)), f"is not a known key{suggestion}")

    def number(self, section: Mapping, key: str, default: float | None = None) -> float:
        if key not in section:
            if default is None:
                raise self.fail(key, "is missing")
            return float(default)
        value = section[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number (got {value!r})")
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite (got {value!r})")
        return float(value)

    def positive(self, section: Mapping, key: str, default: float | None = None) -> float:
        value = self.number(section, key, default)
        if value <= 0:
            raise self.fail(key, f"must be > 0 (got {value:g})")
        return value

    def points(self, value: Any, key: str, *, min_count: int = 1) -> np.ndarray:
        """A list of [x, y] pairs as an (m, 2) float array."""
        if not isinstance(value, (list, tuple)):
            raise self.fail(key, f"must be a list of [x, y] points (got {type(value).__name__})")
        if len(value) < min_count:
            raise self.fail(key, f"must have at least {min_count} points (got {len(value)})")
        for i, p in enumerate(value):
            if (
                not isinstance(p, (list, tuple))
                or len(p) != 2
                or any(isinstance(c, bool) or not isinstance(c, (int, float)) for c in p)
            ):
                raise self.fail(f"{key}[{i}]", f"must be a pair of numbers [x, y] (got {p!r})")
            if not all(math.isfinite(c) for c in p):
                raise self.fail(f"{key}[{i}]", f"must be finite (got {p!r})")
        return np.array(value, dtype=float)

    def polygon(self, value: Any, key: str) -> np.ndarray:
        pts = self.points(value, key, min_count=3)
        if len(pts) > 3 and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]  # an explicitly closed ring
        if len(pts) < 3:
            raise self.fail(key, "must have at least 3 distinct vertices")
        poly = shapely.Polygon(pts)
        if not shapely.LinearRing(pts).is_simple:
            raise self.fail(key, "is self-intersecting (must be a simple polygon)")
        if not poly.is_valid or poly.area <= 0:
            raise self.fail(key, f"is not a valid simple polygon ({shapely.is_valid_reason(poly)})")
        return pts

    def polygons(self, section: Mapping, key: str, full_key: str, *, required: bool) -> tuple[np.ndarray, ...]:
        value = section.get(key)
        if value is None:
            if required:
                raise self.fail(full_key, "is missing")
            return ()
        if not isinstance(value, (list, tuple)):
            raise self.fail(full_key, f"must be a list of polygons (got {type(value).__name__})")
        if required and not value:
            raise self.fail(full_key, "must hold at least one polygon")
        return tuple(frozen_array(self.polygon(p, f"{full_key}[{i}]")) for i, p in enumerate(value))


def _get(data: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(data, Mapping):
            return None
        data = data.get(part)
    return data


def _join(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def read_text(path: str | os.PathLike, label: str | None = None) -> str:
    """A text file's content; SwarmpathError naming ``label`` (default: the path) on failure."""
    label = label or str(path)
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SwarmpathError(f"{label}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SwarmpathError(f"{label}: cannot read ({exc.__class__.__name__}: {exc})") from None


def read_mapping(path: str | os.PathLike, label: str | None = None) -> Mapping[str, Any]:
    """Parse a YAML or JSON file into a mapping; SwarmpathError on any failure."""
    label = label or str(path)
    return parse_mapping(read_text(path, label), label, json_text=str(path).endswith(".json"))


def parse_mapping(text: str, label: str, *, json_text: bool = False) -> Mapping[str, Any]:
    """Parse YAML (or JSON) text into a mapping; SwarmpathError naming ``label`` on failure."""
    try:
        data = json.loads(text) if json_text else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
        raise SwarmpathError(f"{label}: not valid {'JSON' if json_text else 'YAML'} ({first})") from None
    if not isinstance(data, Mapping):
        raise SwarmpathError(f"{label}: must hold a mapping at the top level (got {type(data).__name__})")
    return data


def scenario_from_text(text: str, label: str) -> Scenario:
    """A scenario from the text of its file (how worker processes rebuild it)."""
    return scenario_from_mapping(parse_mapping(text, label), label=label, default_name=Path(label).stem)


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Load, validate and return a scenario (FORMATS.md), every default applied.

    Raises
    ------
    SwarmpathError
        naming the file and the offending key, for any rule of FORMATS.md broken,
        including a start configuration that is itself infeasible.
    """
    data = read_mapping(path)
    default_name = Path(path).stem
    return scenario_from_mapping(data, label=str(path), default_name=default_name)


def scenario_from_mapping(data: Mapping[str, Any], *, label: str = "<scenario>", default_name: str = "scenario") -> Scenario:
    """Validate a parsed scenario mapping; see :func:`load_scenario`."""
    f = _Fields(label)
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
    _check_safety(f, margins, mav_radius, min_sep, max_range, (xmin, ymin, xmax, ymax))
    planner = data.get("planner") or {}
    if not isinstance(planner, Mapping):
        raise f.fail("planner", f"must be a mapping (got {type(planner).__name__})")

    scenario = Scenario(
        name=name,
        world=World(bounds=(xmin, ymin, xmax, ymax), obstacles=obstacles, goal_areas=goal_areas),
        team=Team(start=frozen_array(start), mav_radius=mav_radius),
        constraints=Constraints(
            min_separation=min_sep,
            max_range=max_range,
            localization=mode,
            min_neighbors=int(min_nb),
            line_of_sight=los,
        ),
        camera=Camera(footprint=(float(footprint[0]), float(footprint[1]))),
        motion=motion,
        safety=Safety(**margins),
        planner=MappingProxyType(dict(planner)),
        source=label,
    )
    _check_start(scenario, f)
    return scenario


def _check_safety(f: _Fields, margins: dict[str, float], mav_radius: float, min_sep: float, max_range: float,
                  bounds: tuple, names: Mapping[str, str] | None = None) -> None:
    """The margins must be >= 0 and leave room: a range above the separation, a team in the bounds."""
    name = {key: f"safety.{key}" for key in SAFETY_KEYS} | dict(names or {})
    for key, value in margins.items():
        if value < 0:
            raise f.fail(name[key], f"must be >= 0 (got {value:g})")
    if max_range - margins["range_margin"] <= min_sep + margins["separation_margin"]:
        raise f.fail(name["range_margin"], "leaves no room between the separation and the range kept with margins "
                     f"({max_range:g} - {margins['range_margin']:g} <= {min_sep:g} + {margins['separation_margin']:g})")
    xmin, ymin, xmax, ymax = bounds
    if 2 * (mav_radius + margins["obstacle_margin"]) >= min(xmax - xmin, ymax - ymin):
        raise f.fail(name["obstacle_margin"], f"leaves no room inside world.bounds (got {margins['obstacle_margin']:g})")


def with_safety(scenario: Scenario, overrides: Mapping[str, float]) -> Scenario:
    """The scenario with some safety margins replaced (``run --obstacle-margin`` etc.), checked
    as the file's would be; errors name the command-line option."""
    if not overrides:
        return scenario
    margins = {key: getattr(scenario.safety, key) for key in SAFETY_KEYS} | {k: float(v) for k, v in overrides.items()}
    c = scenario.constraints
    _check_safety(_Fields(scenario.source), margins, scenario.team.mav_radius, c.min_separation, c.max_range,
                  scenario.world.bounds, names={key: "--" + key.replace("_", "-") for key in SAFETY_KEYS})
    return replace(scenario, safety=Safety(**margins))


#: The scenarios shipped with the package (``swarmpath run corridor``).
BUNDLED = Path(__file__).resolve().parents[1] / "scenarios"


def resolve_scenario(arg: str) -> Path:
    """A scenario file path, or the name of a bundled scenario (``corridor``, ``forest``...)."""
    path = Path(arg)
    if path.exists() or path.suffix in (".yaml", ".yml", ".json"):
        return path
    bundled = BUNDLED / f"{arg}.yaml"
    if bundled.exists():
        return bundled
    names = ", ".join(sorted(p.stem for p in BUNDLED.glob("*.yaml")))
    raise SwarmpathError(f"{arg}: no such scenario file or bundled scenario (bundled: {names})")


def _prefixed(section: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    return {f"{prefix}.{k}": v for k, v in section.items()}


def _check_start(scenario: Scenario, f: _Fields) -> None:
    # Imported here: the checker is built on the scenario model, not the other way round.
    from swarmpath.geometry.feasibility import FeasibilityChecker

    found = FeasibilityChecker(scenario).config_violations(scenario.team.start)
    if found:
        v = found[0]
        raise f.fail("team.start", f"is infeasible: {v.describe(with_index=False)}")


# ---------------------------------------------------------------------------------------
# Plan files


@dataclass(frozen=True)
class Plan:
    """A plan file's content (FORMATS.md, section Plan file).

    waypoints, (r, n, 2), m; times, (r,) s or None; samples_t (m,) s and
    samples_positions (m, n, 2) m, or None; meta, free-form JSON-able mapping; pieces,
    the timed trajectory as ``(duration s, coef (d + 1, n, 2) m)`` pairs, ascending
    powers of the local time, consecutive from t = 0, or None.
    """

    scenario: str
    waypoints: np.ndarray
    times: np.ndarray | None = None
    samples_t: np.ndarray | None = None
    samples_positions: np.ndarray | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    pieces: tuple[tuple[float, np.ndarray], ...] | None = None


def load_plan(path: str | os.PathLike, scenario: Scenario) -> Plan:
    """Load and validate a plan file against its scenario.

    Raises
    ------
    SwarmpathError
        naming the file and key: wrong shapes, non-finite numbers, a first
        configuration that is not ``team.start``, times not starting at 0 or not
        strictly increasing, samples more than 0.05 s apart, pieces of a wrong shape
        or with durations that are not > 0.
    """
    label = str(path)
    text = read_text(path, label)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SwarmpathError(f"{label}: not valid JSON ({exc})") from None
    return plan_from_mapping(data, scenario, label=label)


def plan_from_mapping(data: Any, scenario: Scenario, *, label: str = "<plan>") -> Plan:
    """Validate a parsed plan mapping; see :func:`load_plan`."""
    f = _Fields(label)
    if not isinstance(data, Mapping):
        raise f.fail("", "must hold a JSON object at the top level")
    if "format" in data and data["format"] != PLAN_FORMAT:
        raise f.fail("format", f"must be '{PLAN_FORMAT}' (got {data['format']!r})")
    name = data.get("scenario", scenario.name)
    if name != scenario.name:
        raise f.fail("scenario", f"names '{name}' but the scenario is '{scenario.name}'")
    n = scenario.n
    if "waypoints" not in data:
        raise f.fail("waypoints", "is missing")
    W = _array(f, data["waypoints"], "waypoints", (None, n, 2), "(r, n, 2)", n)
    if W.shape[0] < 1:
        raise f.fail("waypoints", "must hold at least one configuration")
    gap = np.abs(W[0] - scenario.team.start).max()
    if gap > 1e-6:
        raise f.fail("waypoints[0]", f"must equal team.start of {scenario.source} (differs by {gap:.3g} m)")

    times = None
    if data.get("times") is not None:
        times = _array(f, data["times"], "times", (W.shape[0],), "(r,), one per configuration", n)
        if times[0] != 0:
            raise f.fail("times[0]", f"must be 0 (got {times[0]:g})")
        bad = np.flatnonzero(np.diff(times) <= 0)
        if bad.size:
            raise f.fail(f"times[{bad[0] + 1}]", "must be strictly increasing")

    samples_t = samples_P = None
    if data.get("samples") is not None:
        samples = data["samples"]
        if not isinstance(samples, Mapping) or "t" not in samples or "positions" not in samples:
            raise f.fail("samples", "must be an object with keys 't' and 'positions'")
        samples_t = _array(f, samples["t"], "samples.t", (None,), "(m,)", n)
        samples_P = _array(f, samples["positions"], "samples.positions", (samples_t.shape[0], n, 2), "(m, n, 2) with m = len(samples.t)", n)
        dt = np.diff(samples_t)
        if np.any(dt <= 0):
            raise f.fail(f"samples.t[{int(np.flatnonzero(dt <= 0)[0]) + 1}]", "must be strictly increasing")
        if np.any(dt > MAX_SAMPLE_DT + 1e-9):
            i = int(np.flatnonzero(dt > MAX_SAMPLE_DT + 1e-9)[0])
            raise f.fail(f"samples.t[{i + 1}]", f"is {dt[i]:.3g} s after the previous sample (at most {MAX_SAMPLE_DT} s)")

    pieces = None if data.get("pieces") is None else _pieces(f, data["pieces"], n)
    meta = data.get("meta") or {}
    if not isinstance(meta, Mapping):
        raise f.fail("meta", "must be an object")
    return Plan(scenario=scenario.name, waypoints=W, times=times, samples_t=samples_t, samples_positions=samples_P,
                meta=meta, pieces=pieces)


def _pieces(f: _Fields, value: Any, n: int) -> tuple[tuple[float, np.ndarray], ...]:
    """FORMATS.md plan pieces: a list of {"duration": T > 0, "coef": (d + 1, n, 2)}."""
    if not isinstance(value, list):
        raise f.fail("pieces", 'must be a list of {"duration": T, "coef": C} objects')
    out = []
    for j, item in enumerate(value):
        key = f"pieces[{j}]"
        if not isinstance(item, Mapping) or "duration" not in item or "coef" not in item:
            raise f.fail(key, "must be an object with keys 'duration' and 'coef'")
        T = item["duration"]
        if isinstance(T, bool) or not isinstance(T, (int, float)) or not math.isfinite(T) or T <= 0:
            raise f.fail(f"{key}.duration", f"must be a finite number > 0 (got {T!r})")
        C = _array(f, item["coef"], f"{key}.coef", (None, n, 2), "(d + 1, n, 2)", n)
        if C.shape[0] < 1:
            raise f.fail(f"{key}.coef", "must hold at least one coefficient")
        out.append((float(T), C))
    return tuple(out)


def _array(f: _Fields, value: Any, key: str, shape: tuple, shape_text: str, n: int) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (ValueError, TypeError):
        raise f.fail(key, f"must be a numeric array of shape {shape_text} (ragged or non-numeric)") from None
    if a.ndim != len(shape) or any(want is not None and got != want for got, want in zip(a.shape, shape)):
        raise f.fail(key, f"must have shape {shape_text} for {n} MAVs (got {a.shape})")
    if not np.all(np.isfinite(a)):
        raise f.fail(key, "must hold finite numbers only (found NaN or infinity)")
    return a


def plan_to_mapping(plan: Plan) -> dict[str, Any]:
    """The JSON object of a plan file."""
    out: dict[str, Any] = {"format": PLAN_FORMAT, "scenario": plan.scenario, "waypoints": np.asarray(plan.waypoints).tolist()}
    if plan.times is not None:
        out["times"] = np.asarray(plan.times).tolist()
    if plan.samples_t is not None:
        out["samples"] = {"t": np.asarray(plan.samples_t).tolist(), "positions": np.asarray(plan.samples_positions).tolist()}
    if plan.pieces is not None:
        out["pieces"] = [{"duration": float(T), "coef": np.asarray(C).tolist()} for T, C in plan.pieces]
    out["meta"] = jsonable(plan.meta)
    return out


def jsonable(value: Any) -> Any:
    """Plain JSON values: arrays to lists, numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def save_plan(path: str | os.PathLike, plan: Plan) -> None:
    """Write a plan file atomically (a reader never sees a half-written file)."""
    write_atomic(path, json.dumps(plan_to_mapping(plan), separators=(",", ":")) + "\n")


def write_atomic(path: str | os.PathLike, text: str | bytes) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    mode = "wb" if isinstance(text, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
