"""The degree-7 re-fit: continuity to snap, end states, exactness, and the bounds it states."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import BSpline, PPoly

from conftest import ROOT
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing import refit as R
from swarmpath.timing.parametrise import parametrise
from swarmpath.timing.trajectory import TimedPath


@pytest.fixture(scope="module")
def snap_path():
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    W = load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn).waypoints
    return parametrise(W, FeasibilityChecker(scn), profile="snap").path


def dense(path: TimedPath, m: int = 20001) -> np.ndarray:
    return np.linspace(0.0, path.duration, m)


def one_sided(path: TimedPath, t: float, order: int, side: int) -> np.ndarray:
    """The order-th derivative at t from one side, by the piece that holds t +- 1e-9."""
    return path.poly.derivative(order)(t + side * 1e-9) if order else path.poly(t + side * 1e-9)


def test_refit_is_degree_7_continuous_to_snap_and_keeps_the_end_states(snap_path):
    f = R.refit(snap_path, 31)
    assert f.poly.c.shape == (8, 31, 3, 2)
    assert f.duration == pytest.approx(snap_path.duration, abs=1e-12)
    for order in range(5):
        d = f.poly.derivative(order) if order else f.poly
        scale = np.abs(d(dense(f))).max()
        for t in f.breaks[1:-1]:
            left, right = one_sided(f, t, order, -1), one_sided(f, t, order, +1)
            assert np.abs(left - right).max() <= 1e-6 * scale + 1e-9, (order, t)
        for t in (0.0, f.duration):
            want = snap_path.poly.derivative(order)(t) if order else snap_path.poly(t)
            got = d(t)
            assert np.abs(got - want).max() <= 1e-7 * scale + 1e-9, (order, t)


def test_a_stretch_is_fitted_in_its_own_time_and_matches_its_ends(snap_path):
    x = snap_path.breaks
    t0, t1 = x[10], x[60]
    f = R.refit(snap_path, 12, t0=t0, t1=t1)
    assert f.duration == pytest.approx(t1 - t0, abs=1e-12)
    t = np.linspace(0, t1 - t0, 5001)
    assert np.abs(f.evaluate(t) - snap_path.evaluate(t0 + t)).max() < 0.05
    for order in range(5):
        for tau, side in ((0.0, +1), (t1 - t0, -1)):
            want = one_sided(snap_path, t0 + tau, order, side)
            got = f.poly.derivative(order)(tau) if order else f.poly(tau)
            assert np.abs(got - want).max() < 1e-5, (order, tau)


def random_spline(rng, pieces: int, n: int, duration: float | None = None) -> TimedPath:
    """A degree-7 spline continuous to snap on uniform breaks (2 s apart by default), as a TimedPath."""
    x = np.linspace(0.0, duration or 2.0 * pieces, pieces + 1)
    t = R._knots(x)
    c = rng.normal(size=(t.size - 8, n, 2))
    s = BSpline(t, c, 7)
    from math import factorial

    coef = np.stack([s(x[:-1], nu=m) / factorial(m) for m in range(8)])[::-1]
    return TimedPath(PPoly(coef, x))


@given(st.integers(0, 2**31 - 1), st.integers(2, 9))
def test_a_spline_of_the_refits_own_kind_is_reproduced(seed, pieces):
    path = random_spline(np.random.default_rng(seed), pieces, 2)
    f = R.refit(path, pieces)
    t = dense(path, 4001)
    assert np.abs(f.evaluate(t) - path.evaluate(t)).max() < 1e-8


def test_fewer_pieces_approximate_worse_more_pieces_better(snap_path):
    errors = [R.distance(R.refit(snap_path, k), snap_path).max() for k in (8, 16, 31)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3


@given(st.integers(0, 2**31 - 1), st.integers(1, 6))
def test_distance_bounds_the_sampled_distance_and_is_tight(seed, pieces):
    rng = np.random.default_rng(seed)
    a = random_spline(rng, pieces, 3)
    b = random_spline(rng, pieces + 2, 3, duration=a.duration + 1.0)  # other breaks, and longer
    bound = R.distance(a, b, offset=0.5)
    t = dense(a, 50001)
    seen = np.linalg.norm(a.evaluate(t) - b.evaluate(t + 0.5), axis=-1).max(axis=0)
    assert np.all(bound >= seen)
    assert np.all(bound <= 1.05 * seen + 1e-9)


def test_distance_with_an_offset_compares_a_stretch_with_the_plan(snap_path):
    x = snap_path.breaks
    part = R.stretch(snap_path, x[5], x[40])
    assert R.distance(part, snap_path, offset=x[5]).max() < 1e-12
    assert R.count(snap_path, x[5], x[40]) == 35 == part.poly.c.shape[1]


def test_peak_bounds_speed_and_acceleration(snap_path):
    t = dense(snap_path)
    for order, limit in ((1, 2.0), (2, 1.0)):
        seen = np.linalg.norm(snap_path.evaluate(t, order), axis=-1).max(axis=0)
        bound = R.peak(snap_path, order)
        assert np.all(bound >= seen) and np.all(bound <= 1.02 * seen + 1e-9)
        assert bound.max() <= limit + 1e-6  # the snap profile keeps the limits (Jensen)


def test_rest_breaks_are_where_every_mav_is_still(snap_path):
    rests = R.rest_breaks(snap_path)
    assert rests[0] == 0.0 and rests[-1] == snap_path.duration
    v = np.linalg.norm(snap_path.evaluate(rests, 1), axis=-1).max(axis=-1)
    assert np.all(v < 1e-9)
    moving = np.setdiff1d(snap_path.breaks, rests)
    assert np.all(np.linalg.norm(snap_path.evaluate(moving, 1), axis=-1).max(axis=-1) > 1e-9)


def test_float32_rounding_moves_a_plan_by_micrometres(snap_path):
    f = R.to_float32(snap_path)
    assert np.all(f.pieces()[1] == f.pieces()[1].astype(np.float32))
    assert 0 < R.distance(f, snap_path).max() < 1e-5


def test_halve_keeps_the_trajectory_on_twice_the_breaks(snap_path):
    part = R.stretch(snap_path, snap_path.breaks[3], snap_path.breaks[4])
    halves = R.halve(part)
    assert halves.poly.c.shape[1] == 2 and halves.duration == part.duration
    assert R.distance(halves, part).max() < 1e-12
    assert R.distance(R.halve(snap_path), snap_path).max() < 1e-9
    # velocities jump at the constant profile's breaks: each half takes its own piece's
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    W = load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn).waypoints
    constant = parametrise(W, FeasibilityChecker(scn), profile="constant").path
    assert R.distance(R.halve(constant), constant).max() < 1e-9
