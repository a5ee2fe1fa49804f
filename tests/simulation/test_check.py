"""simulation.check: N draws of a level flown and counted, against the same draws flown one
by one with fly_batch (an independent path: its own timing, Reference and judging)."""

import numpy as np
import pytest

from conftest import make_scenario
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.metrics import SLACK_NAMES
from swarmpath.simulation import Disturbance, check, fly_batch
from swarmpath.simulation.montecarlo import draw_seed
from swarmpath.stats import wilson
from swarmpath.timing.parametrise import parametrise

pytest.importorskip("rotorpy")


def tight():
    """MAVs 0 and 1 meet 3 mm over min_separation, MAV 2 passes 3 mm under an obstacle:
    moderate wind breaks some flights (3 of 8 draws of seed 4 succeed), on either rule."""
    scenario = make_scenario(world={"bounds": [0, 0, 14, 10], "obstacles": [[[6.5, 7.5], [7.5, 7.5], [7.5, 9], [6.5, 9]]],
                                    "goal_areas": [[[11, 3], [13, 3], [13, 9], [11, 9]]]},
                             team={"start": [[2, 3], [2, 6], [2, 8]]},
                             constraints={"min_separation": 0.5, "max_range": 4.0})
    W = np.array([[[2, 3], [2, 6], [2, 8]], [[6, 4.7485], [6, 5.2515], [6, 7.497]], [[11, 4], [11, 6], [11, 7.497]]])
    return scenario, W


@pytest.mark.slow
def test_counts_equal_the_same_draws_flown_one_by_one():
    scenario, W = tight()
    path = parametrise(W, FeasibilityChecker(scenario), profile="smooth").path
    calls = []
    result = check(scenario, path, level="moderate", flights=8, seed=4, progress=lambda done, ok: calls.append((done, ok)))
    seeds = [draw_seed(4, j) for j in range(8)]
    assert result.seeds == tuple(seeds) and len(set(seeds)) == 8
    alone = [fly_batch(scenario, W, profile="smooth", disturbances=[Disturbance.draw_level(np.random.default_rng(s), "moderate")],
                       seeds=[s])[0] for s in seeds]
    feasible = [r["feasible"] for r in alone]
    assert 0 < sum(feasible) < 8, "the case should hold successes and failures"
    assert {"obstacles", "separation"} <= set(result.first_violations)
    assert result.successes == sum(feasible) and result.flights == 8 and result.success == sum(feasible) / 8
    assert (result.wilson_low, result.wilson_high) == wilson(sum(feasible), 8)
    rules = {}
    for r in alone:
        if r["violations"]:
            rules[r["violations"][0]["rule"]] = rules.get(r["violations"][0]["rule"], 0) + 1
    assert dict(result.first_violations) == rules
    for name in SLACK_NAMES:
        assert result.least_slacks[name] == pytest.approx([r["slacks"][name] for r in alone], abs=1e-12)
    assert [c[0] for c in calls] == list(range(1, 9)) and calls[-1][1] == result.successes
    assert all(b[1] - a[1] in (0, 1) for a, b in zip(calls, calls[1:]))


def test_calm_air_and_bad_input():
    scenario, W = tight()
    path = parametrise(W, FeasibilityChecker(scenario), profile="smooth").path
    calm = check(scenario, path, level="calm", flights=2)
    assert calm.successes == 2 and calm.first_violations == {}
    assert np.all(calm.least_slacks["separation_slack"] > 0)
    with pytest.raises(SwarmpathError, match="level must be one of"):
        check(scenario, path, level="breezy", flights=2)
    with pytest.raises(SwarmpathError, match="flights must be >= 1"):
        check(scenario, path, flights=0)
