"""Certified curves: the checker's Bernstein-hull certificates of pieces against dense sampling with its exact configuration test."""

from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import make_scenario
from swarmpath.geometry import curves, feasibility
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.geometry.primitives import pair_indices
from swarmpath.geometry.tolerances import SLACK

START3 = [[1, 1], [2, 1], [1.5, 1.8]]


def power(B, T):
    """Ascending power coefficients in tau (J, d + 1, n, 2) of Bernstein control points on [0, T]."""
    B = np.asarray(B, dtype=float)
    d = B.shape[1] - 1
    A = np.zeros_like(B)
    for m in range(d + 1):
        for k in range(m + 1):
            A[:, m] += comb(d, m) * comb(m, k) * (-1) ** (m - k) * B[:, k]
    return A / (np.asarray(T, dtype=float)[:, None] ** np.arange(d + 1))[:, :, None, None]


def evaluate(C, T, s):
    """Positions (J, m, n, 2) of pieces C (J, d + 1, n, 2) at s = tau / T (m,)."""
    tau = np.asarray(T)[:, None] * np.asarray(s)[None, :]  # (J, m)
    powers = tau[..., None] ** np.arange(C.shape[1])  # (J, m, d + 1)
    return np.einsum("jmk,jknc->jmnc", powers, C)


def one(*mavs):
    """Bernstein control points (1, d + 1, n, 2) from one control polygon per MAV."""
    return np.stack([np.asarray(m, dtype=float) for m in mavs], axis=1)[None]


def judge(checker, B, T=(2.0,)):
    C = power(B, T)
    return C, checker.piece_violations(np.asarray(T), C)


def brute_ok(checker, C, T, m=4001):
    """Dense sampling with the exact checker: (J,) bool, every one of m instants valid."""
    P = evaluate(C, T, np.linspace(0.0, 1.0, m))
    J = P.shape[0]
    return checker.is_valid_configs(P.reshape((-1,) + P.shape[2:])).reshape(J, m).all(axis=1)


# ------------------------------------------------------------------ hand-built cases

@pytest.fixture(scope="module")
def box():
    return FeasibilityChecker(make_scenario())  # obstacle [4, 6]^2, MAVs 0.5 .. 4 m apart


def test_bulge_into_an_obstacle_between_clear_ends_is_found(box):
    # Ends (3, 3.5) and (7, 3.5) are clear, the end control legs too near them, but the
    # middle reaches (5, 4.375): inside the obstacle [4, 6]^2.
    B = one([[3, 3.5], [4, 3.5], [5, 5], [6, 3.5], [7, 3.5]], [[x, 1.5] for x in range(3, 8)])
    C, found = judge(box, B)
    assert box.is_valid_configs(evaluate(C, [2.0], [0.0, 1.0])[0]).all()
    rules = {(v.rule, v.mavs) for v in found}
    assert ("obstacles", (0,)) in rules
    rec = next(v for v in found if v.rule == "obstacles")
    assert rec.kind == "piece" and rec.index == 0 and 0 < rec.s < 1
    assert 4 < rec.place[0] < 6 and 4 < rec.place[1] < 6
    assert box.config_violations(evaluate(C, [2.0], [rec.s])[0, 0])  # a real instant
    assert not box.is_valid_pieces([2.0], C)[0]


def arch(apex, y0=3.0, y2=3.5):
    """MAV 0 flies a parabola from (3, y0) to (7, y2) peaking at y = apex (off the
    dyadic instants, so no halving lands on it); MAV 1 flies 1.5 m below its start."""
    m, e = apex - y0, y2 - y0  # y - y0 = 2 x u + (e - 2 x) u^2 peaks at x^2 / (2 x - e)
    x = m + np.sqrt(m * m - m * e)
    return one([[3, y0], [5, y0 + x], [7, y2]], [[3, 1.5], [5, 1.5], [7, 1.5]])


@pytest.mark.parametrize("depth", [0.0, 0.5 * SLACK])
def test_curve_touching_an_obstacle_within_the_slack_is_certified(box, depth):
    B = arch(4 + depth)  # tangent to the obstacle's bottom edge y = 4
    C, found = judge(box, B)
    top = evaluate(C, [2.0], np.linspace(0, 1, 100001))[0, :, 0, 1].max()
    assert top == pytest.approx(4 + depth, abs=1e-9)
    assert found == []


def test_curve_entering_just_beyond_the_slack_is_refused(box):
    C, found = judge(box, arch(4 + 3 * SLACK))
    assert [v.rule for v in found] == ["obstacles"]


def test_separation_dip_in_the_middle(box):
    # Ends 2 m apart; both bow towards each other and meet at 0.4 m < 0.5 m mid-way.
    B = one([[1, 1], [2.8, 1], [1, 1]], [[3, 1], [1.6, 1], [3, 1]])
    C, found = judge(box, B)
    mid = evaluate(C, [2.0], [0.5])[0, 0]
    assert np.linalg.norm(mid[0] - mid[1]) < 0.5
    assert [(v.rule, v.mavs) for v in found] == [("separation", (0, 1))]
    assert abs(found[0].s - 0.5) < 0.25


