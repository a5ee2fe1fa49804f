"""`swarmpath verify`: a plan judged by the exact checker, with its metrics (FORMATS.md)."""

from __future__ import annotations

import math
import sys
import types
from dataclasses import asdict
from pathlib import Path

from swarmpath import metrics
from swarmpath.geometry.curves import piece_violations
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.visibility import ShortestPaths
from swarmpath.scenario.io import Plan, load_plan, load_scenario
from swarmpath.scenario.model import Scenario


def verify_plan(scenario_path: Path, plan_path: Path, *, with_margins: bool = False) -> dict:
    """Load both files and return the verification report of :func:`report`."""
    scenario = load_scenario(scenario_path)
    return report(scenario, load_plan(plan_path, scenario), with_margins=with_margins)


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
        found += piece_violations([T for T, _ in plan.pieces], [C for _, C in plan.pieces], judge)
    end = W[-1]
    paths = ShortestPaths(scenario)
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


class _VerifyModule(types.ModuleType):
    """This module, callable as the API's :func:`swarmpath.api.verify`.

    ``swarmpath.verify`` names both this module and the API function; importing the
    module rebinds the package attribute to it, so the module itself answers the call.
    """

    def __call__(self, scenario: Scenario, plan, *, with_margins: bool = False) -> dict:
        from swarmpath.api import verify

        return verify(scenario, plan, with_margins=with_margins)


sys.modules[__name__].__class__ = _VerifyModule
