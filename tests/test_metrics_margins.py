"""The ideal-end lower bound and the margins a plan keeps (docs/formats.md, Metrics).

Hand-built cases with values known in closed form, and property tests against brute force:
dense sampling of instants for the margins (the metric is never above the sampled least
value, and for the exact ones close to it), the independent oracle's shortest paths to
points of C for the ideal-end bound, a point sampler for the erosion of the goal union,
and random feasible plans (certified by the checker) for ``bound <= length``.
"""

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import oracle
import swarmpath
from conftest import ROOT, make_scenario, scenario_dict, seg
from swarmpath import metrics
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.tolerances import SLACK
from swarmpath.geometry.visibility import ShortestPaths
from swarmpath.cli import main
from swarmpath.pipeline import run
from swarmpath.scenario.io import load_scenario, scenario_from_mapping

SEEDS = st.integers(0, 2**32 - 1)


# ------------------------------------------------------------------ hand-built


def test_erosion_of_a_triangle_is_not_a_mitre_buffer():
    # Right triangle with legs 4: a 1 x 1 box fits where c + (0.5, 0.5) is under the
    # hypotenuse x + y = 4 and c - (0.5, 0.5) is inside the legs: the triangle with
    # corners (0.5, 0.5), (2.5, 0.5), (0.5, 2.5), area 2.
    tri = shapely.Polygon([(0, 0), (4, 0), (0, 4)])
    C = metrics.erode_by_box(tri, 0.5, 0.5)
    assert C.area == pytest.approx(2.0)
    assert C.symmetric_difference(shapely.Polygon([(0.5, 0.5), (2.5, 0.5), (0.5, 2.5)])).area < 1e-12
    assert tri.buffer(-0.5, join_style="mitre").area > 2.5  # the buffer would let boxes stick out


def test_ideal_end_bound_in_open_space():
    goal = [[[6, 8], [9, 8], [9, 9.5], [6, 9.5]]]  # C = [6.5, 8.5] x [8.5, 9]
    scn = make_scenario(world={"obstacles": [], "goal_areas": goal})  # start (1, 1), (2, 1)
    W = seg([[1, 1], [2, 1]], [[6.5, 8.75], [8, 8.75]])  # two disjoint footprints inside
    expected = np.hypot(5.5, 7.5) + np.hypot(4.5, 7.5)
    assert metrics.lower_bound_ideal_end(scn, W) == pytest.approx(expected, abs=1e-5)
    assert metrics.lower_bound_ideal_end(scn, W) <= expected
    assert metrics.lower_bound_ideal_end(scn, W) <= metrics.lower_bound(scn, W) <= metrics.length(W)


def test_ideal_end_bound_undefined_below_ideal_or_unreachable():
    goal = [[[6, 8], [9, 8], [9, 9.5], [6, 9.5]]]
    scn = make_scenario(world={"obstacles": [], "goal_areas": goal})
    overlapping = seg([[1, 1], [2, 1]], [[7, 8.75], [7.5, 8.75]])
    assert metrics.lower_bound_ideal_end(scn, overlapping) is None
    assert metrics.lower_bound_ideal_end(scn, seg([[1, 1], [2, 1]])) is None
    # the goal under an obstacle: no free centre in C
    end = seg([[1, 1], [2, 1]], [[6.5, 8.75], [8, 8.75]])
    covered = make_scenario(world={"obstacles": [[[5, 7], [10, 7], [10, 10], [5, 10]]], "goal_areas": goal})
    assert metrics.is_ideal_end(covered, end[-1]) and metrics.lower_bound_ideal_end(covered, end) is None
    # the goal's corner of the map sealed off by two walls that touch the bounds (no slits)
    walls = [[[5, 7], [10, 7], [10, 7.3], [5, 7.3]], [[5, 7], [5.3, 7], [5.3, 10], [5, 10]]]
    sealed = make_scenario(world={"obstacles": walls, "goal_areas": goal})
    paths = ShortestPaths(sealed)
    C = metrics.ideal_centres(sealed, paths.space)
    assert C.area > 0 and np.isinf(paths.region_distances(sealed.team.start, C)).all()
    assert paths.region_distances(np.array([[8.0, 9.0]]), C)[0] == 0.0
    assert metrics.lower_bound_ideal_end(sealed, end) is None


