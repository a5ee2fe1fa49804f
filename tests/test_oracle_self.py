"""Sanity checks of the independent oracle (tests/oracle.py) on hand-built cases."""

import itertools
import math
import pathlib
import sys

import numpy as np
import pytest
import shapely
import yaml

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import oracle as O  # noqa: E402

SCENARIOS = sorted((pathlib.Path(__file__).resolve().parents[1] / "swarmpath" / "scenarios").glob("*.yaml"))
assert SCENARIOS, "bundled scenarios not found"
GOAL = [[0, 0], [5, 0], [5, 5], [0, 5]]


def make(start, bounds=(-5, -5, 10, 10), obstacles=(), goals=(GOAL,), sep=0.5, R=4.0, camera=None, **kw):
    """A raw scenario dict with only the required keys plus those given."""
    team = {"start": [list(map(float, p)) for p in start]}
    if "mav_radius" in kw:
        team["mav_radius"] = kw.pop("mav_radius")
    scn = {
        "world": {
            "bounds": list(bounds),
            "obstacles": [[list(v) for v in o] for o in obstacles],
            "goal_areas": [[list(v) for v in g] for g in goals],
        },
        "team": team,
        "constraints": {"min_separation": sep, "max_range": R, **kw},
    }
    if camera is not None:
        scn["camera"] = camera
    return scn


# --------------------------------------------------------------------------- scenarios


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_bundled_scenarios_start_is_feasible(path):
    scn = yaml.safe_load(path.read_text())
    start = np.asarray(scn["team"]["start"], float)
    assert O.config_violations(scn, start) == set()
    W = np.stack([start, start])
    res = O.verify(scn, W, per_segment=10)
    assert res["feasible"] and res["rules"] == []
    assert res["length"] == 0.0
    assert res["lower_bound"] == pytest.approx(0.0, abs=1e-12)
    assert 0.0 <= res["coverage"] <= 1.0


def test_defaults_applied():
    sc = O.parse_scenario(make([(0, 0), (1, 0)]))
    assert sc.mav_radius == 0.0
    assert sc.localization == "connected"
    assert sc.min_neighbors == 1
    assert sc.line_of_sight is False
    assert sc.footprint == (1.0, 1.0)
    assert sc.obstacle_union is None


# --------------------------------------------------------------------------- sampling / length


def test_sample_path_and_length():
    W = np.array([[[0, 0], [1, 0]], [[2, 0], [1, 2]], [[2, 3], [1, 2]]], float)
    P, seg, s = O.sample_path(W, 4)
    assert P.shape == (10, 2, 2)
    assert list(seg) == [0] * 5 + [1] * 5
    assert np.allclose(s[:5], [0, 0.25, 0.5, 0.75, 1])
    assert np.allclose(P[2], [[1, 0], [1, 1]])
    assert np.allclose(P[4], W[1]) and np.allclose(P[5], W[1]) and np.allclose(P[-1], W[2])
    assert O.length(W) == pytest.approx(2 + 2 + 3 + 0)
    P1, seg1, s1 = O.sample_path(W[:1], 4)
    assert P1.shape == (1, 2, 2)


# --------------------------------------------------------------------------- rules


def test_swap_collides_and_detour_does_not():
    scn = make([(0, 0), (2, 0)])
    W = np.array([[[0, 0], [2, 0]], [[2, 0], [0, 0]]], float)
    assert O.path_violations(scn, W) == {"separation"}
    P, _, _ = O.sample_path(W, 100)
    assert O.samples_violations(scn, P) == {"separation"}
    assert O.samples_violations(scn, P[:10]) == set()
    detour = np.array(
        [[[0, 0], [2, 0]], [[0, 1], [2, 0]], [[2, 1], [2, -0.5]], [[2, 1], [0, -0.5]], [[2, 0], [0, 0]]],
        float,
    )
    assert O.path_violations(scn, detour) == set()


