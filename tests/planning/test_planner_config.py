"""PlannerConfig: defaults, the scenario's planner mapping, overrides, one-line errors."""

import math

import pytest

from planning_cases import variant
from swarmpath.errors import SwarmpathError
from swarmpath.planning import PlannerConfig


def test_thesis_defaults():
    c = PlannerConfig()
    assert c.branching == 5  # BF = 5, Hobza 2015
    assert c.heading_spread == pytest.approx(math.pi / 4)
    assert c.step > 0 and c.iterations > c.coverage_start >= 0


def test_scenario_mapping_then_overrides():
    scn = variant("forest", planner={"step": 0.5, "iterations": 123, "targets": "point"})
    c = PlannerConfig.from_scenario(scn)
    assert (c.step, c.iterations, c.targets) == (0.5, 123, "point")
    c = PlannerConfig.from_scenario(scn, iterations=7, seed=None, branching=None)
    assert (c.step, c.iterations, c.seed, c.branching) == (0.5, 7, 0, 5)  # None: not given


def test_ints_accepted_for_floats_and_frozen():
    c = PlannerConfig.from_scenario(variant("forest", planner={"step": 2}))
    assert c.step == 2.0 and isinstance(c.step, float)
    with pytest.raises(AttributeError):
        c.step = 3.0  # frozen
    assert c.to_dict()["step"] == 2.0


@pytest.mark.parametrize(
    "planner, message",
    [
        ({"step": -1}, "forest.yaml: planner.step must be > 0 (got -1)"),
        ({"step": 0}, "forest.yaml: planner.step must be > 0 (got 0)"),
        ({"step": "far"}, "forest.yaml: planner.step must be a number (got 'far')"),
        ({"branching": 0}, "forest.yaml: planner.branching must be >= 1 (got 0)"),
        ({"branching": 2.5}, "forest.yaml: planner.branching must be a whole number (got 2.5)"),
        ({"iterations": True}, "forest.yaml: planner.iterations must be a whole number (got True)"),
        ({"goal_bias": 1.5}, "forest.yaml: planner.goal_bias must be in [0, 1] (got 1.5)"),
        ({"heading_spread": 4}, "forest.yaml: planner.heading_spread must be in [0, pi] rad (got 4)"),
        ({"targets": "swarm"}, "forest.yaml: planner.targets must be one of formation, point (got 'swarm')"),
        ({"stepp": 1}, "forest.yaml: planner.stepp is not a known key; did you mean 'step'?"),
        ({"coverage_start": -3}, "forest.yaml: planner.coverage_start must be >= 0 (got -3)"),
        ({"step": float("nan")}, "forest.yaml: planner.step must be finite (got nan)"),
    ],
)
def test_bad_values_name_file_and_key(planner, message):
    scn = variant("forest", label="forest.yaml", planner=planner)
    with pytest.raises(SwarmpathError) as err:
        PlannerConfig.from_scenario(scn)
    assert str(err.value) == message
    assert "\n" not in str(err.value)


def test_bad_override_is_reported_like_a_file_value():
    scn = variant("forest", label="forest.yaml")
    with pytest.raises(SwarmpathError, match=r"^forest.yaml: planner.step must be > 0 \(got -1\)$"):
        PlannerConfig.from_scenario(scn, step=-1)


def test_direct_construction_is_validated():
    with pytest.raises(SwarmpathError, match="planner.batch must be >= 1"):
        PlannerConfig(batch=0)
