"""Exact line of sight (docs/formats.md rule 4) and closed boundary slits (rule 2).

Line of sight used to be sampled every 0.05 m of motion; these cases are blocked for
less than one such step, so only the event analysis finds them. The property test
compares the event analysis with a brute-force sampling far finer than any gap.
"""

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import oracle
from conftest import make_scenario, scenario_dict, seg
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.scenario.io import scenario_from_mapping

# A thin sliver between y = 0.31 and 0.312 at x = 5: the sight from (0, y) to (10, 0)
# passes x = 5 at y / 2, so it is cut for y in (0.62, 0.624) only.
SPIKE = [[4.99, 0.31], [5.01, 0.31], [5.0, 0.312]]
SIGHT = dict(
    world={"bounds": [-1, -2, 11, 2], "obstacles": [SPIKE], "goal_areas": [[[9, 1], [10, 1], [10, 1.9], [9, 1.9]]]},
    team={"start": [[0, 1], [10, 0]]},
    constraints={"min_separation": 0.5, "max_range": 12.0, "line_of_sight": True},
)


def test_a_sight_cut_shorter_than_the_old_sampling_step_is_found():
    c = FeasibilityChecker(make_scenario(**SIGHT))
    W = seg([[0, 1], [10, 0]], [[0, -1], [10, 0]])  # MAV 0 moves 2 m: s steps of 0.025 once sampled
    assert c.is_valid_config(W[0]) and c.is_valid_config(W[1])
    for s in np.arange(0, 1.0001, 0.025):  # what the sampled check saw: all clear
        assert c.is_valid_config(W[0] + s * (W[1] - W[0]))
    assert not c.is_valid_motion(W[0], W[1])
    (v,) = c.violations(W)
    assert v.rule == "localization" and 0.188 < v.s < 0.19
    assert "s in (0.18" in v.detail
    # the reported instant is really cut
    assert "localization" in oracle.config_violations(scenario_dict(**SIGHT), W[0] + v.s * (W[1] - W[0]))


def test_the_far_end_moving_sweeps_the_sight_over_the_sliver():
    c = FeasibilityChecker(make_scenario(**SIGHT))
    W = seg([[0, 0.63], [10, 0]], [[0, 0.63], [10, -0.06]])
    assert not c.is_valid_motion(W[0], W[1])
    clear = seg([[0, 0.7], [10, 0]], [[0, 0.7], [10, 0.1]])
    assert c.is_valid_motion(clear[0], clear[1])


def test_sight_clear_of_the_box_skips_the_event_analysis_and_agrees():
    c = FeasibilityChecker(make_scenario(**SIGHT))
    W = seg([[0, 1.5], [10, 1.0]], [[0, 1.0], [10, 1.5]])
    assert c.is_valid_motion(W[0], W[1])


WALLS = [
    [[3.0, 2.0], [3.2, 2.0], [3.2, 8.0], [3.0, 8.0]],
    [[6.0, 0.0], [6.3, 0.0], [6.3, 5.0], [6.0, 5.0]],  # touches the lower bound
    [[5.0, 7.0], [8.0, 6.0], [6.0, 7.2]],  # a slanted triangle: vertices off the grid
]
LOS = scenario_dict(
    world={"bounds": [0, 0, 10, 10], "obstacles": WALLS, "goal_areas": [[[8, 8], [9.5, 8], [9.5, 9.5], [8, 9.5]]]},
    team={"start": [[1, 1], [2, 1], [1, 2]]},
    constraints={"min_separation": 0.3, "max_range": 9.0, "line_of_sight": True},
)
LOS_CHECKER = FeasibilityChecker(scenario_from_mapping(LOS, label="los.yaml"))


def _sampled_cut(W: np.ndarray, count: int) -> bool:
    """Brute force for 3 MAVs: is the team ever cut off (fewer than 2 of its 3 edges)?"""
    sc = oracle.parse_scenario(LOS)
    s = np.linspace(0, 1, count)
    P = W[0] + s[:, None, None] * (W[1] - W[0])
    I, J = np.array([0, 0, 1]), np.array([1, 2, 2])
    a, b = P[:, I].reshape(-1, 2), P[:, J].reshape(-1, 2)
    edge = np.hypot(*(a - b).T) <= sc.max_range + oracle.TOL
    edge &= ~shapely.intersects(sc.eroded_union, shapely.linestrings(np.stack([a, b], axis=1)))
    return bool((edge.reshape(count, 3).sum(axis=1) < 2).any())