def test_bounds_with_slack_and_radius():
    scn = make([(0, 0), (1, 0)], bounds=(0, 0, 10, 10))
    assert O.config_violations(scn, [(-0.9e-6, 0), (1, 0)]) == set()
    assert O.config_violations(scn, [(-1.1e-6, 0), (1, 0)]) == {"bounds"}
    scn = make([(0.5, 0.5), (1.5, 0.5)], bounds=(0, 0, 10, 10), mav_radius=0.5)
    assert O.config_violations(scn, [(0.5, 0.5), (1.5, 0.5)]) == set()
    assert O.config_violations(scn, [(0.49, 0.5), (1.5, 0.5)]) == {"bounds"}


def test_obstacles_closed_free_space_and_touching_obstacles():
    sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    right = [(1, 0), (2, 0), (2, 1), (1, 1)]
    scn = make([(-1, 0.5), (-1, -1)], obstacles=[sq, right], R=20)
    # on the boundary, or within 1e-6 inside: allowed
    assert O.config_violations(scn, [(0, 0.5), (-1, -1)]) == set()
    assert O.config_violations(scn, [(0.5e-6, 0.5), (-1, -1)]) == set()
    assert O.config_violations(scn, [(1e-5, 0.5), (-1, -1)]) == {"obstacles"}
    # the shared edge x = 1 between the two touching squares is interior of the union
    assert O.config_violations(scn, [(1, 0.5), (-1, -1)]) == {"obstacles"}
    # sliding along the outside edge is fine
    W = np.array([[[-1, 0.0], [-1, -1]], [[3, 0.0], [-1, -1]]], float)
    assert O.path_violations(scn, W) == set()
    # corner-touching squares: the touching point itself is not interior
    diag = [(1, 1), (2, 1), (2, 2), (1, 2)]
    scn2 = make([(0, 2), (-1, -1)], obstacles=[sq, diag], R=20)
    W = np.array([[[0, 2], [-1, -1]], [[2, 0], [-1, -1]]], float)
    assert O.path_violations(scn2, W) == set()


def test_obstacles_with_radius():
    sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    scn = make([(-0.3, 0.5), (-2, -2)], obstacles=[sq], mav_radius=0.3, R=20)
    assert O.config_violations(scn, [(-0.3, 0.5), (-2, -2)]) == set()
    assert O.config_violations(scn, [(-0.3 + 0.5e-6, 0.5), (-2, -2)]) == set()
    assert O.config_violations(scn, [(-0.29, 0.5), (-2, -2)]) == {"obstacles"}
    # diagonal off the corner: distance to the corner (1, 1) decides
    d = 0.3 / math.sqrt(2)
    assert O.config_violations(scn, [(1 + d + 1e-7, 1 + d + 1e-7), (-2, -2)]) == set()
    assert O.config_violations(scn, [(1 + d - 1e-4, 1 + d - 1e-4), (-2, -2)]) == {"obstacles"}


def test_corner_clip_needs_refinement():
    """A segment clipping an obstacle corner by 0.5 mm deep, between grid samples."""
    eps = 1e-3
    sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    W = np.array([[[-2, 4 - eps], [-2, -3]], [[4, -2 - eps], [-2, -3]]], float)
    scn = make(W[0], obstacles=[sq], R=20)
    assert O.path_violations(scn, W, per_segment=10, refine=False) == set()
    assert O.path_violations(scn, W, per_segment=10) == {"obstacles"}


def test_separation_near_miss_between_samples():
    W = np.array([[[0, 0], [10.05, 0.499]], [[10, 0], [0.05, 0.499]]], float)
    scn = make(W[0], bounds=(-1, -1, 12, 2), R=20)
    assert O.path_violations(scn, W, per_segment=10, refine=False) == set()
    assert O.path_violations(scn, W, per_segment=10) == {"separation"}
    assert O.config_violations(scn, [(0, 0), (0.5 - 0.5e-6, 0)]) == set()
    assert O.config_violations(scn, [(0, 0), (0.5 - 2e-6, 0)]) == {"separation"}


