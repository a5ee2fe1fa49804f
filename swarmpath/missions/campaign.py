"""Mission campaigns: many missions over bundled and generated maps, random events, statistics.

A campaign draws each mission's map (a bundled scenario, or one of
:func:`swarmpath.scenario.generate.random_scenario`'s), its disturbance level and its events
(:func:`swarmpath.missions.generate.random_events`, each event drawn against a dry run of
the mission's own re-planning, :func:`swarmpath.missions.loop.forecast`), plans each map once
per level before take-off, and flies the missions in batches, one engine (the compiled
one by default) for every MAV of a batch (:func:`swarmpath.missions.loop.fly_missions`). Every mission's
outcome is a plain row (:func:`row`) for the statistics of :func:`summary`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, Iterator

import numpy as np

from swarmpath.missions.events import events_from_mapping
from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions, forecast, initial_plan, mission_margins


@dataclass(frozen=True)
class MissionSpec:
    """One mission of a campaign: ``label`` (map), its scenario mapping, level, seed, events mapping."""

    label: str
    scenario: dict
    level: str
    seed: int
    events: dict


class Planned:
    """Plans before take-off, made once per map and level (a campaign flies a map many times)."""

    def __init__(self):
        self._plans: dict = {}
        self.wall = 0.0
        self.skipped: list[str] = []

    def duration(self, label: str, level: str) -> float:
        """The undisturbed duration of a map's plan at a level, s (inf if not planned)."""
        for (name, lvl, _), plan in self._plans.items():
            if name == label and lvl == level:
                return float(plan.times[-1])
        return float("inf")

    def get(self, label: str, scenario, options: MissionOptions):
        options = mission_margins(scenario, options)[0]
        key = (label, options.level, options.safety)
        if key not in self._plans:
            started = time.perf_counter()
            self._plans[key] = initial_plan(scenario, options, seed=0)
            self.wall += time.perf_counter() - started
        return self._plans[key]


def draw_events(spec_scenario: dict, scenario, options: MissionOptions, plan, rng: np.random.Generator, *,
                count=(1, 3)) -> dict:
    """Random events for one mission, drawn against its own dry run."""
    from swarmpath.missions.generate import random_events

    options = mission_margins(scenario, options)[0]
    margin = max(options.safety.obstacle_margin, options.safety.range_margin)  # new obstacles and links keep it
    trace = forecast(scenario, options, initial=plan, seed=0)
    return random_events(rng, spec_scenario, trace, count=count, margin=margin)


def fly_batch(specs: list[MissionSpec], planned: Planned, *, options: MissionOptions = MissionOptions(),
              engine: str | None = None) -> list[dict]:
    """Fly a batch of missions together; one :func:`row` each."""
    runs = mission_runs(specs, planned, options=options)
    started = time.perf_counter()
    results = fly_missions(runs, engine=engine)
    wall = time.perf_counter() - started
    return [row(spec, result, wall / len(specs)) for spec, result in zip(specs, results)]


def mission_runs(specs: list[MissionSpec], planned: Planned, *,
                 options: MissionOptions = MissionOptions()) -> list[MissionRun]:
    """The missions of specs, ready to fly (each map's plan before take-off made once)."""
    from swarmpath.scenario.io import scenario_from_mapping

    runs = []
    for spec in specs:
        scenario = scenario_from_mapping(spec.scenario, label=spec.label)
        opts = replace(options, level=spec.level)
        plan = planned.get(spec.label, scenario, opts)
        runs.append(MissionRun(scenario, events_from_mapping(spec.events, scenario), options=opts, seed=spec.seed,
                               initial=plan))
    return runs


