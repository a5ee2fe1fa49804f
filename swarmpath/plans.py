"""Plan files (docs/formats.md, section Plan file): the :class:`Plan`, loaded and validated
against its scenario (errors name the file and the key), saved atomically."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.files import jsonable, read_text, write_atomic
from swarmpath.scenario.fields import Fields
from swarmpath.scenario.model import Scenario

PLAN_FORMAT = "swarmpath.plan/1"
#: docs/formats.md: samples are at most this far apart in time, s.
MAX_SAMPLE_DT = 0.05


@dataclass(frozen=True)
class Plan:
    """A plan file's content (docs/formats.md, section Plan file).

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
    f = Fields(label)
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


def _pieces(f: Fields, value: Any, n: int) -> tuple[tuple[float, np.ndarray], ...]:
    """docs/formats.md plan pieces: a list of {"duration": T > 0, "coef": (d + 1, n, 2)}."""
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


def _array(f: Fields, value: Any, key: str, shape: tuple, shape_text: str, n: int) -> np.ndarray:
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


def save_plan(path: str | os.PathLike, plan: Plan) -> None:
    """Write a plan file atomically (a reader never sees a half-written file)."""
    write_atomic(path, json.dumps(plan_to_mapping(plan), separators=(",", ":")) + "\n")