def test_ideal_end_bound_goes_round_a_wall_touching_the_bounds():
    # A wall from the left bound: no slit along x = 0 (rule 2), so the way to C goes round
    # the wall's right end (6, 4) -> (6, 5), then to C's nearest corner (2.5, 6.5).
    wall = [[0, 4], [6, 4], [6, 5], [0, 5]]
    goal = [[0.5, 6], [3, 6], [3, 8], [0.5, 8]]  # C = [1, 2.5] x [6.5, 7.5]
    scn = make_scenario(world={"obstacles": [wall], "goal_areas": [goal]})
    W = seg([[1, 1], [2, 1]], [[1, 7], [2.5, 7]])
    tail = 1 + np.hypot(3.5, 1.5)
    expected = np.hypot(5, 3) + np.hypot(4, 3) + 2 * tail
    got = metrics.lower_bound_ideal_end(scn, W)
    assert got <= expected and got == pytest.approx(expected, abs=1e-5)


def test_ideal_end_bound_exact_to_a_hidden_edge():
    # The nearest point of C to the start is behind a wall; the path bends at the wall's
    # end and meets C at the foot of the perpendicular on another edge of C.
    # The nearest point of C, (4, y), is behind a wall that stands on the bottom bound; the
    # path bends over the wall's top (3, 9), (3.2, 9) and meets C's left edge at its foot.
    wall = [[3, 0], [3.2, 0], [3.2, 9], [3, 9]]
    goal = [[3.5, 0.5], [9.5, 0.5], [9.5, 9.9], [3.5, 9.9]]  # C = [4, 9] x [1, 9.4]
    scn = make_scenario(world={"obstacles": [wall], "goal_areas": [goal]}, team={"start": [[1, 8], [1, 7]]})
    W = seg([[1, 8], [1, 7]], [[5, 5], [7, 5]])
    expected = sum(np.hypot(2, 9 - y) + 0.2 + 0.8 for y in (8.0, 7.0))
    got = metrics.lower_bound_ideal_end(scn, W)
    assert got <= expected and got == pytest.approx(expected, abs=1e-5)


def test_free_space_leaves_no_slit_along_the_bounds():
    start, target = np.array([[1.0, 0.0]]), np.array([[9.0, 0.0]])
    over = 2 * np.hypot(3, 9) + 2  # up the wall's left side and down its right
    for wall in ([[4, 0], [6, 0], [6, 9], [4, 9]], [[4, -1], [6, -1], [6, 9], [4, 9]]):
        scn = make_scenario(world={"obstacles": [wall], "goal_areas": [[[8, 8], [9, 8], [9, 9]]]})
        d = ShortestPaths(scn).distances(start, target)[0, 0]
        assert d == pytest.approx(over)
    # and one touching the top bound, sliding along y = ymax
    scn = make_scenario(world={"obstacles": [[[4, 10], [6, 10], [6, 1], [4, 1]]], "goal_areas": [[[8, 8], [9, 8], [9, 9]]]})
    assert ShortestPaths(scn).distances(np.array([[1.0, 10.0]]), np.array([[9.0, 10.0]]))[0, 0] == pytest.approx(over)


