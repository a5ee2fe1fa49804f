"""Re-planning's fast paths: plans from scratch on the cached route space, pieces certified, every event kind."""

import numpy as np
import pytest

from swarmpath.errors import SwarmpathError
from swarmpath.missions.events import events_from_mapping
from swarmpath.missions.loop import MissionOptions, MissionRun, fly_missions, initial_plan
from swarmpath.scenario.io import scenario_from_mapping
from swarmpath.scenario.model import Safety

from test_mission import STRIP, events_of, every_plan_certified, switches_are_continuous

OPTIONS = MissionOptions(level="calm", margins=Safety(0.1, 0.1, 0.1), latency=0.2)


@pytest.fixture(scope="module")
def strip():
    scenario = scenario_from_mapping(STRIP, label="strip.yaml")
    return scenario, initial_plan(scenario, OPTIONS)


def dry(strip, events, options=OPTIONS):
    scenario, plan = strip
    run = MissionRun(scenario, events_from_mapping({"events": events}, scenario), options=options, initial=plan)
    (result,) = fly_missions([run], engine="reference")
    return run, result


def pieces_certified(run, result):
    """Every re-plan's pieces pass the timing checker of the world its commit knew (the mission's own)."""
    for plan, meta in zip(result.plans[1:], (p.meta["mission"] for p in result.plans[1:])):
        T = np.array([d for d, _ in plan.pieces])
        found = run.replanner.violations(T, [np.asarray(c) for _, c in plan.pieces], meta["t0"], meta["mavs"],
                                         run.replanner.known(meta["t0"]), first_only=False,
                                         relaxed=meta["trigger"] == "split")
        assert not found, found[:2]


@pytest.mark.parametrize("kind", ["obstacle", "lose", "goal", "wind"])
def test_each_event_kind_is_handled_dry_and_every_plan_is_certified(strip, kind):
    run, result = dry(strip, events_of(strip, kind))
    assert result.success, result.verdict.reasons
    assert result.replans[0].trigger == kind
    assert all(r.outcome in ("kept", "replanned") for r in result.replans)
    switches_are_continuous(result)
    every_plan_certified(result)
    pieces_certified(run, result)
    if kind == "goal":
        assert result.replans[0].strategy == "full"
        assert result.verdict.coverage_value == pytest.approx(3.0)  # three footprints in the new goal
    if kind == "obstacle":
        assert result.replans[0].strategy in ("detour", "full")


def test_a_plan_from_scratch_is_deployed_on_the_route_space_made_once_per_world(strip):
    # two goal moves: the second re-plan plans in the same world, on the same route space
    goals = [{"t": 3.0, "kind": "goal", "goal_areas": [[[10, 5], [13, 5], [13, 7.5], [10, 7.5]]]},
             {"t": 6.0, "kind": "goal", "goal_areas": [[[12.5, 0.5], [15.5, 0.5], [15.5, 3], [12.5, 3]]]}]
    run, result = dry(strip, goals)
    assert result.success, result.verdict.reasons
    assert [r.strategy for r in result.replans] == ["full", "full"]
    assert len(run.replanner._routes) == 1
    every_plan_certified(result)
    pieces_certified(run, result)


def test_where_deploy_refuses_the_planner_plans_and_the_plan_is_certified(strip, monkeypatch):
    import swarmpath.planning.deploy as deploy_module

    def refuse(*args, **kwargs):
        raise SwarmpathError("refused for the test")

    monkeypatch.setattr(deploy_module, "deploy", refuse)
    run, result = dry(strip, events_of(strip, "goal"))
    assert result.success, result.verdict.reasons
    assert result.replans[0].strategy == "full"
    every_plan_certified(result)
    pieces_certified(run, result)


def test_deploy_on_a_route_space_given_is_deploy_on_its_own(strip):
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.planning.deploy import deploy, route_space

    scenario, _ = strip
    checker = FeasibilityChecker(scenario)
    own = deploy(scenario, checker, rng=np.random.default_rng(3))
    given = deploy(scenario, checker, rng=np.random.default_rng(3), paths=route_space(checker))
    assert np.array_equal(own.W, given.W)