def test_localization_modes():
    q = [(0, 0), (3, 0), (6, 0)]
    assert O.config_violations(make(q), q) == set()
    assert O.config_violations(make(q, localization="all"), q) == {"localization"}
    assert O.config_violations(make(q, localization="nearest"), q) == set()
    assert O.config_violations(make(q, localization="nearest", min_neighbors=2), q) == {"localization"}
    far = [(0, 0), (3, 0), (7.1, 0)]
    assert O.config_violations(make(q), far) == {"localization"}
    # range slack
    assert O.config_violations(make(q), [(0, 0), (4 + 0.5e-6, 0), (8, 0)]) == set()
    assert O.config_violations(make(q), [(0, 0), (4 + 2e-6, 0), (8, 0)]) == {"localization"}
    # two pairs of two: every MAV has a neighbour, yet the graph is not connected
    pairs = [(0, 0), (1, 0), (8, 0), (9, 0)]
    assert O.config_violations(make(pairs), pairs) == {"localization"}
    assert O.config_violations(make(pairs, localization="nearest"), pairs) == set()


def test_localization_gap_between_samples():
    """B hands over from A to C through a 2.7 cm stretch where it reaches neither."""
    A, C = (0, 0), (3.9, 0)
    W = np.array([[A, C, (-0.975, 3.5)], [A, C, (4.925, 3.5)]], float)
    scn = make(W[0])
    assert O.config_violations(scn, W[0]) == set() and O.config_violations(scn, W[1]) == set()
    assert O.path_violations(scn, W, per_segment=10, refine=False) == set()
    assert O.path_violations(scn, W, per_segment=10) == {"localization"}


def test_line_of_sight():
    wall = [(2, -1), (2.1, -1), (2.1, 1), (2, 1)]
    q = [(0, 0), (4, 0)]
    assert O.config_violations(make(q, obstacles=[wall]), q) == set()
    assert O.config_violations(make(q, obstacles=[wall], line_of_sight=True), q) == {"localization"}
    # grazing the wall's end is not entering it
    q2 = [(0, 1), (4, 1)]
    assert O.config_violations(make(q2, obstacles=[wall], line_of_sight=True), q2) == set()


# --------------------------------------------------------------------------- lower bound


def test_lower_bound_empty_map_is_best_straight_assignment():
    start = [(1, 1), (2, 1), (3, 1)]
    end = np.array([(8, 8), (1, 6), (5, 2)], float)
    scn = make(start, bounds=(0, 0, 10, 10))
    W = np.stack([np.asarray(start, float), end])
    best = min(
        sum(np.linalg.norm(np.subtract(start[i], end[p[i]])) for i in range(3))
        for p in itertools.permutations(range(3))
    )
    assert O.lower_bound(scn, W) == pytest.approx(best, rel=1e-12)


def test_lower_bound_wall_detour():
    wall = [(4, 0), (5, 0), (5, 8), (4, 8)]
    start = np.array([(1, 5), (1, 9)], float)
    end = np.array([(9, 5), (1, 9)], float)
    scn = make(start, bounds=(0, 0, 10, 10), obstacles=[wall])
    lb = O.lower_bound(scn, np.stack([start, end]))
    assert lb == pytest.approx(math.sqrt(18) + 1 + 5, rel=1e-12)
    assert lb > 8 + 1e-3
    assert O.lower_bound(scn, np.stack([start, end]), reflex_only=True) == pytest.approx(lb, rel=1e-12)


