"""The RRT seed planner: every returned path passes the exact checker, always.

Validity is asked again here of a fresh FeasibilityChecker (and, on small cases, of
the independent dense-sampling oracle), not taken from the planner's bookkeeping.
"""

from pathlib import Path
import dataclasses
import re

import numpy as np
import pytest

import oracle
from planning_cases import BUNDLED, bundled, bundled_dict, variant
from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.planning import Planner, PlannerConfig, PlanResult, PlanStatus, RRTPlanner, plan
from swarmpath.scenario.model import Team, frozen_array
from swarmpath.scenario.io import load_scenario

WAREHOUSE = Path(__file__).resolve().parents[2] / "benchmarks" / "scenarios" / "warehouse.yaml"

SEEDS = (0, 1, 2)


def run(scn, seed=0, **overrides):
    config = PlannerConfig.from_scenario(scn, **overrides)
    return plan(scn, FeasibilityChecker(scn), rng=np.random.default_rng(seed), config=config)


def assert_sound(scn, result: PlanResult):
    W = result.W
    assert W.ndim == 3 and W.shape[1:] == (scn.n, 2) and W.shape[0] >= 1
    assert np.array_equal(W[0], scn.team.start)
    assert FeasibilityChecker(scn).is_valid_path(W), FeasibilityChecker(scn).violations(W)[:3]
    assert result.coverage_value == pytest.approx(metrics.coverage_value(scn, W[-1]), abs=1e-9)
    assert result.reached_goal and result.coverage_value > 0
    # The tree: root first, parents before children, W a root-to-node chain of it.
    nodes, parent = result.tree_nodes, result.tree_parent
    assert result.nodes == len(nodes) == len(parent) and parent[0] == -1
    assert np.all(parent[1:] < np.arange(1, len(parent))) and np.all(parent[1:] >= 0)
    end = int(np.flatnonzero((nodes == W[-1]).all(axis=(1, 2)))[0])
    chain = [end]
    while parent[chain[-1]] >= 0:
        chain.append(int(parent[chain[-1]]))
    assert np.array_equal(nodes[chain[::-1]], W)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_paths_are_feasible_and_reach_a_goal(name, seed):
    scn = bundled(name)
    checker = FeasibilityChecker(scn)
    before = checker.n_motion_checks
    result = plan(scn, checker, rng=np.random.default_rng(seed))
    assert_sound(scn, result)
    assert result.checks == checker.n_motion_checks - before > 0
    assert 0 < result.iterations <= PlannerConfig.from_scenario(scn).iterations
    assert result.time_s > 0 and result.message


@pytest.mark.parametrize("name", ["corridor", "rooms", "forest-10"])
def test_paths_pass_the_independent_oracle(name):
    scn = bundled(name)
    result = run(scn, seed=4)
    assert oracle.path_violations(bundled_dict(name), result.W, per_segment=100) == set()
    assert oracle.coverage_value(bundled_dict(name), result.W[-1]) == pytest.approx(result.coverage_value, abs=1e-9)


def test_same_seed_same_result_and_config_seed():
    scn = bundled("forest")
    a, b = run(scn, seed=5), run(scn, seed=5)
    assert np.array_equal(a.W, b.W) and np.array_equal(a.tree_nodes, b.tree_nodes)
    c = plan(scn, FeasibilityChecker(scn), config=PlannerConfig(seed=5))  # rng from config.seed
    assert np.array_equal(a.W, c.W)
    assert not np.array_equal(a.tree_nodes[:20], run(scn, seed=6).tree_nodes[:20])


