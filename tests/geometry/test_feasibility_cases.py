"""Hand-built cases where a sampled or careless checker goes wrong."""

import numpy as np
import pytest

from conftest import make_scenario, seg
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.tolerances import SLACK

EMPTY = {"obstacles": []}
LOOSE = {"max_range": 20.0}  # where localization is not what a case is about


def rules(checker, W):
    return sorted({v.rule for v in checker.violations(W)})


def test_swap_collides_midway_though_both_ends_are_fine():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    W = seg([[1, 1], [3, 1]], [[3, 1], [1, 1]])
    assert c.is_valid_config(W[0]) and c.is_valid_config(W[1])
    assert not c.is_valid_path(W)
    (v,) = c.violations(W)
    assert v.rule == "separation" and v.mavs == (0, 1) and v.s == pytest.approx(0.5)
    assert v.place == pytest.approx((2.0, 1.0))
    # A sampled check at the thesis's 20 samples per segment misses a fast crossing.
    W = seg([[1, 1], [1, 1.6]], [[1.6, 1], [1.6, 1.6]])  # parallel, fine
    assert c.is_valid_path(W)


def test_sampling_at_20_points_misses_what_exact_finds():
    c = FeasibilityChecker(make_scenario(world=EMPTY, constraints=LOOSE))
    # A fast crossing whose closest approach (0.3 m, at s = 0.525) falls between samples.
    W = seg([[0.5, 2], [9.95, 2.3]], [[9.5, 2], [0.95, 2.3]])
    s = np.linspace(0, 1, 21)
    P = W[0] + s[:, None, None] * (W[1] - W[0])
    assert c.is_valid_samples(P)
    assert rules(c, W) == ["separation"]


def test_segment_clipping_an_obstacle_corner():
    c = FeasibilityChecker(make_scenario(constraints=LOOSE))  # obstacle [4, 6] x [4, 6]
    clip = seg([[3, 4.99], [1, 1]], [[5, 6.99], [2, 1]])  # cuts the corner (4, 6) by 7 mm
    assert rules(c, clip) == ["obstacles"]
    (v,) = c.violations(clip)
    assert 4 < v.place[0] < 4.02 and 5.98 < v.place[1] < 6
    miss = seg([[3, 5.01], [1, 1]], [[5, 7.01], [2, 1]])
    assert c.is_valid_path(miss)


def test_touching_an_obstacle_boundary_is_allowed():
    c = FeasibilityChecker(make_scenario(constraints=LOOSE))
    along_edges = seg([[3, 4], [3, 6]], [[7, 4], [7, 6]])  # MAVs slide along bottom and top edges
    assert c.is_valid_path(along_edges)
    through_corner = seg([[3, 5], [1, 1]], [[5, 7], [2, 1]])  # touches the corner (4, 6) only
    assert c.is_valid_path(through_corner)
    # ... but not entering deeper than the slack
    inside = seg([[3, 4 + 10 * SLACK], [3, 6]], [[7, 4 + 10 * SLACK], [7, 6]])
    assert rules(c, inside) == ["obstacles"]
    within_slack = seg([[3, 4 + 0.5 * SLACK], [3, 6]], [[7, 4 + 0.5 * SLACK], [7, 6]])
    assert c.is_valid_path(within_slack)


def test_touching_obstacles_leave_no_gap():
    two = {"obstacles": [[[4, 2], [5, 2], [5, 8], [4, 8]], [[5, 2], [6, 2], [6, 8], [5, 8]]]}
    c = FeasibilityChecker(make_scenario(world=two))
    along_shared_edge = seg([[5, 1], [6, 1]], [[5, 9], [6, 9]])
    assert "obstacles" in rules(c, along_shared_edge)


def test_localization_disconnects_mid_segment_though_connected_at_both_ends():
    c = FeasibilityChecker(make_scenario(world=EMPTY, team={"start": [[1, 1], [2, 1], [3, 1]]}))
    # MAV 2 swings out of range of both others mid-way and comes back.
    W = seg([[1, 5], [4, 5], [7, 5]], [[1, 5.1], [4, 5.1], [7, 5.1]])
    assert c.is_valid_path(W)
    # MAV 1 moves away while MAV 2 passes it: ends connected, middle split.
    W = seg([[2, 2], [5, 2], [8, 2]], [[2, 2], [8, 4], [5, 2]])
    assert c.is_valid_config(W[0]) and c.is_valid_config(W[1])
    (v,) = c.violations(W)
    assert v.rule == "localization" and v.mavs == (0,) and 0 < v.s < 1
    q = W[0] + v.s * (W[1] - W[0])
    d = np.linalg.norm(q[:, None] - q[None], axis=-1)
    assert not np.any((d[v.mavs[0]] <= 4.0) & (np.arange(3) != v.mavs[0]))


