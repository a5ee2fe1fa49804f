"""CoverageModel equals metrics.coverage_value exactly, for values and single-MAV gains."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from planning_cases import bundled, variant
from swarmpath import metrics
from swarmpath.planning import CoverageModel

SQUARE = bundled("corridor")  # one 5 x 5 goal at (24..29, 14..19)
SLANTED = variant(  # a triangle and a square: no rectangle decomposition, Shapely path
    "corridor",
    world={"goal_areas": [[[24, 14], [29, 14], [26, 19]], [[2, 15], [6, 15], [6, 19], [2, 19]]]},
)
OVERLAPPING = variant(  # two goal squares overlapping, an L-shaped union
    "corridor",
    world={"goal_areas": [[[24, 14], [29, 14], [29, 19], [24, 19]], [[20, 16], [26, 16], [26, 18], [20, 18]]]},
    camera={"footprint": [1.5, 0.75]},
)
CASES = [SQUARE, SLANTED, OVERLAPPING]


def test_goal_decomposition():
    assert CoverageModel(SQUARE).rects.tolist() == [[24.0, 14.0, 29.0, 19.0]]
    assert CoverageModel(SLANTED).rects is None
    rects = CoverageModel(OVERLAPPING).rects
    assert rects is not None
    area = ((rects[:, 2] - rects[:, 0]) * (rects[:, 3] - rects[:, 1])).sum()
    assert area == pytest.approx(metrics.goal_region(OVERLAPPING).area)


@pytest.mark.parametrize("scn", CASES, ids=["square", "slanted", "overlapping"])
def test_values_and_gains_match_metrics(scn):
    rng = np.random.default_rng(3)
    model = CoverageModel(scn)
    centre = np.asarray(metrics.goal_region(scn).centroid.coords[0])
    Q = centre + rng.normal(scale=2.5, size=(40, 5, 2))
    Q[:5] = np.round(Q[:5] * 2) / 2  # edges exactly on other edges and on the goal's
    fast = model.values(Q)
    for q, v in zip(Q, fast):
        assert v == pytest.approx(metrics.coverage_value(scn, q), abs=1e-9)
        assert model.value(q) == pytest.approx(v, abs=1e-12)
    i = 2
    rest = np.delete(Q, i, axis=1)
    gains = model.gains(Q[:, i], rest)
    for q, r, g in zip(Q, rest, gains):
        assert g == pytest.approx(metrics.coverage_value(scn, q) - metrics.coverage_value(scn, r), abs=1e-9)


def test_gain_mask_excludes_footprints():
    model = CoverageModel(SQUARE)
    P = np.array([[26.0, 16.0]])
    others = np.array([[[26.0, 16.0], [26.5, 16.0]]])
    assert model.gains(P, others, np.array([[False, False]]))[0] == pytest.approx(1.0)
    only_first = model.gains(P, others, np.array([[True, False]]))[0]
    assert only_first == pytest.approx(np.log2(3) - 1.0)  # the same square again


def test_touches_means_positive_area():
    model = CoverageModel(SQUARE)
    Q = np.array([[[23.5, 10.0], [0.0, 0.0]], [[23.4, 14.0], [0.0, 0.0]], [[23.6, 14.0], [0.0, 0.0]]])
    assert model.touches(Q).tolist() == [False, False, True]  # the edge alone is no overlap
    assert model.goal_distance(np.array([[26.0, 16.0], [20.0, 16.0]])).tolist() == [0.0, 4.0]
    assert model.ideal == SQUARE.n * 1.0


@given(arrays(np.float64, (4, 2), elements=st.floats(22, 31, allow_nan=False)))
def test_value_property(q):
    model = CoverageModel(OVERLAPPING)
    assert model.value(q) == pytest.approx(metrics.coverage_value(OVERLAPPING, q), abs=1e-9)
    assert model.gains(q[:1], q[None, 1:])[0] == pytest.approx(
        metrics.coverage_value(OVERLAPPING, q) - metrics.coverage_value(OVERLAPPING, q[1:]), abs=1e-9
    )
