"""Corner windows of the blend profile: shapes, per-MAV choice, the bang-bang option."""

import numpy as np
import pytest

from conftest import ROOT, make_scenario, seg
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.timing import blend as B
from swarmpath.timing.parametrise import parametrise
from test_timing import limits_hold, random_path

V, A = 2.0, 1.0
W3 = seg([[0, 0], [0, 1]], [[4, 0], [4, 1]], [[6, 3], [6, 4]])  # one corner, two MAVs


def window(through, style, u=1.5):
    c = B._Corners(W3, V, A)
    through = np.array(through, dtype=bool)
    style = np.full(3, style)
    h = float(c.window(through, style, np.full(3, u))[1])
    ts = np.linspace(0, 2 * h, 2001)
    states = np.stack([B._window_state(c, 1, through, style, u, h, t) for t in ts])  # (m, 4, n, 2)
    return c, h, ts, states


@pytest.mark.parametrize("style", [B.BANG, B.CUBIC])
@pytest.mark.parametrize("mask", [[False, False], [True, True], [True, False]])
def test_window_shapes_join_the_lines_and_respect_the_limits(style, mask):
    through = np.zeros((3, 2), dtype=bool)
    through[1] = mask
    u = 1.5
    c, h, ts, s = window(through, style, u)
    v_in, v_out = u * c.e_in[1], u * c.e_out[1]
    assert np.allclose(s[0, 0], W3[1] - v_in * h) and np.allclose(s[0, 1], v_in)
    assert np.allclose(s[-1, 0], W3[1] + v_out * h, atol=1e-6) and np.allclose(s[-1, 1], v_out, atol=1e-6)
    mid = B._window_state(c, 1, through, np.full(3, style), u, h, h)
    for i, thr in enumerate(mask):  # through MAVs are at their waypoint mid-window
        assert np.allclose(mid[0, i], W3[1, i]) == thr
    acc = np.linalg.norm(s[:, 2], axis=-1).max()
    assert acc <= A * (1 + 1e-9)
    speed = np.linalg.norm(s[:, 1], axis=-1).max()
    factor = c.speed_factor(through, np.full(3, style))[1]
    assert speed <= u * factor * (1 + 1e-9) and speed >= u * factor * (1 - 1e-3)
    # positions are the integral of the velocities (the closed forms agree)
    dt = ts[1] - ts[0]
    assert np.allclose(np.diff(s[:, 0], axis=0), 0.5 * (s[1:, 1] + s[:-1, 1]) * dt, atol=1e-5)


def test_bang_needs_less_window_than_cubic():
    through = np.zeros((3, 2), dtype=bool)
    through[1] = True
    c = B._Corners(W3, V, A)
    hb = c.need(through, np.full(3, B.BANG))[1]
    hc = c.need(through, np.full(3, B.CUBIC))[1]
    assert hb / hc == pytest.approx((np.sqrt(2) + 1) / 4)
    half = through.copy()
    half[1, 1] = False  # a cut MAV needs a quarter of a cubic's window
    assert c.need(half, np.full(3, B.CUBIC))[1] <= hc


@pytest.fixture(params=[(B.CUBIC,), (B.BANG, B.CUBIC)], ids=["cubic", "bang+cubic"])
def shapes(request, monkeypatch):
    monkeypatch.setattr(B, "THROUGH_SHAPES", request.param)
    return request.param


def test_blend_certified_within_limits_and_continuous(shapes):
    scn = load_scenario(ROOT / "swarmpath" / "scenarios" / "corridor.yaml")
    checker = FeasibilityChecker(scn)
    W = load_plan(ROOT / "swarmpath" / "examples" / "corridor-plan.json", scn).waypoints
    stop = parametrise(W, checker, profile="stop")
    blend = parametrise(W, checker, profile="blend")
    assert blend.duration < 0.8 * stop.duration
    limits_hold(blend, scn.motion.max_speed, scn.motion.max_acceleration)
    assert checker.is_valid_samples(blend.path.sample(0.002)[1])
    inner = blend.path.breaks[1:-1]
    for order in (0, 1):  # positions and velocities continuous at every break
        left = blend.path.evaluate(inner - 1e-9, order)
        right = blend.path.evaluate(inner + 1e-9, order)
        assert np.abs(left - right).max() < 1e-6


def test_per_mav_through_and_never_slower_than_stop(shapes):
    scn = make_scenario(team={"start": [[1, 6.05], [1, 7]]})
    checker = FeasibilityChecker(scn)
    W = seg([[1, 6.05], [1, 7]], [[6.05, 6.05], [7, 7]], [[6.05, 1.0], [7, 1.0]])
    blend = parametrise(W, checker, profile="blend")
    stop = parametrise(W, checker, profile="stop")
    assert checker.is_valid_samples(blend.path.sample(0.001)[1])
    assert blend.duration <= stop.duration
    if B.BANG in shapes:  # flies through the corner, faster than stopping there
        assert blend.n_through == 1 and blend.duration < stop.duration


def test_random_paths_certified_with_every_shape(shapes):
    scn = make_scenario(world={"bounds": [0, 0, 40, 40], "obstacles": [[[18, 18], [22, 18], [22, 22], [18, 22]]],
                               "goal_areas": [[[30, 30], [35, 30], [35, 35]]]},
                        team={"start": [[16, 16], [17, 16], [16.5, 16.8]]})
    checker = FeasibilityChecker(scn)
    feasible = [W for W in (random_path(np.random.default_rng(s)) for s in range(40)) if checker.is_valid_path(W)]
    assert len(feasible) >= 5
    for W in feasible:
        blend = parametrise(W, checker, profile="blend")
        stop = parametrise(W, checker, profile="stop")
        assert blend.duration <= stop.duration + 1e-9
        limits_hold(blend, scn.motion.max_speed, scn.motion.max_acceleration)
        assert checker.is_valid_samples(blend.path.sample(0.01)[1])
        assert np.abs(blend.path.evaluate(blend.times[[0, -1]]) - W[[0, -1]]).max() < 1e-9
