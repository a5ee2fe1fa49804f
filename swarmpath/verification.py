"""A plan judged by the exact checker, with its metrics (docs/formats.md): the report of
``swarmpath verify --json`` and :func:`swarmpath.api.verify`."""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker, Violation
from swarmpath.geometry.visibility import shortest_paths
from swarmpath.plans import Plan
from swarmpath.scenario.model import Scenario


def report(scenario: Scenario, plan: Plan, checker: FeasibilityChecker | None = None, *,
           with_margins: bool = False) -> dict:
    """Feasibility of the waypoint path (exact), the samples and the pieces (certified), and the metrics.

    The rules are judged as written, or with ``with_margins`` tightened by the scenario's
    safety margins (what the planning stages keep); the metrics are of the rules as written.

    Keys: feasible, violations (strings naming rule, MAVs, segment and place),
    violation_records, length, lower_bound (None where some final position has no
    free-space path from the starts), lower_bound_ideal_end (None unless the plan ends
    with the ideal coverage value and every start reaches the ideal centres), the
    margins kept along the waypoint path (clearance, separation_slack, range_slack, m;
    >= 0 up to the slack when feasible; range_slack None where line of sight leaves no
    edge set), coverage, coverage_value, and counts.
    """
    checker = checker or FeasibilityChecker(scenario)
    judge = FeasibilityChecker(scenario.with_margins()) if with_margins and scenario.safety.any else checker
    W = plan.waypoints
    found = judge.violations(W)
    if plan.samples_positions is not None:
        found += judge.sample_violations(plan.samples_positions)
    if plan.pieces is not None:  # the timed trajectory, certified at every instant
        found += judge.piece_violations([T for T, _ in plan.pieces], [C for _, C in plan.pieces])
        found += start_state_violations(scenario, plan)
    end = W[-1]
    paths = shortest_paths(scenario)
    bound = metrics.lower_bound(scenario, W, paths=paths)
    return {
        "scenario": scenario.name,
        "feasible": not found,
        "with_margins": bool(with_margins),
        "violations": [str(v) for v in found],
        "violation_records": [asdict(v) for v in found],
        "length": metrics.length(W),
        "lower_bound": bound if math.isfinite(bound) else None,
        "lower_bound_ideal_end": metrics.lower_bound_ideal_end(scenario, W, paths=paths),
        "clearance": metrics.clearance(scenario, W),
        "separation_slack": metrics.separation_slack(scenario, W),
        "range_slack": metrics.range_slack(scenario, W, checker=checker),
        "coverage": metrics.coverage(scenario, end),
        "coverage_value": metrics.coverage_value(scenario, end),
        "mavs": scenario.n,
        "configurations": int(W.shape[0]),
        "samples": 0 if plan.samples_t is None else int(plan.samples_t.shape[0]),
        "duration": None if plan.times is None else float(plan.times[-1]),
    }


def start_state_violations(scenario: Scenario, plan: Plan) -> list[Violation]:
    """FORMATS.md, Moving start: the first piece's position, velocity and acceleration at
    t = 0 equal the team's start state within 1e-6 (a team at rest may start with a jump
    of acceleration, as the ``stop`` and ``blend`` profiles do)."""
    if not plan.pieces or not scenario.team.is_moving:
        return []
    C = np.asarray(plan.pieces[0][1], dtype=float)
    out = []
    for order, (key, want) in enumerate(zip(("team.start", "team.start_velocity", "team.start_acceleration"),
                                            scenario.team.state())):
        have = C[order] * math.factorial(order) if order < C.shape[0] else np.zeros_like(want)
        gap = np.linalg.norm(have - want, axis=-1)
        i = int(np.argmax(gap))
        if gap[i] > 1e-6:
            x, y = (float(v) for v in C[0, i])
            out.append(Violation("start state", (i,), "piece", 0, 0.0, (x, y),
                                 f"begins at {np.round(have[i], 6).tolist()}, not {key} {np.round(want[i], 6).tolist()}"))
    return out
