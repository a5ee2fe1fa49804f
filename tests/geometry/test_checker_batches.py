"""The checker judges long batches in chunks (memory): the same answers and records as at once."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_scenario
from swarmpath.geometry import feasibility as F
from swarmpath.geometry.feasibility import FeasibilityChecker


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), chunk=st.integers(1, 40))
def test_chunked_batches_agree_with_one_batch(seed, chunk):
    rng = np.random.default_rng(seed)
    scn = make_scenario(team={"start": [[1, 1], [2, 1], [1, 2], [2, 2]]})
    checker = FeasibilityChecker(scn)
    # samples round the start: some keep the rules, some break separation, range or obstacles
    P = np.array(scn.team.start) + rng.normal(0, 1.5, size=(int(rng.integers(1, 30)), 4, 2)) * rng.random((1, 1, 1))
    Q = P + rng.normal(0, 1.0, size=P.shape)
    whole = (checker.is_valid_configs(P), checker.is_valid_motions(P, Q), checker.sample_violations(P),
             checker.violations(np.concatenate([P[:1], Q[:1], P[1:2]])))
    saved, F.CHUNK_PAIRS = F.CHUNK_PAIRS, chunk  # 4 MAVs: 6 pairs, so batches of 1 to 6 configurations
    try:
        parts = (checker.is_valid_configs(P), checker.is_valid_motions(P, Q), checker.sample_violations(P),
                 checker.violations(np.concatenate([P[:1], Q[:1], P[1:2]])))
    finally:
        F.CHUNK_PAIRS = saved
    assert np.array_equal(whole[0], parts[0]) and np.array_equal(whole[1], parts[1])
    assert whole[2] == parts[2] and whole[3] == parts[3]
