"""swarmpath.stats: the sequential confirmation rule against a brute-force reading of its
definition (scipy's Wilson interval at every n, every continuation tried), and its exact
error rates against an enumeration of every sequence of outcomes."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmpath.stats import Z95, Confirmation, boundary, operating, reaches, wilson


def low(s, n, z):
    """scipy's Wilson lower bound at the two-sided level of z."""
    from scipy.stats import norm

    return wilson(s, n, confidence=1 - 2 * norm.sf(z))[0]


def brute_decide(outcomes, target, max_flights, z, calibration):
    """The rule from its definition, nothing precomputed: at each n, confirm if the bound
    reaches the target; out of reach if no number of flights up to max_flights would let
    it, even were every later flight to succeed."""
    s = 0
    for n, ok in enumerate(outcomes, start=1):
        s += ok
        if low(s, n, z) >= target:
            return "confirmed", n
        if n >= calibration and not any(low(s + N - n, N, z) >= target for N in range(n, max_flights + 1)):
            return "grow", n
    return "fly", None


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))),
       st.floats(0.5, 0.995), st.floats(1.5, 3.0))
def test_reaches_is_the_wilson_bound(case, target, z):
    s, n = case
    bound = low(s, n, z)
    if abs(bound - target) > 1e-9:  # scipy's root finding and the closed form agree to about 1e-12
        assert bool(reaches(s, n, target, z)) == (bound >= target)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.6, 0.99), st.integers(5, 150), st.floats(Z95, 2.6))
def test_boundary_is_the_least_flights_per_failure_count(target, max_flights, z):
    got = boundary(target, max_flights, z).tolist()
    want = []
    for f in itertools.count():
        n = next((n for n in range(f + 1, max_flights + 1) if low(n - f, n, z) >= target - 1e-12), None)
        if n is None:
            break
        want.append(n)
    assert got == want


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.6, 0.97), st.integers(8, 60), st.integers(0, 30), st.floats(0.5, 1.0))
def test_decisions_equal_the_brute_force_rule(seed, target, max_flights, calibration, p):
    calibration = min(calibration, max_flights)
    rule = Confirmation.design(target, max_flights, alpha=0.05)
    outcomes = (np.random.default_rng(seed).random(max_flights) < p).tolist()
    verdict, n = rule.decide(outcomes, calibration)
    assert (verdict, n) == brute_decide(outcomes, target, max_flights, rule.z, calibration)
    # before the decision the rule asks for more, and never for flights it could decide without
    more, N = rule.decide(outcomes[:n - 1], calibration)
    assert more == "fly" and n <= N <= max_flights


@pytest.mark.parametrize("target, max_flights, calibration", [(0.6, 12, 0), (0.7, 14, 5), (0.8, 13, 13)])
@pytest.mark.parametrize("p", [0.55, 0.7, 0.9])
def test_error_rates_equal_an_enumeration_of_every_sequence(target, max_flights, calibration, p):
    rule = Confirmation.design(target, max_flights, alpha=0.1)
    confirm = grow = flights = 0.0
    for seq in itertools.product((True, False), repeat=max_flights):
        weight = p ** sum(seq) * (1 - p) ** (max_flights - sum(seq))
        verdict, n = rule.decide(seq, calibration)
        confirm += weight * (verdict == "confirmed")
        grow += weight * (verdict == "grow")
        flights += weight * n
    assert confirm + grow == pytest.approx(1.0)
    assert operating(rule.boundary, p, max_flights, calibration) == pytest.approx((confirm, grow, flights), rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("target, max_flights", [(0.99, 600), (0.97, 600), (0.9, 200), (0.6, 16), (0.99, 1000)])
def test_the_design_keeps_alpha_and_is_the_least_z_that_does(target, max_flights):
    rule = Confirmation.design(target, max_flights)
    assert rule.error <= rule.alpha == 0.05 and rule.z >= Z95
    assert operating(rule.boundary, target, max_flights)[0] == rule.error
    if rule.z > Z95:  # just below, the rule confirms a plan of rate `target` too often
        looser = boundary(target, max_flights, rule.z - 1e-5)
        assert operating(looser, target, max_flights)[0] > rule.alpha
    assert rule.confidence >= 0.95 and low(rule.boundary[0], rule.boundary[0], rule.z) >= target


def test_hand_built_cases():
    # the plain 95 % bound looked at after every flight: 381 flights with none failing, or
    # 563 with one, and it confirms a 0.99 plan 3.5 % of the time, not 2.5 %
    assert boundary(0.99, 600, Z95).tolist() == [381, 563]
    assert operating([381, 563], 0.99, 600)[0] == pytest.approx(0.99**381 + 381 * 0.01 * 0.99**562)
    assert Confirmation.design(0.99, 600).boundary == (381, 563)  # 3.5 % is within 5 %
    rule = Confirmation.design(0.99, 600, alpha=0.025)
    assert rule.boundary == (417,) and rule.error == pytest.approx(0.99**417)
    assert rule.decide([True] * 417) == ("confirmed", 417)
    assert rule.decide([True] * 200 + [False], calibration=60) == ("grow", 201)
    assert rule.decide([False], calibration=60) == ("fly", 60)
    assert rule.decide([]) == ("fly", 417)