def test_lower_bound_with_radius_rounds_the_corners():
    sq = [(8, 8), (12, 8), (12, 12), (8, 12)]
    start = np.array([(2, 10), (2, 2)], float)
    end = np.array([(18, 10), (2, 2)], float)
    scn = make(start, bounds=(0, 0, 20, 20), obstacles=[sq], mav_radius=1.0)
    lb = O.lower_bound(scn, np.stack([start, end]))
    # exact: tangent to the unit circle at (8, 12), arc, top edge y = 13, arc, tangent
    d = math.hypot(6, 2)
    tangent = math.sqrt(d * d - 1)
    ang_cp = math.atan2(-2, -6) % (2 * math.pi)  # direction centre -> start
    ang_t = ang_cp - math.acos(1 / d)  # upper tangent point
    arc = ang_t - math.pi / 2
    exact = 2 * (tangent + arc) + 4
    assert exact - 1e-3 <= lb <= exact + 1e-9


def test_lower_bound_snaps_points_within_slack():
    sq = [(4, 4), (6, 4), (6, 6), (4, 6)]
    start = np.array([(1, 5), (1, 1)], float)
    end = np.array([(4 + 0.5e-6, 5), (1, 1)], float)  # just inside the obstacle, within the slack
    scn = make(start, bounds=(0, 0, 10, 10), obstacles=[sq])
    assert O.lower_bound(scn, np.stack([start, end])) == pytest.approx(3.0, abs=1e-5)
    end[0, 0] = 4.5  # deep inside: no lower bound
    assert O.lower_bound(scn, np.stack([start, end])) == math.inf


def test_assignment_large_n_matches_brute_force():
    rng = np.random.default_rng(1)
    C = rng.uniform(0, 10, size=(9, 9))
    brute = min(C[np.arange(9), list(p)].sum() for p in itertools.permutations(range(9)))
    assert O._min_assignment(C) == pytest.approx(brute, rel=1e-12)


# --------------------------------------------------------------------------- coverage


def test_coverage_single_footprint_inside_goal():
    q = [(2, 2), (2, 8)]
    scn = make(q)
    assert O.coverage(scn, q) == pytest.approx(1 / 25)
    assert O.coverage_value(scn, q) == pytest.approx(1.0)


def test_coverage_value_coincident_and_offset_footprints():
    q = [(2, 2), (2, 2)]
    scn = make(q)
    assert O.coverage(scn, q) == pytest.approx(1 / 25)
    assert O.coverage_value(scn, q) == pytest.approx(math.log2(3))
    q = [(2, 2), (2.5, 2)]
    assert O.coverage(scn, q) == pytest.approx(1.5 / 25)
    assert O.coverage_value(scn, q) == pytest.approx(1.0 + 0.5 * math.log2(3))
    # footprint centred on the goal's corner, custom footprint size
    scn = make(q, camera={"footprint": [2.0, 1.0]})
    q = [(0, 0), (-3, -3)]
    assert O.coverage(scn, q) == pytest.approx(0.5 / 25)
    assert O.coverage_value(scn, q) == pytest.approx(0.5)


def test_coverage_levels_match_inclusion_over_subsets():
    """Area covered >= k times equals the area of the union of all k-wise intersections."""
    rng = np.random.default_rng(7)
    goals = [[(0, 0), (4, 0), (4, 2), (0, 2)], [(1, 1), (3, 1), (3, 5), (1, 5)]]  # overlapping goals
    for _ in range(5):
        q = rng.uniform(0, 5, size=(4, 2))
        scn = make(q, goals=goals, camera={"footprint": [1.5, 1.2]})
        sc = O.parse_scenario(scn)
        rects = [shapely.box(x - 0.75, y - 0.6, x + 0.75, y + 0.6) for x, y in q]
        levels = O.coverage_levels(scn, q)
        at_least = np.cumsum(levels[::-1])[::-1]
        for k in range(1, 5):
            inter = [shapely.intersection_all(c) for c in itertools.combinations(rects, k)]
            ref = shapely.union_all(inter).intersection(sc.goal_union).area
            assert at_least[k - 1] == pytest.approx(ref, abs=1e-9)
        assert at_least[0] == pytest.approx(O.coverage(scn, q) * sc.goal_union.area, abs=1e-9)
