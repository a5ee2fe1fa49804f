"""The snap profile: blend mollified, continuous snap, limits and certificates kept."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_scenario, seg
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.timing import snap as S
from swarmpath.timing.parametrise import parametrise
from test_timing import limits_hold, random_path


def jumps(path, order):
    """Largest jump of the order-th derivative across the interior breakpoints, from the
    pieces' own coefficients (each piece's end against the next one's start)."""
    T, C = path.pieces()
    m = np.arange(C.shape[1])
    falling = np.prod(m[:, None] - np.arange(order)[None, :], axis=1) if order else np.ones(m.size)
    power = np.maximum(m - order, 0)
    end = np.einsum("jm,jm...->j...", falling * T[:, None] ** power, C)
    start = falling[order] * C[:, order] if order < C.shape[1] else 0 * C[:, 0]
    return float(np.abs(end[:-1] - start[1:]).max())


def box_average_brute(f, t, width, boxes, lo, hi):
    """``f * K`` at times t by discrete convolution on a fine grid over [lo, hi] (brute force):
    K, ``boxes`` boxes of width w."""
    k = 2000
    dt = width / k
    grid = np.arange(lo, hi + dt / 2, dt)
    g = f(grid)
    for _ in range(boxes):
        g = np.convolve(g, np.ones(k + 1) / (k + 1), mode="same")
    return np.interp(t, grid, g)


@settings(max_examples=20)
@given(st.integers(0, 2**32 - 1), st.floats(0.05, 0.5))
def test_mollify_is_the_convolution(seed, width):
    rng = np.random.default_rng(seed)
    T = rng.uniform(0.1, 1.5, 4)
    C = rng.normal(0, 1, (4, 4))
    C[0, 1:] = 0.0  # at rest at the start, so the held extension is smooth enough
    x = np.concatenate([[0.0], np.cumsum(T)])

    def f(t):
        j = np.clip(np.searchsorted(x, t, side="right") - 1, 0, 3)
        tau = np.clip(t, 0, x[-1]) - x[j]
        out = np.einsum("...m,...m->...", np.clip(tau, 0, None)[..., None] ** np.arange(4), C[j])
        end = np.polyval(C[3, ::-1], T[3])
        return np.where(t >= x[-1], end, out)

    D, M = S.mollify(T, C, width)
    assert D.sum() == pytest.approx(T.sum() + 3 * width)
    xs = np.concatenate([[0.0], np.cumsum(D)]) - 1.5 * width
    t = np.linspace(xs[0], xs[-1], 97)[1:-1]
    j = np.clip(np.searchsorted(xs, t, side="right") - 1, 0, len(D) - 1)
    ours = np.einsum("km,km->k", (t - xs[j])[:, None] ** np.arange(M.shape[1]), M[j])
    assert np.allclose(ours, box_average_brute(f, t, width, 3, xs[0] - 3 * width, xs[-1] + 3 * width), atol=2e-3)


def test_snap_is_continuous_to_snap_keeps_the_limits_and_is_certified():
    scn = make_scenario(world={"bounds": [0, 0, 40, 40], "obstacles": [], "goal_areas": [[[30, 30], [35, 30], [35, 35]]]},
                        team={"start": [[16, 16], [17, 16], [16.5, 16.8]]})
    checker = FeasibilityChecker(scn)
    W = random_path(np.random.default_rng(3))
    assert checker.is_valid_path(W)
    result = parametrise(W, checker, profile="snap", max_speed=2.0, max_acceleration=1.0)
    path = result.path
    for order in range(5):  # position, velocity, acceleration, jerk, snap
        assert jumps(path, order) < 1e-5, order
    limits_hold(result, 2.0, 1.0)
    t = np.linspace(0, path.duration, 5001)
    assert np.linalg.norm(path.evaluate(t, 3), axis=-1).max() <= 1.5 * 1.0 / S.WIDTH_S * (1 + 1e-6)
    assert np.linalg.norm(path.evaluate(t, 4), axis=-1).max() <= 4 * 1.0 / S.WIDTH_S**2 * (1 + 1e-6)
    assert checker.is_valid_pieces(*path.pieces()).all()
    assert np.allclose(path.evaluate(0.0), W[0]) and np.allclose(path.evaluate(path.duration), W[-1])
    blend = parametrise(W, checker, profile="blend", max_speed=2.0, max_acceleration=1.0)
    # without stops: blend's duration plus the kernel's support once
    assert result.duration == pytest.approx(blend.duration + S.BOXES * S.WIDTH_S * (1 + blend.n_stops))
    assert np.all(np.diff(result.times) > 0)


