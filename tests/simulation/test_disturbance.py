"""Disturbance: defaults, ranges (errors name the field), Monte Carlo draws. No RotorPy needed."""

import numpy as np
import pytest

from swarmpath.errors import SwarmpathError
from swarmpath.simulation.disturbance import DRAW_AT_SEVERITY_1, MAX_WIND, Disturbance


def test_default_is_calm_and_exact():
    d = Disturbance()
    assert d.is_calm and d.wind_speed == 0.0
    rng = np.random.default_rng(0)
    assert np.all(d.start_offsets(4, rng) == 0)
    assert np.all(d.mass_factors(4, rng) == 1.0)
    assert np.all(d.gust_phases(4, rng) == 0)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"wind": (MAX_WIND, 1.0)}, "disturbance.wind"),
        ({"wind": (1.0,)}, "disturbance.wind"),
        ({"gust": (0.0, 6.0)}, "disturbance.gust"),
        ({"gust_frequency": 0.0}, "disturbance.gust_frequency"),
        ({"gust_spread": 1.5}, "disturbance.gust_spread"),
        ({"start_offset": -0.1}, "disturbance.start_offset"),
        ({"mass_error": 0.31}, "disturbance.mass_error"),
        ({"mass_spread": float("nan")}, "disturbance.mass_spread"),
        ({"mass_error": True}, "disturbance.mass_error"),
    ],
)
def test_out_of_range_values_are_rejected_by_name(kwargs, field):
    with pytest.raises(SwarmpathError, match=field):
        Disturbance(**kwargs)


def test_draws_stay_within_the_documented_ranges():
    rng = np.random.default_rng(1)
    for severity in (0.0, 0.3, 1.0):
        for _ in range(200):
            d = Disturbance.draw(rng, severity)
            assert d.wind_speed <= DRAW_AT_SEVERITY_1["wind"] * severity + 1e-12
            assert np.hypot(*d.gust) <= DRAW_AT_SEVERITY_1["gust"] * severity + 1e-12
            assert 0.05 - 1e-12 <= d.gust_frequency <= 1.0 + 1e-12
            assert abs(d.mass_error) <= DRAW_AT_SEVERITY_1["mass_error"] * severity + 1e-12
            assert d.start_offset == pytest.approx(DRAW_AT_SEVERITY_1["start_offset"] * severity)
    assert Disturbance.draw(rng, 0.0).is_calm
    with pytest.raises(SwarmpathError, match="severity"):
        Disturbance.draw(rng, 1.5)


def test_draw_is_reproducible_and_round_trips_through_a_dict():
    a = Disturbance.draw(np.random.default_rng(7), 0.8)
    b = Disturbance.draw(np.random.default_rng(7), 0.8)
    assert a == b
    assert Disturbance.from_dict(a.to_dict()) == a
    with pytest.raises(SwarmpathError, match="disturbance.speed is not a known key"):
        Disturbance.from_dict({"speed": 3})


def test_per_mav_realisations():
    d = Disturbance(start_offset=0.1, mass_error=0.1, mass_spread=0.05, gust=(1, 0), gust_frequency=0.5, gust_spread=0.5)
    rng = np.random.default_rng(3)
    offsets = d.start_offsets(1000, rng)
    assert offsets.shape == (1000, 2) and 0.09 < offsets.std() < 0.11
    factors = d.mass_factors(1000, rng)
    assert np.all((factors >= 1.05) & (factors <= 1.15))
    phases = d.gust_phases(1000, rng)
    assert np.all((phases >= 0) & (phases <= 0.5 / 0.5))
    w = d.wind_at(np.array([0.0, 0.5, 1.0]))  # 0.5 Hz: sin(0), sin(pi / 2), sin(pi)
    assert np.allclose(w, [[0, 0, 0], [1, 0, 0], [0, 0, 0]], atol=1e-12)


def test_named_levels_stay_within_their_bounds():
    from swarmpath.simulation.disturbance import LEVELS

    rng = np.random.default_rng(4)
    assert Disturbance.draw_level(rng, "calm") == Disturbance()
    for level in ("light", "moderate", "strong"):
        top = LEVELS[level]
        draws = [Disturbance.draw_level(rng, level) for _ in range(300)]
        assert max(d.wind_speed for d in draws) <= top["wind"] + 1e-12
        assert max(d.wind_speed for d in draws) > 0.9 * top["wind"]
        assert max(np.hypot(*d.gust) for d in draws) <= top["gust"] + 1e-12
        assert max(abs(d.mass_error) for d in draws) <= top["mass_error"] + 1e-12
        assert all(d.start_offset == top["start_offset"] and d.mass_spread == top["mass_spread"] for d in draws)
    assert LEVELS["light"]["wind"] == 1.5 and LEVELS["moderate"]["start_offset"] == 0.05
    # strong is severity 1, draw for draw
    assert Disturbance.draw_level(np.random.default_rng(9), "strong") == Disturbance.draw(np.random.default_rng(9), 1.0)
    with pytest.raises(SwarmpathError, match="level must be one of"):
        Disturbance.draw_level(rng, "hurricane")
