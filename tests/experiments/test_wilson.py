"""The Wilson interval (scipy's binomtest) against its closed form."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from swarmpath.stats import wilson


def closed_form(k, n, z=1.959963984540054):
    """Wilson (1927): centre and half-width of the score interval, no continuity correction."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


@given(st.integers(1, 5000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_matches_the_closed_form(case):
    k, n = case
    lo, hi = wilson(k, n)
    assert (lo, hi) == pytest.approx(closed_form(k, n), abs=1e-12)
    assert 0 <= lo <= k / n <= hi <= 1


def test_no_runs_and_other_levels():
    assert wilson(0, 0) == (0.0, 1.0)
    narrow, wide = wilson(40, 50, confidence=0.8), wilson(40, 50, confidence=0.99)
    assert wide[0] < narrow[0] < 0.8 < narrow[1] < wide[1]