def test_nearest_and_all_modes():
    start = [[1, 1], [2, 1], [5.5, 1], [6.5, 1]]  # two pairs 3.5 m apart
    nearest = FeasibilityChecker(make_scenario(world=EMPTY, team={"start": start},
                                               constraints={"localization": "nearest", "min_neighbors": 1}))
    assert nearest.is_valid_config(np.array(start, float))
    connected = FeasibilityChecker(make_scenario(world=EMPTY, team={"start": start}))
    far = np.array([[1, 1], [2, 1], [7, 1], [8, 1]], float)  # two pairs 5 m apart: disconnected
    assert nearest.is_valid_config(far) and not connected.is_valid_config(far)
    complete = make_scenario(world=EMPTY, team={"start": [[1, 1], [2, 1], [1.5, 2]]}, constraints={"localization": "all"})
    c = FeasibilityChecker(complete)
    assert not c.is_valid_config(np.array([[1, 1], [2, 1], [5.5, 1]]))  # 0-2 is 4.5 m
    assert c.is_valid_config(np.array([[1, 1], [2, 1], [4.5, 1]]))


def test_line_of_sight_blocks_edges_through_obstacles():
    start = [[3, 5], [7, 5.0], [3, 4]]
    wall = {"obstacles": [[[4.9, 0.5], [5.1, 0.5], [5.1, 9.5], [4.9, 9.5]]]}
    blind = FeasibilityChecker(make_scenario(world=wall, team={"start": [[1, 1], [2, 1], [1.5, 2]]}))
    sight = FeasibilityChecker(make_scenario(world=wall, team={"start": [[1, 1], [2, 1], [1.5, 2]]},
                                             constraints={"line_of_sight": True}))
    q = np.array(start, float)
    assert blind.is_valid_config(q)
    assert not sight.is_valid_config(q)


def test_exactly_at_the_limits_with_slack():
    c = FeasibilityChecker(make_scenario(world=EMPTY))
    assert c.is_valid_config(np.array([[1, 1], [1.5 - 0.5 * SLACK, 1]]))
    assert not c.is_valid_config(np.array([[1, 1], [1.5 - 2 * SLACK, 1]]))
    assert c.is_valid_config(np.array([[1, 1], [5 + 0.5 * SLACK, 1]]))
    assert not c.is_valid_config(np.array([[1, 1], [5 + 2 * SLACK, 1]]))
    assert c.is_valid_config(np.array([[0, 0], [1, 0]]))  # on the bounds
    assert not c.is_valid_config(np.array([[-2 * SLACK, 0], [1, 0]]))


def test_mav_radius_inflates_obstacles_and_shrinks_bounds():
    c = FeasibilityChecker(make_scenario(team={"start": [[1, 1], [2, 1]], "mav_radius": 0.3}, constraints=LOOSE))
    assert not c.is_valid_config(np.array([[0.2, 1], [1.2, 1]]))
    assert c.is_valid_config(np.array([[0.3, 1], [1.3, 1]]))
    assert not c.is_valid_motion(np.array([[3.75, 3], [2, 1]]), np.array([[3.75, 7], [2, 1]]))
    assert c.is_valid_motion(np.array([[3.7, 3], [2, 1]]), np.array([[3.7, 7], [2, 1]]))
    # the inflated corner is round: diagonal clearance sqrt(2) * 0.2 = 0.28 < 0.3
    assert not c.is_valid_config(np.array([[3.8, 3.8], [2, 1]]))
    assert c.is_valid_config(np.array([[3.78, 3.78], [2, 1]]))


def test_batch_equals_one_by_one_and_counts():
    c = FeasibilityChecker(make_scenario())
    rng = np.random.default_rng(3)
    Q0 = rng.uniform(0, 10, (50, 2, 2))
    Q1 = Q0 + rng.normal(0, 1, (50, 2, 2))
    batch = c.is_valid_motions(Q0, Q1)
    single = [c.is_valid_motion(a, b) for a, b in zip(Q0, Q1)]
    assert list(batch) == single
    assert c.n_motion_checks == 100
    assert batch.any() and not batch.all()


def test_inputs_are_not_modified_and_shapes_checked():
    c = FeasibilityChecker(make_scenario())
    W = seg([[1, 1], [2, 1]], [[1, 2], [2, 2]])
    before = W.copy()
    c.violations(W)
    c.is_valid_path(W)
    assert np.array_equal(W, before)
    with pytest.raises(ValueError):
        c.is_valid_path(np.zeros((3, 3, 2)))


def test_single_configuration_path_and_samples():
    c = FeasibilityChecker(make_scenario(constraints=LOOSE))
    assert c.is_valid_path(seg([[1, 1], [2, 1]]))
    P = seg([[1, 1], [2, 1]], [[5, 5], [2, 1]])
    (v,) = c.sample_violations(P)
    assert v.kind == "sample" and v.index == 1 and v.rule == "obstacles"