def test_a_corner_wrapped_at_zero_clearance_becomes_a_stop():
    # MAV 0 wraps the obstacle's corner (6, 6) at 5 cm: any average of its turn cuts into it
    scn = make_scenario(team={"start": [[1, 6.0], [1, 7]]})
    checker = FeasibilityChecker(scn)
    W = seg([[1, 6.0], [1, 7]], [[6.0, 6.0], [7, 7]], [[6.0, 1.0], [7, 1.0]])
    assert checker.is_valid_path(W)
    out = S.snap(W, checker, v=2.0, a=1.0)
    assert out.n_forced == 1 and out.certified
    assert checker.is_valid_pieces(*out.path.pieces()).all()
    # the stop is at the waypoint, at rest
    k = out.times[1]
    assert np.allclose(out.path.evaluate(k), W[1]) and np.allclose(out.path.evaluate(k, 1), 0, atol=1e-9)


def test_a_corner_wrapped_closely_narrows_its_kernel_instead_of_stopping():
    # MAV 0 wraps the obstacle's corner (6, 6) 3 mm off: the 0.3 s kernel pulls its turn about
    # 1 cm inwards (refused), a narrower one 4x less (accepted): no stop, a shorter mission
    c = 0.003
    scn = make_scenario(team={"start": [[1, 6 + c], [1, 7]]})
    checker = FeasibilityChecker(scn)
    W = seg([[1, 6 + c], [1, 7]], [[6 + c, 6 + c], [7, 7]], [[6 + c, 1.0], [7, 1.0]])
    assert checker.is_valid_path(W)
    out = S.snap(W, checker, v=2.0, a=1.0)
    assert out.n_forced == 0 and out.certified
    assert checker.is_valid_pieces(*out.path.pieces()).all()
    for order in range(5):
        assert jumps(out.path, order) < 1e-5, order
    t = np.linspace(0, out.path.duration, 5001)
    narrowest = S.WIDTH_S * 0.5**S.MAX_NARROW
    assert np.linalg.norm(out.path.evaluate(t, 3), axis=-1).max() <= 1.5 * 1.0 / narrowest * (1 + 1e-6)
    stopped = S.snap(W, checker, v=2.0, a=1.0, width=S.WIDTH_S, max_narrow=0)
    assert stopped.n_forced == 1 and out.path.duration < stopped.path.duration - 1.0


def test_parts_judged_once_give_the_snap_of_judging_every_piece_each_round(monkeypatch):
    # oracle: every round judges all the pieces again (the per-part memo left out)
    def everything(checker, parts, keys, judged):
        pieces = [p for part in parts for p in part]
        return checker.piece_violations([p.duration for p in pieces], [p.coef for p in pieces])

    calls = []
    scn = make_scenario(team={"start": [[1, 6.0], [1, 7]]})
    checker = FeasibilityChecker(scn)
    for c in (0.0, 0.003, 0.02):  # a stop, a narrowed kernel, neither
        W = seg([[1, 6 + c], [1, 7]], [[6 + c, 6 + c], [7, 7]], [[6 + c, 1.0], [7, 1.0]], [[9, 1.0], [9.5, 1.5]])
        counting = checker.piece_violations
        monkeypatch.setattr(checker, "piece_violations", lambda T, C: calls.append(len(T)) or counting(T, C))
        memo = S.snap(W, checker, v=2.0, a=1.0)
        monkeypatch.setattr(S, "_judged", everything)
        whole = S.snap(W, checker, v=2.0, a=1.0)
        monkeypatch.undo()
        (Tm, Cm), (Tw, Cw) = memo.path.pieces(), whole.path.pieces()
        assert np.array_equal(Tm, Tw) and np.array_equal(Cm, Cw) and np.array_equal(memo.times, whole.times)
        assert (memo.n_forced, memo.certified) == (whole.n_forced, whole.certified)
    assert calls  # the memo judged pieces
