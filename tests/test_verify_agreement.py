"""`swarmpath verify` agrees with the independent oracle on every bundled scenario.

Plans are random walks of the team (feasible and infeasible by turns) and jumps onto the
goal area (infeasible, but with coverage to compare). Verdicts and the set of broken
rules must agree; lengths to 1e-6, lower bounds to 1e-3 relative.
"""

import numpy as np
import pytest

import oracle
from conftest import bundled_dict
from swarmpath.plans import Plan
from swarmpath.scenario.io import load_scenario
from swarmpath.verification import report


def plans(scn, rng, count):
    start = scn.team.start
    out = []
    for k in range(count):
        steps = rng.normal(0, 0.6, (4, 1, 2)) + rng.normal(0, 0.15 * (k % 3), (4, scn.n, 2))
        out.append(np.concatenate([start[None], start + np.cumsum(steps, axis=0)]))
    goal = np.asarray(scn.world.goal_areas[0]).mean(axis=0)
    formation = start - start.mean(axis=0)
    out.append(np.stack([start, formation + goal]))
    out.append(np.stack([start, 0.8 * formation + goal + [0.3, -0.2]]))
    return out


def test_agreement_on_bundled_scenarios(bundled_path):
    scn = load_scenario(bundled_path)
    raw = bundled_dict(bundled_path)
    rng = np.random.default_rng(7)
    verdicts = []
    per_segment = 1500 if scn.n <= 10 else 300
    for W in plans(scn, rng, 6 if scn.n <= 10 else 3):
        mine = report(scn, Plan(scenario=scn.name, waypoints=W))
        ref = oracle.verify(raw, W, per_segment=per_segment)
        mine_rules = sorted({r["rule"] for r in mine["violation_records"]})
        assert mine["feasible"] == ref["feasible"] and mine_rules == ref["rules"], (mine["violations"][:3], ref["rules"])
        assert mine["length"] == pytest.approx(ref["length"], rel=1e-6, abs=1e-6)
        bound = np.inf if mine["lower_bound"] is None else mine["lower_bound"]
        assert bound == pytest.approx(ref["lower_bound"], rel=1e-3)
        assert mine["coverage"] == pytest.approx(ref["coverage"], abs=1e-9)
        assert mine["coverage_value"] == pytest.approx(ref["coverage_value"], abs=1e-9)
        verdicts.append(mine["feasible"])
    assert not all(verdicts), "every plan feasible: the comparison proves little"
    assert any(verdicts) or scn.n > 10