def test_clearance_by_hand():
    scn = make_scenario(world={"obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]]]})
    W = seg([[1, 3], [2, 1]], [[7, 3], [3, 1]])  # MAV 0 passes 1 m under the square
    assert metrics.clearance(scn, W) == pytest.approx(1.0)
    W = seg([[1, 3], [2, 1]], [[7, 3], [3, 0.25]])  # MAV 1 ends 0.25 m from the bottom bound
    assert metrics.clearance(scn, W) == pytest.approx(0.25)
    corner = seg([[1, 7], [2, 1]], [[7, 1], [3, 1]])  # diagonal through the corner region
    assert metrics.clearance(scn, corner) == pytest.approx(0.0)
    with_radius = make_scenario(world={"obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]]]}, team={"start": [[1, 1], [2, 1]], "mav_radius": 0.3})
    assert metrics.clearance(with_radius, seg([[1, 3], [2, 1]], [[7, 3], [3, 1]])) == pytest.approx(0.7)
    assert metrics.clearance(make_scenario(world={"obstacles": []}), seg([[1, 3], [2, 1]])) == pytest.approx(1.0)


def test_separation_slack_by_hand():
    scn = make_scenario(world={"obstacles": []})
    W = seg([[1, 1], [3, 2]], [[3, 1], [1, 2]])  # pass each other 1 m apart at s = 0.5
    assert metrics.separation_slack(scn, W) == pytest.approx(0.5)
    W = seg([[1, 1], [3, 1]], [[3, 1], [1, 1]])  # head on: they meet
    assert metrics.separation_slack(scn, W) == pytest.approx(-0.5)
    assert metrics.separation_slack(scn, seg([[1, 1], [2, 1]])) == pytest.approx(0.5)


def three(mode="connected", k=1, **constraints):
    return make_scenario(world={"obstacles": []}, team={"start": [[0, 0], [2, 0], [0, 3]]},
                         constraints={"max_range": 4.0, "localization": mode, "min_neighbors": k, **constraints})


# MAV 2 flies along y = 3 from above MAV 0 to above MAV 1: its best link is to the nearer
# of the two, longest halfway, sqrt(10); the ends only need 3.
FERRY = seg([[0, 0], [2, 0], [0, 3]], [[0, 0], [2, 0], [2, 3]])


def test_range_slack_peaks_inside_a_segment():
    assert metrics.range_slack(three(), FERRY) == pytest.approx(4 - np.sqrt(10), abs=1e-9)
    assert metrics.range_slack(three(), FERRY) <= 4 - np.sqrt(10)
    assert metrics.range_slack(three("nearest"), FERRY) == pytest.approx(4 - np.sqrt(10), abs=1e-9)
    # every MAV's second neighbour, or every pair: the longest pair, at the ends
    assert metrics.range_slack(three("nearest", 2), FERRY) == pytest.approx(4 - np.sqrt(13))
    assert metrics.range_slack(three("all"), FERRY) == pytest.approx(4 - np.sqrt(13))
    assert metrics.range_slack(three(), FERRY[:1]) == pytest.approx(1.0)


def test_range_slack_with_line_of_sight():
    # A small block hides MAV 2 from MAV 1 until MAV 2 passes x = x_u, where the sight
    # line from (2, 0) leaves the block's (eroded) top right corner: up to then MAV 2 links
    # to MAV 0 only, at distance hypot(x, 3).
    block = [[1.5, 0.9], [1.7, 0.9], [1.7, 1.1], [1.5, 1.1]]
    scn = make_scenario(world={"obstacles": [block]}, team={"start": [[0, 0], [2, 0], [0, 3]]},
                        constraints={"max_range": 4.0, "line_of_sight": True})
    cx, cy = 1.7 - SLACK, 1.1 - SLACK
    x_u = 2 + (cx - 2) * 3 / cy
    expected = 4 - np.hypot(x_u, 3)
    got = metrics.range_slack(scn, FERRY)
    assert got <= expected + 1e-12 and got == pytest.approx(expected, abs=1e-8)
    # a wall between MAV 2 and the others: no edge set keeps rule 4
    wall = make_scenario(world={"obstacles": [[[4, 1], [8, 1], [8, 1.5], [4, 1.5]]]},
                         team={"start": [[0, 0], [2, 0], [0, 3]]}, constraints={"max_range": 4.0, "line_of_sight": True})
    assert metrics.range_slack(wall, FERRY + [5, 0]) is None
    assert metrics.range_slack(wall, FERRY) == pytest.approx(4 - np.sqrt(10), abs=1e-9)


# ------------------------------------------------------------------ brute force

PER_SEGMENT = 1500


def lipschitz_gap(W):
    """How far the least sampled margin may lie above the exact one: each margin moves at
    most twice the fastest MAV's motion per unit s, and samples are 1 / PER_SEGMENT apart."""
    return 2 * np.linalg.norm(np.diff(W, axis=0), axis=-1).max() / PER_SEGMENT if len(W) > 1 else 0.0


def sampled(W, per_segment):
    P, _, _ = oracle.sample_path(W, per_segment)
    return P


def brute_clearance(data, P):
    sc = oracle.parse_scenario(data)
    xmin, ymin, xmax, ymax = sc.bounds
    flat = P.reshape(-1, 2)
    box = np.min([flat[:, 0] - xmin, xmax - flat[:, 0], flat[:, 1] - ymin, ymax - flat[:, 1]], axis=0)
    if sc.obstacle_union is not None:
        box = np.minimum(box, shapely.distance(sc.obstacle_union, shapely.points(flat)))
    return float(box.min() - sc.mav_radius)


def brute_separation(data, P):
    sc = oracle.parse_scenario(data)
    I, J = np.triu_indices(P.shape[1], 1)
    return float(np.linalg.norm(P[:, I] - P[:, J], axis=-1).min() - sc.min_separation)


def brute_range(data, P):
    """max_range minus the largest, over the sampled instants, best edge set's longest edge."""
    sc = oracle.parse_scenario(data)
    m, n, _ = P.shape
    I, J = np.triu_indices(n, 1)
    D = np.linalg.norm(P[:, :, None] - P[:, None], axis=-1)
    if sc.line_of_sight and sc.eroded_union is not None:
        lines = shapely.linestrings(np.stack([P[:, I], P[:, J]], axis=2).reshape(-1, 2, 2))
        k, p = np.divmod(np.flatnonzero(shapely.intersects(sc.eroded_union, lines)), len(I))
        D[k, I[p], J[p]] = D[k, J[p], I[p]] = np.inf
    D[:, np.arange(n), np.arange(n)] = np.inf
    if sc.localization == "all":
        g = D[:, I, J].max(axis=1)
    elif sc.localization == "nearest":
        g = np.sort(D, axis=2)[:, :, sc.min_neighbors - 1].max(axis=1)
    else:  # minimax path lengths (Floyd-Warshall with max for + and min for min)
        B = D.copy()
        for k in range(n):
            B = np.minimum(B, np.maximum(B[:, :, k:k + 1], B[:, k:k + 1, :]))
        g = B[:, I, J].max(axis=1)
    return sc.max_range - g.max()


def random_map(rng, *, most=4, radius=None, mode=None):
    """A small random scenario dict: a few boxes and a triangle (some touching the bounds)."""
    obstacles = []
    for _ in range(int(rng.integers(0, 4))):
        x, y = rng.uniform(2, 8, 2)
        w, h = rng.uniform(0.3, 2.5, 2)
        y0 = 0.0 if rng.random() < 0.25 else y - h / 2  # now and then from the bottom bound
        obstacles.append([[x - w / 2, y0], [x + w / 2, y0], [x + w / 2, y + h / 2], [x - w / 2, y + h / 2]])
    if rng.random() < 0.5:
        c = rng.uniform(2, 8, 2)
        obstacles.append((c + rng.uniform(-1.2, 1.2, (3, 2))).tolist())
    gx, gy = rng.uniform(4, 6.5, 2)
    goal = [[gx, gy], [gx + 3.5, gy], [gx + 3.5, gy + 3], [gx + 1.0, gy + 2.7]]
    n = int(rng.integers(2, most + 1))
    start = (np.array([1.0, 1.2]) + np.array([[0.8 * i, 0.4 * (i % 2)] for i in range(n)])).tolist()
    return scenario_dict(
        world={"obstacles": obstacles, "goal_areas": [goal]},
        team={"start": start, "mav_radius": float(radius if radius is not None else rng.choice([0.0, 0.0, 0.15]))},
        constraints={"max_range": 4.0, "localization": mode or str(rng.choice(["connected", "nearest", "all"])),
                     "min_neighbors": 1},
        camera={"footprint": [float(rng.uniform(0.5, 1.2)), float(rng.uniform(0.5, 1.2))]},
    )


def random_case(seed, make_map, **options):
    """(rng, raw scenario, Scenario) for a seed; None where the random start is infeasible."""
    rng = np.random.default_rng(seed)
    data = make_map(rng, **options)
    try:
        return rng, data, swarmpath.load_scenario(data)
    except SwarmpathError:
        return None


def random_path(rng, scn, configs):
    """A joint path from the start through random team positions (not necessarily feasible)."""
    start = scn.team.start
    steps = rng.normal(0, 1.2, (configs, 1, 2)) + rng.normal(0, 0.35, (configs, scn.n, 2))
    return np.concatenate([start[None], start + np.cumsum(steps, axis=0)])


@settings(max_examples=40)
@given(SEEDS)
def test_margins_never_above_dense_samples(seed):
    case = random_case(seed, random_map)
    if case is None:
        return
    rng, data, scn = case
    W = random_path(rng, scn, int(rng.integers(1, 4)))
    P = sampled(W, PER_SEGMENT)
    gap = lipschitz_gap(W)
    for metric, brute in ((metrics.clearance, brute_clearance), (metrics.separation_slack, brute_separation),
                          (metrics.range_slack, brute_range)):
        value, ref = metric(scn, W), brute(data, P)
        assert ref - gap - 1e-9 <= value <= ref + 1e-9, metric.__name__


def sight_map(rng):
    """A few small posts among a team spread wide, in range of each other: sight decides."""
    posts = []
    for _ in range(int(rng.integers(1, 4))):
        c, a = rng.uniform(2, 8, 2), rng.uniform(0.1, 0.4)
        posts.append([[c[0] - a, c[1] - a], [c[0] + a, c[1] - a], [c[0] + a, c[1] + a], [c[0] - a, c[1] + a]])
    n = int(rng.integers(3, 6))
    return scenario_dict(world={"obstacles": posts}, team={"start": [[0.5 + 0.8 * i, 0.5] for i in range(n)]},
                         constraints={"max_range": 6.0, "localization": str(rng.choice(["connected", "connected", "nearest"])),
                                      "line_of_sight": True})


@settings(max_examples=40)
@given(SEEDS)
def test_range_slack_with_sight_never_above_dense_samples(seed):
    case = random_case(seed, sight_map)
    if case is None:
        return
    rng, data, scn = case
    W = rng.uniform(2, 8, (int(rng.integers(2, 4)), scn.n, 2))
    value, ref = metrics.range_slack(scn, W), brute_range(data, sampled(W, PER_SEGMENT))
    if value is None:
        assert ref == -np.inf  # some sampled instant has no edge set in sight either
        return
    # A certified bound from below; refined to the exact value here, as the sight of a
    # pair is blocked over intervals longer than the sampling step.
    assert ref - lipschitz_gap(W) - 1e-9 <= value <= ref + 1e-9


@settings(max_examples=30)
@given(SEEDS, st.floats(0.2, 2.0), st.floats(0.2, 2.0))
def test_erosion_matches_a_point_sampler(seed, w, h):
    rng = np.random.default_rng(seed)
    parts = [shapely.box(*sorted(rng.uniform(0, 6, 2)), *sorted(rng.uniform(0, 6, 2))) for _ in range(2)]
    parts = [shapely.box(*p.bounds[:2], p.bounds[2] + 1.5, p.bounds[3] + 1.5) for p in parts]
    parts.append(shapely.Polygon(rng.uniform(0, 8, (3, 2))).buffer(0))
    region = shapely.union_all(parts)
    C = metrics.erode_by_box(region, w / 2, h / 2)
    pts = rng.uniform(-1, 9, (3000, 2))
    boxes = shapely.box(pts[:, 0] - w / 2, pts[:, 1] - h / 2, pts[:, 0] + w / 2, pts[:, 1] + h / 2)
    truth = shapely.covers(region, boxes)
    geoms = shapely.points(pts)
    mine = shapely.covers(C, geoms)
    clear = shapely.distance(C.boundary, geoms) > 1e-9 if not C.is_empty else np.ones(len(pts), bool)
    assert np.array_equal(truth[clear], mine[clear])


@settings(max_examples=15)
@given(SEEDS)
def test_ideal_end_bound_against_oracle_paths_to_points_of_c(seed):
    case = random_case(seed, random_map, radius=0.0)
    if case is None:
        return
    rng, data, scn = case
    paths = ShortestPaths(scn)
    C = metrics.ideal_centres(scn, paths.space)
    mine = paths.region_distances(scn.team.start, C)
    # the exact C (without the slack), sampled densely along its outline
    w, h = scn.camera.footprint
    exact = shapely.intersection(metrics.erode_by_box(metrics.goal_region(scn), w / 2, h / 2), paths.space)
    if exact.is_empty:
        return
    spacing = 0.05
    outline = shapely.get_parts(shapely.boundary(shapely.get_parts(exact)))
    points = np.concatenate([shapely.get_coordinates(shapely.segmentize(line, spacing)) for line in outline])
    ref = oracle.shortest_path_matrix(data, scn.team.start, points).min(axis=1)
    assert np.all(mine <= ref + 1e-9)
    reached = np.isfinite(ref)
    assert np.all(mine[reached] >= ref[reached] - spacing / 2 - 1e-5)


def random_feasible_plan(rng, scn, checker, paths):
    """A random walk of straight feasible segments, ending (when it can) at an ideal end."""
    W = [scn.team.start]
    for _ in range(40):  # up to 5 steps of the team, each a feasible segment
        q = W[-1] + rng.normal(0, 1.0, (1, 2)) + rng.normal(0, 0.2, (scn.n, 2))
        if len(W) < 6 and checker.is_valid_motion(W[-1], q):
            W.append(q)
    C = metrics.ideal_centres(scn, paths.space)
    w, h = scn.camera.footprint
    if not C.is_empty:
        lo, hi = np.asarray(C.bounds[:2]), np.asarray(C.bounds[2:])
        for _ in range(30):
            first = rng.uniform(lo, hi)
            end = first + np.array([[max(w, 0.6) * i * 1.05, 0.0] for i in range(scn.n)])
            if not shapely.covers(C, shapely.points(end)).all():
                continue
            for via in [None, *rng.uniform(0, 10, (3, 2))]:
                legs = [end] if via is None else [end - end.mean(axis=0) + via, end]
                chain = [W[-1], *legs]
                if all(checker.is_valid_motion(a, b) for a, b in zip(chain[:-1], chain[1:])):
                    return np.array(W + legs)
    return np.array(W)


@settings(max_examples=30)
@given(SEEDS)
def test_lower_bounds_never_exceed_length_of_feasible_plans(seed):
    case = random_case(seed, random_map, most=3, mode="connected")
    if case is None:
        return
    rng, data, scn = case
    checker, paths = FeasibilityChecker(scn), ShortestPaths(scn)
    W = random_feasible_plan(rng, scn, checker, paths)
    assert checker.is_valid_path(W)
    length = metrics.length(W)
    assert metrics.lower_bound(scn, W, paths=paths) <= length + 1e-6
    ideal = metrics.lower_bound_ideal_end(scn, W, paths=paths)
    if ideal is not None:  # the walk reached an ideal end
        assert ideal <= length + 1e-6
    for margin in (metrics.clearance(scn, W), metrics.separation_slack(scn, W), metrics.range_slack(scn, W, checker=checker)):
        assert margin >= -SLACK - 1e-9


def test_verify_reports_the_margins(capsys):
    scenario, plan = ROOT / "swarmpath" / "scenarios" / "corridor.yaml", ROOT / "swarmpath" / "examples" / "corridor-plan.json"
    loaded = swarmpath.load_scenario(scenario)
    report = swarmpath.verify(loaded, swarmpath.load_plan(plan, loaded))
    assert report["feasible"]
    assert 0 < report["lower_bound_ideal_end"] <= report["lower_bound"] <= report["length"]
    for key in ("clearance", "separation_slack", "range_slack"):
        assert report[key] >= -SLACK
    assert main(["verify", str(scenario), str(plan)]) == 0
    out = capsys.readouterr().out
    assert "ideal-end bound" in out and "range slack" in out and "clearance" in out


@pytest.mark.parametrize("name", ["corridor", "rooms"])
def test_bounds_and_margins_of_minimised_plans(name):
    # Minimised plans wrap round obstacle corners and keep pairs at their limits: the
    # tightest cases for the bounds (never above the length) and the margins (never below 0).
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / f"{name}.yaml")
    W = run(scn, seed=3).final.W
    length, paths = metrics.length(W), ShortestPaths(scn)
    ideal = metrics.lower_bound_ideal_end(scn, W, paths=paths)
    assert ideal is not None and ideal <= metrics.lower_bound(scn, W, paths=paths) <= length + 1e-6
    for margin in (metrics.clearance(scn, W), metrics.separation_slack(scn, W), metrics.range_slack(scn, W)):
        assert margin >= -SLACK - 1e-9