def test_range_exceeded_briefly(box):
    # 3.6 m apart at both ends, 4.2 m mid-way: max_range 4 broken for a moment.
    B = one([[1, 1], [1, 0.4], [1, 1]], [[1, 4.6], [1, 5.2], [1, 4.6]])
    C, found = judge(box, B)
    assert [v.rule for v in found] == ["localization"]
    d = np.linalg.norm(np.diff(evaluate(C, [2.0], [found[0].s])[0, 0], axis=0))
    assert d > 4.0


def test_range_kept_throughout_is_certified(box):
    B = one([[1, 1], [1, 0.8], [1, 1]], [[1, 4.6], [1, 4.75], [1, 4.6]])
    assert judge(box, B)[1] == []


def test_line_of_sight_blocked_mid_piece():
    scn = make_scenario(world={"obstacles": [[[4.9, 3], [5.1, 3], [5.1, 6], [4.9, 6]]]},
                        constraints={"line_of_sight": True})
    checker = FeasibilityChecker(scn)
    # Both MAVs slide up past the wall's lower end: in sight at the ends, not mid-way.
    B = one([[4, 2.5], [4, 4.5], [4, 2.5]], [[6, 2.5], [6, 4.5], [6, 2.5]])
    C, found = judge(checker, B)
    assert [v.rule for v in found] == ["localization"]
    low = one([[4, 2.0], [4, 2.4], [4, 2.0]], [[6, 2.0], [6, 2.4], [6, 2.0]])
    assert judge(checker, low)[1] == []


def test_straight_pieces_use_the_exact_segment_test(box):
    # A stop-profile ramp: s = tau^2 / 4 over T = 2, on the segment (1, 5) -> (3.5, 5) ...
    q0 = np.array([[1.0, 5.0], [1.0, 7.0]])
    q1 = np.array([[3.9, 5.0], [3.9, 7.0]])
    C = np.zeros((1, 6, 2, 2))
    C[0, 0], C[0, 2] = q0, (q1 - q0) / 4
    B = curves.bernstein([2.0], C)
    straight, Q0, Q1 = curves.straight(B)
    assert straight[0] and np.allclose(Q0[0], q0) and np.allclose(Q1[0], q1)
    assert box.piece_violations([2.0], C) == []
    # ... and one that runs into the obstacle is refused, at the right instant.
    C[0, 2] = (np.array([[5.0, 5.0], [5.0, 7.0]]) - q0) / 4
    found = box.piece_violations([2.0], C)
    assert [(v.rule, v.mavs) for v in found] == [("obstacles", (0,))]
    assert box.config_violations(evaluate(C, [2.0], [found[0].s])[0, 0])


def test_hover_and_mixed_degrees(box):
    still = np.zeros((1, 2, 2))
    still[0] = [[1, 1], [2, 1]]
    B = one([[3, 3.0], [5, 3.5], [7, 3.0]], [[3, 1.5], [5, 1.5], [7, 1.5]])
    curved = power(B, [1.0])[0]
    assert box.is_valid_pieces([0.1, 1.0], [still, curved]).all()


def test_refused_at_the_limit_says_so(box, monkeypatch):
    B = arch(4 - 1e-4)  # clear by 0.1 mm: needs a few halvings
    assert judge(box, B)[1] == []
    monkeypatch.setattr(feasibility, "PIECE_MAX_DEPTH", 2)
    C, found = judge(box, B)
    assert [v.rule for v in found] == ["obstacles"] and "could not be certified" in found[0].detail
    assert found[0].mavs == (0,)


# ------------------------------------------------------------------ against brute force

def random_pieces(rng, J, d, spread):
    """J curved pieces of 3 MAVs around random centres, control points wandering by ``spread`` m."""
    centre = rng.uniform(1.5, 8.5, (J, 1, 1, 2))
    formation = rng.normal(0, 1.2, (J, 1, 3, 2))
    walk = np.cumsum(rng.normal(0, spread, (J, d + 1, 3, 2)), axis=1)
    B = centre + formation + walk - walk.mean(axis=1, keepdims=True)
    T = rng.uniform(0.2, 5.0, J)
    return T, power(B, T)


def scenario_for(los, mode, radius):
    return FeasibilityChecker(make_scenario(
        world={"obstacles": [[[4, 4], [6, 4], [6, 6], [4, 6]], [[7, 1], [9, 2], [8, 3]]]},
        team={"start": START3, "mav_radius": radius},
        constraints={"line_of_sight": los, "localization": mode, "max_range": 3.0}))


@settings(max_examples=25)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from(["connected", "nearest", "all"]),
       st.sampled_from([0.0, 0.2]), st.sampled_from([2, 3, 5]), st.sampled_from([0.05, 0.3, 1.0]))
