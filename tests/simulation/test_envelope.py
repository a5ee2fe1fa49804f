"""The tracking envelope: fitting against brute force, the loader's errors, the shipped
calibration's margins (monotone in level and target, small in calm and light air), and a
small flown check of the predicted success."""

import json
import math
from dataclasses import replace
import subprocess
import sys

import numpy as np
import pytest

from swarmpath.errors import SwarmpathError
from swarmpath.scenario.io import load_scenario, resolve_scenario
from swarmpath.simulation import envelope as env

BUNDLED_SMALL = ("corridor", "forest", "rooms", "forest-10", "plaza-20")
LEVELS = ("calm", "light", "moderate", "strong")


# ------------------------------------------------------------------ fitting


def test_fit_tail_matches_brute_force_quantiles_and_mean_excess():
    A = np.random.default_rng(1).gamma(2.0, 0.004, 5000)
    fit = env.fit_tail(A)
    for q, b in zip(env.BODY_QUANTILES, fit["body"]):
        assert b == np.sort(A)[math.ceil(q * (A.size - 1))]  # the 'higher' order statistic
    above = A[A > fit["u"]]
    assert fit["k"] == above.size and fit["sigma"] == pytest.approx((above - fit["u"]).mean())
    assert fit["sigma_low"] < fit["sigma"] < fit["sigma_high"] and fit["max"] == A.max()


def test_exceedance_is_never_below_the_empirical_share_in_the_body():
    A = np.random.default_rng(2).lognormal(-5, 0.6, 4000)
    fit = env.fit_tail(A)
    x = np.linspace(0, fit["u"], 200)
    brute = (A[None] > x[:, None]).mean(axis=1)
    assert np.all(env.exceedance(fit, x) >= brute - 1e-12)
    assert env.exceedance(fit, -0.001) == 1.0


def test_exponential_tail_recovers_an_exponential_and_its_interval_covers():
    """On exponential data the tail is exact: the model's exceedance at far slacks is the
    true one within the interval, and the 95 % interval of the scale covers the true scale
    in about 95 % of samples."""
    rng = np.random.default_rng(3)
    covered = 0
    for _ in range(200):
        fit = env.fit_tail(rng.exponential(0.01, 2000))
        covered += fit["sigma_low"] <= 0.01 <= fit["sigma_high"]
    assert 180 <= covered <= 199
    fit = env.fit_tail(rng.exponential(0.01, 200000))
    x = 0.08
    assert env.exceedance(fit, x, scale="sigma_low") <= math.exp(-x / 0.01) <= env.exceedance(fit, x, scale="sigma_high")


def test_fit_tail_of_too_few_windows_is_not_fitted():
    assert env.fit_tail(np.ones(env.MIN_WINDOWS - 1)) == {"n": env.MIN_WINDOWS - 1}


def _windows(rng, k, scale):
    demand = rng.uniform(0, 2.2, k)
    phase = rng.choice(3, k, p=[0.8, 0.15, 0.05])
    A = rng.exponential(scale * (1 + demand) * (1 + phase))
    return {"A": A, "demand": demand, "phase": phase}


def _synthetic_entry(scale=0.002, **meta):
    rng = np.random.default_rng(4)
    return env.fit_entry(_windows(rng, 60000, scale), _windows(rng, 60000, 1.4 * scale), **meta)


def test_fit_entry_bins_and_the_envelope_is_monotone_in_demand_and_start():
    e = env.Envelope(_synthetic_entry())
    x = np.full(6, 0.02)
    d = np.array([0.0, 0.3, 0.7, 1.2, 1.8, 2.2])
    for kind in ("mav", "pair"):
        run = e.exceedance(kind, x, d, 0)
        assert np.all(np.diff(run) >= 0)
        assert np.all(e.exceedance(kind, x, d, 1) >= run) and np.all(e.exceedance(kind, x, d, 2) >= e.exceedance(kind, x, d, 1))
    assert np.all(e.exceedance("pair", x, d, 0) >= e.exceedance("mav", x, d, 0))