@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1))
def test_exact_sight_agrees_with_very_fine_sampling(seed):
    rng = np.random.default_rng(seed)
    # a loose team moving a few metres: cut off in about two thirds of the cases
    q0 = np.clip(rng.uniform(1, 9, (1, 2)) + rng.normal(0, 1.0, (3, 2)), 0.2, 9.8)
    q1 = np.clip(q0 + rng.normal(0, 1.5, (1, 2)) + rng.normal(0, 1.0, (3, 2)), 0.2, 9.8)
    W = np.stack([q0, q1])
    loc = [v for v in LOS_CHECKER.violations(W) if v.rule == "localization"]
    if not loc:  # 20001 instants: no MAV moves more than about 1 mm between two
        assert not _sampled_cut(W, 20001), "exact analysis missed a localization failure"
    for v in loc:
        assert "localization" in oracle.config_violations(LOS, W[0] + v.s * (W[1] - W[0]))


def test_obstacle_touching_the_bounds_leaves_no_slit():
    slit = make_scenario(world={"obstacles": [[[4, 0], [6, 0], [6, 2], [4, 2]]]}, team={"start": [[1, 1], [2, 1]]})
    c = FeasibilityChecker(slit)
    under = seg([[2, 0], [2, 3]], [[8, 0], [8, 3]])
    assert not c.is_valid_motion(under[0], under[1])
    (v,) = [v for v in c.violations(under) if v.rule == "obstacles"]
    assert v.mavs == (0,) and 4 <= v.place[0] <= 6
    assert not c.is_valid_config(np.array([[5, 0], [5, 3]]))
    along = seg([[0.5, 0], [2, 3]], [[3.5, 0], [2, 3]])  # along the bound, clear of the obstacle
    assert c.is_valid_motion(along[0], along[1])
    # a point contact with the bounds is no slit: the touching point is not interior
    touch = FeasibilityChecker(make_scenario(world={"obstacles": [[[4, 0], [5, 1], [6, 1], [5, 1.5]]]}))
    assert touch.is_valid_motion(np.array([[2, 0], [2, 3]]), np.array([[8, 0], [8, 3]]))


def test_lower_bound_agrees_that_the_slit_is_closed():
    from swarmpath.geometry.visibility import free_space

    slit = make_scenario(world={"obstacles": [[[4, 0], [6, 0], [6, 2], [4, 2]]]})
    assert not shapely.covers(free_space(slit), shapely.LineString([(2, 0), (8, 0)]))


def _sampled_edges(W: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Brute force: (len(s), 3) edges of the 3-MAV team of LOS at each instant."""
    sc = oracle.parse_scenario(LOS)
    P = W[0] + s[:, None, None] * (W[1] - W[0])
    I, J = np.array([0, 0, 1]), np.array([1, 2, 2])
    a, b = P[:, I].reshape(-1, 2), P[:, J].reshape(-1, 2)
    edge = np.hypot(*(a - b).T) <= sc.max_range + oracle.TOL
    edge &= ~shapely.intersects(sc.eroded_union, shapely.linestrings(np.stack([a, b], axis=1)))
    return edge.reshape(len(s), 3)


def test_edge_timeline_and_edges_throughout_match_brute_force():
    rng = np.random.default_rng(7)
    Q0 = np.clip(rng.uniform(1, 9, (40, 1, 2)) + rng.normal(0, 1.0, (40, 3, 2)), 0.2, 9.8)
    Q1 = np.clip(Q0 + rng.normal(0, 1.5, (40, 1, 2)) + rng.normal(0, 1.0, (40, 3, 2)), 0.2, 9.8)
    throughout = LOS_CHECKER.edges_throughout(Q0, Q1)
    s = np.linspace(0, 1, 4001)
    for k in range(len(Q0)):
        W = np.stack([Q0[k], Q1[k]])
        events, member = LOS_CHECKER.edge_timeline(W[0], W[1])
        assert events[0] == 0.0 and events[-1] == 1.0 and np.all(np.diff(events) > 0)
        mids = 0.5 * (events[:-1] + events[1:])
        assert np.array_equal(member, _sampled_edges(W, mids))
        assert np.array_equal(throughout[k], member.all(axis=0))
        # the sampled edges never lack an edge the exact analysis says is there throughout
        assert _sampled_edges(W, s)[:, throughout[k]].all()


def test_split_for_localization_gives_pieces_with_fixed_edges_in_sight():
    from swarmpath.optimisation.refine import split_for_localization

    # MAVs 0 and 1 see each other over the wall at x = 3; MAV 2 passes under it, left to
    # right: it sees MAV 0 until x = 3.22 and MAV 1 from x = 3.08 on, so no one set of
    # edges serves the whole segment
    W = seg([[1.5, 8.8], [4.0, 8.8], [2.0, 1.0]], [[1.5, 8.8], [4.0, 8.8], [4.5, 1.0]])
    assert LOS_CHECKER.is_valid_path(W)
    finer = split_for_localization(W, LOS_CHECKER)
    assert LOS_CHECKER.is_valid_path(finer)
    edges = LOS_CHECKER.edges_throughout(finer[:-1], finer[1:])
    from swarmpath.geometry.primitives import adjacency, graph_ok

    assert graph_ok(adjacency(edges, 3), "connected", 1).all()
    assert len(finer) > len(W)
