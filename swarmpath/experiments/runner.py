"""Batch experiments: the thesis's protocol (Hobza 2015, section 5.1), at scale.

For each map, ``trajectories`` planner seeds each give one raw path; each raw path is
shortcut and minimised ``repeats`` times with different seeds. Work is sent to an
executor (local worker processes or a Dask cluster) as plain data: the scenario's text
and the seeds; workers rebuild the scenario and the checker themselves. Rows are
committed as they arrive, and what the database already holds is skipped, so a batch
killed at any moment and started again completes the rest.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from swarmpath.errors import SwarmpathError
from swarmpath.experiments.executors import Executor
from swarmpath.experiments.store import Store
from swarmpath.pipeline import SmoothingConfig


@dataclass(frozen=True)
class Experiment:
    """One map's batch: scenario (file text and label), counts, seed and stage options."""

    label: str
    scenario_text: str
    trajectories: int
    repeats: int
    seed: int = 0
    planner_options: dict = field(default_factory=dict)
    smoothing: SmoothingConfig = SmoothingConfig()
    planner: str = "rrt"

    @property
    def config(self) -> dict:
        smoothing = asdict(self.smoothing)
        if not smoothing.pop("fixed_end"):  # absent: the thesis's fixed end, keyed as before the free end
            smoothing["free_end"] = True
        config = {"seed": self.seed, "planner": self.planner_options, "smoothing": smoothing}
        if self.planner != "rrt":  # the thesis's planner keeps the keys experiments had before
            config["planner_name"] = self.planner
        return config

    @property
    def key(self) -> str:
        """Same scenario text and options, same experiment (counts may grow)."""
        blob = json.dumps({"kind": "smoothing", "scenario": self.scenario_text, **self.config}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def plan_seed(self, t: int) -> int:
        return self.seed + t

    def smooth_seed(self, t: int, r: int) -> int:
        return int(np.random.SeedSequence([self.seed, t, r]).generate_state(1)[0])


def plan_task(scenario_text: str, label: str, seed: int, planner_options: dict, planner: str = "rrt") -> dict:
    """Worker: plan one raw path with ``planner``; a row of the ``trajectories`` table (without keys)."""
    from swarmpath import api, metrics
    from swarmpath.scenario.io import scenario_from_text

    scenario = scenario_from_text(scenario_text, label)
    try:
        result = api.plan(scenario, seed=seed, planner=planner_options, planner_name=planner)
    except SwarmpathError as exc:
        return {"status": "failed", "message": str(exc)}
    W = result.W
    return {
        "status": "ok",
        "message": result.message,
        "raw_path": json.dumps(W.tolist()),
        "original_length": metrics.length(W),
        "raw_configurations": int(W.shape[0]),
        "plan_iterations": result.iterations,
        "plan_nodes": result.nodes,
        "plan_checks": result.checks,
        "plan_time": result.time_s,
        "coverage": metrics.coverage(scenario, W[-1]),
        "coverage_value": metrics.coverage_value(scenario, W[-1]),
    }


def smooth_task(scenario_text: str, label: str, raw_path: str, seed: int, smoothing: dict) -> dict:
    """Worker: shortcut and minimise one raw path; a row of the ``runs`` table (without keys)."""
    from swarmpath import api, metrics
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.geometry.visibility import shortest_paths
    from swarmpath.scenario.io import scenario_from_text

    started = time.perf_counter()
    scenario = scenario_from_text(scenario_text, label)
    W = np.array(json.loads(raw_path), dtype=float)
    try:
        short, best = api.smooth(scenario, W, seed=seed, smoothing=SmoothingConfig(**smoothing))
    except SwarmpathError as exc:
        return {"status": "failed", "message": str(exc)}
    final = best.W
    paths = shortest_paths(scenario)  # the rules as written, for both bounds; one graph per worker
    return {
        "status": "ok",
        "original_length": metrics.length(W),
        "raw_configurations": int(W.shape[0]),
        "shortcut_configurations": short.configurations,
        "shortcut_length": short.length,
        "minimised_configurations": best.configurations,
        "minimised_length": best.length,
        "lower_bound": metrics.lower_bound(scenario, final, paths=paths),
        "lower_bound_ideal_end": metrics.lower_bound_ideal_end(scenario, final, paths=paths),
        "coverage": metrics.coverage(scenario, final[-1]),
        "coverage_value": metrics.coverage_value(scenario, final[-1]),
        "feasible": int(FeasibilityChecker(scenario).is_valid_path(final)),  # certified afresh
        "shortcut_time": short.time_s,
        "minimising_time": best.time_s,
        "wall_time": time.perf_counter() - started,
        "final_path": json.dumps(final.tolist()),
    }


def run_batch(experiments: list[Experiment], store: Store, executor: Executor, *, progress: bool = True) -> dict:
    """Run every missing trajectory and run of ``experiments``; returns counts."""
    from tqdm import tqdm

    pending: dict = {}
    total = sum(e.trajectories * e.repeats for e in experiments)
    counts = {"runs": 0, "skipped": 0, "failed": 0, "trajectories": 0}
    bar = tqdm(total=total, unit="run", disable=not progress, dynamic_ncols=True)

    def submit_runs(e: Experiment, eid: int, t: int, raw_path: str, plan_time: float, done: set):
        for r in range(e.repeats):
            if (t, r) in done:
                continue
            f = executor.submit(smooth_task, e.scenario_text, e.label, raw_path, e.smooth_seed(t, r), asdict(e.smoothing))
            pending[f] = ("run", e, eid, t, r, plan_time)

    for e in experiments:
        eid = store.experiment(key=e.key, kind="smoothing", scenario=Path(e.label).stem, scenario_text=e.scenario_text,
                               config=e.config)
        runs_done = store.done("runs", eid, ("trajectory", "repeat"))
        planned = {row["trajectory"]: row for row in store.rows(
            "SELECT trajectory, status, raw_path, plan_time FROM trajectories WHERE experiment_id = ?", (eid,))}
        for t in range(e.trajectories):
            finished = sum((t, r) in runs_done for r in range(e.repeats))
            if t in planned and planned[t]["status"] != "ok":
                finished = e.repeats  # the planner failed for this seed: nothing to repeat
            counts["skipped"] += finished
            bar.update(finished)
            if finished == e.repeats:
                continue
            if t in planned:
                submit_runs(e, eid, t, planned[t]["raw_path"], planned[t]["plan_time"], runs_done)
            else:
                f = executor.submit(plan_task, e.scenario_text, e.label, e.plan_seed(t), e.planner_options, e.planner)
                pending[f] = ("plan", e, eid, t, None, None)

    try:
        while pending:
            for f in executor.wait_any(list(pending)):
                kind, e, eid, t, r, plan_time = pending.pop(f)
                row = f.result()
                if kind == "plan":
                    store.insert("trajectories", {"experiment_id": eid, "trajectory": t, "plan_seed": e.plan_seed(t), **row})
                    counts["trajectories"] += 1
                    if row["status"] == "ok":
                        submit_runs(e, eid, t, row["raw_path"], row["plan_time"], set())
                    else:
                        counts["failed"] += e.repeats
                        bar.update(e.repeats)
                else:
                    store.insert("runs", {"experiment_id": eid, "trajectory": t, "repeat": r, "plan_seed": e.plan_seed(t),
                                          "smooth_seed": e.smooth_seed(t, r), "plan_time": plan_time, **row})
                    counts["runs" if row["status"] == "ok" else "failed"] += 1
                    bar.update(1)
    finally:
        bar.close()
    return counts