def test_deviation_is_the_error_across_the_velocity_and_all_of_it_at_rest():
    E = np.array([[0.03, 0.04], [0.03, 0.04], [0.03, 0.04]])
    V = np.array([[2.0, 0.0], [0.0, -1.0], [0.01, 0.0]])
    assert np.allclose(env.deviation(E, V), [0.04, 0.03, 0.05])


def test_window_peaks_and_lows_are_per_window_extremes():
    t = np.arange(0, 3.5, 0.01)
    v = np.sin(7 * t)[:, None] * [1.0, 2.0]
    peaks, starts = env.window_peaks(t, v)
    lows, _ = env.window_lows(t, v)
    assert starts.tolist() == [0.0, 1.0, 2.0, 3.0]
    for w, s in enumerate(starts):
        sel = (t >= s - 1e-9) & (t < s + 1 - 1e-9)
        assert np.allclose(peaks[w], v[sel].max(axis=0)) and np.allclose(lows[w], v[sel].min(axis=0))


# ------------------------------------------------------------------ the loader


def _file(tmp_path, entries, **over):
    data = {"format": env.FORMAT, "entries": entries,
            "binding": {"obstacle_margin": 0.05, "separation_margin": 0.05, "range_margin": 0.02}, **over}
    path = tmp_path / "envelope.json"
    path.write_text(json.dumps(data))
    env._read.cache_clear()
    return path