def row(spec: MissionSpec, result, wall_s: float) -> dict[str, Any]:
    """A mission's outcome as plain values."""
    v = result.verdict
    return {
        "label": spec.label, "level": spec.level, "seed": spec.seed, "mavs": result.scenario.n,
        "events": [e["kind"] for e in spec.events["events"]], "events_file": spec.events,
        "success": v.success, "best_reported": v.best_reported, "reasons": list(v.reasons),
        "rules_broken": v.rules_broken,
        "violations": [str(x) for x in v.violations[:5]],
        "splits": len(v.splits),
        "replans": [{"trigger": r.trigger, "outcome": r.outcome, "strategy": r.strategy, "latency": r.latency,
                     "reaction": r.reaction, "wall": r.wall, "cpu": r.cpu, "missed": r.missed,
                     "commit_delay": None if r.commit is None else r.commit - r.t}
                    for r in result.replans],
        "extra_time": result.extra_time, "undisturbed": result.undisturbed_duration,
        "min_separation": v.min_separation, "min_clearance": v.min_clearance,
        "margins": [result.options.safety.obstacle_margin, result.options.safety.separation_margin,
                    result.options.safety.range_margin],
        "worst_deviation": _worst_deviation(result),
        "flown": float(result.flight.t[-1]), "wall_s": wall_s,
    }


def bundled_specs(names, levels, missions: int, *, seed: int = 0, count=(1, 3),
                  options: MissionOptions = MissionOptions(), planned: Planned | None = None) -> Iterator[MissionSpec]:
    """``missions`` missions per bundled map and level, each with its own events."""
    from swarmpath.files import read_mapping
    from swarmpath.scenario.io import load_scenario, resolve_scenario

    planned = planned or Planned()
    for name in names:
        path = resolve_scenario(name)
        mapping = dict(read_mapping(path))
        scenario = load_scenario(path)
        for level in levels:
            opts = replace(options, level=level)
            plan = planned.get(name, scenario, opts)
            for k in range(missions):
                rng = np.random.default_rng([seed, _h(name), _h(level), k])
                yield MissionSpec(name, mapping, level, int(rng.integers(2**31)),
                                  draw_events(mapping, scenario, opts, plan, rng, count=count))


def generated_specs(maps: int, levels, missions: int, *, seed: int = 0, mavs=(3, 20), count=(1, 3),
                    options: MissionOptions = MissionOptions(), planned: Planned | None = None,
                    size=(15.0, 30.0)) -> Iterator[MissionSpec]:
    """``missions`` missions on each of ``maps`` random maps (families at random), the maps'
    levels taking turns (one plan before take-off per map). A map that the planner cannot
    plan (or whose events cannot be drawn), or whose start keeps less than the level's margins
    (:func:`~swarmpath.missions.loop.mission_margins` capped at the start's slack: the level's
    own start errors would break a rule at take-off, before any plan acts), is drawn again (it
    is counted in ``skipped``)."""
    from swarmpath.errors import SwarmpathError
    from swarmpath.scenario.generate import random_scenario
    from swarmpath.scenario.io import scenario_from_mapping

    planned = planned or Planned()
    made = 0
    k = 0
    while made < maps:
        rng = np.random.default_rng([seed, 7, k])
        label = f"generated-{seed}-{k}"
        k += 1
        mapping = random_scenario(rng, mavs=mavs, size=size, name=label)
        scenario = scenario_from_mapping(mapping, label=label)
        specs = []
        level = levels[made % len(levels)]
        try:
            opts = replace(options, level=level)
            _, choice = mission_margins(scenario, opts)
            tight = sorted(k for k, src in choice["source"].items() if src == "start")
            if tight:  # the level's start errors alone can break a rule at take-off: no mission to fly
                raise SwarmpathError(f"its start keeps less than the {level} level's {', '.join(tight)}")
            plan = planned.get(label, scenario, opts)
            for j in range(missions):
                r = np.random.default_rng([seed, 7, k, _h(level), j])
                specs.append(MissionSpec(label, mapping, level, int(r.integers(2**31)),
                                         draw_events(mapping, scenario, opts, plan, r, count=count)))
        except SwarmpathError as exc:
            planned.skipped.append(f"{label}: {exc}")
            continue  # no plan (or no events): another map
        made += 1
        yield from specs


def _worst_deviation(result) -> float:
    """The largest horizontal distance of a flying MAV from its reference over the flight, m."""
    f = result.flight
    err = np.linalg.norm(f.positions[..., :2] - f.planned[..., :2], axis=-1)
    for e in result.events:
        if e.kind == "lose":
            err[f.t >= e.t, e.mav] = 0.0
    return float(err.max())


def _h(text: str) -> int:
    return int.from_bytes(text.encode()[:8].ljust(8, b"\0"), "little") % 2**31
