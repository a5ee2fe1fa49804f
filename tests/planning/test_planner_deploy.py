"""The deployment planner: its formation is coverage-ideal and feasible, its path certified,
and the ideal-end bound holds for every feasible plan that ends with the ideal coverage value."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planning_cases import bundled, variant
from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.visibility import ShortestPaths
from swarmpath.planning import DeployPlanner, Planner
from swarmpath.planning.deploy import (FORMATION_SPACING, _routes_to, choose_end, coordinate, deploy, formation_at,
                                       in_step_connected, route_space)


def footprints_disjoint(scenario, q) -> bool:
    w, h = scenario.camera.footprint
    d = np.abs(q[:, None] - q[None])
    overlap = (d[..., 0] < w - 1e-9) & (d[..., 1] < h - 1e-9)
    return not overlap[~np.eye(len(q), dtype=bool)].any()


@pytest.mark.parametrize("scenario", [
    bundled("corridor"), bundled("rooms"), bundled("forest-10"), bundled("plaza-20"),
    variant("forest", constraints={"line_of_sight": True, "max_range": 2.5}),
    variant("rooms", constraints={"localization": "all"}, camera={"footprint": [1.5, 0.8]}),
], ids=["corridor", "rooms", "forest-10", "plaza-20", "forest-sight", "rooms-all-wide"])
def test_formation_is_coverage_ideal_and_feasible(scenario):
    checker = FeasibilityChecker(scenario)
    paths = route_space(checker)
    end = choose_end(scenario, checker, paths)
    assert end.shape == (scenario.n, 2)
    assert metrics.is_ideal_end(scenario, end) and footprints_disjoint(scenario, end)
    assert checker.is_valid_config(end)  # separation and localization (sight) where the team stands
    # ends at the goal's near side: no cheaper lattice cell is left unused beyond the team's need
    ideal = metrics.lower_bound_ideal_end(scenario, np.stack([end]), paths=ShortestPaths(scenario))
    own = metrics.lower_bound(scenario, np.stack([end]))
    assert ideal <= own <= ideal * 1.1


@pytest.mark.parametrize("name", ["corridor", "forest", "rooms"])
def test_deploy_path_is_certified_and_ends_ideal(name):
    scenario = bundled(name)
    checker = FeasibilityChecker(scenario)
    result = deploy(scenario, checker, rng=np.random.default_rng(0))
    assert isinstance(DeployPlanner(), Planner)
    W = result.W
    assert np.array_equal(W[0], scenario.team.start)
    assert FeasibilityChecker(scenario).is_valid_path(W)
    assert result.coverage_value == pytest.approx(result.ideal_value) and metrics.is_ideal_end(scenario, W[-1])
    # every MAV flies its own shortest route: the plan is as long as the lower bound of its end
    assert metrics.length(W) == pytest.approx(metrics.lower_bound(scenario, W), rel=2e-3)


def test_deploy_refuses_a_goal_walled_off_in_one_line():
    # Four walls round the goal: no cell in it or next to it can be reached.
    walls = [[[28, 28], [36, 28], [36, 29], [28, 29]], [[28, 35], [36, 35], [36, 36], [28, 36]],
             [[28, 29], [29, 29], [29, 35], [28, 35]], [[35, 29], [36, 29], [36, 35], [35, 35]]]
    scenario = variant("fields-50", world={"bounds": [0, 0, 40, 40], "obstacles": walls,
                                           "goal_areas": [[[30, 30], [34, 30], [34, 34], [30, 34]]]},
                       team={"start": [[1.5, 1.5], [2.7, 1.5], [1.5, 2.7]], "mav_radius": 0.0})
    with pytest.raises(SwarmpathError, match="no connected formation of 3 disjoint footprints .* no formation reaching"):
        deploy(scenario, FeasibilityChecker(scenario))


def test_a_goal_too_small_gets_the_best_coverage_formation():
    # Room for 1 footprint, not 3: both lattices are tried and the exact value decides.
    scenario = variant("corridor", world={"goal_areas": [[[24, 14], [25.5, 14], [25.5, 15.5], [24, 15.5]]]})
    checker = FeasibilityChecker(scenario)
    end = choose_end(scenario, checker, route_space(checker))
    assert checker.is_valid_config(end)
    assert metrics.coverage(scenario, end) >= 0.8


def test_the_formation_keeps_the_separation_margin():
    # Footprints 0.6 m, separation 0.5 m and a margin of 0.2 m: cells 0.6 m apart break the
    # separation kept; 0.7 m apart, three fit the 2.05 m strip side by side, at the ideal.
    scenario = variant("corridor", camera={"footprint": [0.6, 0.6]},
                       world={"goal_areas": [[[24, 14], [26.05, 14], [26.05, 14.65], [24, 14.65]]]},
                       safety={"separation_margin": 0.2})
    checker = FeasibilityChecker(scenario.with_margins())
    end = choose_end(scenario, checker, route_space(checker))
    assert checker.is_valid_config(end) and metrics.is_ideal_end(scenario, end)


def test_coordinated_motion_waits_where_routes_meet():
    # Three MAVs whose routes all pass one corner: they must file past it, one after another.
    scenario = bundled("corridor")
    checker = FeasibilityChecker(scenario)
    paths = route_space(checker)
    end = choose_end(scenario, checker, paths)
    routes = paths.routes(scenario.team.start, end)
    W, rounds, _ = coordinate(routes, checker, paths, rng=np.random.default_rng(1))
    assert checker.is_valid_path(W) and np.allclose(W[-1], end)
    still = np.all(np.linalg.norm(np.diff(W, axis=0), axis=-1) < 1e-12, axis=0)
    assert rounds >= len(W) - 1 and not still.all()


def test_a_team_that_stalls_on_one_assignment_deploys_on_the_other():
    # plaza-20, seed 1: on the squares' routes the team stalls 18 MAVs short; on lengths it arrives.
    scenario = bundled("plaza-20")
    checker = FeasibilityChecker(scenario)
    result = deploy(scenario, checker, rng=np.random.default_rng(1))
    assert checker.is_valid_path(result.W) and metrics.is_ideal_end(scenario, result.W[-1])


def random_plans(scenario, rng, count):
    """Feasible plans that end with the ideal coverage value, by many routes: straight
    segments through random detours (kept where the checker accepts them), and the deploy
    planner's path to random ideal formations."""
    checker = FeasibilityChecker(scenario)
    paths = route_space(checker)
    end = choose_end(scenario, checker, paths)
    plans = []
    while len(plans) < count:
        # a random ideal end: the formation shifted inside the goal, in a random MAV order
        shift = rng.uniform(-0.5, 0.5, 2)
        q = end[rng.permutation(scenario.n)] + shift
        if not (metrics.is_ideal_end(scenario, q) and checker.is_valid_config(q)):
            continue
        routes = paths.routes(scenario.team.start, q)
        if any(r is None for r in routes):
            continue
        try:
            W, _, _ = coordinate(routes, checker, paths, rng=rng)
        except SwarmpathError:
            continue
        # random detours: push inner configurations off the routes where still feasible
        for k in rng.permutation(np.arange(1, len(W) - 1))[: len(W) // 2]:
            trial = W.copy()
            trial[k] = W[k] + rng.normal(0, 0.5, W[k].shape)
            if checker.is_valid_path(trial[k - 1:k + 2]):
                W = trial
        plans.append(W)
    return plans


@pytest.mark.parametrize("name", ["corridor", "rooms"])
def test_ideal_end_bound_holds_on_random_feasible_plans(name):
    scenario = bundled(name)
    rng = np.random.default_rng(7)
    sp = ShortestPaths(scenario)
    for W in random_plans(scenario, rng, 4):
        assert FeasibilityChecker(scenario).is_valid_path(W)
        ideal = metrics.lower_bound_ideal_end(scenario, W, paths=sp)
        assert ideal is not None
        assert metrics.length(W) >= ideal - 1e-9
        assert metrics.lower_bound(scenario, W, paths=sp) >= ideal - 1e-9


@settings(max_examples=20, deadline=None, derandomize=True)
@given(n=st.integers(2, 40), spacing=st.floats(0.75, 1.5), goal=st.tuples(st.floats(20, 61), st.floats(20, 61)))
def test_moving_in_step_to_the_formation_keeps_separation_in_free_space(n, spacing, goal):
    # C-CAPT: assigned on squared lengths, straight motions in step keep 1/sqrt(2) of the
    # smaller spacing (here >= 0.75 / sqrt(2) > min_separation 0.5); on lengths they need not.
    cols = int(np.ceil(np.sqrt(n)))
    start = [[1.5 + spacing * (k % cols), 1.5 + spacing * (k // cols)] for k in range(n)]
    x, y = goal
    scenario = variant("fields-50", world={"bounds": [0, 0, 80, 80], "obstacles": [],
                                           "goal_areas": [[[x, y], [x + 18, y], [x + 18, y + 18], [x, y + 18]]]},
                       team={"start": start, "mav_radius": 0.0})
    checker = FeasibilityChecker(scenario)
    end = choose_end(scenario, checker, route_space(checker))
    I, J = np.triu_indices(n, 1)
    q0 = np.asarray(start)
    assert checker.pair_motions_valid(q0[I], end[I], q0[J], end[J]).all()


def rock_map(side: int, rock: float):
    """A side x side team 1.2 m apart at the bottom-left of a 40 x 40 m map, a square rock
    of ``rock`` m in the middle of its way, the goal at the top-right."""
    start = [[1.5 + 1.2 * (k % side), 1.5 + 1.2 * (k // side)] for k in range(side * side)]
    a, b = 20 - rock / 2, 20 + rock / 2
    return variant("fields-50", world={"bounds": [0, 0, 40, 40], "obstacles": [[[a, a], [b, a], [b, b], [a, b]]],
                                       "goal_areas": [[[30, 30], [39, 30], [39, 39], [30, 39]]]},
                   team={"start": start, "mav_radius": 0.0})


def test_a_team_wider_than_the_range_passes_a_rock_as_a_group():
    # 49 MAVs (8.5 m across, range 4) and a 3.8 m rock: the routes split round it and the
    # streams lose each other in its wake; along them the team stalled 49 MAVs short (52 s).
    scenario = rock_map(7, 3.8)
    checker = FeasibilityChecker(scenario)
    _, routes = _routes_to(scenario, checker, route_space(checker), scenario.team.start, 2)
    assert not in_step_connected(routes, checker)
    result = deploy(scenario, checker, rng=np.random.default_rng(0))
    assert "waypoint formations" in result.message
    assert np.array_equal(result.W[0], scenario.team.start)
    assert FeasibilityChecker(scenario).is_valid_path(result.W) and metrics.is_ideal_end(scenario, result.W[-1])


@settings(max_examples=15, deadline=None, derandomize=True)
@given(x=st.floats(2, 78), y=st.floats(2, 78), n=st.integers(2, 120))
def test_waypoint_formations_are_feasible_lattice_cells(x, y, n):
    # Anywhere on the fields map (by walls and obstacles too): n cells that keep rules 1-4,
    # on the point's own lattice (so formations at two points on open ground are translates).
    scenario = bundled("fields-50")
    start = [[1.5 + 0.8 * (k % 10), 1.5 + 0.8 * (k // 10)] for k in range(n)]
    checker = FeasibilityChecker(variant("fields-50", team={"start": start}))
    paths = route_space(checker)
    spacing = FORMATION_SPACING * scenario.constraints.min_separation
    cells = formation_at(np.array([x, y]), n, spacing, checker, [paths])
    assert cells is not None and cells.shape == (n, 2)
    assert checker.is_valid_config(cells)
    off = (cells - cells[0]) / spacing
    assert np.allclose(off, np.round(off), atol=1e-9)


@settings(max_examples=8, deadline=None)
@given(n=st.integers(17, 40), x=st.floats(24, 34), y=st.floats(24, 34))
def test_a_team_larger_than_its_goal_watches_all_of_it(n, x, y):
    # A 4 x 4 m goal holds 16 footprints of 1 m^2: the team cannot end at the ideal value;
    # the best-coverage formation is worth at least watching the whole goal once (16 m^2:
    # the footprint lattice tiles it) and keeps every rule.
    cols = int(np.ceil(np.sqrt(n)))
    start = [[1.5 + 1.2 * (k % cols), 1.5 + 1.2 * (k // cols)] for k in range(n)]
    scenario = variant("fields-50", world={"bounds": [0, 0, 40, 40], "obstacles": [[[18, 18], [22, 18], [22, 22], [18, 22]]],
                                           "goal_areas": [[[x, y], [x + 4, y], [x + 4, y + 4], [x, y + 4]]]},
                       team={"start": start, "mav_radius": 0.0})
    checker = FeasibilityChecker(scenario)
    result = deploy(scenario, checker, rng=np.random.default_rng(0))
    assert result.status.name == "BEST_COVERAGE" and checker.is_valid_path(result.W)
    value = metrics.coverage_value(scenario, result.W[-1])
    assert value >= 16 - 1e-6 and result.coverage_value == pytest.approx(value)


def test_a_waypoint_formation_skips_a_space_shrunk_to_nothing():
    # Shrunk by half a hop, a narrow map's route space can vanish (a 5-MAV warehouse of
    # 16 x 15 m raised ValueError there): the next space is asked instead.
    from swarmpath.planning.deploy import _shrunk

    scenario = bundled("corridor")
    checker = FeasibilityChecker(scenario)
    paths = route_space(checker)
    gone = _shrunk(paths, checker, 100.0)
    assert gone.space.is_empty
    cells = formation_at(np.array(scenario.team.start[0]), 3, FORMATION_SPACING * checker.min_separation, checker, [gone, paths])
    assert cells is not None and checker.is_valid_config(cells)
