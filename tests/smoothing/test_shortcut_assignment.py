"""The large-team assignment search of the shortcut stage against brute force.

``_least_distance`` (lazy table, entries no optimum can use left out) against the optimum
over every permutation or the whole table; ``_repaired_assignment`` (sparse swap counts,
the search cut short when too few swaps are left) against the plain loop that counts
every pair of every proposal and runs all its rounds.
"""

import importlib
import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from conftest import make_scenario
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import pair_indices
S = importlib.import_module("swarmpath.smoothing.shortcut")  # the package exports the function of that name



class Table:
    """A MAV-to-target table of known truth, asked like ``_OwnMotions``."""

    def __init__(self, a, b, truth):
        self.a, self.b, self.truth = a, b, truth
        self.known = np.where(np.eye(truth.shape[0], dtype=bool), 1, -1).astype(np.int8)

    def __call__(self, m, t):
        m, t = np.broadcast_arrays(np.asarray(m), np.asarray(t))
        self.known[m, t] = self.truth[m, t]
        return self.truth[m, t]


def random_table(rng, n):
    a = rng.uniform(0, 10, (n, 2))
    b = a + rng.normal(0, 3, (n, 2)) if rng.random() < 0.5 else rng.uniform(0, 10, (n, 2))
    dist = np.linalg.norm(a[:, None] - b[None], axis=-1)
    if rng.random() < 0.3:
        dist = np.round(dist)  # ties
    truth = rng.random((n, n)) < rng.uniform(0.2, 1.0)
    if rng.random() < 0.5:  # a band of failing segments, as behind an obstacle
        mid = 0.5 * (a[:, None] + b[None])
        truth &= np.abs(mid[..., 0] - rng.uniform(0, 10)) > rng.uniform(0, 3)
    truth[np.arange(n), np.arange(n)] = True  # the identity's segments passed
    return a, b, dist, truth


def best_cost(dist, truth):
    """Least total distance over the assignments the table allows: every permutation for
    small teams, else the whole table's optimum."""
    n = dist.shape[0]
    rows = np.arange(n)
    if n <= 6:
        return min(dist[rows, list(p)].sum() for p in itertools.permutations(range(n)) if truth[rows, list(p)].all())
    _, full = linear_sum_assignment(np.where(truth, dist, 1e9))
    return dist[rows, full].sum()


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 100_000), n=st.sampled_from([1, 2, 3, 4, 5, 6, 7, 12, 30, 60]))
def test_least_distance_is_the_optimum(seed, n):
    a, b, dist, truth = random_table(np.random.default_rng(seed), n)
    perm = S._least_distance(dist, Table(a, b, truth))
    assert perm is not None and truth[np.arange(n), perm].all()
    assert dist[np.arange(n), perm].sum() <= best_cost(dist, truth) + 1e-9


def plain_repair(a, b, dist, own, budget, checker, *, max_repairs):
    """The repair loop judging every pair of every proposal, all rounds."""
    n = a.shape[0]
    perm = S._least_distance(dist, own)
    if perm is None:
        return None
    I, J = pair_indices(n)
    near = cKDTree(a).query(a, k=min(4, n))[1][:, 1:]
    rows = np.arange(n)
    for _ in range(max_repairs + 1):
        if dist[rows, perm].sum() <= budget and checker.is_valid_motion(a, b[perm]):
            return perm
        bad = np.flatnonzero(~checker.pair_motions_valid(a[I], b[perm][I], a[J], b[perm][J]))
        if bad.size == 0:
            return None
        swaps = {(int(I[p]), int(J[p])) for p in bad}
        for m in set(I[bad].tolist()) | set(J[bad].tolist()):
            swaps.update((min(m, int(o)), max(m, int(o))) for o in near[m] if o != m)
        swaps = [(x, y) for x, y in sorted(swaps) if own(x, perm[y]) and own(y, perm[x])]
        if not swaps:
            return None
        proposals = []
        for x, y in swaps:
            p = perm.copy()
            p[x], p[y] = perm[y], perm[x]
            fails = np.count_nonzero(~checker.pair_motions_valid(a[I], b[p][I], a[J], b[p][J]))
            proposals.append((fails, dist[rows, p].sum(), p))
        fails, _, p = min(proposals, key=lambda f: (f[0], f[1]))  # stable: the first of equals
        if fails >= bad.size:
            return None
        perm = p
    return None


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 100_000), side=st.integers(2, 5), shuffle=st.floats(0.0, 1.0),
       max_repairs=st.integers(0, 8))
def test_repair_is_the_plain_loop(seed, side, shuffle, max_repairs):
    """A grid team flying to a turned, shifted grid, some targets exchanged at random."""
    rng = np.random.default_rng(seed)
    a = np.array([[1.0 + x, 1.0 + y] for x in range(side) for y in range(side)])
    n = a.shape[0]
    t = rng.uniform(0, np.pi)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    b = (a - a.mean(axis=0)) @ R.T + a.mean(axis=0) + rng.uniform(0, 3, 2)
    swap = rng.random(n) < shuffle
    b[swap] = b[swap][rng.permutation(int(swap.sum()))]
    checker = FeasibilityChecker(make_scenario(team={"start": a.tolist()}, world={"obstacles": []},
                                               constraints={"min_separation": 0.5, "max_range": 2 * side + 4}))
    dist = np.linalg.norm(a[:, None] - b[None], axis=-1)
    budget = dist[np.arange(n), np.arange(n)].sum() * rng.uniform(1.0, 1.3)
    got = S._repaired_assignment(a, b, dist, S._OwnMotions(a, b, checker), budget, checker, max_repairs=max_repairs)
    want = plain_repair(a, b, dist, S._OwnMotions(a, b, checker), budget, checker, max_repairs=max_repairs)
    assert (got is None) == (want is None)
    if got is not None:
        np.testing.assert_array_equal(got, want)
        assert checker.is_valid_motion(a, b[got])
