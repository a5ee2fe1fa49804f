"""Statistical reliability: plans flown with quadrotor dynamics under random disturbances.

For each map, ``plans`` planner seeds each give a final (shortcut and minimised) path;
each path is timed with every profile and flown ``runs`` times, draw j of the
disturbances being the same for every profile (paired comparison). Draws are flown in
tasks of ``chunk`` (the compiled engine flies a MAV-flight in about a millisecond, so a
task of one flight costs little more than one of many; a worker keeps the timed plan it
last flew); each finished task is committed at once, and a batch started again skips the
runs already stored.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.experiments.executors import Executor
from swarmpath.experiments.store import Store
from swarmpath.stats import wilson  # noqa: F401  (its home was here; callers import it from both)


@dataclass(frozen=True)
class Reliability:
    """One map's reliability batch."""

    label: str
    scenario_text: str
    plans: int
    runs: int
    profiles: tuple[str, ...] = ("constant", "stop", "blend")
    vehicle: str = "crazyflie"
    severity: float = 1.0
    #: a named disturbance level (calm, light, moderate, strong); when set, replaces severity
    level: str | None = None
    #: the flight controller (swarmpath.simulation.control): plain, feedforward, integral
    controller: str = "integral"
    seed: int = 0
    chunk: int = 1
    planner_options: dict = field(default_factory=dict)

    @property
    def config(self) -> dict:
        draws = {"level": self.level} if self.level else {"severity": self.severity}
        return {"seed": self.seed, "vehicle": self.vehicle, **draws, "controller": self.controller,
                "planner": self.planner_options}

    @property
    def key(self) -> str:
        blob = json.dumps({"kind": "reliability", "scenario": self.scenario_text, **self.config}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def sim_seed(self, t: int, j: int) -> int:
        return int(np.random.SeedSequence([self.seed, t, j, 7]).generate_state(1)[0])


def final_path_task(scenario_text: str, label: str, seed: int, planner_options: dict,
                    margins: dict | None = None) -> dict:
    """Worker: plan, shortcut and minimise with ``seed`` (keeping the safety ``margins``,
    default the scenario's own); a ``trajectories`` row."""
    from swarmpath import api, metrics
    from swarmpath.scenario.io import scenario_from_text, with_safety

    scenario = scenario_from_text(scenario_text, label)
    try:
        scenario = with_safety(scenario, margins or {})
        # the margins given (or the scenario's own), no others: the batch flies that plan
        result = api.run(scenario, seed=seed, planner=planner_options, margins="none")
    except SwarmpathError as exc:
        return {"status": "failed", "message": str(exc)}
    raw, final = result.stages[0].W, result.final.W
    return {"status": "ok", "raw_path": json.dumps(raw.tolist()), "final_path": json.dumps(final.tolist()),
            "original_length": metrics.length(raw), "raw_configurations": int(raw.shape[0]),
            "plan_time": sum(s.time_s for s in result.stages),
            "coverage": metrics.coverage(scenario, final[-1]), "coverage_value": metrics.coverage_value(scenario, final[-1])}


def flight_task(scenario_text: str, label: str, final_path: str, profile: str, vehicle: str, severity: float | str,
                seeds: list[int], controller: str = "integral", timing_margins: dict | None = None) -> list[dict]:
    """Worker: fly one timed plan under the disturbances drawn from ``seeds`` at ``severity``
    (a number in [0, 1], or a level's name); ``flights`` rows. The plan is timed keeping the
    safety margins ``timing_margins`` (default none: the rules as written, which judge the flights)."""
    import time

    from swarmpath.simulation import Disturbance, fly_timed

    started = time.perf_counter()
    scenario, checker, path, samples, against = _timed_plan(scenario_text, label, final_path, profile,
                                                            json.dumps(timing_margins or {}, sort_keys=True))
    draws = [Disturbance.draw_level(np.random.default_rng(s), severity) if isinstance(severity, str)
             else Disturbance.draw(np.random.default_rng(s), severity) for s in seeds]
    results, _ = fly_timed(scenario, path, draws, seeds, profile=profile, vehicle=vehicle, controller=controller,
                           checker=checker, samples=samples, against=against)
    wall = (time.perf_counter() - started) / len(seeds)
    rows = []
    for result in results:
        first = result["violations"][0]["text"] if result["violations"] else None
        rows.append({
            "status": "ok", "disturbance": json.dumps(result["disturbance"]), "duration": result["plan_duration"],
            "success": int(result["feasible"]), "violations": result["n_violations"], "first_violation": first,
            "planned_min_separation": result["planned_min_separation"], "flown_min_separation": result["min_separation"],
            "localized_share": result["localized_share"], "min_clearance": result["min_clearance"],
            "max_tracking_error": result["worst_tracking_error"], "wall_time": wall,
            **result["slacks"], **{f"planned_{k}": v for k, v in result["planned_slacks"].items()},
        })
    return rows


@functools.lru_cache(maxsize=4)
def _timed_plan(scenario_text: str, label: str, final_path: str, profile: str, timing_margins: str):
    """A worker's timed plan, kept for its next tasks (a round's flights all fly one plan):
    (scenario, the checker of the rules as written, the TimedPath, its Samples, their Reference)."""
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.pipeline import planning_checker
    from swarmpath.scenario.io import scenario_from_text, with_safety
    from swarmpath.simulation import reference_of, samples_of
    from swarmpath.timing.parametrise import parametrise

    scenario = scenario_from_text(scenario_text, label)
    checker = FeasibilityChecker(scenario)
    margins = json.loads(timing_margins)
    timing_checker = planning_checker(with_safety(scenario, margins)) if margins else checker
    path = parametrise(np.array(json.loads(final_path), dtype=float), timing_checker, profile=profile).path
    samples = samples_of(path, scenario.motion.altitude)
    return scenario, checker, path, samples, reference_of(scenario, samples, checker)


def flight_rows(eid: int, trajectory: int, profile: str, plan_seed: int, repeats: list[int], seeds: list[int],
                results: list[dict]) -> list[dict]:
    """``flights`` rows of one :func:`flight_task`'s results, keyed by trajectory, profile and repeat."""
    return [{"experiment_id": eid, "trajectory": trajectory, "profile": profile, "repeat": j, "plan_seed": plan_seed,
             "sim_seed": s, **row} for j, s, row in zip(repeats, seeds, results)]


def run_reliability(batches: list[Reliability], store: Store, executor: Executor, *, progress: bool = True) -> dict:
    """Run every missing flight of ``batches``; returns counts (``runs``, ``skipped``,
    ``failed``) and the batches' ``experiments`` (their ids in the store)."""
    from tqdm import tqdm

    pending: dict = {}
    counts = {"runs": 0, "skipped": 0, "failed": 0, "experiments": []}
    total = sum(b.plans * b.runs * len(b.profiles) for b in batches)
    bar = tqdm(total=total, unit="flight", disable=not progress, dynamic_ncols=True)

    def submit_flights(b: Reliability, eid: int, t: int, final_path: str, done: set):
        for profile in b.profiles:
            todo = [j for j in range(b.runs) if (t, profile, j) not in done]
            for start in range(0, len(todo), b.chunk):
                part = todo[start:start + b.chunk]
                f = executor.submit(flight_task, b.scenario_text, b.label, final_path, profile, b.vehicle, b.level or b.severity,
                                    [b.sim_seed(t, j) for j in part], b.controller)
                pending[f] = ("flights", b, eid, t, (profile, part))

    for b in batches:
        eid = store.experiment(key=b.key, kind="reliability", scenario=Path(b.label).stem, scenario_text=b.scenario_text,
                               config=b.config)
        counts["experiments"].append(eid)
        done = store.done("flights", eid, ("trajectory", "profile", "repeat"))
        planned = {r["trajectory"]: r for r in store.rows(
            "SELECT trajectory, status, final_path FROM trajectories WHERE experiment_id = ?", (eid,))}
        for t in range(b.plans):
            finished = sum((t, p, j) in done for p in b.profiles for j in range(b.runs))
            counts["skipped"] += finished
            bar.update(finished)
            if t in planned and planned[t]["status"] != "ok":
                bar.update(b.runs * len(b.profiles) - finished)
                continue
            if finished == b.runs * len(b.profiles):
                continue
            if t in planned:
                submit_flights(b, eid, t, planned[t]["final_path"], done)
            else:
                f = executor.submit(final_path_task, b.scenario_text, b.label, b.seed + t, b.planner_options)
                pending[f] = ("plan", b, eid, t, None)
    try:
        while pending:
            for f in executor.wait_any(list(pending)):
                kind, b, eid, t, extra = pending.pop(f)
                result = f.result()
                if kind == "plan":
                    store.insert("trajectories", {"experiment_id": eid, "trajectory": t, "plan_seed": b.seed + t, **result})
                    if result["status"] == "ok":
                        submit_flights(b, eid, t, result["final_path"], set())
                    else:
                        counts["failed"] += b.runs * len(b.profiles)
                        bar.update(b.runs * len(b.profiles))
                    continue
                profile, part = extra
                rows = flight_rows(eid, t, profile, b.seed + t, part, [b.sim_seed(t, j) for j in part], result)
                store.insert_many("flights", rows)
                counts["runs"] += len(rows)
                bar.update(len(rows))
    finally:
        bar.close()
    return counts
