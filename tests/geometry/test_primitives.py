"""Closed forms against brute force."""

import numpy as np
import scipy.sparse.csgraph as csgraph
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarmpath.geometry.primitives import adjacency, graph_ok, is_connected, min_sq_distance, within_interval

coord = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
vec = arrays(float, 2, elements=coord)
S = np.linspace(0.0, 1.0, 20001)


@given(vec, vec)
def test_min_sq_distance_matches_dense_sampling(D0, V):
    d2, s = min_sq_distance(D0[None], V[None])
    dense = np.sum((D0[None] + S[:, None] * V[None]) ** 2, axis=1)
    assert d2[0] <= dense.min() + 1e-9
    # the s it names attains the value it claims
    at = np.sum((D0 + s[0] * V) ** 2)
    assert abs(at - d2[0]) <= 1e-9 * max(1.0, at)
    assert 0.0 <= s[0] <= 1.0


@given(vec, vec, st.floats(0.1, 8))
def test_within_interval_matches_dense_sampling(D0, V, R):
    lo, hi = within_interval(D0[None], V[None], R)
    dist = np.linalg.norm(D0[None] + S[:, None] * V[None], axis=1)
    inside = (lo[0] <= S) & (S <= hi[0])
    # Exact up to the resolution where the distance is within 1e-7 of R.
    clear = np.abs(dist - R) > 1e-6 * max(1.0, np.linalg.norm(V))
    assert np.array_equal(inside[clear], (dist <= R)[clear])


def test_within_interval_edge_cases():
    # not moving, inside and outside
    lo, hi = within_interval(np.array([[1.0, 0.0], [5.0, 0.0]]), np.zeros((2, 2)), 2.0)
    assert (lo[0], hi[0]) == (0.0, 1.0)
    assert lo[1] > hi[1]
    # tangent: touches R at s = 0.5 only
    lo, hi = within_interval(np.array([[-1.0, 2.0]]), np.array([[2.0, 0.0]]), 2.0)
    assert np.isclose(lo[0], 0.5) and np.isclose(hi[0], 0.5)
    # interval outside [0, 1] is empty
    lo, hi = within_interval(np.array([[5.0, 0.0]]), np.array([[1.0, 0.0]]), 1.0)
    assert lo[0] > hi[0]


@given(st.integers(2, 9), st.integers(0, 2**32 - 1), st.floats(0.05, 0.9))
def test_is_connected_matches_scipy(n, seed, p):
    rng = np.random.default_rng(seed)
    member = rng.random((6, n * (n - 1) // 2)) < p
    A = adjacency(member, n)
    expect = [csgraph.connected_components(a, directed=False)[0] == 1 for a in A]
    assert list(is_connected(A)) == expect
    degree = A.sum(-1).min(-1)
    assert list(graph_ok(A, "nearest", 2)) == list(degree >= 2)
    assert list(graph_ok(A, "all", 1)) == list(degree == n - 1)
