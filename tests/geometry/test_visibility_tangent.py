"""Shortest paths on tangent segments only, against the full visibility graph they replace.

``visibility_reference`` is the implementation of commit b6242d5, which tests every pair
of nodes with ``covers``; the lengths (point to point, to the ideal centres, the routes'
and both lower bounds) must agree to 1e-6 on every bundled map at its own radius and at
0.05, 0.15 and 0.3 m, on generated maps of every family and on hand-built corners. The
reference costs a ``covers`` per pair of nodes, so most maps here buffer corners with
fewer chords (both modules' ``QUAD_SEGS``; the screening is the same on any arc), and a
few run at the real 16; ``benchmarks/bench_bounds.py`` compares every map at 16.
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import pytest
import shapely
import visibility_reference as reference
from hypothesis import given, settings
from hypothesis import strategies as st

import oracle
from conftest import BUNDLED, make_scenario
from swarmpath import metrics
from swarmpath.geometry import visibility
from swarmpath.geometry.visibility import ShortestPaths, _reflex_vertices, _tangent, shortest_paths
from swarmpath.scenario.generate import FAMILIES, random_scenario
from swarmpath.scenario.io import load_scenario, scenario_from_mapping

RADII = (0.05, 0.15, 0.3)


@contextlib.contextmanager
def chords(quad_segs: int):
    """Both implementations buffer corners with ``quad_segs`` chords a quarter circle."""
    saved = visibility.QUAD_SEGS, reference.QUAD_SEGS
    visibility.QUAD_SEGS = reference.QUAD_SEGS = quad_segs
    try:
        yield
    finally:
        visibility.QUAD_SEGS, reference.QUAD_SEGS = saved


def with_radius(scn, r):
    return dataclasses.replace(scn, team=dataclasses.replace(scn.team, mav_radius=r))


def probes(scn, rng, k=12):
    """Points to route between: the starts, random points (some inside obstacles or out of
    reach), free-space nodes (zero-length legs) and points a hair off the boundary."""
    xmin, ymin, xmax, ymax = scn.world.bounds
    space = visibility.free_space(scn)
    nodes = _reflex_vertices(space)[0]
    picked = nodes[rng.choice(len(nodes), min(4, len(nodes)), replace=False)] if len(nodes) else np.zeros((0, 2))
    edge = shapely.line_interpolate_point(space.boundary, rng.uniform(0, space.boundary.length, 4))
    near = shapely.get_coordinates(edge) + rng.normal(0, 3e-7, (4, 2))
    free = rng.uniform([xmin, ymin], [xmax, ymax], (k, 2))
    return np.vstack([scn.team.start, free, picked, near])


def assert_same(scn, rng):
    """Every query of the new graph equals the reference's to 1e-6 (inf where it is inf)."""
    new, old = ShortestPaths(scn), reference.ShortestPaths(scn)
    P = probes(scn, rng)
    np.testing.assert_allclose(new.distances(P, P), old.distances(P, P), rtol=0, atol=1e-6)
    C = metrics.ideal_centres(scn, new.space)
    np.testing.assert_allclose(new.region_distances(P, C), old.region_distances(P, C), rtol=0, atol=1e-6)
    ends = P[rng.permutation(len(P))]
    for a, b in zip(new.routes(P, ends), old.routes(P, ends)):
        assert (a is None) == (b is None)
        if a is not None:
            assert metrics.length(a[:, None]) == pytest.approx(metrics.length(b[:, None]), abs=1e-6)
    W = np.stack([scn.team.start, P[rng.choice(len(P), scn.n, replace=False)]])
    assert metrics.lower_bound(scn, W, paths=new) == pytest.approx(metrics.lower_bound(scn, W, paths=old), abs=1e-6)
    total = new.region_distances(scn.team.start, C).sum()  # lower_bound_ideal_end's sum
    assert total == pytest.approx(old.region_distances(scn.team.start, C).sum(), abs=1e-6)


# ----------------------------------------------------------------- the screen itself


@given(st.floats(0.05, np.pi - 1e-3), st.floats(0, 2 * np.pi), st.floats(0, 2 * np.pi))
@settings(max_examples=300)
def test_tangent_is_both_arms_on_one_side_of_the_line(opening, turn, heading):
    """A triangle's apex (its wedge ``opening`` wide, turned by ``turn``): a line misses the
    wedge's inside exactly when both edges from the apex lie on one closed side of it."""
    apex = np.array([5.0, 5.0])
    arms = np.array([[np.cos(turn), np.sin(turn)], [np.cos(turn + opening), np.sin(turn + opening)]])
    space = shapely.box(0, 0, 10, 10).difference(shapely.Polygon([apex, apex + 2 * arms[0], apex + 2 * arms[1]]))
    nodes, wedges, _ = _reflex_vertices(space)
    at = np.flatnonzero(np.all(np.abs(nodes - apex) < 1e-12, axis=1))
    assert at.size == 1
    d = np.array([np.cos(heading), np.sin(heading)])
    sides = arms[:, 0] * d[1] - arms[:, 1] * d[0]
    if np.min(np.abs(sides)) < 1e-6:
        return  # on an arm: the tolerance decides
    tangent = _tangent(wedges[at[0]], d[0], d[1], 1.0)
    assert bool(tangent) == bool(sides[0] * sides[1] > 0)


