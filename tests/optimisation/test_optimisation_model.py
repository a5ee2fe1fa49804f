"""The smooth models behind 'fast': convex pieces, signed distances, exact derivatives."""

import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "smoothing"))

from detour_paths import ROUTES, bundled, detour_path  # noqa: E402
from swarmpath.optimisation.features import convex_pieces, segment_polygon_distance  # noqa: E402
from swarmpath.optimisation.model import LengthModel, localization_edges  # noqa: E402


@pytest.mark.parametrize("name", ["rooms", "forest", "fields-50"])
def test_pieces_are_convex_and_cover_the_union(name):
    _, checker = bundled(name)
    pc = convex_pieces(checker)
    polys = [shapely.Polygon(v[ok]) for v, ok in zip(pc.vertices, pc.valid)]
    for p in polys:
        assert p.is_valid and p.area == pytest.approx(p.convex_hull.area)
    assert shapely.union_all(polys).symmetric_difference(checker.union).area < 1e-9
    assert sum(p.area for p in polys) == pytest.approx(checker.union.area)


@pytest.mark.parametrize("name", ["rooms", "corridor"])
def test_signed_distance_matches_shapely(name):
    scenario, checker = bundled(name)
    pc = convex_pieces(checker)
    rng = np.random.default_rng(0)
    xmin, ymin, xmax, ymax = scenario.world.bounds
    a = rng.uniform([xmin, ymin], [xmax, ymax], size=(3000, 2))
    b = a + rng.normal(scale=3.0, size=a.shape)
    M = len(a)
    sd = np.min([
        segment_polygon_distance(a, b, *(np.broadcast_to(x[k], (M,) + x[k].shape) for x in (pc.vertices, pc.ends, pc.normals, pc.valid)))
        for k in range(len(pc))
    ], axis=0)
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    hit = shapely.intersects(lines, checker.union)
    np.testing.assert_allclose(sd[~hit], shapely.distance(lines[~hit], checker.union), atol=1e-12)
    assert (sd[hit] <= 1e-12).all()


def test_derivatives_match_finite_differences():
    scenario, checker = bundled("corridor")
    W = detour_path(checker, ROUTES["corridor"], rng=np.random.default_rng(1), step=3.0)
    model = LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=2.0, margin=1e-4)
    assert model.n_constraints > 0
    x = model.x0 + np.random.default_rng(2).normal(scale=1e-3, size=model.x0.shape)
    d = model.derivatives(x)
    h = 1e-7
    J = np.zeros((d.g.size, x.size))
    J[np.repeat(np.arange(d.g.size), 8)[d.cols.ravel() >= 0], d.cols.ravel()[d.cols.ravel() >= 0]] = d.vals.ravel()[d.cols.ravel() >= 0]
    for j in np.random.default_rng(3).choice(x.size, size=12, replace=False):
        e = np.zeros_like(x)
        e[j] = h
        fp, gp, _ = model.trial(x + e)
        fm, gm, _ = model.trial(x - e)
        assert (fp - fm) / (2 * h) == pytest.approx(d.grad[j], abs=1e-6)
        np.testing.assert_allclose((gp - gm) / (2 * h), J[:, j], atol=1e-5)


def test_line_of_sight_rows_keep_sight_segments_off_obstacle_vertices():
    import dataclasses

    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.optimisation.model import _closest_on_segments

    scenario, _ = bundled("corridor")
    sight = dataclasses.replace(scenario, constraints=dataclasses.replace(scenario.constraints, line_of_sight=True))
    checker = FeasibilityChecker(sight)
    W = detour_path(checker, ROUTES["corridor"], rng=np.random.default_rng(1), step=3.0)
    assert checker.is_valid_path(W)
    model = LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=2.0, margin=1e-4)
    k, i, j, v = model.sight
    assert len(k) > 0 and set(zip(k, i, j)) <= set(zip(*model.rng))
    # the rows measure the vertex's distance to the sight segment, less the margin
    g = model.trial(model.x0)[1]
    m0 = len(model.sep[0]) + len(model.rng[0]) + len(model.vtx[0])
    vertex = convex_pieces(checker).vertices.reshape(-1, 2)[v]
    p, _ = _closest_on_segments(vertex, W[k, i], W[k, j])
    expected = np.linalg.norm(p - vertex, axis=1) - 1e-4
    rows = g[m0:m0 + len(k)] - model.shift[m0:m0 + len(k)] + (model.clear_limit - 1e-4)
    np.testing.assert_allclose(rows, expected, atol=1e-9)