def test_no_goal_within_budget_names_the_budget_and_what_blocked():
    with pytest.raises(SwarmpathError) as err:
        run(bundled("corridor"), iterations=50)
    text = str(err.value)
    assert text.startswith("corridor: no goal area reached within planner.iterations=50; raise it (nearest approach: MAV ")
    assert re.search(r"at \(\d+\.\d\d, \d+\.\d\d\), \d+\.\d\d m from a goal area", text) and "\n" not in text
    scn = variant("corridor", planner={"iterations": 40})  # the scenario's own planner mapping
    with pytest.raises(SwarmpathError, match=r"planner.iterations=40; raise it \(nearest approach"):
        run(scn)
    # between shelves: the rules that refused the steps, most first
    with pytest.raises(SwarmpathError) as err:
        run(load_scenario(WAREHOUSE), iterations=100)
    shares = re.search(r"; steps refused by (.*)\)$", str(err.value)).group(1).split(", ")
    values = [int(re.fullmatch(r"(localization|bounds or obstacles|separation) (\d+) %", p).group(2)) for p in shares]
    assert values == sorted(values, reverse=True) and 98 <= sum(values) <= 102


def test_unreachable_goal_raises():
    walls = [
        [[23, 13], [30, 13], [30, 13.5], [23, 13.5]],
        [[23, 19.5], [30, 19.5], [30, 20], [23, 20]],
        [[23, 13], [23.5, 13], [23.5, 20], [23, 20]],
        [[29.5, 13], [30, 13], [30, 20], [29.5, 20]],
    ]
    scn = variant("corridor", world={"obstacles": bundled_dict("corridor")["world"]["obstacles"] + walls})
    with pytest.raises(SwarmpathError, match="no goal area reached within planner.iterations=600.*"
                                             "no free path from team.start to a goal area"):
        run(scn, iterations=600)


def test_infeasible_start_raises():
    scn = bundled("corridor")
    bad = dataclasses.replace(scn, team=Team(start=frozen_array([[1.5, 1.5], [1.6, 1.5], [2.25, 2.8]])))
    with pytest.raises(SwarmpathError, match=r"team.start is infeasible: separation: MAVs 0, 1"):
        plan(bad, FeasibilityChecker(bad), rng=np.random.default_rng(0))


def test_start_watching_the_goal():
    scn = variant("corridor", team={"start": [[25.0, 15.0], [26.5, 15.0], [25.5, 16.5]]})
    result = run(scn)
    assert_sound(scn, result)
    assert result.coverage_value == pytest.approx(3.0) and result.status is PlanStatus.IDEAL


@pytest.mark.parametrize(
    "sections",
    [
        {"constraints": {"line_of_sight": True}},
        {"constraints": {"localization": "all"}},
        {"constraints": {"localization": "nearest", "min_neighbors": 2}},
        {"team": {"mav_radius": 0.3}},
        {"world": {"goal_areas": [[[24, 14], [29, 14], [26, 19]], [[2, 15], [6, 15], [6, 19], [2, 19]]]}},
        {"camera": {"footprint": [3.0, 2.0]}},
    ],
    ids=["line_of_sight", "all", "nearest", "radius", "slanted_goals", "big_footprint"],
)
def test_variants(sections):
    scn = variant("corridor", **sections)
    assert_sound(scn, run(scn, seed=1))


@pytest.mark.parametrize("overrides", [{"targets": "point", "goal_bias": 0.2}, {"batch": 1, "branching": 3}, {"coverage_start": 2000}])
def test_other_settings(overrides):
    scn = bundled("forest")
    result = run(scn, **overrides)
    assert_sound(scn, result)
    if "coverage_start" in overrides:
        assert result.iterations >= 2000


def test_small_goal_ends_below_ideal_without_error():
    scn = variant("corridor", world={"goal_areas": [[[25, 15], [25.5, 15], [25.5, 15.5], [25, 15.5]]]})
    result = run(scn, stall=50)
    assert_sound(scn, result)
    assert result.status in (PlanStatus.STALLED, PlanStatus.DEADLOCK, PlanStatus.BUDGET)
    assert result.coverage_value <= 0.25 * np.log2(4) + 1e-9  # 0.25 m^2 watched by all three at best


def test_protocol_and_frozen_result():
    scn = bundled("rooms")
    planner = RRTPlanner()
    assert isinstance(planner, Planner)
    result = planner.plan(scn, FeasibilityChecker(scn), rng=np.random.default_rng(0))
    assert np.array_equal(result.W, run(scn, seed=0).W)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.W = None
    assert result.success and 0 < result.coverage_ratio <= 1
