"""Deploy's file mode: the team through a door one behind the other, certified by the checker;
the order it fills the formation in never sends a MAV through a cell taken before."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planning_cases import bundled
from swarmpath import metrics
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.planning.deploy import (_routes_to, deploy, file_attempt, file_end, in_step_separated,
                                       route_space)
from swarmpath.planning.deploy_file import _waves, cell_tree, file_order, neighbour_links
from swarmpath.scenario.generate import passage_scenario, team_parameters
from swarmpath.scenario.io import scenario_from_mapping


def door_map(seed: int):
    """A generated passages map of 14 x 10 m, one wall with a door a team of 9-10 MAVs files through."""
    rng = np.random.default_rng(seed)
    team = team_parameters(rng, mavs=(8, 10))
    return scenario_from_mapping(passage_scenario(rng, team=team, bounds=(0, 0, 14, 10), walls=1))


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_a_team_whose_routes_meet_in_a_door_files_through_it(seed):
    # Flown in step, MAVs on the routes meet in the door:
    # along the routes on a budget or in file, the path is the checker's and ends ideal.
    scenario = door_map(seed)
    checker = FeasibilityChecker(scenario)
    _, routes = _routes_to(scenario, checker, route_space(checker), scenario.team.start, 2)
    assert not in_step_separated(routes, checker)
    result = deploy(scenario, checker, rng=np.random.default_rng(0))
    assert result.message.endswith("in file") or "along the MAVs' routes" in result.message
    assert np.array_equal(result.W[0], scenario.team.start)
    assert FeasibilityChecker(scenario).is_valid_path(result.W) and metrics.is_ideal_end(scenario, result.W[-1])


def test_the_file_fills_a_compact_formation_of_lattice_neighbours():
    scenario = door_map(1)
    checker = FeasibilityChecker(scenario)
    paths = route_space(checker)
    start = np.asarray(scenario.team.start, dtype=float)
    end = file_end(scenario, checker, paths, start)
    assert end is not None and checker.is_valid_config(end) and metrics.is_ideal_end(scenario, end)
    links = neighbour_links(end, checker)
    assert not (links & ~checker.edges_among(end)).any()  # only the checker's links
    tree = cell_tree(end, 0, checker)
    assert np.all(np.isfinite(tree.depth)) and (tree.parent >= 0).sum() == len(end) - 1
    W, _ = file_attempt(start, end, checker, paths)
    assert checker.is_valid_path(W)
    assert {tuple(p) for p in np.round(W[-1], 9)} == {tuple(p) for p in np.round(end, 9)}


@settings(max_examples=30, deadline=None, derandomize=True)
@given(mask=st.lists(st.booleans(), min_size=36, max_size=36), entry=st.integers(0, 35))
def test_reverse_preorder_never_passes_a_taken_cell_and_keeps_parents_in_reach(mask, entry):
    # Random subsets of a 6 x 6 lattice (a bundled map's rules, no obstacle there): the way
    # to each cell passes no cell taken before it, and each taken cell's parent is taken
    # or on the next MAV's way (so a file along that way links it).
    scenario = bundled("corridor")
    checker = FeasibilityChecker(scenario)
    g = np.arange(6) * max(scenario.constraints.min_separation, 0.5)
    cells = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2) + np.array([1.0, 1.0])
    keep = np.array(mask)
    keep[entry] = True
    cells = cells[keep]
    root = int(np.count_nonzero(keep[:entry + 1]) - 1)
    tree = cell_tree(cells, root, checker)
    rank, order = file_order(np.arange(len(cells), dtype=float)[::-1], tree)
    assert sorted(order) == list(range(len(cells))) and order[-1] == root
    assert list(rank) == list(range(len(cells)))[::-1]
    ways = [{tuple(p) for p in tree.path(k)} for k in order]
    for k, cell in enumerate(order):
        taken = {tuple(cells[c]) for c in order[:k]}
        assert not (ways[k] & taken)
        if k + 1 < len(order):
            for c in order[:k + 1]:
                p = tree.parent[c]
                assert p < 0 or p in order[:k + 1] or tuple(cells[p]) in ways[k + 1]


def test_waves_hold_the_file_from_each_place_on_and_up_to_it():
    s, target = np.zeros(4), np.array([1.0, 1.0, 0.0, 1.0])
    order = np.array([2, 0, 3, 1])  # MAV 1 leads, then 3, 0, 2 (2 does not move)
    cheap, costly = list(_waves(s, target, order))
    assert np.allclose(cheap[0], 0.5 * target)
    # From place 1 on (MAVs 3, 0, 2) wait: MAV 1 moves alone.
    assert any(np.array_equal(p, [0.0, 1.0, 0.0, 0.0]) for p in cheap)
    # Up to place 1 (MAVs 1, 3) wait: MAV 0 moves.
    assert any(np.array_equal(p, [1.0, 0.0, 0.0, 0.0]) for p in cheap)
    assert len(costly) == 6 and all(((p == s) | (p == target)).all() for p in costly)