# ----------------------------------------------------------------- bundled and generated maps


@pytest.mark.parametrize("radius", [None, *RADII], ids=["own", *map(str, RADII)])
@pytest.mark.parametrize("path", BUNDLED, ids=[p.stem for p in BUNDLED])
def test_bundled_maps_agree_with_the_full_graph(path, radius):
    scn = load_scenario(path)
    scn = scn if radius is None else with_radius(scn, radius)
    with chords(1):
        assert_same(scn, np.random.default_rng(7))


@pytest.mark.parametrize("name, radius", [("corridor", 0.05), ("rooms", 0.15), ("rooms", 0.3)])
def test_real_arcs_agree_with_the_full_graph(name, radius):
    path = next(p for p in BUNDLED if p.stem == name)
    assert_same(with_radius(load_scenario(path), radius), np.random.default_rng(3))


@given(st.integers(0, 10**6), st.sampled_from(FAMILIES), st.sampled_from([None, *RADII]))
@settings(max_examples=15)
def test_generated_maps_agree_with_the_full_graph(seed, family, radius):
    """Generated maps of every family, line of sight or not (it does not enter rules 1-2)."""
    scn = scenario_from_mapping(random_scenario(np.random.default_rng(seed), family=family, size=(10.0, 14.0),
                                                mavs=(2, 4)))
    scn = scn if radius is None else with_radius(scn, radius)
    with chords(2):
        assert_same(scn, np.random.default_rng(seed))


# ----------------------------------------------------------------- corners by hand


def square(x, y, s=1.0):
    return [[x, y], [x + s, y], [x + s, y + s], [x, y + s]]


CASES = {
    # two squares touching at a corner: the way through the pinch bends at both copies of it
    "pinch": {"obstacles": [square(3, 3, 2), square(5, 5, 2)], "radius": 0.0},
    # a row of squares whose corners lie on one line: paths graze every one of them
    "collinear": {"obstacles": [square(2, 4), square(4.5, 4), square(7, 4)], "radius": 0.0},
    # the same with radius: arcs on a common tangent
    "collinear arcs": {"obstacles": [square(2, 4), square(4.5, 4), square(7, 4)], "radius": 0.2},
    # overlapping and flush with the bounds, a thin wall, a non-convex obstacle
    "mixed": {"obstacles": [square(0, 3, 2), square(1.5, 4, 2), [[5, 0], [5.1, 0], [5.1, 7], [5, 7]],
                            [[7, 6], [9, 6], [9, 9], [8.5, 9], [8.5, 6.5], [7, 6.5]]], "radius": 0.1},
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_hand_built_corners_agree(case):
    spec = CASES[case]
    world = {"obstacles": spec["obstacles"], "goal_areas": [square(8.2, 0.5, 1.3)]}
    raw = {"world": world, "team": {"start": [[0.5, 8.5], [1.5, 9.0]], "mav_radius": spec["radius"]}}
    scn = make_scenario(**raw)
    assert_same(scn, np.random.default_rng(11))
    if spec["radius"] == 0:  # the oracle's all-vertex graph, exact on polygons
        P = probes(scn, np.random.default_rng(11))
        np.testing.assert_allclose(ShortestPaths(scn).distances(scn.team.start, P),
                                   oracle.shortest_path_matrix(_raw(scn), scn.team.start, P), rtol=0, atol=1e-9)


def _raw(scn) -> dict:
    """The scenario as a mapping for the oracle (which reads no swarmpath objects)."""
    return {"world": {"bounds": list(scn.world.bounds), "obstacles": [o.tolist() for o in scn.world.obstacles],
                      "goal_areas": [g.tolist() for g in scn.world.goal_areas]},
            "team": {"start": scn.team.start.tolist(), "mav_radius": scn.team.mav_radius},
            "constraints": {"min_separation": scn.constraints.min_separation, "max_range": scn.constraints.max_range}}


# ----------------------------------------------------------------- one graph per map and radius


def test_one_graph_per_map_and_radius():
    scn = make_scenario()
    other_team = dataclasses.replace(scn, team=dataclasses.replace(scn.team, start=scn.team.start + 0.5))
    assert shortest_paths(scn) is shortest_paths(other_team)
    assert shortest_paths(with_radius(scn, 0.1)) is not shortest_paths(scn)
    moved = make_scenario(world={"obstacles": [square(4, 4.5, 2)]})
    assert shortest_paths(moved) is not shortest_paths(scn)
    for k in range(visibility.CACHED + 1):
        shortest_paths(with_radius(scn, 0.01 * (k + 1)))
    assert len(visibility._built) == visibility.CACHED
    with pytest.raises(ValueError):
        shortest_paths(scn).nodes[0, 0] = 1.0  # shared: read-only
