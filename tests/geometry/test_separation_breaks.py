"""``separation_breaks`` (box prefilter, then rule 3 on the pairs left) finds exactly the
pairs that judging every pair with ``pair_motions_valid`` finds."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_scenario
from swarmpath.geometry import feasibility as F
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.tolerances import SLACK


def brute_force(checker, A0, A1, B0, B1):
    ok = checker.pair_motions_valid(A0[:, None], A1[:, None], B0[None], B1[None])
    return set(zip(*map(np.ndarray.tolist, np.nonzero(~ok))))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), sep=st.sampled_from([SLACK, 0.3, 0.5, 2.0]),
       k=st.integers(0, 30), m=st.integers(0, 30), spread=st.sampled_from([0.5, 3.0, 20.0]),
       chunk=st.sampled_from([1, 7, F.CHUNK_PAIRS]))
def test_the_pairs_of_judging_every_pair(seed, sep, k, m, spread, chunk):
    rng = np.random.default_rng(seed)
    checker = FeasibilityChecker(make_scenario(team={"start": [[1, 1], [4, 1]]},
                                               constraints={"min_separation": sep, "max_range": 100.0}))
    A0, B0 = rng.uniform(0, spread, (k, 2)), rng.uniform(0, spread, (m, 2))
    # some at rest, some moving far, some ending close to a B segment
    A1 = A0 + rng.normal(0, spread / 4, (k, 2)) * rng.integers(0, 2, (k, 1))
    B1 = B0 + rng.normal(0, spread / 4, (m, 2))
    if k and m:
        A1[::3] = B1[rng.integers(0, m, A1[::3].shape[0])] + rng.normal(0, sep + 1e-3, (A1[::3].shape[0], 2))
    saved, F.CHUNK_PAIRS = F.CHUNK_PAIRS, chunk
    try:
        kk, mm = checker.separation_breaks(A0, A1, B0, B1)
    finally:
        F.CHUNK_PAIRS = saved
    assert set(zip(kk.tolist(), mm.tolist())) == brute_force(checker, A0, A1, B0, B1)
    assert len(set(zip(kk.tolist(), mm.tolist()))) == kk.size  # each pair once


@pytest.mark.parametrize("gap", [0.5 - SLACK - 1e-9, 0.5 - SLACK, 0.5 - SLACK + 1e-9, 0.5, 0.5 + 1e-9])
def test_boxes_just_apart_along_an_axis(gap):
    """Two MAVs flying in parallel ``gap`` apart: broken exactly when rule 3 says so."""
    checker = FeasibilityChecker(make_scenario(constraints={"min_separation": 0.5, "max_range": 100.0}))
    A0, A1 = np.array([[1.0, 1.0]]), np.array([[5.0, 1.0]])
    B0, B1 = A0 + [0.0, gap], A1 + [0.0, gap]
    kk, _ = checker.separation_breaks(A0, A1, B0, B1)
    assert kk.size == len(brute_force(checker, A0, A1, B0, B1)) == (0 if gap >= 0.5 - SLACK else 1)