def test_loader_names_the_file_and_the_combination_not_calibrated(tmp_path):
    path = _file(tmp_path, {"crazyflie/integral/light": _synthetic_entry()})
    assert env.load_entry("crazyflie", "integral", "light", path=path)["max_demand"] > 2
    with pytest.raises(SwarmpathError) as info:
        env.load_entry("hummingbird", "plain", "gale", path=path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "'gale'" in message and "levels: light" in message


def test_loader_errors_are_one_line(tmp_path):
    for path, text in ((tmp_path / "missing.json", None), (tmp_path / "bad.json", "{"),
                       (tmp_path / "other.json", json.dumps({"format": "x/1"}))):
        if text is not None:
            path.write_text(text)
        env._read.cache_clear()
        with pytest.raises(SwarmpathError) as info:
            env.load_entry(path=path)
        assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_margins_for_grows_with_the_target_and_refuses_a_demand_beyond_calibration(tmp_path):
    path = _file(tmp_path, {"crazyflie/integral/light": _synthetic_entry()})
    scenario = load_scenario(resolve_scenario("forest"))
    m = [env.margins_for(scenario, level="light", target=t, path=path) for t in (0.9, 0.99, 0.999)]
    for key in env.SAFETY_KEYS:
        assert m[0][key] <= m[1][key] <= m[2][key]
    assert m[0]["obstacle_margin"] < m[2]["obstacle_margin"]
    fast = replace(scenario, motion=replace(scenario.motion, max_acceleration=5.0))
    with pytest.raises(SwarmpathError, match="max_acceleration 5"):
        env.margins_for(fast, level="light", path=path)
    with pytest.raises(SwarmpathError, match="target"):
        env.margins_for(scenario, level="light", target=1.0, path=path)


# ------------------------------------------------------------------ the shipped calibration


def test_shipped_calibration_has_every_level_for_the_default_and_every_combination():
    env._read.cache_clear()
    data = env._read(str(env.CALIBRATION))
    assert data["created"] and data["commit"] and data["window_s"] == env.WINDOW_S
    for vehicle in ("crazyflie", "hummingbird"):
        for controller in ("plain", "feedforward", "integral"):
            for level in LEVELS:
                e = env.load_entry(vehicle, controller, level)
                assert sum(e["flights"].values()) >= 1 and e["windows"]["mav"] > 0


@pytest.mark.parametrize("name", BUNDLED_SMALL)
def test_margins_are_monotone_in_level_and_small_in_calm_and_light_air(name):
    scenario = load_scenario(resolve_scenario(name))
    m = {level: env.margins_for(scenario, level=level) for level in LEVELS}
    for key in env.SAFETY_KEYS:
        values = [m[level][key] for level in LEVELS]
        assert all(np.isfinite(values)) and values == sorted(values), (key, values)
        assert m["calm"][key] <= 0.08 and m["light"][key] <= 0.12
    hi = env.margins_for(scenario, level="light", target=0.999)
    assert all(hi[k] >= m["light"][k] for k in env.SAFETY_KEYS)


def test_envelope_imports_neither_torch_nor_rotorpy():
    code = ("import sys, swarmpath, swarmpath.simulation.envelope as e; e.margins_for(swarmpath.load_scenario('corridor'), "
            "level='light'); print(any(m in sys.modules for m in ('torch', 'rotorpy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_predicted_success_reads_the_plan_s_slacks():
    """A plan kept 3 cm off every rule is predicted to fly in light air far more often than
    the same path timed against the rules as written (which grazes a corner)."""
    import swarmpath
    from swarmpath.pipeline import planning_checker
    from swarmpath.scenario.io import with_safety
    from swarmpath.timing.parametrise import parametrise

    scenario = swarmpath.load_scenario("forest")
    margins = {k: 0.03 for k in env.SAFETY_KEYS}
    W = swarmpath.run(with_safety(scenario, margins), seed=1).final.W
    kept = parametrise(W, planning_checker(with_safety(scenario, env.timing_margins(margins))), profile="snap")
    p, low, high, rules = env.predicted_success(scenario, kept, margins, level="calm", per_rule=True)
    assert 0 <= low <= p <= high <= 1 and set(rules) == set(env.SAFETY_KEYS)
    W0 = swarmpath.run(scenario, seed=1, margins="none").final.W
    grazing = parametrise(W0, planning_checker(scenario), profile="snap")
    p0, _, _ = env.predicted_success(scenario, grazing, level="light")
    p1, _, _ = env.predicted_success(scenario, kept, margins, level="light")
    assert p1 > p0 and p0 < 0.5


@pytest.mark.slow
def test_predicted_success_agrees_with_a_few_flights():
    """Light air, forest with the margins margins_for chooses: predicted >= 0.9, and of 12
    flights at least 10 keep every rule (a tolerant check: the batch is small)."""
    pytest.importorskip("rotorpy")
    import swarmpath
    from swarmpath.geometry.feasibility import FeasibilityChecker
    from swarmpath.pipeline import planning_checker
    from swarmpath.scenario.io import with_safety
    from swarmpath.simulation import Disturbance, judge, simulate_teams
    from swarmpath.timing.parametrise import parametrise

    scenario = swarmpath.load_scenario("forest")
    margins = env.margins_for(scenario, level="light")
    W = swarmpath.run(with_safety(scenario, margins), seed=1).final.W
    timing = parametrise(W, planning_checker(with_safety(scenario, env.timing_margins(margins))), profile="snap")
    p, low, high = env.predicted_success(scenario, timing, margins, level="light")
    assert low >= 0.9
    seeds = range(900, 912)
    flights = simulate_teams(scenario, timing.path, [Disturbance.draw_level(np.random.default_rng(s), "light")
                                                     for s in seeds], rngs=[np.random.default_rng(s) for s in seeds])
    checker = FeasibilityChecker(scenario)
    assert sum(judge(f, checker, scenario).feasible for f in flights) >= 10


def test_the_api_exposes_the_envelope():
    import swarmpath

    scenario = swarmpath.load_scenario("corridor")
    assert swarmpath.margins_for(scenario, level="light") == env.margins_for(scenario, level="light")
    with pytest.raises(SwarmpathError, match="no calibration"):
        swarmpath.margins_for(scenario, level="light", vehicle="blimp")