def test_whatever_is_certified_holds_at_every_sampled_instant(seed, los, mode, radius, d, spread):
    checker = scenario_for(los, mode, radius)
    T, C = random_pieces(np.random.default_rng(seed), 12, d, spread)
    ok = checker.is_valid_pieces(T, C)
    found = checker.piece_violations(T, C)
    assert set(np.flatnonzero(~ok)) == {v.index for v in found}  # both variants agree
    if ok.any():
        assert brute_ok(checker, C[ok], T[ok], m=1001 if los else 4001).all()
    for v in found:  # every real violation names a real instant
        if "could not be certified" not in v.detail:
            q = evaluate(C[v.index][None], T[[v.index]], [v.s])[0, 0]
            assert v.rule in {w.rule for w in checker.config_violations(q)}


def test_the_random_pieces_exercise_both_verdicts():
    rng = np.random.default_rng(7)
    checker = scenario_for(False, "connected", 0.0)
    T, C = random_pieces(rng, 80, 3, 0.3)
    ok = checker.is_valid_pieces(T, C)
    brute = brute_ok(checker, C, T, m=1001)
    assert not (ok & ~brute).any()  # never accepts what sampling refutes
    assert 0.15 < ok.mean() < 0.85
    # conservative, not timid: most pieces feasible at every sample are certified
    assert ok[brute].mean() > 0.9


# ------------------------------------------------------------------ pairs within reach

def team_pieces(rng, side, J, d, spread, drift):
    """J curved pieces of a side x side grid team 1.1 m apart: a shared drift and wandering
    control points; in some pieces a pair comes within 0.3 m mid-way, or the last MAV leaves."""
    start = np.array([[1.0 + 1.1 * (k % side), 1.0 + 1.1 * (k // side)] for k in range(side * side)])
    walk = np.cumsum(rng.normal(0, spread, (J, d + 1) + start.shape), axis=1)
    B = start + rng.uniform(0, drift, (J, 1, 1, 2)) * np.linspace(0, 1, d + 1)[None, :, None, None] + walk - walk.mean(axis=1, keepdims=True)
    B[::3, d // 2, 1] = B[::3, d // 2, 0] + [0.3, 0.0]
    B[1::3, :, -1] += np.linspace(0, 3.0, d + 1)[:, None]
    T = rng.uniform(0.3, 3.0, J)
    return start.tolist(), T, power(B, T)


def every_pair(self, lo, hi, reach2):
    """The reference: every pair of every row is bounded (no prefilter)."""
    P = pair_indices(lo.shape[1])[0].size
    return np.divmod(np.arange(lo.shape[0] * P), P)


@settings(max_examples=30)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["connected", "nearest", "all"]), st.booleans(),
       st.integers(2, 4), st.sampled_from([2, 5]), st.sampled_from([0.02, 0.1, 0.4]), st.sampled_from([0.0, 3.0]),
       st.sampled_from([1.2, 1.6]), st.booleans())
def test_pieces_judged_on_the_pairs_within_reach_as_on_every_pair(seed, mode, los, side, d, spread, drift, reach, tree):
    start, T, C = team_pieces(np.random.default_rng(seed), side, 8, d, spread, drift)
    checker = FeasibilityChecker(make_scenario(
        world={"bounds": [0, 0, 12, 12], "obstacles": [[[7, 7], [9, 7], [9, 9], [7, 9]]]}, team={"start": start},
        constraints={"min_separation": 0.5, "max_range": 20.0 if mode == "all" else reach, "localization": mode,
                     "min_neighbors": 2, "line_of_sight": los}))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(feasibility, "NEAR_PAIRS_FROM", 1 if tree else 10**9)  # the k-d tree or the loop over pairs
        ok, found = checker.is_valid_pieces(T, C), checker.piece_violations(T, C)
        mp.setattr(FeasibilityChecker, "_piece_pairs", every_pair)
        assert np.array_equal(ok, checker.is_valid_pieces(T, C))
        assert found == checker.piece_violations(T, C)


def test_a_large_team_takes_the_k_d_tree_and_is_sound():
    """A 64-MAV team (the tree's size on): refusals name real instants; what is certified
    holds at every sampled instant."""
    start, T, C = team_pieces(np.random.default_rng(5), 8, 9, 4, 0.05, 3.0)
    checker = FeasibilityChecker(make_scenario(
        world={"bounds": [0, 0, 14, 14], "obstacles": [[[11, 11], [13, 11], [13, 13], [11, 13]]]}, team={"start": start},
        constraints={"min_separation": 0.5, "max_range": 1.6}))
    assert checker.n >= feasibility.NEAR_PAIRS_FROM
    ok = checker.is_valid_pieces(T, C)
    assert 0 < ok.sum() < ok.size
    assert brute_ok(checker, C[ok], T[ok], m=801).all()
    for v in checker.piece_violations(T, C):
        if "could not be certified" not in v.detail:
            q = evaluate(C[v.index][None], T[[v.index]], [v.s])[0, 0]
            assert v.rule in {w.rule for w in checker.config_violations(q)}
