"""The navigation function behind the planner's descent steps (swarmpath.planning.guide)."""

from pathlib import Path
import numpy as np
import pytest

from planning_cases import bundled
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.planning import PlannerConfig, plan
from swarmpath.planning.guide import Guide
from swarmpath.scenario.io import scenario_from_mapping
from test_planner_rrt import assert_sound
from swarmpath.scenario.io import load_scenario

WAREHOUSE = Path(__file__).resolve().parents[2] / "benchmarks" / "scenarios" / "warehouse.yaml"

GOAL = [[16, 4], [18, 4], [18, 6], [16, 6]]


def box(obstacles=(), goals=(GOAL,), radius=0.0, start=((1, 5), (2, 5))):
    return scenario_from_mapping({
        "world": {"bounds": [0, 0, 20, 10], "obstacles": [list(o) for o in obstacles], "goal_areas": list(goals)},
        "team": {"start": [list(p) for p in start], "mav_radius": radius},
        "constraints": {"min_separation": 0.5, "max_range": 4.0}})


def test_open_map_distance_is_straight_within_the_grid_error():
    g = Guide(box())
    P = np.array([[2.0, 5.0], [10.0, 1.0], [17.0, 5.0]])
    straight = np.array([13.5, np.hypot(5.5, 2.5), 0.0])  # to the goal grown by half the footprint
    d = g.distance(P, 0)
    assert np.all(d >= straight - 2 * g.h) and np.all(d <= 1.09 * straight + 2 * g.h), d
    assert d[2] == 0 and g.reachable.all()
    assert np.array_equal(g.distance(P), d)  # one goal: the nearest is that one


def test_walls_are_gone_round_and_enclosed_goals_are_unreachable():
    wall = [[9, 0], [10, 0], [10, 8], [9, 8]]  # a door above it, at y in (8, 10)
    d = Guide(box([wall])).distance(np.array([[5.0, 1.0]]), 0)[0]
    assert d > np.hypot(4, 7) + np.hypot(5.5, 4.5) - 0.5  # round the wall's top end
    ring = [[[15, 3], [19, 3], [19, 3.5], [15, 3.5]], [[15, 6.5], [19, 6.5], [19, 7], [15, 7]],
            [[15, 3], [15.5, 3], [15.5, 7], [15, 7]], [[18.5, 3], [19, 3], [19, 7], [18.5, 7]]]
    g = Guide(box(ring, goals=(GOAL, [[1, 8], [3, 8], [3, 9.5], [1, 9.5]])), start=(1.5, 5))
    assert g.reachable.tolist() == [False, True]
    assert np.isinf(g.distance(np.array([5.0, 5.0]), 0)) and np.isfinite(g.distance(np.array([5.0, 5.0])))


def test_a_door_too_narrow_for_the_clearance_falls_back_to_none():
    walls = [[[9, 0], [10, 0], [10, 4.8], [9, 4.8]], [[9, 5.4], [10, 5.4], [10, 10], [9, 10]]]  # a 0.6 m door
    assert Guide(box(walls, radius=0.1), clearance=0.1, start=(1, 5)).clearance == 0.1  # 0.6 > 2 * (0.1 + 0.1)
    g = Guide(box(walls, radius=0.1), clearance=0.25, start=(1, 5))  # 0.6 < 2 * (0.1 + 0.25): the guide ignores the door...
    assert g.clearance == 0.0 and g.reachable.all()  # ...until nothing else is left


def test_route_keeps_to_one_of_two_equal_aisles():
    shelf = [[5, 4.6], [14, 4.6], [14, 5.4], [5, 5.4]]  # aisles below and above it, equally long
    g = Guide(box([shelf], goals=([[17, 4], [19, 4], [19, 6], [17, 6]],), start=((1, 4.5), (1, 5.5))), start=(1, 5))
    below, above = np.array([9.5, 4.3]), np.array([9.5, 5.7])
    plain = g.distance(np.stack([below, above]), 0)
    route = g.along(np.stack([below, above]), 0)
    assert plain[0] == pytest.approx(plain[1], abs=2 * g.h)
    on, off = np.argsort(route)
    assert route[on] < plain[on] + 2 * (0.3 + g.h) and route[off] > plain[off] + 3.0  # round the shelf's end


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_descent_files_the_team_down_the_warehouse_aisles(seed):
    scn = load_scenario(WAREHOUSE)
    config = PlannerConfig.from_scenario(scn)
    assert config.guide == 0.5
    result = plan(scn, FeasibilityChecker(scn), rng=np.random.default_rng(seed), config=config)
    assert_sound(scn, result)
    assert result.iterations < 3000, result.message


def test_guide_share_is_validated():
    from swarmpath.errors import SwarmpathError

    with pytest.raises(SwarmpathError, match=r"planner.guide must be in \[0, 1\] \(got 1.5\)"):
        PlannerConfig.from_scenario(bundled("forest"), guide=1.5)
    scn = bundled("forest")  # 0: the thesis's RRT alone, still sound
    assert_sound(scn, plan(scn, FeasibilityChecker(scn), rng=np.random.default_rng(3), config=PlannerConfig(guide=0.0)))