@pytest.mark.parametrize("name", ["corridor", "rooms", "forest"])
def test_contacts_with_room_are_those_far_from_the_pressing_mavs_configurations(name):
    """``room`` only drops contacts: each one kept has a MAV whose own segment reaches
    farther than ``room`` from the contact on both sides; none survive a room longer
    than every segment."""
    scenario, checker = bundled(name)
    W = detour_path(checker, ROUTES[name], rng=np.random.default_rng(6), step=4.0)
    model = LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=2.0, margin=1e-4)
    every = model.contacts(model.x0, within=0.5)
    assert every, "the detour should press somewhere mid-segment"
    seg_len = np.linalg.norm(np.diff(W, axis=0), axis=-1)  # (r - 1, n)
    for room in (0.3, 1.0, 3.0):
        kept = model.contacts(model.x0, within=0.5, room=room)
        assert set(kept) <= set(every)
        for _, k, s in kept:
            assert (min(s, 1 - s) * seg_len[k] > room).any()
    assert model.contacts(model.x0, within=0.5, room=float(seg_len.max())) == []


def _corridor_model(free=None, trust=2.0, seed=1, sep_reach=None):
    scenario, checker = bundled("corridor")
    W = detour_path(checker, ROUTES["corridor"], rng=np.random.default_rng(seed), step=3.0)
    return W, checker, LengthModel(W, checker, convex_pieces(checker), localization_edges(W, checker), trust=trust,
                                   margin=1e-4, free=free, sep_reach=sep_reach)


@pytest.mark.parametrize("free", [[0], [1, 2], [0, 2]])
def test_a_model_of_some_mavs_moves_only_those_and_keeps_every_row_they_take_part_in(free):
    W, checker, part = _corridor_model(np.array(free))
    _, _, whole = _corridor_model()
    fixed = np.setdiff1d(np.arange(W.shape[1]), free)
    x = part.x0 + np.random.default_rng(4).normal(scale=0.05, size=part.x0.shape)
    X = part.path(x)
    np.testing.assert_array_equal(X[:, fixed], W[:, fixed])
    np.testing.assert_array_equal(X[[0, -1]], W[[0, -1]])
    # The rows of the part are the whole model's rows that involve a free MAV.
    mine = lambda *mavs: np.isin(mavs, free).any(axis=0)  # noqa: E731
    k, i, j = whole.sep
    assert sorted(zip(*part.sep)) == sorted(zip(k[mine(i, j)], i[mine(i, j)], j[mine(i, j)]))
    k, i, j = whole.rng
    assert sorted(zip(*part.rng)) == sorted(zip(k[mine(i, j)], i[mine(i, j)], j[mine(i, j)]))
    k, i, v = whole.vtx
    assert sorted(zip(*part.vtx)) == sorted(zip(k[mine(i)], i[mine(i)], v[mine(i)]))
    # The same objective and, for every row the part keeps, the same values as the whole
    # model at the same path.
    y = whole.x0.reshape(W.shape[0] - 2, W.shape[1], 2).copy()
    y[:, free] = x.reshape(W.shape[0] - 2, len(free), 2)
    f_part, _, _ = part.trial(x)
    f_whole, _, _ = whole.trial(y.ravel())
    assert f_part == pytest.approx(f_whole, rel=1e-12)
    # Gradients: the whole model's, restricted to the free variables.
    d_part, d_whole = part.derivatives(x), whole.derivatives(y.ravel())
    np.testing.assert_allclose(d_part.grad, d_whole.grad.reshape(y.shape)[:, free].ravel(), atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), trust=st.sampled_from([0.5, 1.0, 2.0]),
       free=st.sampled_from([None, [0], [1, 2]]), sep_reach=st.sampled_from([None, 0.0, 0.3]))
def test_pairs_left_out_of_the_guard_cannot_reach_the_limit_within_the_trust_box(seed, trust, free, sep_reach):
    """Pairs neither modelled nor guarded stay apart for every path in the trust box: the
    guard's pruning drops only what cannot happen (brute force over drawn paths)."""
    from swarmpath.geometry.primitives import min_sq_distance, pair_indices

    W, checker, model = _corridor_model(None if free is None else np.array(free), trust=trust, sep_reach=sep_reach)
    n = W.shape[1]
    I, J = pair_indices(n)
    kept = set(zip(*model.sep)) | set(zip(*model.sep_guard))
    rng = np.random.default_rng(seed)
    for _ in range(20):
        # Corners of the box are the farthest moves.
        x = np.where(rng.random(model.x0.shape) < 0.5, model.lower, model.upper)
        X = model.path(x)
        D0 = X[:-1, I] - X[:-1, J]
        d = np.sqrt(min_sq_distance(D0, (X[1:, I] - X[1:, J]) - D0)[0])
        for k, p in zip(*np.nonzero(d < checker.min_separation)):
            assert (k, I[p], J[p]) in kept
